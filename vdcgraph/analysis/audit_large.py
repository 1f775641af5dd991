"""The audit of a large-motion run (issue 15's Audit item; docs/theory.md section 6b, "Audit").

Judged, from the controller's own logged values:

``cut.<i>``  every inner cut of the chain law (:mod:`vdcgraph.control.large_chain`), from both sides: link i's
             tip in its frame A and link i+1's base in frame B, joined by the joint angle ``cut<i>.U``. The
             required wrenches agree (``F_rA = U F_rB``), the required translation velocities and the velocity
             errors agree (``U^T dV_A = dV_B``), and the required wrench's virtual power agrees up to the joint's
             own rate error, integrated over the run, relative to the gross flow.
``hub.law``  the hub's law identity ``m_B - m_Br = k_mB LP(omega_r - omega)`` with the velocity error
             recomputed from the measured hub angle (backward differences (38), the damper's low-passes).
``outer.hub`` the hub port's net energy into the nu's, ``(omega_r - omega)(m_Br - m_B)``, over its gross flow.

Judged, with the plant's state (a ``simulate`` observer keeps it, with the law's required rows):

``cut.<i>.actual``  the same cut with the actual wrench: the force on what lies beyond the joint is the rate of
             that part's linear momentum (:meth:`~vdcgraph.plant.large_motion.LargeMotionPlant.link_momentum_rate`),
             the moment the motor torque; all rows, over the hold intervals.
``joint.<j>.dissipation``  the energy ``(qd_r - qd)(tau_r - tau)`` (the plant's exact qd) puts into the nu's.
``budget.<end effector>``  its budget in the law's sampled view (as for small motion).

``budget.<link>``  every link's budget (a single link on a pivot, each link of a chain): its nu in its reference
             frame against the integral of its flows, the dropped terms, the plant's damping and geometric
             stiffness (the last two as generalized forces on the modal coordinates: they do no work on the
             frame's turn); the flows by Simpson on :func:`flow_subintervals` sub-intervals per hold interval.

Reported, not judged (:data:`BUDGET_GAP`): the sum of nu.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vdcgraph.errors import ConfigError, Location

__all__ = ["BUDGET_GAP", "MAX_TURN", "SCOPE", "audit_large_motion", "flow_subintervals"]

#: The label of a large-motion audit (printed first by ``vdcgraph audit``).
SCOPE = ("large-motion audit: each inner cut from both sides (the law's values and the actual wrench), the hub law "
         "and port, the joints, the end effector's budget, every link's budget; the sum of nu is reported, not judged "
         "(docs/theory.md section 6b, Audit)")


def _rows(S: dict[str, np.ndarray], i: int, side: str, what: str) -> np.ndarray:
    from vdcgraph.control.large_chain import CUT_ROWS

    return np.column_stack([S[f"cut{i}.{side}.{what}_{r}"] for r in CUT_ROWS])


def _to_b(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Frame A's (x, y, w) rows in frame B, turned by the joint angle q [rad] (translation rows: U^T)."""
    c, s = np.cos(q), np.sin(q)
    return np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]])


