"""TEST ORACLE: the seed paper's single-link VDC controller, written for one free-floating link only.

It was the package's own single-link controller until every robot took the graph solver's path (issue 11);
it stays here, unchanged in its arithmetic, so that tests can check the graph solver against an independent
reading of the seed paper's law on its one link (to 1e-12).

The VDC controller of a free-floating flexible link with a free tip (the seed paper, Sections 4-5).

The controller sees only the measurements ``y(0), y'(0), y(l), y'(l)`` and the desired tip trajectory.
Its whole memory lives in one flat array, laid out by named blocks, so that a run can be checkpointed by
a copy and the stability analysis can probe the step with unit vectors.

One sample k (``step``):

1. velocities by backward differences of the measurements (38);
2. the task: required tip velocities (47)-(48) and tip wrench (49)-(50);
3. the required field of the link, tip to base, by one of two propagation methods:
   ``marching`` (the paper's Section 4, corrected: docs/theory.md section 2) or ``series`` (the band-limited
   flatness series of docs/theory.md section 3b, with a jet filter on the feedback parts);
4. the base: required wrench f_Br = EI y_r'''(0), m_Br = -EI y_r''(0) (16) and the actuator laws
   (51)-(52), dampers on the velocity errors, optionally low-passed.

These classes are the readable definition. :func:`build_controller` compiles them into one matrix
(:mod:`vdcgraph.control.linear`), which is what the 1 kHz loop runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.blocks import Blocks
from vdcgraph.control.filters import lowpass_pole
from vdcgraph.control.linear import LinearController, compile_linear
from vdcgraph.control.marching import march
from vdcgraph.control.trajectory import trajectory_jet
from vdcgraph.fem.hermite import hermite_basis
from vdcgraph.subsystems.end_effector import EndEffectorParams, required_tip_wrench

__all__ = ["LOG_NAMES", "MarchingVDC", "SeriesVDC", "SingleLinkVDC", "build_single_link"]

# Quantities the step writes to its log row, in this order.
LOG_NAMES = ("y_r0", "yp_r0", "yd_r0", "ydp_r0", "f_Br", "m_Br", "yd_rl", "ydp_rl", "f_B", "m_B",
             "f_Tr", "m_Tr", "int_ef", "int_em")


@dataclass
class SingleLinkVDC:
    """What both propagation methods share: measurements, the task laws and the base laws.

    Attributes
    ----------
    dT : float
        Control period [s].
    rho, EI, length : float
        The controller's link model [kg/m, N m^2, m].
    k_v : float
        Distributed damping gain of the virtual beam [N s/m^2].
    k_fB, k_mB : float
        Base damper gains [N s/m, N m s/rad] of (51)-(52).
    tip : EndEffectorParams
        The end effector's gains: (47)-(48) and the required tip wrench (49)-(50) (all zero: F_Tr = 0).
    position_form : bool
        The printed position form of (51), f_B = f_Br + k_fB (y_r(0) - y(0)), instead of the damper.
    damper_pole, damper_order : float or None, int
        Cascade of identical first-order low-passes on the base velocity errors (None: raw (38)).
    """

    dT: float
    rho: float
    EI: float
    length: float
    k_v: float
    k_fB: float
    k_mB: float
    tip: EndEffectorParams
    position_form: bool
    damper_pole: float | None
    damper_order: int
    trajectory: Any = field(repr=False)
    blocks: Blocks = field(default_factory=Blocks, repr=False)

    def __post_init__(self) -> None:
        b = self.blocks
        b.add("meas_prev", 4, ["previous y(0)", "previous y'(0)", "previous y(l)", "previous y'(l)"])
        # the integral states exist only when an integral gain uses them (no idle neutral eigenvalues)
        n_int = 2 if self.tip.k_fI > 0.0 or self.tip.k_mI > 0.0 else 0
        b.add("tip_wrench_int", n_int, ["integral of the tip velocity error (49)",
                                        "integral of the tip angular velocity error (50)"][:n_int])
        self._allocate()
        b.add("damper_f", self.damper_order, [f"base force damper filter {i + 1}" for i in range(self.damper_order)])
        b.add("damper_m", self.damper_order, [f"base moment damper filter {i + 1}" for i in range(self.damper_order)])

    # -- to be provided by a propagation method
    def _allocate(self) -> None:
        raise NotImplementedError

    def _propagate(self, s: NDArray[np.float64], ref: NDArray[np.float64], meas: NDArray[np.float64],
                   vd: NDArray[np.float64], fb_l: tuple[float, float], tip_wrench: tuple[float, float]
                   ) -> tuple[float, float, float, float, float, float]:
        """Required base values ``y_r(0), y_r'(0), y_r''(0), y_r'''(0), yd_r(0), yd_r'(0)``."""
        raise NotImplementedError

    @property
    def n_state(self) -> int:
        return self.blocks.size

    def state_labels(self) -> list[str]:
        """Names of the state entries, in order."""
        return self.blocks.labels()

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """State for a robot at rest, measured at ``meas``."""
        s = np.zeros(self.n_state)
        s[self.blocks["meas_prev"]] = meas
        return s

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """One control sample: update ``s`` in place and write ``f_B`` [N], ``m_B`` [N m] into ``u``.

        Parameters
        ----------
        s : ndarray
            Controller state.
        meas : ndarray, shape (4,)
            ``y(0), y'(0), y(l), y'(l)`` at this sample [m, rad].
        ref : ndarray
            The reference row of this sample (see :meth:`reference`): ``y_d(l)`` and its derivatives.
        u : ndarray, shape (2,)
            Output: ``f_B``, ``m_B``.
        log : ndarray, optional
            Receives the values named in :data:`LOG_NAMES`.
        """
        B = self.blocks
        dT = self.dT
        prev = B["meas_prev"]
        vd = (meas - s[prev]) / dT  # (38)
        s[prev] = meas
        # (47)-(48): required tip velocities = desired + feedback; the desired tip angle is zero.
        fb_f = self.tip.lambda_f * (ref[0] - meas[2])
        fb_m = self.tip.lambda_m * (0.0 - meas[3])
        vr_l = ref[1] + fb_f
        wr_l = fb_m
        # (49)-(50): required tip wrench, a damper plus the integral of the velocity error.
        int_f = int_m = 0.0
        wi = B["tip_wrench_int"]
        if wi.stop > wi.start:
            s[wi.start] += dT * (vr_l - vd[2])
            s[wi.start + 1] += dT * (wr_l - vd[3])
            int_f, int_m = s[wi.start], s[wi.start + 1]
        f_Tr, m_Tr = required_tip_wrench(self.tip, vr_l - vd[2], wr_l - vd[3], int_f, int_m)
        y_r0, yp_r0, ypp_r0, yppp_r0, vr_0, wr_0 = self._propagate(s, ref, meas, vd, (fb_f, fb_m), (f_Tr, m_Tr))
        # (16): the required base wrench of the virtual beam.
        f_Br = self.EI * yppp_r0
        m_Br = -self.EI * ypp_r0
        # (51)-(52): base dampers on the velocity errors.
        e_f = vr_0 - vd[0]
        e_m = wr_0 - vd[1]
        if self.damper_pole is not None:
            e_f = _cascade(s, B["damper_f"], self.damper_pole, e_f)
            e_m = _cascade(s, B["damper_m"], self.damper_pole, e_m)
        u[0] = f_Br + (self.k_fB * (y_r0 - meas[0]) if self.position_form else self.k_fB * e_f)
        u[1] = m_Br + self.k_mB * e_m
        if log is not None:
            log[:] = (y_r0, yp_r0, vr_0, wr_0, f_Br, m_Br, vr_l, wr_l, u[0], u[1], f_Tr, m_Tr, int_f, int_m)


