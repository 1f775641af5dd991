"""Active damping paths in parallel to the VDC law (issue 17, docs/damping.md).

Each damped channel c (the base force ``f_B``, the base moment ``m_B``, a joint's torque) gets

    u_c += d_c,   d_c = sum over its paths of F_p(z) (sum_k w_pk e_k)

where e_k is channel k's VDC velocity error (a path's ``mix`` weights w_pk; by default its own channel's
error alone), the very signal its own damper acts on (51)-(52):
``e_f = yd_r(0) - yd(0)``, ``e_m = yd_r'(0) - yd'(0)`` at the base, ``qd_r - qd`` at a joint, with the
measured rates as the backward differences (38). Each path's filter F_p(s) (band-pass, PPF or a user
transfer function, :mod:`vdcgraph.description.damping`) is discretized exactly at the control period
under a zero-order hold (``scipy.signal.cont2discrete``, method ``zoh``: exact for the sampled error held
over the period, as the controller sees it), once, when the controller is built.

The paths are an *active* element, not a VDC subsystem: they do not come from a virtual power flow and are
not passive; their stability is what ``vdcgraph stability`` certifies (they are part of the compiled
controller's matrix) and their power ``d_c * V_c`` at the actuator is logged so that the power-flow audit can
book it as what it is.

Two forms, equal to round-off (a test checks it): :class:`DampedVDC` wraps the readable solver and runs the
filters after its step; :func:`compose` builds the same law from the compiled controller's matrix, which is
what the fast path and the tuner use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.linear import LinearController

__all__ = ["DampedVDC", "DampingBlock", "compose", "damping_block", "discretize", "with_damping"]

Array = NDArray[np.float64]


def discretize(num: Array, den: Array, dT: float) -> tuple[Array, Array, Array, Array]:
    """Exact zero-order-hold discretization of ``num(s) / den(s)`` at the period ``dT`` [s].

    Returns the discrete ``(A, B, C, D)`` of ``x+ = A x + B e``, ``d = C x + D e`` (single input, single
    output; controllable canonical realization of ``scipy.signal.tf2ss``, balanced by the transform
    ``cont2discrete`` keeps). A static gain (``den`` of degree 0) has no state. A strictly proper filter has
    ``D = 0``: its output answers the error one sample later, a lag of up to one more sample on top of the
    loop's (docs/damping.md).
    """
    import scipy.linalg
    import scipy.signal

    den = np.trim_zeros(np.asarray(den, float), "f")
    if den.size == 1:  # a static gain: no state (tf2ss would give one at s = 0, a unit eigenvalue of the loop)
        num = np.trim_zeros(np.asarray(num, float), "f")
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[float(num[-1]) / den[0] if num.size else 0.0]])
    A, B, C, D = scipy.signal.tf2ss(num, den)
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), dT, method="zoh")
    Ad, Bd, Cd = (np.asarray(X, float) for X in (Ad, Bd, Cd))
    # The canonical form's states differ by powers of the filter's frequencies ((2 pi 200 Hz)^3 ~ 2e9 for a
    # PPF): a diagonal similarity that balances Ad, then equal norms of B's rows and C's columns, keeps the
    # closed loop's eigenproblem well conditioned (the same filter: d is unchanged to round-off).
    _, (scale, _) = scipy.linalg.matrix_balance(Ad, permute=False, separate=True)
    Ad, Bd, Cd = Ad * (1.0 / scale)[:, None] * scale[None, :], Bd / scale[:, None], Cd * scale[None, :]
    k = math.sqrt(max(float(np.abs(Cd).max()), 1e-300) / max(float(np.abs(Bd).max()), 1e-300))
    return Ad, Bd * k, Cd / k, np.asarray(Dd, float)


@dataclass(frozen=True)
class DampingBlock:
    """All damping paths of a robot as one discrete state space over its channels.

    ``x+ = A x + B e``, ``d = C x + D e``: e the channels' velocity errors, d what each channel adds.

    Attributes
    ----------
    channels : tuple of str
        Channel names (``f_B``, ``m_B``, joint names), in the order of e and d.
    inputs : tuple of str
        The actuator input each channel adds to (``f_B``, ``m_B``, ``<joint>.tau``).
    labels : tuple of str
        One per filter state.
    """

    channels: tuple[str, ...]
    inputs: tuple[str, ...]
    A: Array
    B: Array
    C: Array
    D: Array
    labels: tuple[str, ...] = ()

    @property
    def n_state(self) -> int:
        return int(self.A.shape[0])

    @property
    def log_names(self) -> tuple[str, ...]:
        """The log columns of the paths' outputs: ``damping.<channel>`` [N or N m]."""
        return tuple(f"damping.{c}" for c in self.channels)