def audit_large_motion(model: Any, duration: float | None = None, sub: int | None = None) -> Any:
    """Simulate a large-motion robot and audit its cut flows (module docstring). Returns an
    :class:`~vdcgraph.analysis.audit.AuditReport` whose ``meta["scope"]`` is :data:`SCOPE`.

    ``sub``: the Simpson sub-intervals per hold interval of the flows (even; default :func:`flow_subintervals`
    of the plant's stiffest mode: 8 on rotary_large, 32 on two_link_large)."""
    from vdcgraph import control
    from vdcgraph.analysis.audit import TOLERANCES, AuditReport, Check, _named, _noise_floor, _verdict, _worst
    from vdcgraph.analysis.audit_graph import _Replay
    from vdcgraph.simulation import simulate

    T = float(model.simulation.duration if duration is None else duration)
    C = control.build(model)
    src = getattr(C, "source", C)
    src = getattr(src, "inner", src)
    gain = getattr(src, "k_mB", None)
    if gain is None:
        raise ConfigError(f"the large-motion audit needs the large-motion VDC law's hub damper (got "
                          f"{type(src).__name__})", Location(str(model.source_path)), "controller")
    pole = getattr(src, "hub_pole", getattr(src, "base_pole", None))
    order = int(getattr(src, "hub_order", getattr(src, "base_order", 0)))
    from vdcgraph.plant import build_plant

    P = build_plant(model)
    rec = _LawRecorder(C)
    result = simulate(model, duration=T, plant=P, controller=C, observer=rec)
    S, h = result.series, float(model.simulation.dt)
    if result.t.size < 5:
        raise ConfigError(f"the run is too short to audit ({result.t.size} samples; need 5)")
    checks: list[Check] = []

    # ---- the hub: its law's identity and its port's flow
    rate = S["omega_r"] if "omega_r" in S else S["ydp_r0"]
    e = _Replay()("hub", 0, h, rate, S["hub.phi"], 1.0, pole, order)
    d = S["m_B"] - S["m_Br"]
    mag = float(np.abs(d).max()) or 1e-300
    law = float(np.abs(d - gain * e).max() / mag)
    checks.append(_named(Check("hub.law", "outer", "hub", _verdict(law, TOLERANCES["base_law"]), law,
                               TOLERANCES["base_law"],
                               f"m_B - m_Br equals k_mB LP(omega_r - omega) (the velocity error recomputed from the "
                               f"measured hub angle) to {law:.3g} of its largest value {mag:.3g} N m.",
                               {"scale_Nm": mag}), "unexplained"))
    omega = np.concatenate([[0.0], np.diff(S["hub.phi"]) / h])
    c = ((rate - omega) * (-d))[:-1] * h
    gross, net = float(np.abs(c).sum()), float(c.sum())
    ratio = net / gross if gross > 0 else 0.0
    v = _verdict(ratio, TOLERANCES["outer"])
    cause = "unexplained"
    reason = f"the hub port puts {net:.3g} J into the nu's = {100 * ratio:.3g} % of its gross flow {gross:.3g} J."
    if v != "pass" and pole is not None and gain > 0 and checks[-1].verdict == "pass":
        v, cause = "warn", "sampled damper not passive"
        reason += " The hub damper acts through low-passes on sampled velocity errors: not passive at every instant."
    checks.append(_named(Check("outer.hub", "outer", "hub", v, ratio, TOLERANCES["outer"], reason,
                               {"net_J": net, "gross_J": gross, "scale_J": gross}), cause))

    # ---- every inner cut from both sides
    cuts = sorted(int(k[3:-2]) for k in S if k.startswith("cut") and k.endswith(".U"))
    F_all = [np.abs(_rows(S, i, "B", "F_r")).max(axis=0) for i in cuts]
    fscale = np.maximum(np.max(F_all, axis=0), 1e-300) if cuts else np.ones(3)
    for i in cuts:
        q = S[f"cut{i}.U"]
        FA, FB = _rows(S, i, "A", "F_r"), _rows(S, i, "B", "F_r")
        VrA, VrB = _rows(S, i, "A", "V_r"), _rows(S, i, "B", "V_r")
        dA, dB = VrA - _rows(S, i, "A", "V"), VrB - _rows(S, i, "B", "V")
        wr = float((np.abs(_to_b(FA, q) - FB).max(axis=0) / fscale).max())
        vscale = max(float(np.abs(VrB[:, :2]).max()), 1e-300)
        vr = float(np.abs(_to_b(VrA, q) - VrB)[:, :2].max() / vscale)
        escale = max(float(np.abs(dB[:, :2]).max()), 1e-300)
        ve = float(np.abs(_to_b(dA, q) - dB)[:, :2].max() / escale)
        pA, pB = (dA * FA).sum(axis=1), (dB * FB).sum(axis=1)
        joint = (dB[:, 2] - dA[:, 2]) * FB[:, 2]
        dW = np.cumsum((pA + joint - pB)[:-1] * h)
        scale = float(np.abs(pB[:-1]).sum() * h) or 1e-300
        pw = float(np.abs(dW).max() / scale)
        verdict = _worst([_verdict(wr, TOLERANCES["cut_wrench"]), _verdict(max(vr, ve), TOLERANCES["cut_velocity"]),
                          _verdict(pw, TOLERANCES["cut_power"])])
        reason = (f"cut {i} (joint angle U) from both sides: required wrenches F_rA = U F_rB to {100 * wr:.3g} % of the "
                  f"wrench scale, required translation velocities to {100 * vr:.3g} %, velocity errors U^T dV_A = dV_B "
                  f"to {100 * ve:.3g} % of their largest ({escale:.3g} m/s); the required wrench's virtual power "
                  f"p_A + joint term = p_B to {100 * pw:.3g} % of its gross flow {scale:.3g} J (the actual wrench's "
                  "part is equal on both sides by Newton's third law across the joint, not measured here).")
        checks.append(_named(Check(f"cut.{i}", "cut", f"cut{i}", verdict, max(wr, vr, ve, pw), TOLERANCES["cut_wrench"],
                                   reason, {"wrench_rel": wr, "velocity_rel": vr, "velocity_error_rel": ve,
                                            "power_rel": pw, "scale_J": scale}),
                             "time discretization" if ve > max(wr, vr) else "unexplained"))
    fl = _flows(model, P, rec, result, sub=sub or flow_subintervals(P.max_frequency(), h))
    more, series = _budget_checks(model, rec, fl, result)
    checks += more
    _noise_floor(checks, max(float(c.details.get("scale_J", 0.0)) for c in checks if c.kind == "budget"))
    meta = {"robot_name": model.name, "source": model.source_path, "robot_sha256": model.source_hash,
            "duration": float(result.t[-1]), "dt": h, "diverged": result.diverged, "scope": SCOPE,
            "not_audited": "the verdict of the sum of nu (reported, docs/theory.md section 6b, Audit)",
            "flow_subintervals": fl["sub"],
            "propagation": model.controller.propagation}
    if result.diverged:
        checks.append(Check("run.diverged", "global", "run", "fail", float(result.summary["diverged_at"]), {},
                            f"the run diverged at t = {result.summary['diverged_at']:.4g} s"))
    return AuditReport(robot=model.name, meta=meta, checks=checks, series={"t": result.t} | series)


