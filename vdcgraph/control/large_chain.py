"""VDC of a chain of flexible links whose frames turn through any angle (docs/theory.md section 6b, "chains").

A pivot base (the shoulder motor's hub), then ``link (-> joint -> link)* -> end effector``
(``graph.limits`` rule 8), under the large-motion plant. Each link's law is the seed paper's law (12) written in the *reference frame*
of that link: the frame the link would have if the arm were rigid and followed its desired angles exactly
(angle Theta_i = theta_d + the desired joint angles q_d up to link i, origin at the rigid arm's joint).
The joints' q_d(t) are the task's ``joints``; the shoulder's theta_d(t) is read off the tip task as in
robots/rotary_large.yaml, ``y_d = L theta_d + sum_j L_j q_d,j`` (L the whole length, L_j the length beyond
joint j: the rigid arm's tip position to first order, so that the robot's small-motion model is today's
controller with the same task). The reference
frames' motion is known ahead of time, with its exact time derivatives, from the joint trajectories; it
enters each link's required field as the known inertial loading of section 6b,

    rho (Z_r,tt + a_y,i(t) + alpha_i(t) x) + EI Z_r'''' = 0,

Z the lateral offset of a material point from the reference frame's x axis, a_y,i the reference origin's
lateral acceleration in the frame's own axes (it carries the Coriolis and centripetal terms of the whole
rigid chain), alpha_i the frame's angular acceleration. The lift Y = Z + A + x Theta (A_tt = a_y) turns it
into today's series (:func:`vdcgraph.control.series.series_jet_transfer`) on the jets of Y.

Between link i-1's tip and link i's base (a joint, reference rotation q_d,i):

- positions:   Z_r,i(0) = cos(q_d,i) Z_r,i-1(l)   (link i-1 is axially rigid: its tip moves laterally);
- slopes:      Z_r,i-1'(l) = Z_r,i'(0) - (q_r,i - q_d,i);
- wrenches:    f_T,i-1 = cos(q_d,i) f_B,i + sin(q_d,i) N_B,i,   m_T,i-1 = m_B,i,
               N_T,i-1 = cos(q_d,i) N_B,i - sin(q_d,i) f_B,i            (F_T = U F_B, U the rotation);
- axial force: N_B,i = rho_i l_i (a_x,i - omega_i^2 l_i / 2) + rho_i l_i (sin(q_d,i) Z_r,i-1(l))_tt + N_T,i

(products with the time-varying cos, sin taken with Leibniz's rule on the jets, so that every jet is the
true time derivative). The inner tips' lateral values Z_r,i-1(l) and the end effector's tip slope are
*released*: solved each sample so that every cut's position relation holds and the pin's required
position is zero. The propagation is affine in them, so one pass with the unknowns as extra
columns and one small linear solve give everything. The hub's required angle is link 1's required base
slope; the joints follow ``q_r = q_d + int lambda_q (q_d - q)`` through the jet filter, as in
:mod:`vdcgraph.control.solver`. Commands: ``m_B = m_rB,1 + k_mB LP(omega_r - omega)`` (51)-(52) and
``tau_i = m_rB,i + k_q,i LP(qd_r,i - qd_i)``.

Dropped (measured in docs/theory.md section 6b): the spin terms of each link's lateral equation
(-rho omega^2 Z, -(N Z')'), the Coriolis and tangential terms of the small relative motion
(2 omega X_t, alpha X_rel in the lateral, alpha Z and 2 omega Z_t in the axial equation).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.blocks import Blocks
from vdcgraph.control.jet import jet_filter
from vdcgraph.control.series import series_jet_transfer
from vdcgraph.control.solver import _cascade, _damper, tip_integrals
from vdcgraph.control.trajectory import trajectory_jet
from vdcgraph.subsystems.end_effector import required_tip_wrench

__all__ = ["CUT_ROWS", "ChainLargeVDC", "build_chain_controller", "leibniz", "sin_cos_jets"]

#: Rows of every cut log entry: velocity and wrench components in a side's reference frame
#: (axial [m/s | N], lateral [m/s | N], angular [rad/s | N m]).
CUT_ROWS = ("x", "y", "w")
# Per link, the measured positions in its reference frame (axial X, lateral Z, angle Z') at both ends.
_GEOMETRY = ("X(0)", "Z(0)", "X(l)-l", "Z(l)", "Z'(0)", "Z'(l)")


def leibniz(g: NDArray[np.float64]) -> NDArray[np.float64]:
    """The matrix of ``x -> g x`` on jets (time derivatives 0..J-1): ``(g x)^(n) = sum C(n, m) g^(n-m) x^(m)``.

    Parameters
    ----------
    g : ndarray, shape (J,)
        Jets of a known signal g(t).
    """
    binom, index, lower = _leibniz_pattern(g.size)
    return binom * g[index] * lower


@functools.cache
def _leibniz_pattern(J: int) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    n, m = np.indices((J, J))
    lower = (m <= n).astype(float)
    binom = np.array([[math.comb(i, k) if k <= i else 0 for k in range(J)] for i in range(J)], dtype=float)
    return binom, np.where(m <= n, n - m, 0), lower


def _mul(f: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Jets of the product f g (derivative jets, Leibniz)."""
    return leibniz(g) @ f