def _cascade(s: NDArray[np.float64], blk: slice, a: float, e: float) -> float:
    """Run ``e`` through the cascade of identical first-order low-passes stored in ``s[blk]``."""
    for i in range(blk.start, blk.stop):
        e = a * s[i] + (1.0 - a) * e
        s[i] = e
    return e


@dataclass
class MarchingVDC(SingleLinkVDC):
    """Propagation by the paper's tip-to-base march (40)-(46), N sections, with a stored field.

    Attributes
    ----------
    N : int
        Sections of the march.
    tip_pole, tip_order : float or None, int
        Optional cascade of first-order low-passes on the feedback parts of the required tip velocities.
    """

    N: int = 100
    tip_pole: float | None = None
    tip_order: int = 0

    @property
    def n_ref(self) -> int:
        return 2

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Reference rows ``[y_d(l), yd_d(l)]`` at the sample times ``t`` [m, m/s]."""
        return trajectory_jet(self.trajectory, t, 1).T.copy()

    def _allocate(self) -> None:
        n1 = self.N + 1
        self._H = hermite_basis(np.linspace(0.0, self.length, n1), self.length)  # cubic through the ends
        self._zeros = np.zeros(n1)
        b = self.blocks
        b.add("tip", 4, ["tip y_r(l) integrator", "tip y_r'(l) integrator", "tip y_r''(l)", "tip y_r'''(l)"])
        b.add("Y1", n1, [f"stored field y_r(k-1) node {j}" for j in range(n1)])
        b.add("Y2", n1, [f"stored field y_r(k-2) node {j}" for j in range(n1)])
        b.add("yp0_prev", 1, ["stored y_r'(0)"])
        b.add("tip_lp_f", self.tip_order, [f"tip force low-pass filter {i + 1}" for i in range(self.tip_order)])
        b.add("tip_lp_m", self.tip_order, [f"tip moment low-pass filter {i + 1}" for i in range(self.tip_order)])

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """At rest: the stored fields are the cubic through the measured end values (exact for an
        undeformed or statically end-loaded beam) and the tip integrators start at the measured tip."""
        s = super().initial_state(meas)
        B = self.blocks
        field0 = self._H @ meas
        s[B["Y1"]] = field0
        s[B["Y2"]] = field0
        tip = B["tip"].start
        s[tip], s[tip + 1] = meas[2], meas[3]
        s[B["yp0_prev"].start] = meas[1]
        return s

    def required_field(self, s: NDArray[np.float64], ref: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The required field y_r at the N + 1 nodes (:meth:`field_points`) after the latest step [m]."""
        return s[self.blocks["Y1"]]

    def field_points(self) -> NDArray[np.float64]:
        """Where :meth:`required_field` is given [m]."""
        return np.linspace(0.0, self.length, self.N + 1)

    def _propagate(self, s, ref, meas, vd, fb_l, tip_wrench):  # type: ignore[no-untyped-def]
        B = self.blocks
        dT = self.dT
        fb_f, fb_m = fb_l
        if self.tip_pole is not None:
            fb_f = _cascade(s, B["tip_lp_f"], self.tip_pole, fb_f)
            fb_m = _cascade(s, B["tip_lp_m"], self.tip_pole, fb_m)
        tip = B["tip"].start
        # Tip values of the required field: positions integrate the required velocities, so that (45)
        # at the tip returns them; curvature and shear from the required tip wrench (16).
        s[tip] += dT * (ref[1] + fb_f)
        s[tip + 1] += dT * fb_m
        s[tip + 2] = -tip_wrench[1] / self.EI
        s[tip + 3] = tip_wrench[0] / self.EI
        # (40)-(46): the required field, tip to base, node by node (compiling makes it one matrix).
        Y1, Y2 = B["Y1"], B["Y2"]
        yd_field = self._H @ vd if self.k_v > 0.0 else self._zeros
        Y, yp_r0, ypp_r0, yppp_r0 = march(s[tip : tip + 4], s[Y1], s[Y2], yd_field, self.rho, self.EI,
                                          self.k_v, self.length, dT)
        y_r0_prev = s[Y1.start]
        s[Y2] = s[Y1]
        s[Y1] = Y
        y_r0 = Y[0]
        # Required base velocities by (45) on the stored base values.
        vr_0 = (y_r0 - y_r0_prev) / dT
        i_yp = B["yp0_prev"].start
        wr_0 = (yp_r0 - s[i_yp]) / dT
        s[i_yp] = yp_r0
        return y_r0, yp_r0, ypp_r0, yppp_r0, vr_0, wr_0