def damping_block(damping: dict[str, Any], dT: float) -> DampingBlock:
    """The :class:`DampingBlock` of ``controller.damping`` (channel -> paths) at the period ``dT`` [s]."""
    from vdcgraph.description.damping import channel_input

    channels = tuple(damping)
    for paths in damping.values():  # a channel only mixed into another's path is a source, not damped
        channels += tuple(src for p in paths for src in getattr(p, "mix", {}) if src not in channels)
    parts, labels = [], []
    for c, ch in enumerate(channels):
        for i, path in enumerate(damping.get(ch, ())):
            Ad, Bd, Cd, Dd = discretize(*path.transfer(), dT)
            w = np.zeros(len(channels))
            for src, weight in (getattr(path, "mix", None) or {ch: 1.0}).items():
                w[channels.index(src)] += weight
            parts.append((c, w, Ad, Bd, Cd, Dd))
            labels += [f"damping {ch} path {i} ({path.type}) filter {k + 1}" for k in range(Ad.shape[0])]
    n, m = sum(p[2].shape[0] for p in parts), len(channels)
    A, B, C, D = np.zeros((n, n)), np.zeros((n, m)), np.zeros((m, n)), np.zeros((m, m))
    k = 0
    for c, w, Ad, Bd, Cd, Dd in parts:
        r = slice(k, k + Ad.shape[0])
        A[r, r], B[r], C[c, r] = Ad, np.outer(Bd[:, 0], w), Cd[0]
        D[c] += Dd[0, 0] * w
        k = r.stop
    return DampingBlock(channels, tuple(channel_input(ch) for ch in channels), A, B, C, D, tuple(labels))


def _error_taps(solver: Any, channels: tuple[str, ...]) -> list[tuple[str, int, float]]:
    """Per channel: (log column of the required rate, measurement index, orientation) of its velocity error."""
    out = []
    for ch in channels:
        if ch == "f_B":
            out.append(("yd_r0", solver.root_meas[0], 1.0))
        elif ch == "m_B":
            out.append(("ydp_r0", solver.root_meas[1], float(solver.root_o)))
        else:
            j = next(j for j in solver.joints if j.name == ch)
            out.append((f"{ch}.qd_r", j.meas[0], 1.0))
    return out


