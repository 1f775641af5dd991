"""The large-motion plant: planar floating frame of reference over the robot graph.

Every flexible link has a body frame at its base port: origin o, angle phi of any size. Its deflection in
that frame is small, w(x, t) = Psi(x) eta(t), expanded in the link's clamped-free modes, so
w(0) = w'(0) = 0: the frame is the beam's *tangent* frame at its base (the "clamped" frame; the frame
angle is the cross-section angle at the base). A material point sits at

    p(x) = o + R(phi) S [x, w(x)]^T,        S = diag(orientation, 1)

and the kinetic energy is that of its true velocity, T = 1/2 int rho |p_t|^2 dx, exactly (no small-angle
approximation of the rigid motion). The strain energy is 1/2 int EI w''^2 dx = 1/2 eta^T diag(omega^2) eta.
With ``centrifugal_stiffening`` the kinetic energy also carries the foreshortening of the deflected beam
under its own spin, -1/2 omega^2 eta^T G eta (G: the geometric stiffness of the axial force
N(x) = rho omega^2 (l^2 - x^2)/2; see :mod:`vdcgraph.fem.floating_frame`), which stiffens the link as it
spins and keeps the energy exact. Axial loads from frame translation or from downstream bodies are not
included in N(x).

Frames follow the graph from the base to the tips:

- the base's port is at the origin (``clamped``), turns about it (``pivot``: angle phi_0), or moves freely
  in the plane (``free``: x_0, y_0, phi_0);
- a link's tip port is at o + R S [l, w(l)], angle phi + orientation * w'(l);
- a revolute joint adds its angle q (any size) to the angle; its motor torque is the generalized force on q
  (equal and opposite moments on the two sides); a locked joint is a rigid cut;
- a rigid body (mass m, centre of mass c, inertia J_B about B, all along its own x axis) moves rigidly
  with its port B, its tips at B + R [s_i, 0].

The generalized coordinates are the base's freedoms, each link's modal amplitudes and each unlocked
joint's angle; every frame angle is a *linear* function of them. The equations of motion follow from
d'Alembert's principle in each body's frame: M(q) q_tt = B(q) u - K q - D q_t - h(q, q_t), with h the
centrifugal and Coriolis terms. Modal damping 2 zeta omega on every elastic coordinate.

Integration: ``substeps`` equal steps per control period with the input held (zero-order hold), by one of
two integrators (``plant.integrator``):

- ``modal_hold`` (default): the linear part of the dynamics (mass matrix M0 frozen per period, K, the
  modal diagonal of the damping) is integrated exactly in its modes, the modal zero-order hold of
  :mod:`vdcgraph.plant.oscillator`; the rest (velocity terms, the change of M, inputs through B(q)) is held
  at its midpoint value, by fixed-point iteration to a relative tolerance of 1e-8. Exact for a linear plant
  whatever the stiffness, the implicit midpoint rule for the rigid coordinates (second order); it does not
  keep the energy of an undamped multi-link arm (docs/large_motion.md, Energy).
- ``midpoint``: the implicit midpoint rule on the whole dynamics, M(q_m) (v1 - v0) = h F(q_m, v_m), by
  simplified Newton to the same tolerance: symmetric, second order, no numerical dissipation (energy and
  momenta kept to the iteration's tolerance), but the fast modes are integrated with the rule's phase error.

The dynamics and the steps run as numba kernels (:mod:`vdcgraph.plant.large_motion_kernel`) when numba
imports; this module is their numpy reference.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.fem.floating_frame import ClampedModes, clamped_modes
from vdcgraph.graph.signals import input_signals, large_motion_sensor_signals
from vdcgraph.plant.oscillator import oscillator_step, split_modes

__all__ = ["LargeMotionPlant", "build_large_motion_plant"]

_NEWTON_TOL = 1e-8
_NEWTON_MAX = 50
_RHO_FLOOR = 1e-3  # the contraction estimate is never trusted below this
_NOT_CONVERGED = (f"large-motion plant: the step did not converge in {_NEWTON_MAX} iterations (the motion is too "
                  "violent for the control period; raise plant.substeps)")


def _newton_done(d: float, prev: float, rho: float, v1: NDArray[np.float64]) -> tuple[bool, float]:
    """Whether a period's Newton iteration has converged, and the updated contraction estimate.

    The iteration contracts linearly: ``rho * d`` estimates the correction still to come, with ``rho`` as
    last observed in this period (unknown, taken as 1, until two corrections were made; never below
    ``_RHO_FLOOR``). ``d`` is this correction's norm, ``prev`` the last one's (``inf`` before the first);
    converged when ``min(d, rho d) <= _NEWTON_TOL (1 + |v1|)``. The compiled kernels
    (:mod:`vdcgraph.plant.large_motion_kernel`) apply the same rule inline.
    """
    if prev < math.inf and prev > 0.0:
        rho = max(d / prev, _RHO_FLOOR)
    return min(d, rho * d) <= _NEWTON_TOL * (1.0 + math.sqrt(v1 @ v1)), rho


@dataclass(frozen=True)
class _Link:
    sub: int
    name: str
    port_in: int
    port_out: int
    cols: NDArray[np.intp]  # its modal coordinates in q
    sign: float  # orientation
    modes: ClampedModes
    rho: float
    Sx: float  # int rho x dx
    Jx: float  # int rho x^2 dx
    c0: int = 0  # cols == range(c0, c1)
    c1: int = 0
    alpha_row: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # orientation * angle row of B
    Mre: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 0)))  # [0; s; xs]
    proj: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))  # columns s, Psi(l)
    # Workspaces of the dynamics, constant parts filled at compile time: the body-frame Jacobian
    # (3 + k, n), the body mass matrix (3 + k, 3 + k) and M_b c_b + h_b (3 + k).
    Jf: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 0)))
    Mbf: NDArray[np.float64] = field(default_factory=lambda: np.zeros((3, 3)))
    hf: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    tip_read: bool = True  # whether anything reads its tip port's Jacobian (a child or an input)


@dataclass(frozen=True)
class _Body:
    sub: int
    name: str
    port_in: int
    ports_out: tuple[tuple[int, float], ...]  # (port index, offset s along the body's x)
    Mb: NDArray[np.float64]  # 3x3 body-frame mass matrix of (v_x, v_y, omega)
    mc: float  # m * com


@dataclass(frozen=True)
class _Joint:
    sub: int
    name: str
    port_in: int
    port_out: int
    col: int  # -1 when locked


@dataclass
class _Frames:
    """Pose and velocity of every port at one (q, v), fixed frame."""

    o: NDArray[np.float64]  # (n_ports, 2)
    phi: NDArray[np.float64]  # (n_ports,)
    ot: NDArray[np.float64]  # (n_ports, 2)
    omega: NDArray[np.float64]  # (n_ports,)


@dataclass(frozen=True, eq=False)
class LargeMotionPlant:
    """Compiled large-motion plant (see the module notes for the formulation).

    The state is one flat array ``x = [q, q_t]`` of the generalized coordinates (names in
    :attr:`coordinate_names`) and their rates; ``initial_state()`` is the straight robot at rest.

    Attributes
    ----------
    dt : float
        Control (zero-order-hold) period [s].
    substeps : int
        Integrator steps per period.
    integrator : {"modal_hold", "midpoint"}
        The step rule (see :meth:`LargeMotionPlant.step` and the module notes).
    centrifugal_stiffening : bool
        Whether the spin's axial force stiffens the links.
    coordinate_names : tuple of str
        ``<base>.x, <base>.y, <base>.phi`` (those the base has), ``<link>.eta<i>`` (modal amplitudes
        [kg^(1/2) m]), ``<joint>.q`` [rad], in graph order.
    sensor_names, input_names : tuple of str
        See :func:`vdcgraph.graph.signals.large_motion_sensor_signals` and
        :func:`vdcgraph.graph.signals.input_signals`.
    omega, zeta : ndarray
        Per elastic coordinate: its clamped-free natural frequency [rad/s] and damping ratio [-].
    assembly : Assembly
        The small-motion assembly of the same robot (its linearization about the straight configuration);
        kept for what reads link lengths and meshes.
    """

    dt: float
    substeps: int
    centrifugal_stiffening: bool
    coordinate_names: tuple[str, ...]
    sensor_names: tuple[str, ...]
    input_names: tuple[str, ...]
    omega: NDArray[np.float64]
    zeta: NDArray[np.float64]
    assembly: Any
    integrator: str = "modal_hold"
    _n: int = 0
    _n_ports: int = 0
    _root: tuple[int, int, int, int] = (0, -1, -1, -1)  # port, col x, col y, col phi
    _ops: tuple[Any, ...] = ()
    _links: tuple[_Link, ...] = ()
    _bodies: tuple[_Body, ...] = ()
    _joints: tuple[_Joint, ...] = ()
    _a: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))  # (n_ports, n) angle rows
    _K: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # diagonal stiffness
    _n_rigid: int = 0  # coordinates without stiffness (base freedoms, joints)
    _perm: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))  # rigid ones first
    _iperm: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))  # its inverse
    _D: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))  # diagonal damping 2 zeta omega
    _rigid_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))  # K == 0
    _cache: dict[str, Any] = field(default_factory=dict)  # the last propagator (see _propagator)
    _kernel: Any = None  # packed arrays of the compiled kernels (None: the numpy reference)
    _inputs: tuple[tuple[str, int], ...] = ()  # (kind, port or coordinate) per input
    _sensors: tuple[tuple[str, Any], ...] = ()
    _ws_A: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2, 0)))  # workspace
    _ws_qv: NDArray[np.float64] = field(default_factory=lambda: np.zeros((2, 0)))  # workspace

    takes_loads: bool = True  # external loads enter step() as extra held inputs, after input_names

    # ------------------------------------------------------------------------------------------ sizes

    @property
    def n_coordinates(self) -> int:
        return self._n

    @property
    def n_state(self) -> int:
        return 2 * self._n

    def index(self, name: str) -> int:
        """Position of the generalized coordinate ``name`` in q (its rate is at ``n_coordinates + i``)."""
        try:
            return self.coordinate_names.index(name)
        except ValueError:
            raise KeyError(f"no coordinate {name!r} (coordinates: {', '.join(self.coordinate_names)})") from None

    def initial_state(self) -> NDArray[np.float64]:
        """Straight along +x, undeformed, at rest."""
        return np.zeros(self.n_state)

    # ------------------------------------------------------------------------------------- kinematics

    def _frames(self, q: NDArray[np.float64], v: NDArray[np.float64]) -> _Frames:
        """The ports' frames at (q, v); with q, v of shape (n, m), at m states at once (each value then has the
        states on its second axis: o (n_ports, m, 2), phi (n_ports, m))."""
        npt = self._n_ports
        batch = q.ndim == 2
        cos, sin = (np.cos, np.sin) if batch else (math.cos, math.sin)
        # Plain floats through the recursion (numpy's per-call cost dominates at these sizes).
        zero = np.zeros(q.shape[1]) if batch else 0.0
        ox = [zero] * npt
        oy = [zero] * npt
        vx = [zero] * npt
        vy = [zero] * npt
        if batch:
            phi, omega = list(self._a @ q), list(self._a @ v)
        else:
            qv = np.stack((q, v))
            phi, omega = (qv @ self._a.T).tolist()
        port, cx, cy, _ = self._root
        if cx >= 0:
            if batch:
                ox[port], oy[port], vx[port], vy[port] = q[cx], q[cy], v[cx], v[cy]
            else:
                ox[port], oy[port], vx[port], vy[port] = float(q[cx]), float(q[cy]), float(v[cx]), float(v[cy])
        for kind, obj in self._ops:
            if kind == "link":
                L: _Link = obj
                p, t = L.port_in, L.port_out
                c, s = cos(phi[p]), sin(phi[p])
                r0 = L.sign * L.modes.length
                if batch:
                    r1, wt = L.modes.tip @ q[L.c0:L.c1], L.modes.tip @ v[L.c0:L.c1]
                else:
                    r1, wt = (qv[:, L.c0:L.c1] @ L.modes.tip).tolist()
                Rx, Ry = c * r0 - s * r1, s * r0 + c * r1
                w = omega[p]
                ox[t], oy[t] = ox[p] + Rx, oy[p] + Ry
                vx[t], vy[t] = vx[p] - w * Ry - wt * s, vy[p] + w * Rx + wt * c
            elif kind == "joint":
                J: _Joint = obj
                a, b = J.port_in, J.port_out
                ox[b], oy[b], vx[b], vy[b] = ox[a], oy[a], vx[a], vy[a]
            else:
                B: _Body = obj
                p = B.port_in
                c, s = cos(phi[p]), sin(phi[p])
                w = omega[p]
                for pt, off in B.ports_out:
                    Rx, Ry = c * off, s * off
                    ox[pt], oy[pt] = ox[p] + Rx, oy[p] + Ry
                    vx[pt], vy[pt] = vx[p] - w * Ry, vy[p] + w * Rx
        if batch:
            return _Frames(o=np.stack((ox, oy), axis=-1), phi=np.array(phi), ot=np.stack((vx, vy), axis=-1),
                           omega=np.array(omega))
        return _Frames(o=np.column_stack((ox, oy)), phi=np.asarray(phi), ot=np.column_stack((vx, vy)),
                       omega=np.asarray(omega))

    # ---------------------------------------------------------------------------------------- dynamics

    @property
    def compiled(self) -> bool:
        """Whether the dynamics and the propagator run as compiled kernels
        (:mod:`vdcgraph.plant.large_motion_kernel`) rather than the numpy reference."""
        return self._kernel is not None

    def dynamics(self, q: NDArray[np.float64], v: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Mass matrix, velocity terms and input matrix at ``(q, v)`` (see :meth:`dynamics_numpy`)."""
        if self._kernel is not None:
            from vdcgraph.plant import large_motion_kernel

            return large_motion_kernel.dynamics(np.ascontiguousarray(q, dtype=float),
                                                np.ascontiguousarray(v, dtype=float), *self._kernel)
        return self.dynamics_numpy(q, v)

    def dynamics_numpy(self, q: NDArray[np.float64], v: NDArray[np.float64]
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Mass matrix, velocity terms and input matrix at ``(q, v)``: the pure-numpy reference.

        Returns
        -------
        M : ndarray, shape (n, n)
            Generalized mass matrix M(q) (kinetic energy 1/2 v^T M v) [kg, kg m, kg m^2].
        h : ndarray, shape (n,)
            Centrifugal and Coriolis generalized forces (on the left-hand side).
        B : ndarray, shape (n, n_inputs)
            Generalized forces of unit inputs.

        Notes
        -----
        Each body contributes ``J^T (M_b (J q_tt + c) + h_b)`` with J its body-frame Jacobian: the rows of
        its frame's origin acceleration in its own axes, of its angular acceleration and of its modal
        accelerations. The 2-vectors of the recursion are plain floats and the constant parts (angle
        rows, modal blocks) are precomputed: the cost is dominated by numpy's per-call overhead, so the
        code keeps the number of array operations small.
        """
        n = self._n
        npt = self._n_ports
        A = self._ws_A  # d o / d q of every port, (n_ports, 2, n); rows set before they are read
        # Per-port scalars as Python floats (cheaper than numpy scalars): acceleration bias and position.
        cax = [0.0] * npt
        cay = [0.0] * npt
        ox = [0.0] * npt
        oy = [0.0] * npt
        a = self._a
        qv = self._ws_qv
        qv[0] = q
        qv[1] = v
        phi, omega = (qv @ a.T).tolist()
        port, cx, cy, _ = self._root
        A[port] = 0.0
        if cx >= 0:
            A[port, 0, cx] = 1.0
            A[port, 1, cy] = 1.0
            ox[port], oy[port] = float(q[cx]), float(q[cy])
        M = np.zeros((n, n))
        h = np.zeros(n)
        cf = self.centrifugal_stiffening
        for kind, obj in self._ops:
            if kind == "link":
                L: _Link = obj
                p = L.port_in
                c, s = math.cos(phi[p]), math.sin(phi[p])
                sg = L.sign
                w = omega[p]
                wl = sg * w  # angular velocity seen in the link's own (possibly mirrored) axes
                md = L.modes
                c0, c1 = L.c0, L.c1
                ev = qv[:, c0:c1]  # (eta, eta_t)
                Ap = A[p]
                # Body-frame Jacobian (preallocated; the angular row and the modal rows are constant): the
                # rows of the frame's origin acceleration in the link's axes are the only ones to fill.
                Jf, Mbf, hf = L.Jf, L.Mbf, L.hf
                np.dot(np.array([[sg * c, sg * s], [-s, c]]), Ap, out=Jf[0:2])
                cbx = sg * (c * cax[p] + s * cay[p])
                cby = -s * cax[p] + c * cay[p]
                (Sw, r1), (Swt, wt) = (ev @ L.proj).tolist()  # int rho w, w(l) and their rates
                if cf:
                    Geta = md.G @ ev[0]
                    dvec = Geta - ev[0]
                    (ee, eet) = (ev @ (ev[0] - Geta)).tolist()
                else:
                    dvec = -ev[0]
                    (ee, eet) = (ev @ ev[0]).tolist()
                # ee = eta.eta (- eta.G.eta): the deflection's share of the inertia about the frame origin.
                m, Sx = md.mass, L.Sx
                Mbf[0, 2] = Mbf[2, 0] = -Sw
                Mbf[2, 2] = L.Jx + ee
                M += Jf.T @ (Mbf @ Jf)
                # M_b c_b + h_b: c_b (the frame's acceleration bias) has only its two origin rows.
                hf[0] = m * cbx - wl * wl * Sx - 2.0 * wl * Swt
                hf[1] = m * cby - wl * wl * Sw
                hf[2] = -Sw * cbx + Sx * cby + 2.0 * wl * eet
                np.multiply(dvec, wl * wl, out=hf[3:])
                hf[3:] += cby * md.s
                h += hf @ Jf
                # Tip port: o + R S [l, w(l)], its Jacobian and its acceleration bias.
                r0 = sg * md.length
                Rx, Ry = c * r0 - s * r1, s * r0 + c * r1
                t = L.port_out
                ox[t], oy[t] = ox[p] + Rx, oy[p] + Ry
                if L.tip_read:
                    At = A[t]
                    np.multiply(np.array([[-Ry], [Rx]]), a[p], out=At)
                    At += Ap
                    At[:, c0:c1] += np.array([[-s], [c]]) * md.tip
                    cax[t] = cax[p] - w * w * Rx - 2.0 * w * wt * c
                    cay[t] = cay[p] - w * w * Ry - 2.0 * w * wt * s
            elif kind == "joint":
                Jt: _Joint = obj
                A[Jt.port_out] = A[Jt.port_in]
                cax[Jt.port_out], cay[Jt.port_out] = cax[Jt.port_in], cay[Jt.port_in]
                ox[Jt.port_out], oy[Jt.port_out] = ox[Jt.port_in], oy[Jt.port_in]
            else:
                Bd: _Body = obj
                p = Bd.port_in
                c, s = math.cos(phi[p]), math.sin(phi[p])
                w = omega[p]
                Jr = np.empty((3, n))
                np.dot(np.array([[c, s], [-s, c]]), A[p], out=Jr[0:2])
                Jr[2] = a[p]
                cbx = c * cax[p] + s * cay[p]
                cby = -s * cax[p] + c * cay[p]
                Mb = Bd.Mb
                M += Jr.T @ (Mb @ Jr)
                h += (Mb @ np.array([cbx, cby, 0.0]) + np.array([-w * w * Bd.mc, 0.0, 0.0])) @ Jr
                for pt, off in Bd.ports_out:
                    Rx, Ry = c * off, s * off
                    ox[pt], oy[pt] = ox[p] + Rx, oy[p] + Ry
                    np.outer((-Ry, Rx), a[p], out=A[pt])
                    A[pt] += A[p]
                    cax[pt] = cax[p] - w * w * Rx
                    cay[pt] = cay[p] - w * w * Ry
        Bm = np.zeros((n, len(self._inputs)))
        for j, (kind, where) in enumerate(self._inputs):
            if kind == "col":
                Bm[where, j] = 1.0
            elif kind == "moment":
                Bm[:, j] = a[where]
            else:  # lateral force at a port, along the port frame's y axis
                c, s = math.cos(phi[where]), math.sin(phi[where])
                Bm[:, j] = c * A[where, 1] - s * A[where, 0]
        return M, h, Bm

    def linear_modes(self, M: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Modes of the linearization with the mass matrix ``M`` (M-orthonormal) and their frequencies.

        Parameters
        ----------
        M : ndarray, shape (n, n)
            Mass matrix M(q) of :meth:`dynamics`.

        Returns
        -------
        Phi : ndarray, shape (n, n)
            ``Phi^T M Phi = I``, ``Phi^T K Phi = diag(omega^2)``: first the rigid modes (the base's freedoms
            and the joints, omega = 0), then the flexible ones, each with its rigid part (the motion of the
            frames that the deflection drags along).
        omega : ndarray, shape (n,)
            Natural frequencies [rad/s].
        """
        p = self._perm
        Phi_p, om = split_modes(M[np.ix_(p, p)], self._K[p[self._n_rigid:]], self._n_rigid)
        return Phi_p[self._iperm], om

    def max_frequency(self, x: NDArray[np.float64] | None = None) -> float:
        """The plant's stiffest natural frequency [rad/s] at state ``x`` (default: the initial state): the
        largest sqrt of the generalized eigenvalues of (K, M(q)) (the joints' massless roots included)."""
        from scipy.linalg import eigh

        n = self._n
        x = self.initial_state() if x is None else x
        M = self.dynamics(x[:n], x[n:])[0]
        K = np.diag(self._K) if np.ndim(self._K) == 1 else self._K
        return float(np.sqrt(max(float(eigh(K, M, eigvals_only=True).max()), 0.0)))

    def acceleration(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """q_tt at state ``x`` under input ``u`` (for checks; the step does not use it)."""
        n = self._n
        if u.size < len(self._inputs):
            u = np.concatenate((u, np.zeros(len(self._inputs) - u.size)))
        q, v = x[:n], x[n:]
        M, h, Bm = self.dynamics(q, v)
        return np.linalg.solve(M, Bm @ u - self._K * q - self._D * v - h)

    # ------------------------------------------------------------------------------------ integration

    def _propagator(self, M0: NDArray[np.float64], hs: float) -> tuple[Any, ...]:
        """Exact step ``hs`` of M0 q_tt + D0 q_t + K q = G with G held: ``[q1; v1] = F [q0; v0] + P G``.

        D0 is the modal diagonal of the damping D (``Phi^T D Phi``'s diagonal in the modes of (K, M0));
        the rest, Dr = D - D0, is returned for the step to treat implicitly at the midpoint, with
        ``S = (I + P_v Dr / 2)^-1`` (None when there is no damping). The last propagator is kept (a pure
        function of ``M0`` and ``hs``: a pinned link has the same M0 every period).
        """
        key = self._cache.get("key")
        if key is not None and key[0] == hs and np.array_equal(key[1], M0):
            return self._cache["value"]
        if self._kernel is not None:
            from vdcgraph.plant import large_motion_kernel

            F, P, Dr, S, damped = large_motion_kernel.propagator(
                M0, self._perm, self._n_rigid, self._K[self._perm[self._n_rigid:]], self._D, hs)
            value = (F, P, Dr, S) if damped else (F, P, None, None)
            self._cache.update(key=(hs, M0.copy()), value=value)
            return value
        n = self._n
        Phi, om = self.linear_modes(M0)
        W = Phi.T @ M0  # Phi^-1
        Dr = S = None
        zeta = np.zeros(n)
        if self._D.any():
            c = np.einsum("ij,i,ij->j", Phi, self._D, Phi)  # modal damping 2 zeta_j omega_j
            flex = om > 0.0
            zeta[flex] = c[flex] / (2.0 * om[flex])
            Dr = np.diag(self._D) - W.T @ (c[:, None] * W)
        st = oscillator_step(om, zeta, hs)
        F = np.empty((2 * n, 2 * n))
        F[:, :n] = np.concatenate((Phi * st.a11, Phi * st.a21)) @ W
        F[:, n:] = np.concatenate((Phi * st.a12, Phi * st.a22)) @ W
        P = np.concatenate((Phi * st.b1, Phi * st.b2)) @ Phi.T
        if Dr is not None:
            S = np.linalg.inv(np.eye(n) + 0.5 * P[n:] @ Dr)
        value = (F, P, Dr, S)
        self._cache.update(key=(hs, M0.copy()), value=value)
        return value

    def step(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> None:
        """Advance ``x`` in place by one control period with ``u`` held (``substeps`` equal steps of
        :attr:`integrator`: :meth:`step_modal_hold` or :meth:`step_midpoint`)."""
        if u.size < len(self._inputs):  # no external loads given: they are zero
            u = np.concatenate((u, np.zeros(len(self._inputs) - u.size)))
        _STEPS[self.integrator](self, x, u)

    def step_midpoint(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> None:
        """``integrator: midpoint``: advance ``x`` in place by one period with ``u`` (all inputs) held.

        Each substep solves ``M(q_m) (v1 - v0) = h F(q_m, v_m, u)`` at the midpoint ``q_m = q0 + h/4 (v0 + v1)``,
        ``v_m = (v0 + v1)/2`` (F = B u - K q - D v - h(q, v)) by a simplified Newton iteration with the matrix
        ``M + h/2 D + h^2/4 K`` factored once per control period (M at its start): the neglected terms (the
        change of M over the period and the derivatives of the velocity terms) are O(h) small, so the
        iteration contracts fast. Its starting value is exact for the linear elastic part. It stops when the
        correction still to come (the last one times the contraction factor last observed in the period, at
        least 1e-3) is below ``1e-8 (1 + |v|)`` (2-norms). Symmetric and second order; with no damping and
        no load it adds no numerical dissipation.
        """
        n = self._n
        hs = self.dt / self.substeps
        if self._kernel is not None:
            from vdcgraph.plant import large_motion_kernel

            out, ok = large_motion_kernel.midpoint(
                np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), self._K, self._D, hs,
                self.substeps, _NEWTON_TOL, _NEWTON_MAX, _RHO_FLOOR, self._kernel)
            if not ok:
                raise FloatingPointError(_NOT_CONVERGED)
            x[:] = out
            return
        K, D = self._K, self._D

        def forces(q: NDArray[np.float64], v: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
            M, h, Bm = self.dynamics(q, v)
            return M, Bm @ u - K * q - D * v - h

        q0 = x[:n].copy()
        v0 = x[n:].copy()
        M, F = forces(q0, v0)
        W = M.copy()
        W[np.diag_indices(n)] += 0.5 * hs * D + 0.25 * hs * hs * K
        Winv = np.linalg.inv(W)
        qf, vf = q0, v0  # where F was last evaluated
        rho = 1.0  # contraction factor of the iteration as last observed in this period
        for _ in range(self.substeps):
            # Predictor: F carried linearly from where it was evaluated to (q0, v0), then the midpoint rule
            # of the linear elastic part solved exactly (so the stiff modes start right).
            F0 = F - K * (q0 - qf) - D * (v0 - vf)
            v1 = v0 + Winv @ (hs * F0 - 0.5 * hs * hs * (K * v0))
            prev = math.inf
            for _it in range(_NEWTON_MAX):
                vsum = v0 + v1
                vf = 0.5 * vsum
                qf = q0 + (0.25 * hs) * vsum
                M, F = forces(qf, vf)
                dv = Winv @ (M @ (v1 - v0) - hs * F)
                v1 -= dv
                d = math.sqrt(dv @ dv)
                done, rho = _newton_done(d, prev, rho, v1)
                if done:
                    break
                prev = d
            else:
                raise FloatingPointError(_NOT_CONVERGED)
            q0 = q0 + 0.5 * hs * (v0 + v1)
            v0 = v1
        x[:n] = q0
        x[n:] = v0

    def step_modal_hold(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> None:
        """``integrator: modal_hold``: advance ``x`` in place by one period with ``u`` (all inputs) held.

        The linear part of the dynamics is integrated exactly, the rest by the midpoint rule. With M0 the
        mass matrix at the start of the period, the equations of motion are split as

            M0 q_tt + D0 q_t + K q = G,      G = B(q) u - h(q, q_t) - (M(q) - M0) q_tt,

        and each step of length hs propagates the left side exactly in the modes of (K, M0) (the modal
        zero-order hold of :mod:`vdcgraph.plant.oscillator`) with G held at its midpoint value
        ``G(q_m, v_m, (v1 - v0)/hs)``, ``q_m = (q0 + q1)/2``, ``v_m = (v0 + v1)/2``. G is found by a
        fixed-point iteration started from its value at the start of the period (or of the previous step);
        the iteration contracts by about hs times the rates of the rigid motion, and stops when the
        velocity correction still to come (the last one times the contraction factor last observed in the
        period, at least 1e-3) is below ``1e-8 (1 + |v|)`` (2-norms).

        For a linear plant (M, B constant, h = 0) this is the exact zero-order hold; for the rigid modes
        (omega = 0) it is the implicit midpoint rule, second order; it is symmetric in each step.
        """
        n = self._n
        hs = self.dt / self.substeps
        q0 = x[:n].copy()
        v0 = x[n:].copy()
        # The split's mass matrix: M at the rigid coordinates half a period ahead, undeformed (the stiff
        # coordinates' rates are not a prediction of anything over a period). It makes the step symmetric
        # to O(dt^2); for a pinned link it is the same matrix every period.
        rig = self._rigid_mask
        qp = np.where(rig, q0 + 0.5 * self.dt * v0, 0.0)
        M0, hp, Bp = self.dynamics(qp, np.where(rig, v0, 0.0))
        F, P, Dr, S = self._propagator(M0, hs)
        G = Bp @ u - hp  # all but the damping remainder -Dr v_m
        if self._kernel is not None:
            from vdcgraph.plant import large_motion_kernel

            damped = Dr is not None
            z = np.zeros((n, n))
            out, ok = large_motion_kernel.iterate(
                np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), M0, G, F, P,
                Dr if damped else z, S if damped else z, damped, hs, self.substeps, _NEWTON_TOL, _NEWTON_MAX,
                _RHO_FLOOR, self._kernel)
            if not ok:
                raise FloatingPointError(_NOT_CONVERGED)
            x[:] = out
            return
        rho = 1.0  # contraction factor of the iteration as last observed in this period
        qv0 = x.copy()
        if Dr is not None:
            SP = S @ P[n:]
        for _ in range(self.substeps):
            free = F @ qv0
            if Dr is not None:  # v1 = free_v + P_v (G - Dr (v0 + v1)/2), solved for v1
                free[n:] = S @ (free[n:] - 0.5 * (P[n:] @ (Dr @ v0)))
            qv1 = np.empty(2 * n)
            prev = math.inf
            for _it in range(_NEWTON_MAX):
                if Dr is None:
                    qv1[:] = free + P @ G
                else:
                    qv1[n:] = free[n:] + SP @ G
                    qv1[:n] = free[:n] + P[:n] @ (G - 0.5 * (Dr @ (v0 + qv1[n:])))
                q1, v1 = qv1[:n], qv1[n:]
                M, h, Bm = self.dynamics(0.5 * (q0 + q1), 0.5 * (v0 + v1))
                Gn = Bm @ u - h - (M - M0) @ ((v1 - v0) / hs)
                dG = Gn - G
                G = Gn
                dv = (P[n:] if Dr is None else SP) @ dG
                d = math.sqrt(dv @ dv)
                done, rho = _newton_done(d, prev, rho, v1)
                if done:
                    break
                prev = d
            else:
                raise FloatingPointError(_NOT_CONVERGED)
            # The state with the last G (its correction is the one that met the tolerance).
            if Dr is None:
                qv1[:] = free + P @ G
            else:
                qv1[n:] = free[n:] + SP @ G
                qv1[:n] = free[:n] + P[:n] @ (G - 0.5 * (Dr @ (v0 + qv1[n:])))
            qv0 = qv1
            q0, v0 = qv1[:n], qv1[n:]
        x[:] = qv0

    # ------------------------------------------------------------------------------------ measurement

    def measure(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sensor values in :attr:`sensor_names` order [m, rad, m/s, rad/s]."""
        n = self._n
        q, v = x[:n], x[n:]
        fr = self._frames(q, v)
        o, ot, phi, omega = fr.o.tolist(), fr.ot.tolist(), fr.phi.tolist(), fr.omega.tolist()
        out = [0.0] * len(self._sensors)
        for i, (kind, arg) in enumerate(self._sensors):
            if kind == "zero":
                continue
            if kind == "modal":  # arg: (c0, c1, weights, from velocity?)
                c0, c1, wts, rate = arg
                out[i] = float(wts @ (v[c0:c1] if rate else q[c0:c1]))
            elif kind == "coord":
                out[i] = float(x[arg])
            elif kind == "px":
                out[i] = o[arg][0]
            elif kind == "py":
                out[i] = o[arg][1]
            elif kind == "phi":
                out[i] = phi[arg]
            elif kind == "omega":
                out[i] = omega[arg]
            elif kind in ("vx", "vy"):
                c, s = math.cos(phi[arg]), math.sin(phi[arg])
                vx, vy = ot[arg]
                out[i] = c * vx + s * vy if kind == "vx" else -s * vx + c * vy
            else:
                raise AssertionError(kind)
        return np.array(out)

    def energy(self, x: NDArray[np.float64]) -> float:
        """Kinetic plus strain energy [J]."""
        n = self._n
        q, v = x[:n], x[n:]
        M, _, _ = self.dynamics(q, v)
        return 0.5 * float(v @ M @ v) + 0.5 * float(q @ (self._K * q))

    @property
    def link_names(self) -> tuple[str, ...]:
        """The flexible links, in graph order (the ``link`` index of :meth:`link_shape`)."""
        return tuple(L.name for L in self._links)

    @property
    def link_lengths(self) -> tuple[float, ...]:
        """Their lengths [m]."""
        return tuple(L.modes.length for L in self._links)

    def link_points(self, x: NDArray[np.float64], link: int, fields: Any) -> dict[str, Any]:
        """The motion of points along a link, for the large-motion audit (:mod:`vdcgraph.analysis.audit_large`).

        Parameters
        ----------
        x : ndarray
            Plant state.
        link : int
            Position of the link in :attr:`link_names`.
        fields : tuple of ndarray
            ``(Psi, Psi', Psi'')`` at the points, each ``(n_points, k)``: ``modes.field(points, d)`` of
            :meth:`link_modes` (computed once by the caller).

        Returns
        -------
        dict
            ``o``, ``ot`` (2,): the body frame's origin [m] and its velocity [m/s]; ``phi``, ``omega``: its
            angle [rad] and rate [rad/s]; ``w``, ``wt``, ``w1``, ``w2``, ``wt1`` (n_points,): deflection [m],
            its rate [m/s], slope [rad], curvature [1/m] and slope rate [rad/s] in the body frame; ``eta``, ``etat``:
            the modal amplitudes and their rates; ``damping`` (n_points,): the
            modal damping's lateral force per unit length in the body frame, ``rho Psi (D eta_t)`` [N/m], and
            ``damping_q``: its generalized forces on the modal coordinates, ``D eta_t`` (it does no work on the
            frame's own motion: use these for its virtual power);
            ``momentum`` (2,): the link's linear momentum ``int rho p_t dx`` [kg m/s].
        """
        n = self._n
        L = self._links[link]
        if L.sign != 1.0:
            raise NotImplementedError("link_points: a link of orientation -1")
        q, v = x[..., :n].T, x[..., n:].T  # (n,) or (n, m)
        fr = self._frames(q, v)
        eta, etat = q[L.cols], v[L.cols]
        P0, P1, P2 = fields
        phi, om = fr.phi[L.port_in], fr.omega[L.port_in]
        if x.ndim == 1:
            phi, om = float(phi), float(om)
        Dq = (self._D[L.cols] * etat.T).T
        out = {"phi": phi, "omega": om, "o": fr.o[L.port_in], "ot": fr.ot[L.port_in], "w": P0 @ eta, "wt": P0 @ etat,
               "eta": eta, "etat": etat, "w1": P1 @ eta, "w2": P2 @ eta, "wt1": P1 @ etat,
               "damping": L.rho * (P0 @ Dq), "damping_q": Dq, "momentum": self._momentum(fr, L, eta, etat)}
        if x.ndim == 2:  # the states first
            out = {k: (val.T if k in ("w", "wt", "w1", "w2", "wt1", "eta", "etat", "damping", "damping_q") else val)
                   for k, val in out.items()}
        return out

    def _momentum(self, fr: _Frames, L: _Link, eta: NDArray[np.float64], etat: NDArray[np.float64]
                  ) -> NDArray[np.float64]:
        """``int rho p_t dx`` of a link: m o_t + omega J R (S_x, S_w) + R (0, S_wt) [kg m/s] ((2,), or (m, 2) for
        frames at m states, eta (k, m))."""
        phi, om = fr.phi[L.port_in], fr.omega[L.port_in]
        c, s = np.cos(phi), np.sin(phi)
        Sw, Swt = L.modes.s @ eta, L.modes.s @ etat
        bx, by = -om * Sw, om * L.Sx + Swt  # omega J (S_x, S_w) + (0, S_wt) in the body axes
        return L.modes.mass * fr.ot[L.port_in] + np.stack([c * bx - s * by, s * bx + c * by], axis=-1)

    def link_momentum_rate(self, x: NDArray[np.float64], a: NDArray[np.float64], link: int) -> NDArray[np.float64]:
        """d/dt of the link's linear momentum [N] at state ``x`` with the accelerations ``a``
        (:meth:`acceleration`): the net force on the link (the force at its base when its tip is free).
        Central difference along the motion ``(q_t, q_tt)`` with a step of 1e-6 s (the momentum is smooth
        in the state: its error is of order 1e-12 relative). With ``x`` (m, n_state) and ``a`` (m, n): at m
        states at once, (m, 2)."""
        n = self._n
        L = self._links[link]
        eps = 1e-6
        out = 0.0
        for sgn in (1.0, -1.0):
            q, v = (x[..., :n] + sgn * eps * x[..., n:]).T, (x[..., n:] + sgn * eps * a).T
            out = out + sgn * self._momentum(self._frames(q, v), L, q[L.cols], v[L.cols])
        return out / (2.0 * eps)

    def link_modes(self, link: int) -> Any:
        """The clamped-free modes of a link (:class:`vdcgraph.fem.floating_frame.ClampedModes`) and its
        rho [kg/m]: ``(modes, rho)``."""
        L = self._links[link]
        return L.modes, L.rho

    def link_shape(self, x: NDArray[np.float64], link: int, points: NDArray[np.float64], magnify: float = 1.0,
                   about: str = "frame") -> NDArray[np.float64]:
        """Global (X, Y) of points along a link, its deflection magnified in its body frame [m].

        Parameters
        ----------
        x : ndarray
            Plant state.
        link : int
            Position of the link in :attr:`link_names`.
        points : ndarray
            Body coordinates x along the link, 0...l [m].
        magnify : float
            Factor on the deflection; the frame (origin, angle) is drawn at true scale.
        about : {"frame", "chord"}
            ``"frame"``: p = o + R S [x, magnify * w(x)] (magnified from the tangent frame at the base);
            ``"chord"``: only the deviation of w from the straight line through its two ends,
            w(x) - x/l w(l), is magnified, so both ends stay at their true places and a chain drawn this way
            stays connected.

        Returns
        -------
        ndarray, shape (len(points), 2)
        """
        n = self._n
        L = self._links[link]
        fr = self._frames(x[:n], x[n:])
        pts = np.asarray(points, dtype=float)
        w = L.modes.field(pts) @ x[:n][L.cols]
        if about == "chord":
            chord = pts / L.modes.length * float(L.modes.tip @ x[:n][L.cols])
            w = chord + magnify * (w - chord)
        elif about == "frame":
            w = magnify * w
        else:
            raise ValueError(f"about must be 'frame' or 'chord' (got {about!r})")
        c, s = math.cos(fr.phi[L.port_in]), math.sin(fr.phi[L.port_in])
        bx = L.sign * pts
        return fr.o[L.port_in] + np.stack([c * bx - s * w, s * bx + c * w], axis=1)


# ------------------------------------------------------------------------------------------- compile


def build_large_motion_plant(model: Any, dt: float | None = None, compiled: bool | None = None) -> LargeMotionPlant:
    """Compile the large-motion plant of a robot model (``plant.model: large_motion``).

    Parameters
    ----------
    model : vdcgraph.graph.Model
        Compiled robot; ``model.plant`` gives ``elements``, ``link_modes``, ``zeta``, ``substeps``,
        ``integrator``, ``centrifugal_stiffening``, ``EI_scale``, ``rho_scale``.
    dt : float, optional
        Hold period [s]; default ``model.simulation.dt``.
    compiled : bool, optional
        Run the dynamics and the propagator as numba kernels (:mod:`vdcgraph.plant.large_motion_kernel`;
        the same arithmetic, about ten times faster) or as the numpy reference. Default: compiled when
        numba can be imported.
    """
    from vdcgraph.plant.assembly import assemble

    cfg = model.plant
    dt = float(model.simulation.dt if dt is None else dt)
    asm = assemble(model)  # same checks as the small-motion plant (a massless hinge is refused)
    names: list[str] = []
    ports: dict[tuple[int, str], int] = {}
    a_rows: list[dict[int, float]] = []  # angle of each port as {col: coeff}
    ops: list[tuple[str, Any]] = []
    links: list[_Link] = []
    bodies: list[_Body] = []
    joints: list[_Joint] = []
    root = (0, -1, -1, -1)

    def new_port(key: tuple[int, str], row: dict[int, float]) -> int:
        ports[key] = len(a_rows)
        a_rows.append(dict(row))
        return ports[key]

    def upstream(sub: Any) -> int:
        cut = model.cuts[sub.base_cut]
        return ports[(cut.upstream, cut.upstream_port)]

    for idx in model.base_to_tip:
        sub = model.subsystems[int(idx)]
        p = sub.params
        if sub.type == "base":
            act = p.actuation
            cx = cy = cphi = -1
            if act == "free":
                cx, cy = len(names), len(names) + 1
                names += [f"{sub.name}.x", f"{sub.name}.y"]
            if act in ("free", "pivot"):
                cphi = len(names)
                names.append(f"{sub.name}.phi")
            row = {cphi: 1.0} if cphi >= 0 else {}
            first = None
            for port in sub.tip_ports:
                pi = new_port((sub.index, port), row)
                first = pi if first is None else first
            root = (int(first), cx, cy, cphi)
            continue
        pin = upstream(sub)
        ports[(sub.index, sub.base_port)] = pin
        if sub.type == "flexible_link":
            rho = float(p.rho) * cfg.rho_scale
            EI = float(p.EI) * cfg.EI_scale
            l = float(p.length)
            k = 2 * int(cfg.elements) if cfg.link_modes == "all" else int(cfg.link_modes)
            md = clamped_modes(rho, EI, l, int(cfg.elements), k)
            cols = np.arange(len(names), len(names) + md.omega.size)
            names += [f"{sub.name}.eta{i + 1}" for i in range(md.omega.size)]
            sg = float(getattr(p, "orientation", 1))
            row = dict(a_rows[pin])
            for c, ts in zip(cols, md.tip_slope):
                row[int(c)] = row.get(int(c), 0.0) + sg * float(ts)
            pout = -1
            for port in sub.tip_ports:
                pout = new_port((sub.index, port), row)
            L = _Link(sub=sub.index, name=sub.name, port_in=pin, port_out=pout, cols=cols, sign=sg, modes=md,
                      rho=rho, Sx=rho * l * l / 2.0, Jx=rho * l**3 / 3.0)
            links.append(L)
            ops.append(("link", L))
        elif sub.type == "revolute_joint":
            row = dict(a_rows[pin])
            col = -1
            if not p.locked:
                col = len(names)
                names.append(f"{sub.name}.q")
                row[col] = row.get(col, 0.0) + 1.0
            pout = -1
            for port in sub.tip_ports:
                pout = new_port((sub.index, port), row)
            Jt = _Joint(sub=sub.index, name=sub.name, port_in=pin, port_out=pout, col=col)
            joints.append(Jt)
            ops.append(("joint", Jt))
        elif sub.type == "rigid_body":
            m, com, JB = float(p.mass), float(p.com), float(p.inertia)
            outs = tuple((new_port((sub.index, port), a_rows[pin]), float(p.offset(port))) for port in sub.tip_ports)
            Bd = _Body(sub=sub.index, name=sub.name, port_in=pin, ports_out=outs,
                       Mb=np.array([[m, 0.0, 0.0], [0.0, m, m * com], [0.0, m * com, JB]]), mc=m * com)
            bodies.append(Bd)
            ops.append(("body", Bd))
        elif sub.type == "end_effector":
            pass  # massless free tip: its pose is its port B's
        else:
            raise NotImplementedError(f"the large-motion plant has no model of subsystem type {sub.type!r}")

    n = len(names)
    a = np.zeros((len(a_rows), n))
    for i, row in enumerate(a_rows):
        for c, v in row.items():
            a[i, c] += v
    # Ports whose Jacobian someone reads: the input port of every body and link (actuators act there), and
    # the ports of external loads (``disturbances:``).
    load_ports = []
    for load in (getattr(model, "disturbances", None) or {}).values():
        name, _, port = load.port.rpartition(".")
        load_ports.append(ports[(model.index(name), port)])
    read_ports = {obj.port_in for kind, obj in ops} | {root[0]} | set(load_ports)
    done = []
    for L in links:
        c0, c1 = int(L.cols[0]), int(L.cols[-1]) + 1
        k = c1 - c0
        Mre = np.vstack([np.zeros(k), L.modes.s, L.modes.xs])
        Jf = np.zeros((3 + k, n))
        Jf[2] = L.sign * a[L.port_in]
        Jf[3 + np.arange(k), np.arange(c0, c1)] = 1.0
        Mbf = np.zeros((3 + k, 3 + k))
        Mbf[0, 0] = Mbf[1, 1] = L.modes.mass
        Mbf[1, 2] = Mbf[2, 1] = L.Sx
        Mbf[:3, 3:] = Mre
        Mbf[3:, :3] = Mre.T
        Mbf[3:, 3:] = np.eye(k)  # mass-normalized modes
        done.append(dataclasses.replace(L, c0=c0, c1=c1, alpha_row=L.sign * a[L.port_in], Mre=Mre,
                                        proj=np.column_stack([L.modes.s, L.modes.tip]),
                                        tip_read=L.port_out in read_ports, Jf=Jf, Mbf=Mbf, hf=np.zeros(3 + k)))
    ops = [("link", done[[x.sub for x in links].index(obj.sub)]) if kind == "link" else (kind, obj)
           for kind, obj in ops]
    links = done
    # Elastic stiffness and modal damping 2 zeta omega on the modal coordinates only (the rigid coordinates
    # first in the modes of the step, see LargeMotionPlant.linear_modes).
    Kd = np.zeros(n)
    om = np.zeros(n)
    ze = np.zeros(n)
    for L in links:
        om[L.cols] = L.modes.omega
        Kd[L.cols] = L.modes.omega**2
        ze[L.cols] = float(cfg.zeta)
    perm = np.concatenate((np.flatnonzero(Kd == 0.0), np.flatnonzero(Kd > 0.0))).astype(np.intp)
    n_rigid = int(np.count_nonzero(Kd == 0.0))

    # Inputs, in the order of vdcgraph.graph.signals.input_signals.
    sig_in = input_signals(model)
    inputs: list[tuple[str, int]] = []
    for sig in sig_in:
        sub = model.subsystems[sig.subsystem]
        if sig.quantity == "f_B":
            inputs.append(("force", root[0]))
        elif sig.quantity == "m_B":
            inputs.append(("moment", root[0]))
        elif sig.quantity == "tau":
            inputs.append(("col", names.index(f"{sub.name}.q")))
        elif sig.quantity == "f":
            inputs.append(("force", ports[(sub.index, sub.base_port)]))
        elif sig.quantity == "m":
            inputs.append(("moment", ports[(sub.index, sub.base_port)]))
        else:
            raise AssertionError(sig.quantity)

    # External loads (``disturbances:``), after the actuators: a lateral force along the port frame's y axis
    # (it turns with the port) and a moment, in the order the runner samples them.
    for p_load in load_ports:
        inputs += [("force", p_load), ("moment", p_load)]

    sig_out = large_motion_sensor_signals(model)
    by_sub = {L.sub: L for L in links}
    sensors: list[tuple[str, Any]] = []
    for sig in sig_out:
        sub = model.subsystems[sig.subsystem]
        qn = sig.quantity
        if sub.type == "flexible_link":
            L = by_sub[sub.index]
            if qn in ("y0", "yp0"):
                sensors.append(("zero", None))  # the tangent frame: w(0) = w'(0) = 0 by construction
            else:
                sensors.append(("modal", (int(L.cols[0]), int(L.cols[-1]) + 1,
                                          L.modes.tip if qn == "yl" else L.modes.tip_slope, False)))
        elif sub.type == "revolute_joint":
            c = names.index(f"{sub.name}.q")
            sensors.append(("coord", c if qn == "q" else n + c))
        else:
            pt = root[0] if sub.type == "base" else ports[(sub.index, sub.base_port)]
            kind = {"x": "px", "y": "py", "phi": "phi", "theta": "phi", "angle": "phi", "vx": "vx", "vy": "vy",
                    "omega": "omega"}[qn]
            sensors.append((kind, pt))

    plant = LargeMotionPlant(
        dt=dt, substeps=int(cfg.substeps), integrator=str(cfg.integrator), centrifugal_stiffening=bool(cfg.centrifugal_stiffening),
        coordinate_names=tuple(names), sensor_names=tuple(s.name for s in sig_out),
        input_names=tuple(s.name for s in sig_in), omega=om, zeta=ze, assembly=asm,
        _n=n, _n_ports=len(a_rows), _root=root, _ops=tuple(ops), _links=tuple(links), _bodies=tuple(bodies),
        _joints=tuple(joints), _a=a, _K=Kd, _n_rigid=n_rigid, _perm=perm, _iperm=np.argsort(perm).astype(np.intp),
        _D=2.0 * ze * om, _rigid_mask=Kd == 0.0, _inputs=tuple(inputs), _sensors=tuple(sensors),
        _ws_A=np.zeros((len(a_rows), 2, n)), _ws_qv=np.zeros((2, n)),
    )
    if compiled is None:
        try:  # numba and its LLVM may also fail to load for want of memory: then numpy it is
            import numba  # noqa: F401
        except (ImportError, OSError, MemoryError):
            compiled = False
        else:
            compiled = True
    if compiled:
        from vdcgraph.plant import large_motion_kernel

        plant = dataclasses.replace(plant, _kernel=large_motion_kernel.pack(plant))
    return plant


# The step rule of each ``plant.integrator`` (vdcgraph.description.sections.LARGE_MOTION_INTEGRATORS).
_STEPS = {"modal_hold": LargeMotionPlant.step_modal_hold, "midpoint": LargeMotionPlant.step_midpoint}