@dataclass
class SeriesVDC(SingleLinkVDC):
    """Propagation by the band-limited flatness series of order K (docs/theory.md section 3b).

    The desired trajectory's derivatives enter the tip jets exactly (feed-forward); the feedback parts
    of the tip signals pass a jet filter of order 2K + 2 and cutoff f_c, whose states are the filtered
    signal and its derivatives. No stored field, so no neutral eigenvalues.

    Attributes
    ----------
    K : int
        Series order.
    cutoff : float
        Jet filter cutoff f_c [Hz].
    """

    K: int = 2
    cutoff: float = 5.0

    @property
    def n_ref(self) -> int:
        return 2 * self.K + 2

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Reference rows ``[y_d(l), yd_d(l), ..., y_d^(2K+1)(l)]`` at the sample times ``t``."""
        return trajectory_jet(self.trajectory, t, 2 * self.K + 1).T.copy()

    def _allocate(self) -> None:
        from vdcgraph.control.jet import jet_filter
        from vdcgraph.control.series import series_operator

        m = 2 * self.K + 2
        self._jet = jet_filter(m, self.cutoff, self.dT)
        self._S = series_operator(self.K, self.rho, self.EI, self.length)
        b = self.blocks
        b.add("tip", 2, ["tip y_r(l) feedback integrator", "tip y_r'(l) integrator"])
        names = ("y_r(l) feedback", "y_r'(l)", "y_r''(l)", "y_r'''(l)")
        b.add("jets", 4 * m, [f"jet filter of {n}: derivative {d}" for n in names for d in range(m)])
        self._J = np.zeros(4 * m)

    def field_points(self) -> NDArray[np.float64]:
        """Where :meth:`required_field` is evaluated [m] (41 points along the link)."""
        return np.linspace(0.0, self.length, 41)

    def required_field(self, s: NDArray[np.float64], ref: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The required field y_r at :meth:`field_points` after the latest step [m].

        The series stores no field; it is evaluated from the jet filters' states (the filtered feedback
        parts and their derivatives 0..2K+1) plus the reference row ``ref`` of that step (feed-forward).
        """
        from vdcgraph.control.series import series_field_operator

        m = 2 * self.K + 2
        J = s[self.blocks["jets"]].reshape(4, m).copy()
        if ref is not None:
            J[0] += ref[:m]
        F = series_field_operator(self.K, self.rho, self.EI, self.length, self.field_points())
        return F @ J.reshape(-1)

    def _propagate(self, s, ref, meas, vd, fb_l, tip_wrench):  # type: ignore[no-untyped-def]
        B = self.blocks
        m = 2 * self.K + 2
        tip = B["tip"].start
        # The feedback parts of the tip position and angle integrate the feedback velocities (47)-(48).
        s[tip] += self.dT * fb_l[0]
        s[tip + 1] += self.dT * fb_l[1]
        signals = np.array([s[tip], s[tip + 1], -tip_wrench[1] / self.EI, tip_wrench[0] / self.EI])
        X = s[B["jets"]].reshape(4, m)
        D = self._jet.step_many(X, signals)  # (4, m + 1): derivatives 0..m of each filtered signal
        s[B["jets"]] = X.reshape(-1)
        J = self._J.reshape(4, m)
        J[:] = D[:, :m]
        J[0] += ref[:m]  # the desired trajectory enters exactly: feed-forward
        y_r0, yp_r0, ypp_r0, yppp_r0, vr_0, wr_0 = self._S @ self._J
        return y_r0, yp_r0, ypp_r0, yppp_r0, vr_0, wr_0