@dataclass
class DampedVDC:
    """The readable VDC solver with damping paths after its step (compiled by ``compile_linear``).

    Its state is the solver's followed by the filters'; its log row the solver's (with the applied commands
    ``f_B``, ``m_B``, ``<joint>.tau`` including the paths) followed by ``damping.<channel>``. Everything
    else (reference, trajectory, blocks, gains) is the solver's.
    """

    inner: Any
    block: DampingBlock
    _u_index: list[int] = field(default_factory=list)
    _log_index: list[int] = field(default_factory=list)
    _taps: list[tuple[int, int, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        names = list(self.inner.log_names)
        inputs = list(self.inner.input_names)
        self._u_index = [inputs.index(i) for i in self.block.inputs]
        self._log_index = [names.index(i) for i in self.block.inputs]
        self._taps = [(names.index(col), m, o) for col, m, o in _error_taps(self.inner, self.block.channels)]
        self._prev = self.inner.blocks["meas_prev"]

    @property
    def n_state(self) -> int:
        return self.inner.n_state + self.block.n_state

    @property
    def n_ref(self) -> int:
        return self.inner.n_ref

    @property
    def log_names(self) -> tuple[str, ...]:
        return tuple(self.inner.log_names) + self.block.log_names

    def state_labels(self) -> list[str]:
        return list(self.inner.state_labels()) + list(self.block.labels)

    def initial_state(self, meas: Array) -> Array:
        """The solver's initial state; the filters at rest."""
        return np.concatenate([self.inner.initial_state(meas), np.zeros(self.block.n_state)])

    def velocity_errors(self, meas: Array, meas_prev: Array, log: Array) -> Array:
        """The channels' velocity errors of a step, from its solver log row and the measurements."""
        vd = (meas - meas_prev) / self.inner.dT  # (38)
        return np.array([log[c] - o * vd[m] for c, m, o in self._taps])

    def step(self, s: Array, meas: Array, ref: Array, u: Array, log: Array | None = None) -> None:
        """The solver's step, then the damping paths (module docstring)."""
        ns = self.inner.n_state
        prev = s[self._prev].copy()
        row = np.zeros(len(self.inner.log_names))
        self.inner.step(s[:ns], meas, ref, u, row)
        e = self.velocity_errors(meas, prev, row)
        x = s[ns:]
        d = self.block.C @ x + self.block.D @ e
        s[ns:] = self.block.A @ x + self.block.B @ e
        for c, (iu, il) in enumerate(zip(self._u_index, self._log_index)):
            u[iu] += d[c]
            row[il] += d[c]
        if log is not None:
            log[:] = np.concatenate([row, d])

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or name in ("inner", "block"):
            raise AttributeError(name)
        return getattr(self.inner, name)


def compose(lin: LinearController, block: DampingBlock) -> LinearController:
    """The compiled controller ``lin`` with the damping paths of ``block``, from its matrix alone.

    With ``z = [s; y; r]`` and ``lin.M = [Ms; Mu; Ml]``, the channels' errors are ``e = E z`` (rows of the
    log's required rates minus the backward differences of the measurements), and the new step is

        [s+; x+; u; log; d] = [[Ms, 0], [B E, A], [Mu + G D E, G C], [Ml + H D E, H C], [D E, C]] [z; x]

    (G, H place each channel's output on its command and its log column), columns reordered to the
    state-first input ``[s; x; y; r]``.
    """
    src = DampedVDC(lin.source, block)
    ns, nm, nr, nu, nl = lin.n_state, lin.n_meas, lin.n_ref, lin.n_u, lin.n_log
    nx, nc = block.n_state, len(block.channels)
    n_in = ns + nm + nr
    Ms, Mu, Ml = lin.M[:ns], lin.M[ns : ns + nu], lin.M[ns + nu :]
    E = np.zeros((nc, n_in))
    dT = lin.source.dT
    prev = src._prev.start
    for c, (col, m, o) in enumerate(src._taps):
        E[c] = Ml[col]
        E[c, ns + m] -= o / dT
        E[c, prev + m] += o / dT
    G = np.zeros((nu, nc))
    H = np.zeros((nl, nc))
    for c, (iu, il) in enumerate(zip(src._u_index, src._log_index)):
        G[iu, c] = 1.0
        H[il, c] = 1.0
    DE = block.D @ E
    top = np.vstack([Ms, block.B @ E, Mu + G @ DE, Ml + H @ DE, DE])  # columns of z
    right = np.vstack([np.zeros((ns, nx)), block.A, G @ block.C, H @ block.C, block.C])  # columns of x
    M = np.hstack([top[:, :ns], right, top[:, ns:]])
    n_in2 = n_in + nx
    return LinearController(M=M, n_state=ns + nx, n_meas=nm, n_ref=nr, n_u=nu, n_log=nl + nc, source=src,
                            _z=np.zeros(n_in2), _out=np.zeros(M.shape[0]))


def with_damping(ctrl: Any, damping: dict[str, Any] | None) -> Any:
    """``ctrl`` (the compiled controller or the readable solver) with ``controller.damping``'s paths; itself
    when there are none. The hook of :func:`vdcgraph.control.controller.build_controller`."""
    if not damping:
        return ctrl
    inner = ctrl.source if isinstance(ctrl, LinearController) else ctrl
    block = damping_block(damping, float(inner.dT))
    if isinstance(ctrl, LinearController):
        return compose(ctrl, block)
    return DampedVDC(ctrl, block)


def damping_summary(ctrl: Any, series: dict[str, Array], dt: float) -> dict[str, float]:
    """What the active paths did over a run: per damped channel, the net work its output did on the plant
    ``sum_k d_k (x_k+1 - x_k)`` [J] (exact for the held command; negative: energy taken out) and its peak
    output and power. ``{}`` for a controller without damping paths.

    Parameters
    ----------
    ctrl : controller
        The run's controller (compiled or readable).
    series : dict of str to ndarray
        The run's time series (sensor columns and the log's ``damping.<channel>``).
    dt : float
        Control period [s].
    """
    src = getattr(ctrl, "source", ctrl)
    if not isinstance(src, DampedVDC):
        return {}
    out: dict[str, float] = {}
    names = src.inner.sensor_names
    total = 0.0
    for ch, (_, m, o) in zip(src.block.channels, _error_taps(src.inner, src.block.channels)):
        d = series.get(f"damping.{ch}")
        x = series.get(names[m])
        if d is None or x is None or d.size < 2:
            continue
        work = d[:-1] * np.diff(o * x)
        total += float(work.sum())
        out[f"damping_energy_{ch}"] = float(work.sum())
        out[f"damping_peak_power_{ch}"] = float(np.abs(work).max() / dt)
        out[f"damping_peak_{ch}"] = float(np.abs(d).max())
    out["damping_energy"] = total
    return out