def sin_cos_jets(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Jets of sin(q(t)) and cos(q(t)) from the jets of q (Taylor-coefficient recurrences).

    Parameters
    ----------
    q : ndarray, shape (J,) or (J, ...)
        q and its time derivatives [rad, rad/s, ...] (along axis 0; further axes are independent signals).
    """
    q = np.asarray(q, dtype=float)
    J = q.shape[0]
    fac = [math.factorial(k) for k in range(J)]
    one = q.ndim == 1  # one signal (the 1 kHz loop): Python floats, several times faster than numpy scalars
    sin, cos = (math.sin, math.cos) if one else (np.sin, np.cos)
    qv = q.tolist() if one else q
    qt = [qv[k] * (k / fac[k]) for k in range(J)]  # k q_k, q_k the Taylor coefficients
    s = [sin(qv[0])] + [0.0] * (J - 1)
    c = [cos(qv[0])] + [0.0] * (J - 1)
    for k in range(1, J):
        s[k] = sum(qt[j] * c[k - j] for j in range(1, k + 1)) / k
        c[k] = -sum(qt[j] * s[k - j] for j in range(1, k + 1)) / k
    scale = np.array(fac, dtype=float).reshape((J,) + (1,) * (q.ndim - 1))
    return np.array(s) * scale, np.array(c) * scale


def _shift(x: NDArray[np.float64], by: int) -> NDArray[np.float64]:
    """Jets of the ``by``-th time derivative (truncated at the top: the highest entries are zero)."""
    out = np.zeros_like(x)
    out[: x.shape[0] - by] = x[by:]
    return out


@dataclass
class _Link:
    name: str
    rho: float
    EI: float
    length: float
    T: NDArray[np.float64]  # series jet transfer, tip jets -> base jets


@dataclass
class _Joint:
    name: str
    k_q: float
    lambda_q: float
    pole: float | None
    order: int
    trajectory: Any


@dataclass
class ChainLargeVDC:
    """Readable large-motion VDC of a serial chain on a clamped base (module notes).

    Attributes
    ----------
    dT : float
        Control period [s].
    K : int
        Series order (jets J = 2K + 2).
    links, joints : list
        Joint i (i >= 1) sits between link i-1 and link i; ``joints[i - 1]``.
    k_mB, hub_pole, hub_order : float, float or None, int
        The hub's damper gain [N m s] and its low-pass cascade (``controller.base_damper``).
    tip : EndEffectorParams
        (47)-(50).
    trajectory : trajectory config
        The tip task y_d(t) [m] (the shoulder's theta_d, module notes).
    meas_at : dict
        Position of each needed measurement in the plant's measurement vector.
    cut_log : bool
        Also write the per-cut columns (:attr:`log_names`) for an audit.
    """

    dT: float
    K: int
    cutoff: float
    links: list[_Link]
    joints: list[_Joint]
    k_mB: float
    hub_pole: float | None
    hub_order: int
    tip: Any
    trajectory: Any
    meas_at: dict[str, int]
    n_meas: int
    input_names: tuple[str, ...]
    cut_log: bool = True
    path: Any = None  # a TipPathKinematics (task.path): the joints' desired angles from the tip path
    blocks: Blocks = field(default_factory=Blocks)

    def __post_init__(self) -> None:
        self.J = 2 * self.K + 2
        n = len(self.links)
        b = self.blocks
        b.add("meas_prev", 2 + n + 6 * n, ["previous tip Z(l)", "previous tip Z'(l)", "previous hub angle"]
              + [f"previous {j.name}.q" for j in self.joints]
              + [f"previous {ln.name} {q}" for ln in self.links for q in _GEOMETRY])
        b.add("tip_int", 1, ["tip Z_r(l) integrator (its slope is released)"])
        n_int = 2 if self.tip.k_fI > 0.0 or self.tip.k_mI > 0.0 else 0
        b.add("tip_wrench_int", n_int, ["integral of the tip velocity error (49)",
                                        "integral of the tip angular velocity error (50)"][:n_int])
        b.add("joint_int", n - 1, [f"{j.name} q_r integrator" for j in self.joints])
        names = ["Z_r(l) feedback", "Z_r'(l)", "Z_r''(l)", "Z_r'''(l)"] + [f"{j.name} q_r feedback" for j in self.joints]
        b.add("jets", len(names) * self.J, [f"jet filter of {m}: derivative {d}" for m in names for d in range(self.J)])
        b.add("hub.damper", self.hub_order, [f"hub damper filter {i + 1}" for i in range(self.hub_order)])
        for j in self.joints:
            b.add(f"{j.name}.damper", j.order, [f"{j.name} damper filter {i + 1}" for i in range(j.order)])
        self._jet = jet_filter(self.J, self.cutoff, self.dT)
        self._nu = self.J * n  # unknowns: the tip slope's jets, then every inner tip's lateral jets
        self.n_state = b.size
        self.last: dict[str, Any] = {}
        lengths = np.array([ln.length for ln in self.links])
        self._beyond = np.array([lengths[i:].sum() for i in range(n)])  # L, then L_j beyond joint j

    # ------------------------------------------------------------------ interface
    @property
    def n_ref(self) -> int:
        return self.J * (1 + len(self.joints))

    @property
    def log_names(self) -> tuple[str, ...]:
        out = ["f_Tr", "m_Tr", "tip_Z", "tip_Zp", "theta_r", "omega_r", "m_Br", "m_B"]
        out += [f"{j.name}.{q}" for j in self.joints for q in ("q_r", "qd_r", "tau_r", "tau")]
        if self.cut_log:
            for i in range(1, len(self.links)):
                for side in ("A", "B"):
                    out += [f"cut{i}.{side}.{v}_{r}" for v in ("V_r", "V", "F_r") for r in CUT_ROWS]
                out.append(f"cut{i}.U")
        return tuple(out)

    def state_labels(self) -> list[str]:
        return self.blocks.labels()

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rows: the tip task's jets [m], then each joint's desired angle jets [rad] (J each).

        With a tip path (``task.path``) the desired angles come from its inverse kinematics
        (:mod:`vdcgraph.control.tip_path`) and the first block is ``L theta_d + sum_j L_j q_d,j`` (what
        :meth:`desired_angles` reads back)."""
        if self.path is not None:
            q = self.path.joint_jets(np.atleast_1d(t), self.J - 1)  # (n, J, len(t))
            y = np.tensordot(self._beyond, q, axes=1)
            return np.vstack([y] + list(q[1:])).T.copy()
        parts = [trajectory_jet(self.trajectory, t, self.J - 1)]
        parts += [trajectory_jet(j.trajectory, t, self.J - 1) for j in self.joints]
        return np.vstack(parts).T.copy()

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.zeros(self.n_state)
        lifted, _ = self._lift(meas, self.desired_angles(self.reference(np.zeros(1))[0]))
        s[self.blocks["meas_prev"]] = lifted
        return s

    def desired_angles(self, ref: NDArray[np.float64]) -> NDArray[np.float64]:
        """The desired hub angle theta_d and joint angles q_d [rad] (rows of ``ref``; each row's jets when
        ``ref`` is one reference row): ``theta_d = (y_d - sum_j L_j q_d,j) / L`` (module notes)."""
        J, n = self.J, len(self.links)
        R = np.atleast_2d(ref)
        out = np.zeros((R.shape[0], n, J))
        out[:, 0] = R[:, :J]
        for i in range(1, n):
            out[:, i] = R[:, J * i: J * (i + 1)]
            out[:, 0] -= self._beyond[i] * out[:, i]
        out[:, 0] /= self._beyond[0]
        return out[0] if ref.ndim == 1 else out

    def desired_tip(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Desired tip position in the plane [m]: the rigid arm at the desired angles (pin at the origin,
        the plant starts straight along +x)."""
        q = self.desired_angles(ref)[:, :, 0]
        th = np.cumsum(q, axis=1)
        L = np.array([ln.length for ln in self.links])
        return (L * np.cos(th)).sum(axis=1), (L * np.sin(th)).sum(axis=1)

    # ------------------------------------------------------------------ kinematics
    def _reference_frames(self, qd: NDArray[np.float64]) -> list[dict[str, Any]]:
        """Every reference frame's angle jets, its origin's acceleration jets in its axes (a_x, a_y), the
        rotation from the previous frame (sin, cos jets of q_d) and the link's reference axial force."""
        J = self.J
        out = []
        theta = np.zeros(J)
        ax = np.zeros(J)
        ay = np.zeros(J)
        for i, ln in enumerate(self.links):
            q = qd[i]
            sq, cq = sin_cos_jets(q)
            if i > 0:  # carry the previous origin's acceleration to this joint, then rotate by q_d,i
                prev, lp = out[-1], self.links[i - 1].length
                X = prev["ax"] - lp * prev["w2"]
                Y = prev["ay"] + lp * _shift(prev["theta"], 2)
                ax, ay = _mul(X, cq) + _mul(Y, sq), _mul(Y, cq) - _mul(X, sq)
            theta = theta + q
            w2 = _mul(_shift(theta, 1), _shift(theta, 1))
            out.append({"theta": theta.copy(), "ax": ax, "ay": ay, "w2": w2, "s": sq, "c": cq,
                        "N_ref": ln.rho * ln.length * (ax - 0.5 * ln.length * w2)})
        return out

    def _lift(self, meas: NDArray[np.float64], qd: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[Any]]:
        """Measured positions in the reference frames: the tip's Z(l), Z'(l), the hub and joint angles, every
        link's ``_GEOMETRY`` (X axial, Z lateral, Z' the angle to the link's reference frame) [m, rad]."""
        m = self.meas_at
        phi = 0.0
        o = np.array([meas[m["base.x"]], meas[m["base.y"]]])
        od = o.copy()
        th_d = 0.0
        rows: list[float] = []
        qs = []
        for i, ln in enumerate(self.links):
            q = meas[m["base.phi"]] if i == 0 else meas[m[f"{self.joints[i - 1].name}.q"]]
            qs.append(q)
            phi = phi + q
            th_d = th_d + qd[i, 0]
            c, s = math.cos(phi), math.sin(phi)
            w, wp = meas[m[f"{ln.name}.yl"]], meas[m[f"{ln.name}.ypl"]]
            p = o + np.array([c * ln.length - s * w, s * ln.length + c * w])
            e = np.array([math.cos(th_d), math.sin(th_d)])
            nrm = np.array([-e[1], e[0]])
            tip_angle = phi + wp
            rows += [float((o - od) @ e), float((o - od) @ nrm), float((p - od) @ e) - ln.length,
                     float((p - od) @ nrm), phi - th_d, tip_angle - th_d]
            z_l, zp_l = rows[-3], rows[-1]
            od = od + ln.length * e
            o = p
            phi = tip_angle
        return np.array([z_l, zp_l] + qs + rows), qs

    # ------------------------------------------------------------------ the step
    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """One sample: required variables tip to base (one affine pass and a release solve), then commands."""
        B, J, dT = self.blocks, self.J, self.dT
        n = len(self.links)
        qd = self.desired_angles(ref)
        lifted, _ = self._lift(meas, qd)
        prev = B["meas_prev"]
        vd = (lifted - s[prev]) / dT  # (38)
        s[prev] = lifted
        tip_link = self.links[-1]
        # (47)-(50) at the end effector, in the last link's reference frame (the desired tip is at Z = 0).
        fb_f = self.tip.lambda_f * (0.0 - lifted[0])
        fb_m = self.tip.lambda_m * (0.0 - lifted[1])
        vr_l, wr_l = fb_f, fb_m
        et_f, et_m = vr_l - vd[0], wr_l - vd[1]
        int_f, int_m = tip_integrals(s, B["tip_wrench_int"], dT, et_f, et_m)
        f_Tr, m_Tr = required_tip_wrench(self.tip, et_f, et_m, int_f, int_m)
        ti, ji = B["tip_int"].start, B["joint_int"].start
        s[ti] += dT * fb_f
        for i, j in enumerate(self.joints):
            s[ji + i] += dT * j.lambda_q * (qd[i + 1, 0] - lifted[3 + i])
        sig = np.array([s[ti], 0.0, -m_Tr / tip_link.EI, f_Tr / tip_link.EI] + [s[ji + i] for i in range(n - 1)])
        X = s[B["jets"]].reshape(-1, J)
        D = self._jet.step_many(X, sig)
        s[B["jets"]] = X.reshape(-1)
        tip = D[:4, :J].copy()
        dq = [np.zeros(J)] + [D[4 + i, :J].copy() for i in range(n - 1)]  # q_r - q_d (the hub's: released)
        frames = self._reference_frames(qd)
        rows, _ = self._propagate(tip, dq, frames)
        dq[0] = rows[0]["Zp0"]  # the hub: link 1's required base slope in its reference frame
        # Commands: (51)-(52) at the hub, tau_i = m_rB,i + k_q LP(qd_r - qd) at the joints.
        omega_r = qd[0, 1] + dq[0][1]
        m_Br = rows[0]["m_B"][0]
        m_B = m_Br + self.k_mB * _cascade(s, B["hub.damper"], self.hub_pole, omega_r - vd[2])
        cmds = [m_B]
        jlog: list[float] = []
        for i, j in enumerate(self.joints, start=1):
            qd_r = qd[i, 1] + dq[i][1]
            tau_r = rows[i]["m_B"][0]
            tau = tau_r + j.k_q * _cascade(s, B[f"{j.name}.damper"], j.pole, qd_r - vd[2 + i])
            cmds.append(tau)
            jlog += [qd[i, 0] + dq[i][0], qd_r, tau_r, tau]
        u[:] = cmds
        self.last = {"rows": rows, "frames": frames, "dq": dq, "lifted": lifted, "vd": vd}
        if log is not None:
            out = [f_Tr, m_Tr, lifted[0], lifted[1], qd[0, 0] + dq[0][0], omega_r, m_Br, m_B] + jlog
            if self.cut_log:
                out += self._cut_columns(rows, frames, qd, lifted, vd)
            log[:] = out

    def _propagate(self, tip: NDArray[np.float64], dq: list[NDArray[np.float64]], frames: list[dict[str, Any]]
                   ) -> tuple[list[dict[str, NDArray[np.float64]]], NDArray[np.float64]]:
        """Tip to base with the released values as extra columns, then the release solve (module notes).

        Returns every link's base and tip rows (jets, values after the solve) and the released values.
        """
        J, nu = self.J, self._nu
        n = len(self.links)
        nc = 1 + nu
        eye = np.eye(J)

        def unknown(k: int) -> NDArray[np.float64]:  # block k of the unknowns as an affine jet quantity
            v = np.zeros((J, nc))
            v[:, 1 + k * J: 1 + (k + 1) * J] = eye
            return v

        def known(x: NDArray[np.float64]) -> NDArray[np.float64]:
            v = np.zeros((J, nc))
            v[:, 0] = x
            return v

        loc = np.zeros((4, J, nc))
        loc[0, :, 0] = tip[0]
        loc[1] = unknown(0)  # the end effector's tip slope, released
        loc[2, :, 0], loc[3, :, 0] = tip[2], tip[3]
        N_T = np.zeros((J, nc))
        cons: list[NDArray[np.float64]] = []
        rows: list[dict[str, NDArray[np.float64]]] = [{} for _ in range(n)]
        for i in range(n - 1, -1, -1):
            ln, fr = self.links[i], frames[i]
            A = np.concatenate([[0.0, 0.0], fr["ay"][: J - 2]])  # A_tt = a_y (its position is arbitrary)
            Y = loc.copy()
            Y[0, :, 0] += A + ln.length * fr["theta"]
            Y[1, :, 0] += fr["theta"]
            base = (ln.T @ Y.reshape(4 * J, nc)).reshape(4, J, nc)
            Z0, Zp0 = base[0].copy(), base[1].copy()
            Z0[:, 0] -= A
            Zp0[:, 0] -= fr["theta"]
            f_B, m_B = ln.EI * base[3], -ln.EI * base[2]
            N_B = known(fr["N_ref"]) + N_T
            r = {"Z0": Z0, "Zp0": Zp0, "f_B": f_B, "m_B": m_B, "Zl": loc[0], "Zpl": loc[1],
                 "m_T": -ln.EI * loc[2], "f_T": ln.EI * loc[3], "N_T": N_T}
            if i == 0:
                cons.append(Z0)  # the clamp: the required base position is zero (the slope is the shoulder's)
                r["N_B"] = N_B
                rows[i] = r
                break
            a_prev = unknown(i)  # link i-1's tip lateral value, released
            Lc, Ls = leibniz(fr["c"]), leibniz(fr["s"])
            N_B = N_B + ln.rho * ln.length * _shift(Ls @ a_prev, 2)  # the origin's axial acceleration
            r["N_B"] = N_B
            rows[i] = r
            cons.append(Z0 - Lc @ a_prev)
            prev = self.links[i - 1]
            f_T = Lc @ f_B + Ls @ N_B
            N_T = Lc @ N_B - Ls @ f_B
            loc = np.zeros((4, J, nc))
            loc[0] = a_prev
            loc[1] = Zp0 - known(dq[i])
            loc[2] = -m_B / prev.EI
            loc[3] = f_T / prev.EI
        C = np.vstack(cons)
        sol = np.linalg.solve(C[:, 1:], -C[:, 0])
        x = np.concatenate([[1.0], sol])
        return [{k: v @ x for k, v in r.items()} for r in rows], sol

    def _cut_columns(self, rows: list[dict[str, NDArray[np.float64]]], frames: list[dict[str, Any]],
                     qd: NDArray[np.float64], lifted: NDArray[np.float64], vd: NDArray[np.float64]) -> list[float]:
        """Per inner cut, both sides: V_r, V, F_r in the side's reference frame (docs/theory.md section 6b).

        V is the point's velocity relative to the reference motion, in the reference frame's axes:
        (X_t - omega Z, Z_t + omega X, angular rate relative to the frame); the reference velocities cancel
        in V_r - V, which is the physical velocity error. F_r = (N, f, m).
        """
        out: list[float] = []
        n = len(self.links)
        geo = 2 + n  # where the links' _GEOMETRY starts in the lifted vector
        for i in range(1, n):
            a, b = rows[i - 1], rows[i]
            fa, fb = frames[i - 1], frames[i]
            wa, wb = fa["theta"][1], fb["theta"][1]
            # side A: link i-1's tip (axially rigid: X_r = 0)
            Za = a["Zl"]
            Vr_A = [-wa * Za[0], Za[1], a["Zpl"][1]]
            pa = geo + 6 * (i - 1)
            V_A = [vd[pa + 2] - wa * lifted[pa + 3], vd[pa + 3] + wa * lifted[pa + 2], vd[pa + 5]]
            F_A = [a["N_T"][0], a["f_T"][0], a["m_T"][0]]
            # side B: link i's base, X_r = sin(q_d) Z_r,i-1(l)
            Xb = _mul(Za, fb["s"])
            Zb = b["Z0"]
            Vr_B = [Xb[1] - wb * Zb[0], Zb[1] + wb * Xb[0], b["Zp0"][1]]
            pb = geo + 6 * i
            V_B = [vd[pb] - wb * lifted[pb + 1], vd[pb + 1] + wb * lifted[pb], vd[pb + 4]]
            F_B = [b["N_B"][0], b["f_B"][0], b["m_B"][0]]
            out += Vr_A + V_A + F_A + Vr_B + V_B + F_B + [float(qd[i, 0])]
        return out



def build_chain_controller(model: Any, dT: float) -> ChainLargeVDC:
    """The large-motion chain law of a robot accepted by rule 8 of ``vdcgraph.graph.limits``."""
    from vdcgraph.graph import signals
    from vdcgraph.graph.limits import vdc_limits

    limits = vdc_limits(model)
    if limits:
        raise NotImplementedError("; ".join(f"{lim.where}: {lim.message}" for lim in limits))
    cfg = model.controller
    K = int(cfg.series_order)
    links: list[_Link] = []
    joints: list[_Joint] = []
    for i in model.base_to_tip:  # rule 8: beams and hinges alternate between the base and the end effector
        sub = model.subsystems[int(i)]
        p = sub.params
        if sub.index == model.root or sub.type_info.carries_task:
            continue
        if sub.type_info.behaviour.beam:
            links.append(_Link(sub.name, float(p.rho), float(p.EI), float(p.length),
                               series_jet_transfer(K, float(p.rho), float(p.EI), float(p.length))))
        else:
            pole, order = _damper(getattr(p, "damper", None), dT)
            joints.append(_Joint(sub.name, float(p.k_q), float(p.lambda_q), pole, order,
                                 model.task.joint_trajectory(sub.name)))
    sensors = signals.large_motion_sensor_signals(model)
    at = {s.name: k for k, s in enumerate(sensors)}
    root = model.subsystems[model.root]
    for q in ("x", "y", "phi"):
        at[f"base.{q}"] = at[f"{root.name}.{q}"]
    hub_pole, hub_order = _damper(cfg.base_damper, dT)
    path = model.task.path
    if path is not None:
        from vdcgraph.control.tip_path import TipPathKinematics

        path = TipPathKinematics(np.array([ln.length for ln in links]), path)
    return ChainLargeVDC(path=path, dT=dT, K=K, cutoff=float(cfg.jet_cutoff), links=links, joints=joints,
                         k_mB=float(root.params.k_mB or 0.0), hub_pole=hub_pole, hub_order=hub_order,
                         tip=next(s for s in model.subsystems if s.type_info.carries_task).params, trajectory=model.task.trajectory,
                         meas_at=at, n_meas=len(sensors), input_names=tuple(signals.input_names(model)))
