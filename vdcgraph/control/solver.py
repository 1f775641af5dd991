"""The VDC solver over a robot graph: required variables tip to base, commands base to tip.

The tree ``base -> ... -> end_effector`` is walked in the compiled orders of the model (``tip_to_base``
for the required variables, then the commands); nothing here queries the graph after construction.
Each flexible link carries the law of the seed paper's single link (docs/theory.md section 2); the cuts and
the other subsystems pass the required variables on (docs/theory.md section 4):

- a rigid cut (weld): the same required motion and wrench on both sides;
- a revolute joint between link 1's tip and link 2's base: ``y_rT1 = y_rB2``, ``y_r'T1 = y_r'B2 - q_r``,
  the wrench passes through; the joint law ``tau = tau_r + k_q (qd_r - qd)`` with ``tau_r = m_rB2`` and
  ``qd_r = qd_d + lambda_q (q_d - q)`` makes ``p_B2 - p_T1 = -k_q (qd_r - qd)^2``;
- a rigid body: the child that carries the task fixes the body's required motion (``V_rTi = U_i V_rB``);
  every other child is a free appendage whose required tip values are *released*: solved so that its
  required base motion is the body's at that port. The body's required wrench is
  ``F_rB = M_B Vd_rB + sum U_i^T F_rTi`` (needs the required acceleration: series propagation);
- a fixed pivot base (``y(0) = 0``, moment only): the end effector's required tip slope is released so
  that the required base position is zero (a small linear solve with a matrix found once).

Ports are represented in the global frame by the rows ``(w, theta, f, m)``: lateral displacement,
slope, shear force and moment, as a (4, J) array, J = 1 for the marching (values at sample k) and
J = 2K + 2 for the series (time derivatives 0..2K+1, the "jets"). A link converts them to its local
``(y_r, y_r', y_r'', y_r''')`` (orientation o = +1 or -1 flips slopes and moments).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.blocks import Blocks
from vdcgraph.control.filters import lowpass_pole
from vdcgraph.control.marching import march
from vdcgraph.control.trajectory import trajectory_jet

__all__ = ["LOG_NAMES", "GraphVDC", "LawKit", "build_graph_solver"]

# The log row's first columns, for every robot: the required base and tip values, the base command and
# the tip wrench law (49)-(50); then each joint's and each actuated body's (see GraphVDC.log_names).
LOG_NAMES = ("y_r0", "yp_r0", "yd_r0", "ydp_r0", "f_Br", "m_Br", "yd_rl", "ydp_rl", "f_B", "m_B",
             "f_Tr", "m_Tr", "int_ef", "int_em")


@dataclass
class _Node:
    """One law element of the walk: a beam, a one-coordinate joint, a rigid body, the task's tip or a weld.

    A subsystem type picks its element and parameters in its ``behaviour.vdc_node`` through a
    :class:`LawKit`; ``kind`` labels the element for readers (the audit, the viewers): ``"link"``,
    ``"joint"``, ``"body"``, ``"ee"``, ``"weld"``. The walk asks the element flags, never a type.
    """

    kind: str
    name: str
    parent: int  # node index, -1 when cut to the base
    offset: float = 0.0  # the parent rigid body's tip-port offset this node hangs on [m]
    children: list[int] = field(default_factory=list)
    task: bool = False  # the end effector is in this node's subtree
    # flexible link
    rho: float = 0.0
    EI: float = 0.0
    length: float = 0.0
    N: int = 0
    o: float = 1.0
    k_v: float = 0.0  # distributed damping gain of the virtual beam (12) [N s/m^2] (marching)
    meas: tuple[int, ...] = ()
    zeros: Any = None
    H: Any = None  # cubic through the measured ends at the march nodes (k_v > 0: the measured velocity field)
    T: Any = None  # series jet transfer
    release: Any = None  # free appendage: inverse map from the required base (y, y') jets to (a, b) jets
    # element flags (set by the LawKit)
    beam: bool = False  # a beam: carries a required field (marching) or a jet transfer (series)
    coordinate: bool = False  # a joint: its own coordinate q_r between its ports
    inertial: bool = False  # a rigid body: its required wrench includes M_B Vd_rB; releases appendages
    tip: bool = False  # the task's end effector
    weld: bool = False  # a rigid cut: dropped, its child hangs on its parent
    # one-coordinate joint (axis 1: the slope, a revolute joint; axis 0 would be the lateral displacement)
    axis: int = 1
    k_q: float = 0.0
    lambda_q: float = 0.0
    pole: float | None = None
    order: int = 0
    trajectory: Any = None
    ref: slice = field(default_factory=lambda: slice(0))
    j: int = -1  # index among the joints
    # rigid body
    mass: float = 0.0
    inertia: float = 0.0
    com: float = 0.0
    actuated: bool = False
    k_f: float = 0.0
    k_m: float = 0.0


def _to_local(rep: NDArray[np.float64], n: _Node) -> NDArray[np.float64]:
    """Global port rows (w, theta, f, m) -> the link's local (y, y', y'', y''') (16)."""
    return np.array([rep[0], n.o * rep[1], -n.o * rep[3] / n.EI, rep[2] / n.EI])


def _to_global(loc: NDArray[np.float64], n: _Node) -> NDArray[np.float64]:
    """The link's local (y, y', y'', y''') -> global port rows (w, theta, f = EI y''', m = -EI y'')."""
    return np.array([loc[0], n.o * loc[1], n.EI * loc[3], -n.o * n.EI * loc[2]])


@dataclass
class GraphVDC:
    """Readable VDC solver of a tree robot (compiled to one matrix by ``build_controller``).

    Attributes
    ----------
    dT : float
        Control period [s].
    method : str
        ``"marching"`` or ``"series"``.
    K, cutoff : int, float
        Series order and jet filter cutoff [Hz] (series only).
    nodes : list
        The subsystems below the base, in base-to-tip order; ``nodes[ee]`` is the end effector.
    """

    dT: float
    method: str
    K: int
    cutoff: float
    nodes: list[_Node]
    ee: int
    base_actuation: str
    k_fB: float
    k_mB: float
    base_pole: float | None
    base_order: int
    position_form: bool
    tip_pole: float | None  # low-pass cascade on the feedback parts of the tip velocities (marching)
    tip_order: int
    tip: Any  # EndEffectorParams: (47)-(50)
    trajectory: Any
    root_meas: tuple[int, int]  # measured (w, theta) at the base's port, and the root node's orientation
    root_o: float
    n_meas: int
    input_names: tuple[str, ...]
    sensor_names: tuple[str, ...] = ()
    blocks: Blocks = field(default_factory=Blocks)
    tip_law: Any = None  # (params, e_f, e_m, int_f, int_m) -> (f_Tr, m_Tr): the end effector's (49)-(50)

    def __post_init__(self) -> None:
        if self.tip_law is None:
            raise TypeError("GraphVDC needs tip_law: the end effector's required tip wrench law (49)-(50), which "
                            "its type hands over (build_graph_solver does)")
        self.J = 2 * self.K + 2 if self.method == "series" else 1
        self.n_ref_each = 2 * self.K + 2 if self.method == "series" else 2
        self.links = [n for n in self.nodes if n.beam]
        self.joints = [n for n in self.nodes if n.coordinate]
        self.tip_link = self.nodes[self.nodes[self.ee].parent]
        for i, j in enumerate(self.joints):
            j.j = i
            j.ref = slice(self.n_ref_each * (1 + i), self.n_ref_each * (2 + i))
        b = self.blocks
        b.add("meas_prev", self.n_meas, [f"previous {n}" for n in self.sensor_names] or None)
        b.add("tip_int", 2, ["tip y_r(l) integrator", "tip y_r'(l) integrator"])
        # the integral states exist only when an integral gain uses them (no idle neutral eigenvalues)
        n_int = 2 if self.tip.k_fI > 0.0 or self.tip.k_mI > 0.0 else 0
        b.add("tip_wrench_int", n_int, ["integral of the tip velocity error (49)",
                                        "integral of the tip angular velocity error (50)"][:n_int])
        b.add("joint_int", len(self.joints), [f"{j.name} q_r integrator" for j in self.joints])
        if self.method == "marching":
            from vdcgraph.fem.hermite import hermite_basis

            for ln in self.links:
                ln.zeros = np.zeros(ln.N + 1)
                if ln.k_v > 0.0:
                    ln.H = hermite_basis(np.linspace(0.0, ln.length, ln.N + 1), ln.length)
                b.add(f"{ln.name}.Y1", ln.N + 1, [f"{ln.name} stored field y_r(k-1) node {i}" for i in range(ln.N + 1)])
                b.add(f"{ln.name}.Y2", ln.N + 1, [f"{ln.name} stored field y_r(k-2) node {i}" for i in range(ln.N + 1)])
            b.add("root_prev", 2, ["stored y_r(0)", "stored y_r'(0)"])
            for q in ("f", "m"):
                b.add(f"tip_lp_{q}", self.tip_order, [f"tip {q} low-pass filter {i + 1}" for i in range(self.tip_order)])
            for n in self.nodes:
                if n.inertial:
                    b.add(f"{n.name}.prev", 4, [f"{n.name} stored required {q}" for q in
                                                ("w(k-1)", "theta(k-1)", "w(k-2)", "theta(k-2)")])
        else:
            from vdcgraph.control.jet import jet_filter
            from vdcgraph.control.series import series_jet_transfer

            self._jet = jet_filter(self.J, self.cutoff, self.dT)
            for ln in self.links:
                ln.T = series_jet_transfer(self.K, ln.rho, ln.EI, ln.length)
            names = ["y_r(l) feedback", "y_r'(l)", "y_r''(l)", "y_r'''(l)"] + [f"{j.name} q_r feedback" for j in self.joints]
            b.add("jets", len(names) * self.J, [f"jet filter of {n}: derivative {d}" for n in names for d in range(self.J)])
        self.bodies = [n for n in self.nodes if n.inertial and n.actuated]
        self._yd: dict[str, NDArray[np.float64]] = {}  # measured velocity fields of the k_v > 0 links, per step
        for name, order in [("base_f", self.base_order), ("base_m", self.base_order)] + [
                (f"{j.name}.damper", j.order) for j in self.joints] + [
                (f"{b.name}.{q}", self.base_order) for b in self.bodies for q in ("f", "m")]:
            b.add(name, order, [f"{name} damper filter {i + 1}" for i in range(order)])
        for n in self.links:
            if not n.task and n.beam:
                n.release = self._appendage_release(n)
        # A constrained base releases required values: a pivot (y(0) = 0) the tip slope, a clamp
        # (y(0) = y'(0) = 0) also the required angle of the first joint (the arm then moves by that joint).
        self._release = self.base_actuation in ("pivot", "clamped")
        self._released_joint = -1
        if self.base_actuation == "clamped":
            self._released_joint = 0  # (graph.limits: a clamped base has an actuated joint)
        if self._release:
            self._release_matrix = self._find_release_matrix()

    # ------------------------------------------------------------------ interface
    @property
    def n_state(self) -> int:
        return self.blocks.size

    @property
    def n_ref(self) -> int:
        return self.n_ref_each * (1 + len(self.joints))

    @property
    def log_names(self) -> tuple[str, ...]:
        base = LOG_NAMES
        joints = tuple(f"{j.name}.{q}" for j in self.joints for q in ("q_r", "qd_r", "tau_r", "tau"))
        return base + joints + tuple(f"{b.name}.{q}" for b in self.bodies for q in ("f", "m"))

    def state_labels(self) -> list[str]:
        return self.blocks.labels()

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rows of the end effector's desired tip position jets, then each joint's desired angle jets."""
        order = self.n_ref_each - 1
        parts = [trajectory_jet(self.trajectory, t, order)]
        parts += [trajectory_jet(j.trajectory, t, order) for j in self.joints]
        return np.vstack(parts).T.copy()

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """At rest: stored fields are the cubic through each link's measured ends; integrators at the
        measured values (tip position and slope, joint angles)."""
        from vdcgraph.fem.hermite import hermite_basis

        s = np.zeros(self.n_state)
        B = self.blocks
        s[B["meas_prev"]] = meas
        tip = self.tip_link
        if self.method == "series":
            # The integrators hold the feedback parts; the tip slope's (and its jet) starts at the measured one.
            s[B["tip_int"].start + 1] = meas[tip.meas[3]]
            X = s[B["jets"]].reshape(-1, self.J)
            X[1, 0] = meas[tip.meas[3]]
            s[B["jets"]] = X.reshape(-1)
        else:
            s[B["tip_int"]] = meas[tip.meas[2]], meas[tip.meas[3]]
            s[B["joint_int"]] = [meas[j.meas[0]] for j in self.joints]
            for ln in self.links:
                x = np.linspace(0.0, ln.length, ln.N + 1)
                f0 = hermite_basis(x, ln.length) @ meas[list(ln.meas)]
                s[B[f"{ln.name}.Y1"]] = f0
                s[B[f"{ln.name}.Y2"]] = f0
            s[B["root_prev"]] = meas[self.root_meas[0]], self.root_o * meas[self.root_meas[1]]
            for n in self.nodes:
                if n.inertial:
                    w, th = meas[n.meas[0]], meas[n.meas[1]]
                    s[B[f"{n.name}.prev"]] = w, th, w, th
        return s

    # ------------------------------------------------------------------ the step
    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """One sample: required variables tip to base, then commands base to tip (see the module doc)."""
        B = self.blocks
        dT = self.dT
        prev = B["meas_prev"]
        vd = (meas - s[prev]) / dT  # (38)
        s[prev] = meas
        tip = self.tip_link
        # (47)-(50): the task at the end effector (in the tip link's frame).
        fb_f = self.tip.lambda_f * (ref[0] - meas[tip.meas[2]])
        fb_m = self.tip.lambda_m * (0.0 - meas[tip.meas[3]])
        vr_l, wr_l = ref[1] + fb_f, fb_m
        et_f, et_m = vr_l - vd[tip.meas[2]], wr_l - vd[tip.meas[3]]
        int_f, int_m = tip_integrals(s, B["tip_wrench_int"], dT, et_f, et_m)
        f_Tr, m_Tr = self.tip_law(self.tip, et_f, et_m, int_f, int_m)
        # Joint task: qd_r = qd_d + lambda_q (q_d - q).
        qd_r = [ref[j.ref][1] + j.lambda_q * (ref[j.ref][0] - meas[j.meas[0]]) for j in self.joints]
        ti = B["tip_int"].start
        ji = B["joint_int"].start
        if self.method == "marching":
            # Tip values of the required field: positions integrate the required velocities (feedback parts
            # optionally low-passed), so that (45) at the tip returns them.
            fb_fl = _cascade(s, B["tip_lp_f"], self.tip_pole, fb_f)
            fb_ml = _cascade(s, B["tip_lp_m"], self.tip_pole, fb_m)
            s[ti] += dT * (ref[1] + fb_fl)
            if not self._release:
                s[ti + 1] += dT * fb_ml
            # (40): k_v (y_r_t - y_t) needs the measured velocity field: the cubic through the ends' (38).
            self._yd = {ln.name: ln.H @ vd[list(ln.meas)] for ln in self.links if ln.H is not None}
            for i in range(len(self.joints)):
                s[ji + i] += dT * qd_r[i]
            tip_loc = np.array([[s[ti]], [s[ti + 1]], [-m_Tr / tip.EI], [f_Tr / tip.EI]])
            q_reps = [np.array([s[ji + i]]) for i in range(len(self.joints))]
        else:
            s[ti] += dT * fb_f
            if not self._release:
                s[ti + 1] += dT * fb_m
            for i, j in enumerate(self.joints):
                s[ji + i] += dT * (qd_r[i] - ref[j.ref][1])  # the feedback part: lambda_q (q_d - q)
            signals = np.array([s[ti], s[ti + 1], -m_Tr / tip.EI, f_Tr / tip.EI]
                               + [s[ji + i] for i in range(len(self.joints))])
            X = s[B["jets"]].reshape(-1, self.J)
            D = self._jet.step_many(X, signals)
            s[B["jets"]] = X.reshape(-1)
            tip_loc = D[:4, : self.J].copy()
            tip_loc[0] += ref[: self.J]  # feed-forward: the desired trajectory's exact jets
            q_reps = [D[4 + i, : self.J] + ref[j.ref][: self.J] for i, j in enumerate(self.joints)]
            # The joint law uses the rate of the very q_r the fields use (its jet), so that the virtual
            # power across the joint is exactly the law's term (docs/theory.md section 4).
            qd_r = [q[1] for q in q_reps]
        if self._release:
            self._apply_release(tip_loc, q_reps, s)
            if self.method == "marching":
                s[ti + 1] = tip_loc[1, 0]
            r = self._released_joint
            if r >= 0:  # the released joint's required rate: (45) on its values, or its jet
                if self.method == "marching":
                    qd_r[r] = (q_reps[r][0] - s[ji + r]) / dT
                    s[ji + r] = q_reps[r][0]
                else:
                    qd_r[r] = q_reps[r][1]
        root, reps, fields = self._propagate(s, tip_loc, q_reps)
        self._last_rows = (root, reps, q_reps)  # for required_rows_of_step (the audit of a march)
        # Required base velocities: (45) on the stored base values (marching) or the jets (series).
        if self.method == "marching":
            rp = B["root_prev"].start
            vr_0 = (root[0, 0] - s[rp]) / dT
            wr_0 = (root[1, 0] - s[rp + 1]) / dT
            s[rp], s[rp + 1] = root[0, 0], root[1, 0]
            for ln, Y in zip(self.links, fields):
                s[B[f"{ln.name}.Y2"]] = s[B[f"{ln.name}.Y1"]]
                s[B[f"{ln.name}.Y1"]] = Y
            body_rates = {}
            for k, n in enumerate(self.nodes):
                if n.inertial:
                    p = B[f"{n.name}.prev"].start
                    body_rates[n.name] = ((reps[k][0, 0] - s[p]) / dT, (reps[k][1, 0] - s[p + 1]) / dT)  # (45)
                    s[p + 2], s[p + 3] = s[p], s[p + 1]
                    s[p], s[p + 1] = reps[k][0, 0], reps[k][1, 0]
        else:
            vr_0, wr_0 = root[0, 1], root[1, 1]
        # (16), (51)-(52): the base acts on the velocity errors at its port.
        f_Br, m_Br = root[2, 0], root[3, 0]
        v_0 = vd[self.root_meas[0]]
        w_0 = self.root_o * vd[self.root_meas[1]]
        e_f = _cascade(s, B["base_f"], self.base_pole, vr_0 - v_0)
        e_m = _cascade(s, B["base_m"], self.base_pole, wr_0 - w_0)
        f_B = f_Br + (self.k_fB * (root[0, 0] - meas[self.root_meas[0]]) if self.position_form else self.k_fB * e_f)
        m_B = m_Br + self.k_mB * e_m
        cmds = {"free": [f_B, m_B], "pivot": [m_B], "clamped": []}[self.base_actuation]
        # Joints: tau = tau_r + k_q (qd_r - qd), tau_r = m_rB of what follows the joint.
        joint_log = []
        for i, j in enumerate(self.joints):
            tau_r = reps[j.children[0]][2 + j.axis, 0]  # the wrench row conjugate to q: m_rB for a hinge
            e_q = _cascade(s, B[f"{j.name}.damper"], j.pole, qd_r[i] - vd[j.meas[0]])
            tau = tau_r + j.k_q * e_q
            cmds.append(tau)
            joint_log += [q_reps[i][0], qd_r[i], tau_r, tau]
        # Actuated rigid bodies: F_a = M_B Vd_rB + K_B (V_rB - V_B), on the (filtered) velocity errors.
        for b in self.bodies:
            k = self.nodes.index(b)
            f_own, m_own = self._body_own[b.name]
            if self.method == "series":
                v_r, w_r = reps[k][0, 1], reps[k][1, 1]
            else:
                v_r, w_r = body_rates[b.name]
            e_v = _cascade(s, B[f"{b.name}.f"], self.base_pole, v_r - vd[b.meas[0]])
            e_w = _cascade(s, B[f"{b.name}.m"], self.base_pole, w_r - vd[b.meas[1]])
            cmds += [f_own[0] + b.k_f * e_v, m_own[0] + b.k_m * e_w]
        u[:] = cmds
        if log is not None:
            # The base columns hold what is applied: 0 for a command the base cannot give.
            f_log = f_B if self.base_actuation == "free" else 0.0
            m_log = m_B if self.base_actuation != "clamped" else 0.0
            body_log = cmds[len(cmds) - 2 * len(self.bodies):] if self.bodies else []
            log[:] = [root[0, 0], root[1, 0], vr_0, wr_0, f_Br, m_Br, vr_l, wr_l, f_log, m_log,
                      f_Tr, m_Tr, int_f, int_m] + joint_log + body_log

    def required_fields(self, s: NDArray[np.float64], ref: NDArray[np.float64] | None = None,
                        points: int = 41) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Every link's required field after the latest step: ``{link: (x [m], y_r(x) [m])}``, local frames.

        The marching stores its fields; the series evaluates them from the tip jets, rebuilt from the jet
        filters' states plus the reference row ``ref`` of that step (its feed-forward part).
        """
        B = self.blocks
        if self.method == "marching":
            return {ln.name: (np.linspace(0.0, ln.length, ln.N + 1), s[B[f"{ln.name}.Y1"]].copy())
                    for ln in self.links}
        from vdcgraph.control.series import series_field_operator

        self.required_rows(s, np.zeros(self.n_ref) if ref is None else ref)
        cache = self.__dict__.setdefault("_field_ops", {})
        out = {}
        for ln in self.links:
            if (ln.name, points) not in cache:  # built once per link: a viewer calls this every frame
                x = np.linspace(0.0, ln.length, points)
                cache[(ln.name, points)] = (x, series_field_operator(self.K, ln.rho, ln.EI, ln.length, x))
            x, F = cache[(ln.name, points)]
            out[ln.name] = (x, F @ self._last_tips[ln.name].reshape(-1))
        return out

    def required_fields_many(self, S: NDArray[np.float64], R: NDArray[np.float64] | None = None,
                             points: int = 41) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """:meth:`required_fields` of many states at once (row i of ``S`` and ``R``):
        ``{link: (x [m], y_r (m, n) [m])}``. The marching's fields are columns of the states (one slice for
        all rows); the series evaluates each row's tip jets."""
        B = self.blocks
        if self.method == "marching":
            return {ln.name: (np.linspace(0.0, ln.length, ln.N + 1), np.array(S[:, B[f"{ln.name}.Y1"]]))
                    for ln in self.links}
        rows = [self.required_fields(s, None if R is None else r, points)
                for s, r in zip(S, R if R is not None else [None] * len(S))]
        return {ln.name: (rows[0][ln.name][0], np.array([r[ln.name][1] for r in rows])) for ln in self.links}

    def required_rows(self, s: NDArray[np.float64], ref: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], list[Any], dict[str, NDArray[np.float64]], list[NDArray[np.float64]]]:
        """The required port rows of the latest step, re-derived from the state and its reference row.

        Series only (the jets of every required value are the jet filters' states plus the reference's
        feed-forward). Returns the base port's rows, every node's base-port rows (global (w, theta, f, m)
        x jets), every link's local tip jets and every joint's q_r jets.
        """
        if self.method != "series":
            raise NotImplementedError("required rows are re-derived for the series propagation only "
                                      "(the marching keeps no velocity jets at the cuts)")
        X = s[self.blocks["jets"]].reshape(-1, self.J)
        tip_loc = X[:4].copy()
        tip_loc[0] += ref[: self.J]
        q_reps = [X[4 + i] + ref[j.ref][: self.J] for i, j in enumerate(self.joints)]
        if self._release:
            self._apply_release(tip_loc, q_reps, s)
        root, reps, _ = self._propagate(s, tip_loc, q_reps)
        return root, reps, {k: v.copy() for k, v in self._last_tips.items()}, q_reps

    def required_rows_of_step(self, s_before: NDArray[np.float64], meas: NDArray[np.float64],
                              ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], list[Any],
                                                                 dict[str, NDArray[np.float64]],
                                                                 list[NDArray[np.float64]], NDArray[np.float64]]:
        """The required port rows of one step, for either propagation: the readable step is run on a copy
        of the state *before* it (the march's rows depend on the stored fields it then shifts away).

        Returns what :meth:`required_rows` returns (values only, J = 1, for the marching) and the state
        after the step.
        """
        s = s_before.copy()
        self.step(s, meas, ref, np.zeros(len(self.input_names)))
        root, reps, q_reps = self._last_rows
        return root, reps, {k: v.copy() for k, v in self._last_tips.items()}, q_reps, s

    def _propagate(self, s: NDArray[np.float64], tip_loc: NDArray[np.float64], q_reps: list[NDArray[np.float64]]
                   ) -> tuple[NDArray[np.float64], list[Any], list[NDArray[np.float64]]]:
        """Required port values from the end effector to the base; pure (``s`` is only read).

        Returns the rows (w, theta, f, m) at the base's port, the base-port rows of every node, and (for
        the marching) the new stored field of every link.
        """
        reps: list[Any] = [None] * len(self.nodes)
        fields: dict[str, NDArray[np.float64]] = {}
        self._body_own: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._last_tips: dict[str, NDArray[np.float64]] = {}  # local tip values per link (for viewers)
        for k in range(len(self.nodes) - 1, -1, -1):
            n = self.nodes[k]
            if n.tip:
                continue
            if n.beam:
                if not n.task:
                    continue  # a free appendage: released by the rigid body it hangs on
                loc = tip_loc if k == self.nodes[self.ee].parent else _to_local(reps[n.children[0]], n)
                self._last_tips[n.name] = loc
                base, Y = self._link(s, n, loc)
                if Y is not None:
                    fields[n.name] = Y
                reps[k] = _to_global(base, n)
            elif n.coordinate:
                rep = reps[n.children[0]].copy()
                rep[n.axis] -= q_reps[n.j]  # y'_rT = y'_rB + q_r across a revolute joint
                reps[k] = rep
            else:  # rigid body
                reps[k] = self._body(s, n, reps, fields)
        root = reps[next(i for i, n in enumerate(self.nodes) if n.parent == -1)]
        return root, reps, [fields.get(ln.name, np.zeros(0)) for ln in self.links]

    def _link(self, s: NDArray[np.float64], n: _Node, loc: NDArray[np.float64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Local tip values -> local base values (and the new stored field for the marching)."""
        if self.method == "marching":
            B = self.blocks
            Y, yp, ypp, yppp = march(loc[:, 0], s[B[f"{n.name}.Y1"]], s[B[f"{n.name}.Y2"]],
                                     self._yd.get(n.name, n.zeros), n.rho, n.EI, n.k_v, n.length,
                                     self.dT)  # (40)-(46), node by node
            return np.array([[Y[0]], [yp], [ypp], [yppp]]), Y
        return (n.T @ loc.reshape(-1)).reshape(4, self.J), None

    def _body(self, s: NDArray[np.float64], n: _Node, reps: list[Any], fields: dict[str, Any]
              ) -> NDArray[np.float64]:
        """A rigid body: its required motion from the child carrying the task, released appendages,
        and ``F_rB = M_B Vd_rB + sum U_i^T F_rTi``."""
        J = self.J
        lead = next(c for c in n.children if self.nodes[c].task)
        rep_T = reps[lead]
        s_lead = self.nodes[lead].offset
        w_B = rep_T[0] - s_lead * rep_T[1]
        th_B = rep_T[1]
        f = np.zeros(J)
        m = np.zeros(J)
        for c in n.children:
            child = self.nodes[c]
            if c != lead:
                # Free appendage: the required tip values that give the body's motion at its port
                # (what its stored history alone would give is taken off first: the march is affine).
                w_i = w_B + child.offset * th_B
                target = np.concatenate([w_i, child.o * th_B])
                loc = np.zeros((4, J))
                if self.method == "marching":
                    free = self._link(s, child, loc)[0]
                    target = target - np.concatenate([free[0], free[1]])
                ab = child.release @ target
                loc[0], loc[1] = ab[:J], ab[J:]
                self._last_tips[child.name] = loc
                base, Y = self._link(s, child, loc)
                if Y is not None:
                    fields[child.name] = Y
                reps[c] = _to_global(base, child)
            f += reps[c][2]
            m += child.offset * reps[c][2] + reps[c][3]
        # Inertial part: the required acceleration, from the jets (derivative t + 2, truncated at the
        # top) or, marching, by (46) on the stored required positions of the body.
        acc_w = np.zeros(J)
        acc_t = np.zeros(J)
        if self.method == "marching":
            p = self.blocks[f"{n.name}.prev"].start
            acc_w[0] = (w_B[0] - 2.0 * s[p] + s[p + 2]) / self.dT**2
            acc_t[0] = (th_B[0] - 2.0 * s[p + 1] + s[p + 3]) / self.dT**2
        else:
            acc_w[: J - 2] = w_B[2:]
            acc_t[: J - 2] = th_B[2:]
        f_own = n.mass * (acc_w + n.com * acc_t)
        m_own = n.mass * n.com * acc_w + n.inertia * acc_t
        if n.actuated:
            # Load distribution: the body's own actuator carries its inertia (M_B Vd_rB); what the
            # parent must supply at the cut is only what the children need (sum U_i^T F_rTi).
            self._body_own[n.name] = (f_own, m_own)
            return np.array([w_B, th_B, f, m])
        return np.array([w_B, th_B, f + f_own, m + m_own])

    def _appendage_release(self, n: _Node) -> NDArray[np.float64]:
        """Inverse of the map from a free appendage's tip (a, b) to its base (y, y') (c = d = 0), with the
        stored history at zero (the march is affine in the tip values; the series linear)."""
        J = self.J
        zero = np.zeros(self.n_state)
        A = np.zeros((2 * J, 2 * J))
        for i in range(2 * J):
            loc = np.zeros((4, J))
            loc[i // J, i % J] = 1.0
            base = self._link(zero, n, loc)[0]
            A[:, i] = np.concatenate([base[0], base[1]])
        return np.linalg.inv(A)

    def _constraint(self, root: NDArray[np.float64]) -> NDArray[np.float64]:
        """What a constrained base holds at zero: the required base position (and slope, clamped)."""
        return root[0] if self._released_joint < 0 else np.concatenate([root[0], root[1]])

    def _apply_release(self, tip_loc: NDArray[np.float64], q_reps: list[NDArray[np.float64]],
                       s: NDArray[np.float64]) -> None:
        """Solve the released values (in place) so that the constrained base values are zero.

        The propagation is affine in them for the given state, so: propagate with them at zero, then
        subtract the precomputed inverse sensitivity times what remains.
        """
        J = self.J
        tip_loc[1] = 0.0
        r = self._released_joint
        if r >= 0:
            q_reps[r] = np.zeros(J)
        x = -self._release_matrix @ self._constraint(self._propagate(s, tip_loc, q_reps)[0])
        tip_loc[1] = x[:J]
        if r >= 0:
            q_reps[r] = x[J:]

    def _find_release_matrix(self) -> NDArray[np.float64]:
        """Inverse sensitivity of the constrained base values to the released ones (found by probing)."""
        s = np.zeros(self.n_state)
        J = self.J
        n = J if self._released_joint < 0 else 2 * J
        S = np.zeros((n, n))
        for i in range(n):
            loc = np.zeros((4, J))
            q0 = [np.zeros(J) for _ in self.joints]
            if i < J:
                loc[1, i] = 1.0
            else:
                q0[self._released_joint][i - J] = 1.0
            S[:, i] = self._constraint(self._propagate(s, loc, q0)[0])
        return np.linalg.inv(S)



def tip_integrals(s: NDArray[np.float64], where: slice, dT: float, e_f: float, e_m: float) -> tuple[float, float]:
    """The integrals of (49)-(50), I_k = I_(k-1) + dT e_k, kept in the controller state ``s[where]``.

    Parameters
    ----------
    s : ndarray
        Controller state, updated in place.
    where : slice
        The two integrals' entries (empty when k_fI = k_mI = 0: no integral state, both 0).
    dT : float
        Control period [s].
    e_f, e_m : float
        Tip velocity errors at this sample [m/s, rad/s].

    Returns
    -------
    int_f, int_m : float
        The integrals up to and including this sample [m, rad].
    """
    if where.stop <= where.start:
        return 0.0, 0.0
    s[where.start] += dT * e_f
    s[where.start + 1] += dT * e_m
    return float(s[where.start]), float(s[where.start + 1])


def _cascade(s: NDArray[np.float64], blk: slice, a: float | None, e: float) -> float:
    """Run ``e`` through the cascade of identical first-order low-passes stored in ``s[blk]`` (a: pole)."""
    if a is None:
        return e
    for i in range(blk.start, blk.stop):
        e = a * s[i] + (1.0 - a) * e
        s[i] = e
    return e


def _damper(spec: Any, dT: float) -> tuple[float | None, int]:
    if spec is not None and getattr(spec, "type", spec) == "filtered":
        return lowpass_pole(float(spec.cutoff), dT), int(spec.order)
    return None, 0


class LawKit:
    """What a type's ``vdc_node`` hook builds its law element with
    (:meth:`~vdcgraph.subsystems.behaviour.Behaviour.vdc_node`); one kit per subsystem of the walk."""

    def __init__(self, model: Any, dT: float, index: dict[tuple[int, str], int], sub: Any, parent: int,
                 offset: float) -> None:
        self._model, self.dT, self._index, self._sub = model, dT, index, sub
        self._parent, self._offset = parent, offset
        self.base_law: dict[str, Any] | None = None
        self.tip_law: tuple[Any, Any] | None = None

    def sensor(self, quantity: str) -> int:
        """Position of the subsystem's measured ``quantity`` in the measurement vector."""
        return self._index[(self._sub.index, quantity)]

    def _node(self, kind: str, **kw: Any) -> _Node:
        return _Node(kind, self._sub.name, self._parent, self._offset, **kw)

    def beam(self, **kw: Any) -> _Node:
        """A flexible beam (rho, EI, length, N sections, orientation o, k_v, the four end sensors meas)."""
        return self._node("link", beam=True, **kw)

    def joint(self, *, axis: int, damper: Any, **kw: Any) -> _Node:
        """A one-coordinate joint on port row ``axis`` (1: slope) with gains k_q, lambda_q and a damper."""
        pole, order = _damper(damper, self.dT)
        return self._node("joint", coordinate=True, axis=axis, pole=pole, order=order,
                          trajectory=self._model.task.joint_trajectory(self._sub.name), **kw)

    def body(self, **kw: Any) -> _Node:
        """A rigid body (mass, inertia, com, the sensors of B, actuated, k_f, k_m)."""
        return self._node("body", inertial=True, **kw)

    def tip(self, *, params: Any, law: Any) -> _Node:
        """The task's end effector: its gains and its required tip wrench law (49)-(50)."""
        self.tip_law = (params, law)
        return self._node("ee", tip=True)

    def weld(self) -> _Node:
        """A rigid cut."""
        return self._node("weld", weld=True)

    def base(self, *, actuation: str, k_fB: float, k_mB: float) -> None:
        """The root's base law (51)-(52): what it actuates and its gains."""
        self.base_law = {"base_actuation": actuation, "k_fB": k_fB, "k_mB": k_mB}


def build_graph_solver(model: Any, dT: float) -> GraphVDC:
    """The readable solver of a robot tree: every subsystem's type picks its law element
    (``behaviour.vdc_node``) in ``model.base_to_tip`` order."""
    from vdcgraph.graph import signals
    from vdcgraph.graph.limits import vdc_limits

    sensors = tuple(signals.sensor_names(model))
    inputs = tuple(signals.input_names(model))
    index = signals.sensor_index(model)
    limits = vdc_limits(model)  # the loader reports these with their location; a model built around it:
    if limits:
        raise NotImplementedError("; ".join(f"{lim.where}: {lim.message}" for lim in limits))
    nodes: list[_Node] = []
    at: dict[int, int] = {}  # model index -> node index
    base_law: dict[str, Any] = {}
    tip_law: tuple[Any, Any] | None = None
    for i in model.base_to_tip:
        sub = model.subsystems[int(i)]
        parent = at.get(sub.parent, -1)
        offset = 0.0
        if sub.parent >= 0:
            parent_sub = model.subsystems[sub.parent]
            port = model.cuts[sub.base_cut].upstream_port
            offset = parent_sub.type_info.behaviour.lever_arm(parent_sub.params, port)
        kit = LawKit(model, dT, index, sub, parent, offset)
        n = sub.type_info.behaviour.vdc_node(sub, kit)
        base_law.update(kit.base_law or {})
        tip_law = kit.tip_law or tip_law
        if n is None:
            continue
        at[sub.index] = len(nodes)
        nodes.append(n)
        if parent >= 0:
            nodes[parent].children.append(len(nodes) - 1)
    nodes = _drop_welds(nodes)
    ee = next(k for k, n in enumerate(nodes) if n.tip)
    k = ee
    while k >= 0:
        nodes[k].task = True
        k = nodes[k].parent
    root = next(n for n in nodes if n.parent == -1)
    root_meas, root_o = (root.meas[0], root.meas[1]), (root.o if root.beam else 1.0)
    assert tip_law is not None  # graph.limits: exactly one end effector
    cfg = model.controller
    pole, order = _damper(cfg.base_damper, dT)
    lp = cfg.tip_lowpass
    return GraphVDC(
        dT=dT, method=cfg.propagation, K=int(cfg.series_order), cutoff=float(cfg.jet_cutoff), nodes=nodes,
        ee=ee, **base_law,
        base_pole=pole, base_order=order, position_form=cfg.base_force_law == "position",
        tip_pole=lowpass_pole(float(lp.cutoff), dT) if lp is not None else None,
        tip_order=int(lp.order) if lp is not None else 0,
        tip=tip_law[0], tip_law=tip_law[1],
        trajectory=model.task.trajectory, root_meas=root_meas, root_o=root_o, n_meas=len(sensors),
        input_names=inputs, sensor_names=sensors)


def _drop_welds(nodes: list[_Node]) -> list[_Node]:
    """Remove locked joints (rigid cuts): their child hangs directly on their parent."""
    keep = [k for k, n in enumerate(nodes) if not n.weld]
    new_index = {}
    for k in keep:
        new_index[k] = len(new_index)
    out = []
    for k in keep:
        n = nodes[k]
        p = n.parent
        while p >= 0 and nodes[p].weld:
            n.offset = nodes[p].offset if n.offset == 0.0 else n.offset
            p = nodes[p].parent
        n.parent = new_index[p] if p >= 0 else -1
        out.append(n)
    for n in out:
        n.children = []
    for i, n in enumerate(out):
        if n.parent >= 0:
            out[n.parent].children.append(i)
    return out