def build_single_link(model: Any, dT: float | None = None, *, compiled: bool = False
                      ) -> SingleLinkVDC | LinearController:
    """The oracle's controller of a robot made of a free base, one flexible link and an end effector."""
    dT = float(model.simulation.dt if dT is None else dT)
    bases = model.of_type("base")
    links = model.of_type("flexible_link")
    tips = model.of_type("end_effector")
    assert len(links) == 1 and len(model.subsystems) == 3 and bases[0].params.actuation == "free"
    base, link, tip = bases[0].params, links[0].params, tips[0].params
    cfg = model.controller
    damper = cfg.base_damper
    filtered = damper.type == "filtered"
    common = dict(
        dT=dT, rho=float(link.rho), EI=float(link.EI), length=float(link.length), k_v=float(link.k_v),
        k_fB=float(base.k_fB), k_mB=float(base.k_mB),
        tip=tip,
        position_form=(cfg.base_force_law == "position"),
        damper_pole=lowpass_pole(float(damper.cutoff), dT) if filtered else None,
        damper_order=int(damper.order) if filtered else 0,
        trajectory=model.task.trajectory,
    )
    ctrl: SingleLinkVDC
    if cfg.propagation == "series":
        ctrl = SeriesVDC(**common, K=int(cfg.series_order), cutoff=float(cfg.jet_cutoff))
    else:
        lp = cfg.tip_lowpass
        use_lp = lp is not None
        ctrl = MarchingVDC(**common, N=int(link.sections),
                           tip_pole=lowpass_pole(float(lp.cutoff), dT) if use_lp else None,
                           tip_order=int(lp.order) if use_lp else 0)
    if not compiled:
        return ctrl
    return compile_linear(ctrl, n_meas=4, n_u=2, n_log=len(LOG_NAMES))