#: The largest turn [rad] of the plant's stiffest mode over one of the flows' Simpson sub-intervals.
MAX_TURN = 1.75


def flow_subintervals(omega_max: float, dT: float) -> int:
    """The Simpson sub-intervals per hold interval of the budgets' flows: the least even count >= 4 with
    ``omega_max dT / sub <= MAX_TURN`` (:data:`MAX_TURN` rad).

    Measured (docs/theory.md section 6b, Audit): rotary_large's stiffest mode (11607 rad/s, dT = 1 ms) leaves
    its budget at 1.8 % on 4 sub-intervals (2.9 rad each) and 0.32 % on 8 (1.45 rad); two_link_large's (54624
    rad/s, the joints' massless roots) at 34 % on 8 (6.8 rad), 11 % on 16 (3.4 rad), 0.41 % on 32 (1.7 rad).

    Parameters
    ----------
    omega_max : float
        The plant's stiffest natural frequency [rad/s]
        (:meth:`~vdcgraph.plant.large_motion.LargeMotionPlant.max_frequency`).
    dT : float
        The hold interval (the control period) [s].
    """
    return max(4, 2 * math.ceil(omega_max * dT / (2.0 * MAX_TURN)))


# ----------------------------------------------------------------------------------------- budgets


class _LawRecorder:
    """``simulate`` observer keeping, per sample, the plant state, the held command, the measurements and
    what the law's required field needs (the chain law's rows after its step; the pivot law's state)."""

    def __init__(self, C: Any) -> None:
        from vdcgraph.control.large_chain import ChainLargeVDC

        src = getattr(C, "source", C)
        self.src = src
        self.chain = isinstance(src, ChainLargeVDC)
        self.ns = src.n_state if not self.chain else 0
        self.X: list[np.ndarray] = []
        self.U: list[np.ndarray] = []
        self.Y: list[np.ndarray] = []
        self.S: list[np.ndarray] = []
        self.req: list[list[dict[str, np.ndarray]]] = []
        self.ints: list[tuple[float, float]] = []

    def __call__(self, k: int, x: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray) -> None:
        self.X.append(x.copy())
        self.U.append(u.copy())
        self.Y.append(y.copy())
        if not self.chain:
            self.S.append(s[: self.ns].copy())
            return
        src = self.src
        sl = src.blocks["tip_wrench_int"]
        self.ints.append((float(s[sl.start]), float(s[sl.start + 1])) if sl.stop > sl.start else (0.0, 0.0))
        self.req.append(_chain_required(src))


def _chain_required(src: Any) -> list[dict[str, np.ndarray]]:
    """Per link, from the chain law's last step: its lifted tip jets ``Y`` (4, J: Y, Y', Y'', Y''' at x = l,
    section 6b's lift Y = Z + A + x Theta), its reference frame (Theta and two derivatives, the origin's
    acceleration a_x, a_y in its axes), the required base's axial offset X_r(0) and its rate, and the
    required wrenches (N, f, m) at both ends."""
    from vdcgraph.control.large_chain import leibniz

    rows, frames, J = src.last["rows"], src.last["frames"], src.J
    out = []
    for i, ln in enumerate(src.links):
        r, fr = rows[i], frames[i]
        A = np.concatenate([[0.0, 0.0], fr["ay"][: J - 2]])
        Y = np.array([r["Zl"] + A + ln.length * fr["theta"], r["Zpl"] + fr["theta"], -r["m_T"] / ln.EI,
                      r["f_T"] / ln.EI])
        X0 = leibniz(fr["s"]) @ rows[i - 1]["Zl"] if i > 0 else np.zeros(J)
        out.append({"Y": Y, "A": A[:2], "theta": fr["theta"][:3].copy(), "a": np.array([fr["ax"][0], fr["ay"][0]]),
                    "X0": X0[:3].copy(), "FB": np.array([r["N_B"][0], r["f_B"][0], r["m_B"][0]]),
                    "FT": np.array([r["N_T"][0], r["f_T"][0], r["m_T"][0]])})
    return out


@dataclass
class _LinkGeometry:
    """What one link's flows need that does not change along the run."""

    name: str
    length: float
    rho: float  # the plant's [kg/m]
    EI: float  # the plant's [N m^2]
    x: np.ndarray  # points: 0, Gauss-Legendre nodes, l [m]
    w: np.ndarray  # quadrature weights of the points (0 at the two ends) [m]
    T: np.ndarray  # (n_points, 4J, 4J): the law's series from the tip to each point
    fields: tuple[np.ndarray, np.ndarray, np.ndarray]  # Psi, Psi', Psi'' at the points
    omega: np.ndarray  # the clamped-free modes' frequencies [rad/s]
    pinned: bool  # the base is the pivot (no translation)


def _geometries(model: Any, plant: Any, J: int, gauss: int = 4) -> list[_LinkGeometry]:
    from vdcgraph.control.series import series_jet_transfer

    K = int(model.controller.series_order)
    out = []
    for k, name in enumerate(plant.link_names):
        sub = model.subsystems[model.index(name)]
        rho_c, EI_c, l = float(sub.params.rho), float(sub.params.EI), float(sub.params.length)
        modes, rho = plant.link_modes(k)
        # Gauss-Legendre per element of the plant's mesh: its piecewise cubic modes are integrated exactly
        # (a link's rigid and modal accelerations nearly cancel: a quadrature error would not)
        xg, wg = np.polynomial.legendre.leggauss(gauss)
        ne = int(modes.n_elements)
        he = l / ne
        x = np.concatenate([[0.0], (np.arange(ne)[:, None] * he + 0.5 * he * (xg + 1.0)).ravel(), [l]])
        w = np.concatenate([[0.0], np.tile(0.5 * he * wg, ne), [0.0]])
        T = np.array([series_jet_transfer(K, rho_c, EI_c, l - xi) if l - xi > 0 else np.eye(4 * J) for xi in x])
        out.append(_LinkGeometry(name, l, rho, EI_c * float(model.plant.EI_scale), x, w, T,
                                 tuple(modes.field(x, d) for d in range(3)), np.asarray(modes.omega), k == 0))
    return out


def _rot_t(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(theta_m)^T v_m for angles (m,) [rad] and vectors (m, 2) (global -> each frame's axes)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]])


def _link_terms(g: _LinkGeometry, pts: dict[str, Any], req: dict[str, np.ndarray], vod: np.ndarray,
                F_B: np.ndarray, F_T: np.ndarray, stiffening: bool) -> dict[str, Any]:
    """One link's accompanying function and flows at m instants at once (docs/theory.md section 6b, "Audit").

    Every input has the instants on its first axis (``pts``: :meth:`~vdcgraph.plant.large_motion.LargeMotionPlant.
    link_points`' values stacked, (m,) or (m, n_points) or (m, k); ``req``: the law's required values (m, ...);
    ``vod`` (m, 2): the reference frame's origin velocity [m/s]; ``F_B``, ``F_T`` (m, 3): the actual wrenches); every
    output is per instant (m,) (``e_B``, ``e_T``: (m, 3)).

    In the link's reference frame (angle Theta, rate omega, angular acceleration alpha), e = V_r - V is the
    velocity error (axial, lateral, angular rows; the reference motion cancels: e is the physical velocity
    difference seen in the frame's axes). The plant is a Ritz model: its link moves in the space of the body
    frame's twist (b1, b2: translations, b3 = (-w, x): the turn; a pinned link without b1, b2) and its
    clamped-free modes (0, Psi_j). Its equations hold for virtual velocities in that space, so the error is
    taken there: e_P = sum c_i b_i, the rho-weighted least-squares fit of e (c = G^-1 int rho b e, G the Gram
    matrix), and the position error likewise (D). Then

        nu = 1/2 c^T G c + 1/2 sum omega_j^2 D_j^2,
        d nu/dt = p_B - p_T + int rho e_P . d_r + int e_P,y f_d + int N w' e_P,w + int e_P,x' N_r - W_tr,

    p_B, p_T the virtual power (all rows) of e_P's ends against F_r - F (F: ``F_B``, ``F_T``, the actual
    wrenches (N, f, m) in the reference frame's axes), d_r the inertial terms the law drops, f_d the plant's
    modal damping per length, N its centrifugal axial force (geometric stiffness), N_r the law's axial force
    (its by-parts remainder against the fit's axial shear), and W_tr = sum_j c_j (EI int Z_r'' Psi_j'' -
    omega_j^2 (eta_j + D_j)): the required curvature's part that the modes do not carry (the truncation).
    """
    Y = req["Y"]
    m, J = Y.shape[0], Y.shape[2]
    col = lambda v: v[:, None]  # noqa: E731  (m,) -> (m, 1): against the points' axis
    th, om, al = (col(v) for v in req["theta"].T)
    x, wq, rho = g.x, g.w, g.rho
    Yx = np.tensordot(Y.reshape(m, 4 * J), g.T, axes=([1], [2])).reshape(m, x.size, 4, J)
    Zr = Yx[..., 0, 0] - col(req["A"][:, 0]) - x * th
    Zrt = Yx[..., 0, 1] - col(req["A"][:, 1]) - x * om
    X0, X0t, X0tt = (col(v) for v in req["X0"].T)
    Vr = (X0t - om * Zr, Zrt + om * X0, Yx[..., 1, 1] - om)
    # the plant: p = o + R(phi) (x, w), p_t = o_t + omega J R (x, w) + R (0, w_t)
    phi, omb = col(pts["phi"]), col(pts["omega"])
    c, s = np.cos(phi), np.sin(phi)
    w = pts["w"]
    bx, by = -omb * w, omb * x + pts["wt"]  # omega J (x, w) + (0, w_t), body axes
    dx = col(pts["ot"][:, 0] - vod[:, 0]) + c * bx - s * by
    dy = col(pts["ot"][:, 1] - vod[:, 1]) + s * bx + c * by
    ct, st = np.cos(th), np.sin(th)
    V = (ct * dx + st * dy, -st * dx + ct * dy - om * x, omb + pts["wt1"] - om)
    e = np.stack([Vr[r] - V[r] for r in range(3)], axis=-1)  # (m, n_points, 3)
    # the Ritz space in the body axes (delta: the body frame's angle to the reference frame's)
    cd, sd = np.cos(phi - th), np.sin(phi - th)
    P0, P1, P2 = g.fields
    k = P0.shape[1]
    n0 = 2 if g.pinned else 0
    bX = np.zeros((m, x.size, 3 + k))
    bY = np.zeros((m, x.size, 3 + k))
    bX[..., 0], bY[..., 1] = 1.0, 1.0
    bX[..., 2], bY[..., 2] = -w, x
    bY[..., 3:] = P0
    bX, bY = bX[..., n0:], bY[..., n0:]
    wX, wY = (bX * wq[:, None]).transpose(0, 2, 1), (bY * wq[:, None]).transpose(0, 2, 1)
    G = rho * (wX @ bX + wY @ bY)
    ebx, eby = cd * e[..., 0] + sd * e[..., 1], -sd * e[..., 0] + cd * e[..., 1]
    cc = np.linalg.solve(G, rho * (wX @ ebx[..., None] + wY @ eby[..., None]))[..., 0]
    cm = cc[:, -k:]
    c3 = col(cc[:, 2 - n0])
    ePx, ePy = (bX @ cc[..., None])[..., 0], (bY @ cc[..., None])[..., 0]
    ePw = c3 + cm @ P1.T
    dk = Yx[..., 2, 0] - pts["w2"]
    nu = 0.5 * (cc * (G @ cc[..., None])[..., 0]).sum(axis=1) + 0.5 * g.EI * (dk**2 @ wq)
    cd1, sd1 = cd[:, 0], sd[:, 0]

    def port(i: int, Fr: np.ndarray, F: np.ndarray) -> np.ndarray:  # e_P's end against F_r - F, body axes
        d = Fr - F
        return (ePx[:, i] * (cd1 * d[:, 0] + sd1 * d[:, 1]) + ePy[:, i] * (-sd1 * d[:, 0] + cd1 * d[:, 1])
                + ePw[:, i] * d[:, 2])

    p_B, p_T = port(0, req["FB"], F_B), port(-1, req["FT"], F_T)
    ePrx, ePry = cd * ePx - sd * ePy, sd * ePx + cd * ePy  # e_P in the reference frame's axes
    d_y = al * X0 - om * om * Zr + 2.0 * om * X0t
    d_x = -al * Zr - om * om * X0 - 2.0 * om * Zrt
    W_law = rho * ((ePrx * d_x + ePry * d_y) @ wq)
    N_r = (col(req["FT"][:, 0]) + rho * (g.length - x) * (col(req["a"][:, 0]) + X0tt)
           - 0.5 * rho * om * om * (g.length**2 - x**2))
    ePx_r1 = cd * (-c3 * pts["w1"]) - sd * ePw  # d/dx of e_P's axial row in the reference axes
    W_ax = (ePx_r1 * N_r) @ wq
    # the modal damping acts on the modal coordinates only (generalized force D eta_t): its virtual power is
    # c_m . D eta_t, not int e_P,y rho Psi D eta_t (that distributed force would also work on the frame's turn)
    W_damp = (cm * pts["damping_q"]).sum(axis=1)
    W_spin = np.zeros(m)
    if stiffening:
        N = 0.5 * rho * omb**2 * (g.length**2 - x**2)
        W_spin = (N * pts["w1"] * (cm @ P1.T)) @ wq
    # the Ritz space turns with the body frame (rate omega_b): d/dt of the fit is the fit of d/dt e plus
    # -omega_b int rho e_P . J (e - e_P) (the turn of the space against the error's part outside it)
    rx, ry = ebx - ePx, eby - ePy
    W_turn = pts["omega"] * rho * ((ePx * ry - ePy * rx) @ wq)
    # the strain error against the part of the error's curvature rate that the modes do not carry
    W_tr = g.EI * ((dk * ((Yx[..., 2, 1] - pts["etat"] @ P2.T) - cm @ P2.T)) @ wq)
    e_B, e_T = e[:, 0], e[:, -1]
    return {"nu": nu, "e_B": e_B, "e_T": e_T, "p_B": p_B, "p_T": p_T, "W_law": W_law + W_ax,
            "W_damp": W_damp, "W_spin": W_spin, "W_tr": W_tr + W_turn,
            "p_B_full": (e_B * (req["FB"] - F_B)).sum(axis=1), "p_T_full": (e_T * (req["FT"] - F_T)).sum(axis=1)}


def _flows(model: Any, plant: Any, rec: _LawRecorder, result: Any, sub: int = 4) -> dict[str, Any]:
    """Every link's nu (per sample) and flows (per interval), the ends' velocity errors and actual wrenches.

    The flows are integrated over each hold interval by Simpson's rule on ``sub`` sub-intervals: the plant
    is re-run through the interval from its sample with the held command (a copy of it at the period
    dT / sub), the law's required values are linear between their samples. The sub-intervals matter: the
    hub is massless and its frame is the link's tangent frame at the root, so the frame's angular
    acceleration follows each step of the command at once and the stiff modes answer it within the
    interval (on rotary_large the hub's alpha is -140 rad/s^2 at one sample while the link's angular
    momentum barely changes): sampled products of such quantities do not integrate.
    """
    from vdcgraph.plant.large_motion import build_large_motion_plant

    h = float(model.simulation.dt)
    n = len(rec.X)
    X, U = np.array(rec.X), np.array(rec.U)
    src = rec.src
    J = src.J if rec.chain else src.inner.J
    geo = _geometries(model, plant, J)
    nl = len(geo)
    if rec.chain:
        req = rec.req
    else:  # the pivot law: today's solver's tip jets (lifted), re-derived from its state (one linear map)
        from vdcgraph.analysis.audit_graph import RowMap

        inner = src.inner
        rm = RowMap(inner, len(plant.sensor_names))
        ref = src.reference(result.t[:n])
        _, tips, _ = rm.rows(np.hstack([np.array(rec.S), ref]))
        tip = tips[inner.links[0].name]
        EI_c = geo[0].EI / float(model.plant.EI_scale)
        # the reference frame: the desired angle theta_d = y_d / l and its two derivatives (the pin: a_x = a_y = 0)
        theta = ref[:, :3] / src.length
        req = [[{"Y": tip[k], "A": np.zeros(2), "theta": theta[k], "a": np.zeros(2), "X0": np.zeros(3),
                 "FB": np.array([0.0, 0.0, result.series["m_Br"][k]]),
                 "FT": np.array([0.0, EI_c * tip[k, 3, 0], -EI_c * tip[k, 2, 0]])}] for k in range(n)]
    stiff = bool(plant.centrifugal_stiffening)
    fine = build_large_motion_plant(model, dt=h / sub)

    def at(xs: np.ndarray, u: np.ndarray, rq: list[dict[str, np.ndarray]]) -> list[dict[str, Any]]:
        """The links' terms at the m states ``xs`` (m, n_state) under the held ``u`` with the required values
        ``rq`` (per link, each value with the m instants first): one batched evaluation per link."""
        m = xs.shape[0]
        pts = [plant.link_points(xs, i, g.fields) for i, g in enumerate(geo)]
        a = np.array([plant.acceleration(x, u) for x in xs])
        Pd = np.stack([plant.link_momentum_rate(xs, a, i) for i in range(nl)], axis=1)
        beyond = np.concatenate([np.cumsum(Pd[:, ::-1], axis=1)[:, ::-1], np.zeros((m, 1, 2))], axis=1)  # force at each base
        out = []
        vod = np.zeros((m, 2))
        for i, g in enumerate(geo):
            th = rq[i]["theta"][:, 0]
            F_B = np.column_stack([_rot_t(th, beyond[:, i]), np.full(m, u[i])])
            F_T = (np.column_stack([_rot_t(th, beyond[:, i + 1]), np.full(m, u[i + 1])]) if i + 1 < nl
                   else np.zeros((m, 3)))
            out.append(_link_terms(g, pts[i], rq[i], vod, F_B, F_T, stiff) | {"F_B": F_B})
            vod = vod + g.length * rq[i]["theta"][:, 1:2] * np.column_stack([-np.sin(th), np.cos(th)])
        for i in range(1, nl):  # the joint's own term (qd_r - qd)(tau_r - tau) at the cut's two sides
            out[i]["W_joint"] = (out[i]["e_B"][:, 2] - out[i - 1]["e_T"][:, 2]) * (rq[i]["FB"][:, 2] - out[i]["F_B"][:, 2])
        out[0]["W_joint"] = np.zeros(m)
        return out

    def mix(r0: list[dict[str, np.ndarray]], r1: list[dict[str, np.ndarray]], tau: np.ndarray
            ) -> list[dict[str, np.ndarray]]:
        """The law's required values, linear between two samples, at the fractions ``tau`` (m,) of the interval."""
        return [{k: np.multiply.outer(1.0 - tau, a[k]) + np.multiply.outer(tau, b[k]) for k in a} for a, b in zip(r0, r1)]

    keys = ("p_B", "p_T", "W_law", "W_damp", "W_spin", "W_tr", "p_B_full", "p_T_full", "W_joint")
    simpson = np.array([1.0] + [4.0 if j % 2 else 2.0 for j in range(1, sub)] + [1.0]) * (h / sub / 3.0)
    taus = np.arange(sub + 1) / sub
    nu = np.zeros((nl, n))
    W = np.zeros((nl, n - 1, len(keys)))
    e_ends = np.zeros((nl, n, 2, 3))
    FB_act = np.zeros((nl, n, 3))
    nu_end = np.zeros((nl, n - 1))  # nu at the end of each interval's re-run (the ODE's step, not the plant's)
    xs = np.zeros((sub + 1, X.shape[1]))
    for k in range(n):
        last = k == n - 1
        if last:
            tj = at(X[k][None], U[k], mix(req[k], req[k], taus[:1]))
        else:
            xs[0] = X[k]
            for j in range(sub):  # the plant re-run through the interval with the held command
                xs[j + 1] = xs[j]
                fine.step(xs[j + 1], U[k])
            tj = at(xs, U[k], mix(req[k], req[k + 1], taus))
        for i, t_ in enumerate(tj):
            nu[i, k], e_ends[i, k], FB_act[i, k] = t_["nu"][0], (t_["e_B"][0], t_["e_T"][0]), t_["F_B"][0]
            if not last:
                W[i, k] = simpson @ np.column_stack([t_[key] for key in keys])
                nu_end[i, k] = t_["nu"][-1]
    return {"sub": sub, "nu": nu, "nu_end": nu_end, "W": W, "e_ends": e_ends, "F_B": FB_act, "geo": geo, "req": req, "h": h}


#: Why the sum of nu is reported, not judged (its reason and docs/theory.md 6b).
BUDGET_GAP = ("not judged: the sum of nu is not a budget of its own (the link budgets, the joints' and the hub's "
              "dissipation are judged; docs/theory.md section 6b, Audit)")


_FLOW_NAMES = ("p_B", "p_T", "law", "damping", "spin", "truncation")


def _budget_checks(model: Any, rec: _LawRecorder, fl: dict[str, Any], result: Any) -> tuple[list[Any], dict[str, Any]]:
    """The budget of every link (judged), the end effector's (judged, in
    the law's sampled view), the cuts' full flows with the actual wrench (judged), the joints' dissipation
    (judged) and the sum of nu (reported)."""
    from vdcgraph.analysis.audit import TOLERANCES, Check, _cum, _end_effector_budget, _named, _verdict

    h, nu, W, geo = fl["h"], fl["nu"], fl["W"], fl["geo"]
    S = result.series
    n = nu.shape[1]
    checks: list[Any] = []
    series: dict[str, np.ndarray] = {}
    residuals, scales = [], []
    not_judged = {"pass": math.inf, "warn": math.inf}
    for i, g in enumerate(geo):
        Wi = W[i, :, :6]
        rhs = Wi[:, 0] - Wi[:, 1] + Wi[:, 2:].sum(axis=1)
        res = (nu[i] - nu[i, 0]) - _cum(rhs)
        # the plant's own step against the re-run's (the ODE's) in nu: the plant integrator's share of res
        step = _cum(nu[i, 1:] - fl["nu_end"][i])
        scale = float(np.abs(Wi).sum() + nu[i].max() - nu[i].min()) or 1e-300
        b = float(np.abs(res).max() / scale)
        b_step = float(np.abs(step).max() / scale)
        v = _verdict(b, TOLERANCES["budget"])
        ints = {f"int_{k}_J": float(Wi[:, j].sum()) for j, k in enumerate(_FLOW_NAMES)}
        reason = (f"nu (1/2 int rho |e_P|^2 + 1/2 int EI (Z_r'' - w'')^2, e_P the velocity error fitted to the plant's "
                  f"modal space, in the link's reference frame; docs/theory.md section 6b) matches the integral of "
                  f"p_B - p_T (the actual wrenches from the plant's momentum and the motor torques) + the dropped terms + "
                  f"the plant's damping and geometric stiffness acting on the error to {100 * b:.3g} % of the "
                  f"power scale {scale:.3g} J ({float(np.abs(res).max()):.3g} J; nu peaks at {float(nu[i].max()):.3g} J; "
                  f"int p_B {ints['int_p_B_J']:.3g} J, int p_T {ints['int_p_T_J']:.3g} J, dropped {ints['int_law_J']:.3g} J, "
                  f"damping {ints['int_damping_J']:.3g} J, geometric stiffness {ints['int_spin_J']:.3g} J, the modes' "
                  f"truncation {ints['int_truncation_J']:.3g} J); of it the plant's step against the re-run's "
                  f"{100 * b_step:.3g} %, the rest the flows' quadrature over the hold intervals ({fl['sub']} sub-intervals).")
        cause = "unexplained"
        if v != "pass" and b_step > 0.5 * b:
            reason += " The plant's integrator (its held terms over a substep) is most of it: more plant substeps."
            cause = "time discretization"
        checks.append(_named(Check(f"budget.{g.name}", "budget", g.name, v, b,
                                   TOLERANCES["budget"], reason,
                                   ints | {"judged": True, "sub": fl["sub"], "residual_rel": b, "plant_step_rel": b_step,
                                           "abs_J": float(np.abs(res).max()), "nu_max_J": float(nu[i].max()),
                                           "power_scale_J": scale, "scale_J": scale}), cause))
        residuals.append(np.abs(res))
        scales.append(scale)
        series[f"nu.{g.name}"] = nu[i]
        series[f"budget.{g.name}.residual"] = res
    # ---- the end effector, in the law's own sampled view ((47)-(50) on the tip's lateral offset and angle)
    ee = next(s_ for s_ in model.subsystems if s_.type_info.carries_task)
    p = ee.params
    if rec.chain:
        z = np.column_stack([S["tip_Z"], S["tip_Zp"]])
        vr = np.column_stack([-p.lambda_f * z[:, 0], -p.lambda_m * z[:, 1]])
        ints_ee = np.array(rec.ints)
    else:
        tl = rec.src.inner.tip_link
        z = (np.array(rec.Y) @ rec.src.L.T)[:, [tl.meas[2], tl.meas[3]]]
        vr = np.column_stack([S["yd_rl"], S["ydp_rl"]])
        ints_ee = np.column_stack([S["int_ef"], S["int_em"]])
    Fr = np.column_stack([S["f_Tr"], S["m_Tr"]])
    e = vr - np.vstack([np.zeros((1, 2)), np.diff(z, axis=0) / h])
    ee_check, nu_ee, _, _, sc_ee = _end_effector_budget(ee.name, p, ints_ee, e, Fr, h)
    checks.append(ee_check)
    series[f"nu.{ee.name}"] = nu_ee
    checks.append(Check("budget.massless", "budget", "hub, joints", "pass", 0.0, TOLERANCES["budget"],
                        "massless: nu = 0; their port flows are their dissipation (outer.hub, joint.<j>)."))
    # ---- inner cuts: the full flows (all three rows, the actual wrench's part included) from both sides
    joints_in = np.zeros(n - 1)
    for i in range(1, len(geo)):
        jW = W[i, :, 8]  # the joint's term (qd_r - qd)(tau_r - tau), over the hold intervals
        sub_B, sub_T = W[i, :, 6], W[i - 1, :, 7]
        gross = float(np.abs(sub_B).sum() + np.abs(sub_T).sum()) or 1e-300
        dW = _cum(sub_B - sub_T - jW)
        pw = float(np.abs(dW).max() / gross)
        v = _verdict(pw, TOLERANCES["cut_power"])
        reason = (f"cut {i} with the actual wrench (the plant's force on what lies beyond it, from its momentum; the "
                  f"motor torque): the virtual power p_B of {geo[i].name} - p_T of {geo[i - 1].name} (all rows, over the "
                  f"hold intervals) equals the joint's term (qd_r - qd)(tau_r - tau) to {100 * pw:.3g} % of their gross "
                  f"flow {gross:.3g} J: U^T (V_r - V)_A = (V_r - V)_B with the plant's exact motion (Newton's third "
                  "law F_A = U F_B is built in: the check is of the velocity errors against it and of the torque).")
        checks.append(_named(Check(f"cut.{i}.actual", "cut", f"cut{i}", v, pw, TOLERANCES["cut_power"], reason,
                                   {"power_rel": pw, "abs_J": float(np.abs(dW).max()), "scale_J": gross}),
                             "unexplained"))
        name = rec.src.joints[i - 1].name
        jn = rec.src.joints[i - 1]
        jg, jnet = float(np.abs(jW).sum()), float(jW.sum())
        ratio = jnet / jg if jg > 0 else 0.0
        v = _verdict(ratio, TOLERANCES["joint"])
        cause = "sampled damper not passive" if jn.pole is not None and jn.k_q > 0 else "unexplained"
        if v == "fail" and cause != "unexplained":
            v = "warn"
        checks.append(_named(Check(f"joint.{name}.dissipation", "joint", name, v, ratio, TOLERANCES["joint"],
                                   f"(qd_r - qd)(tau_r - tau) at {name} puts {jnet:.3g} J into the nu's = "
                                   f"{100 * ratio:.3g} % of its gross flow {jg:.3g} J (qd the plant's exact rate).",
                                   {"net_J": jnet, "gross_J": jg, "scale_J": jg}), cause))
        joints_in += jW
    # ---- the sum of nu (reported with the budgets)
    nu_tot = nu.sum(axis=0) + nu_ee
    scale = float(sum(scales) + sc_ee) or 1e-300
    rise = float(max(0.0, (nu_tot - nu_tot[0]).max()) / scale)
    checks.append(Check("global.nu", "global", "robot", "pass", rise, not_judged,
                        f"sum nu (links and end effector) rises at most {100 * rise:.3g} % of the power scale "
                        f"{scale:.3g} J above nu(0) (peaks at {float(nu_tot.max()):.3g} J, ends at {float(nu_tot[-1]):.3g} J). "
                        f"Reported, {BUDGET_GAP}.",
                        {"judged": False, "nu_start_J": float(nu_tot[0]), "nu_max_J": float(nu_tot.max()),
                         "nu_end_J": float(nu_tot[-1]), "scale_J": scale}))
    series["nu.total"] = nu_tot
    return checks, series
