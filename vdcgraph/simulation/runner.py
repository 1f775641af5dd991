"""The closed-loop runner.

Per sample k: measure y_k from the plant, let the controller compute u_k, hold u_k over [t_k, t_k+dT)
while the plant advances exactly. Everything the loop touches is compiled and preallocated before it
starts; the loop itself does no lookups by name.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdcgraph import control, interrupts
from vdcgraph import plant as plant_mod
from vdcgraph.description.limits import MAX_STEPS, steps
from vdcgraph.errors import ConfigError
from vdcgraph.plant.sensors import build_sensors
from vdcgraph.simulation.result import SimulationResult

if TYPE_CHECKING:
    from vdcgraph.graph.model import Model

__all__ = ["LiveRun", "build_loop", "simulate"]

# A measured deflection beyond this many robot lengths is an explosion, not a motion.
_EXPLODE_LENGTHS = 1.0e3
# engine="auto" lifts closed loops up to this many states: beyond, forming the dense lifted matrices (~L n^3)
# costs more than the reference loop saves (chain10, 1004 states: 2.1 s to lift, 0.13 s per 3000 steps stepped).
_LIFT_MAX_STATES = 400
_ENGINES = ("auto", "reference", "lifted", "structured")


def simulate(
    model: Model,
    duration: float | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    snapshot_every: int | None = None,
    plant: Any = None,
    controller: Any = None,
    ideal_sensors: bool = False,
    observer: Callable[[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None] | None = None,
    rerun: Any = None,
    realtime: float | None = None,
    engine: str = "auto",
) -> SimulationResult:
    """Run the closed loop (or the open-loop driver) of a robot.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The compiled robot (``vdcgraph.load_robot``).
    duration : float, optional
        Simulated time [s]; default ``model.simulation.duration``.
    progress : callable, optional
        Called as ``progress(k, n_steps)`` about a hundred times during the run.
    snapshot_every : int, optional
        Keep a copy of the plant and controller states every this many steps (and at the last).
    plant, controller : optional
        Prebuilt plant / controller to use instead of building them from ``model``.
    observer : callable, optional
        Called every step as ``observer(k, x, s, y, u)`` after the controller's step and before the
        plant's: the plant state at t_k, the controller state after sample k, the measurements and the
        commands held over [t_k, t_k + dT). For analyses that need every sample (the audit); it must not
        modify its arguments. An observer with a ``bind`` method gets it called once before the loop
        with the run's :class:`LiveRun` (the logs, row k final once the observer has seen step k).
    ideal_sensors : bool
        Ignore ``model.sensors`` (no noise, no quantization). With noisy sensors, ``simulate`` also runs
        this noise-free twin and reports the command noise (RMS of f_B, m_B about it) in the summary.
    rerun : rerun.RecordingStream or vdcgraph.viz.rerun_live.LiveLogger, optional
        Stream the run into this recording while it is computed: beam shapes at 60 Hz of simulated time,
        every scalar, and (a single link on a free base) the audit's cut power flows and nu at 10 Hz, in
        blocks of 0.25 s of wall time (at most 5 s of simulated time). A ``LiveLogger`` sets the rates,
        the blocks, the flows and the deflection scale. The stream's sinks stay the caller's; nothing of
        rerun is imported without it.
    realtime : float, optional
        Pace the loop so that simulated time advances at ``realtime`` x wall time (1: true speed);
        default: as fast as possible.
    engine : {"auto", "reference", "lifted", "structured"}
        ``"auto"`` (default): lifted up to 400 closed-loop states, structured beyond, where they apply (a
        linear plant and controller, no quantization, no observer other than ``rerun``'s live logger or one
        that takes whole blocks of states (a ``take_block`` method: the streaming audit, on the lifted
        engine), no ``realtime``), else the reference loop. ``"reference"``: the loop one sample at a time, the
        definition (what the stored references of tests/test_one_path_reference.py were made with).
        ``"lifted"``: the linear closed loop as one LTI map stepped in blocks
        (:mod:`vdcgraph.simulation.lifted`); ``"structured"``: the plant's response batched over blocks of
        samples in its modal basis, the controller's matrix sparse, compiled
        (:mod:`vdcgraph.simulation.modal_blocks`; long chains). Both give the reference results to round-off, as amplified by the
        closed loop (tests/simulation/test_lifted.py), and are an error where they do not apply.
        A fast run that trips the divergence guard is run again by the reference loop.

    Returns
    -------
    SimulationResult
        With ``summary["diverged"]`` set (and ``diverged_at``) if the run blew up; the series then stop
        at the last finite sample. Run from the command line (:func:`vdcgraph.interrupts.handle_signals`),
        a SIGINT or SIGTERM ends the loop at the next step with ``summary["interrupted"]`` true and the
        samples computed so far.

    Raises
    ------
    ConfigError
        For a ``duration`` that is not finite and > 0 or makes more than
        :data:`~vdcgraph.description.limits.MAX_STEPS` steps.

    Examples
    --------
    >>> import vdcgraph
    >>> r = vdcgraph.simulate(vdcgraph.load_robot("system1_robust"), duration=1.0)
    >>> r.summary["steps"], r.diverged                 # 1 s at dT = 1 ms
    (1001, False)
    >>> float(abs(r["tip_error"]).max()) < 1e-5        # [m]: the move has barely started
    True
    """
    # Overflow on the way to a divergence is expected and caught by the loop's explicit finiteness test
    # (or, at the first step, by the initial state's); numpy's warnings would only print noise before the
    # divergence message.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return _simulate(model, duration, progress=progress, snapshot_every=snapshot_every, plant=plant,
                         controller=controller, ideal_sensors=ideal_sensors, observer=observer, rerun=rerun,
                         realtime=realtime, engine=engine)


def build_loop(model: Model, engine: str = "auto", plant: Any = None, controller: Any = None) -> tuple[Any, Any]:
    """The plant and the controller :func:`simulate` runs with ``engine`` (``plant``/``controller`` when given).

    The plant's eigenproblem and its many 3x3 exponentials are small BLAS work that OpenBLAS's threads slow
    down on a busy machine (system1_robust, load ~10 on 2 cores: 0.9-1.1 s -> 2 ms): they are built on one
    thread, except for the reference engine, which keeps the default threads: its results are the stored
    references of tests/test_one_path_reference.py to 1e-10, and chain10's move by more than that with the
    thread count.
    """
    from vdcgraph.analysis.stability import blas_threads

    with blas_threads(0 if engine != "reference" else 10**9):
        P = plant if plant is not None else plant_mod.build_plant(model)
        C = controller if controller is not None else control.build(model)
    return P, C


def _simulate(model: Any, duration: float | None, *, progress: Callable[[int, int], None] | None,
              snapshot_every: int | None, plant: Any, controller: Any, ideal_sensors: bool,
              observer: Callable[[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None] | None,
              rerun: Any = None, realtime: float | None = None, engine: str = "auto") -> SimulationResult:
    dt = float(model.simulation.dt)
    T = float(model.simulation.duration if duration is None else duration)
    if not (math.isfinite(T) and T > 0) or steps(T, dt) > MAX_STEPS:
        raise ConfigError(f"duration must be finite, > 0 and at most {MAX_STEPS} steps of dt = {dt:g} s "
                          f"(got {T:g} s)")
    n = int(steps(T, dt))
    P, C = build_loop(model, engine, plant, controller)
    t = np.arange(n) * dt
    ref = C.reference(t)
    names = control.log_names(C)
    sensors = build_sensors(model, P.sensor_names)
    noisy = not (ideal_sensors or sensors.ideal)
    noise = sensors.noise(n) if noisy else None
    load_G, load_values = _disturbances(model, P, t)
    loads_in_step = load_G is None and load_values.shape[1] > 0
    x = P.initial_state()
    s = C.initial_state(P.measure(x))
    meas_log = np.zeros((n, len(P.sensor_names)))
    ctrl_log = np.zeros((n, len(names)))
    snaps_k: list[int] = []
    snaps_x: list[np.ndarray] = []
    snaps_s: list[np.ndarray] = []
    limit = _EXPLODE_LENGTHS * sum(m.length for m in P.assembly.links)
    live = None
    if rerun is not None:
        from vdcgraph.viz.rerun_live import LiveLogger

        live = rerun if isinstance(rerun, LiveLogger) else LiveLogger(rerun)
        live.start(LiveRun(model, P, C, t, ref, meas_log, ctrl_log, names))
    bind = getattr(observer, "bind", None)
    if callable(bind):  # an observer reading the logs as they fill (the streaming audit)
        bind(LiveRun(model, P, C, t, ref, meas_log, ctrl_log, names))
    observer = _chain(observer, live, _Pacer(realtime, dt) if realtime else None)
    t0 = time.perf_counter()
    fast = None
    fast_kind = ""
    if engine not in _ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, _ENGINES))} (got {engine!r})")
    # A live logger alone (no other observer, no pacing) can follow the lifted engine chunk by chunk: it
    # names the samples it wants (LiveLogger.wants_steps) and gets them rebuilt from the block starts, as
    # arrays (LiveLogger.take).
    chunked = live if (observer is live and live is not None and hasattr(live, "take")) else None
    # An observer that takes whole blocks of states (the streaming audit: ``take_block``) follows the lifted
    # engine too: every chunk's states are rebuilt from its block starts (lifted.block_states).
    blocks = observer if (observer is not None and live is None and not realtime
                          and callable(getattr(observer, "take_block", None))) else None
    if engine != "reference" and (observer is None or chunked is not None or blocks is not None) \
            and not (noisy and sensors.quantization > 0.0):
        args = (P, C, x, s, ref, noise if noisy else None, load_G, load_values)
        if engine == "structured" or (engine == "auto" and P.n_state + C.n_state > _LIFT_MAX_STATES):
            if chunked is None and blocks is None:
                fast = _structured_loop(*args, meas_log, ctrl_log, limit, progress, snapshot_every)
                fast_kind = "structured"
        else:
            fast = _lifted_loop(*args, len(names), meas_log, ctrl_log, limit, progress, snapshot_every,
                                short_to_reference=engine == "auto" and chunked is None, chunked=chunked,
                                blocks=blocks)
    if engine in ("lifted", "structured") and fast is None:
        raise ValueError(f"engine {engine!r} needs a linear plant and controller, no quantization, no observer "
                         "and no divergence")
    diverged_at: float | None = None
    why = ""
    if fast is not None:
        k_end, snaps = fast
        interrupted = k_end < n
        for k, xk, sk in snaps:
            snaps_k.append(k)
            snaps_x.append(xk)
            snaps_s.append(sk)
    else:  # the reference loop: the definition (and what runs a nonlinear plant, an observer, quantization)
        k_end, interrupted, diverged_at, why = _step_loop(
            P, C, x, s, ref, noise if noisy else None, sensors, load_G, load_values, loads_in_step, meas_log,
            ctrl_log, limit, dt, observer, progress, snapshot_every, snaps_k, snaps_x, snaps_s)
    wall = time.perf_counter() - t0
    if progress is not None:
        progress(k_end, n)
    t = t[:k_end]
    series = LiveRun(model, P, C, t, ref, meas_log, ctrl_log, names).series(0, k_end)
    summary = _summary(model, t, series, wall, diverged_at, why, T, dt, P.input_names, _tip_link_prefix(P))
    from vdcgraph.control.damping import damping_summary

    summary.update(damping_summary(C, series, dt))  # the active paths' work (docs/damping.md)
    if getattr(model.plant, "model", "small_motion") != "small_motion":
        summary.update(_pose_summary(model, series))
    summary["interrupted"] = interrupted
    # Which loop ran: a re-run that must reproduce this one (audit RUN_DIR) uses the same one (the engines
    # agree to round-off only as the closed loop amplifies it).
    summary["engine"] = "reference" if fast is None else ("structured" if fast_kind == "structured" else "lifted")
    if noisy and not interrupted:  # an interrupted run was asked to stop: no noise-free twin
        clean = simulate(model, duration=T, plant=P, controller=C, ideal_sensors=True,  # no observer: a twin
                         engine="reference" if engine == "reference" else "auto")
        m = min(clean.t.size, t.size)
        for name in P.input_names:  # every actuator command: base force and moment, joint torques
            if name in series:
                d = series[name][:m] - clean.series[name][:m]
                summary[f"command_noise_rms_{name}"] = float(np.sqrt(np.mean(d**2))) if m else 0.0
        summary["sensor_noise_std"] = dict(zip(P.sensor_names, map(float, sensors.std)))
    snapshots: dict[str, np.ndarray] = {}
    if snaps_k:
        snapshots = {"k": np.array(snaps_k), "x": np.array(snaps_x), "s": np.array(snaps_s)}
    result = SimulationResult(t=t, series=series, summary=summary, snapshots=snapshots,
                              plant=P, controller=C, model=model)
    if live is not None:
        live.finish(result)
    return result


def _lifted_loop(P: Any, C: Any, x: np.ndarray, s: np.ndarray, ref: np.ndarray, noise: np.ndarray | None,
                 load_G: np.ndarray | None, load_values: np.ndarray, n_log: int, meas_log: np.ndarray,
                 ctrl_log: np.ndarray, limit: float, progress: Any,
                 snapshot_every: int | None, short_to_reference: bool = False,
                 chunked: Any = None, blocks: Any = None) -> tuple[int, list[Any]] | None:
    """The linear closed loop in blocks (:mod:`vdcgraph.simulation.lifted`): ``(k_end, snapshots)``, or None
    where it does not apply or the run trips the divergence guard (the reference loop then runs it).

    ``chunked``: an observer given, after each chunk's logs are written, the samples
    ``k = chunked.wants_steps(k0, k1)`` names at once, ``chunked.take(k, X, S, Y, U)`` (row i: what the
    reference loop would pass as ``observer(k[i], x, s, y, u)``; the live logger). A chunk that trips the divergence guard ends the fast run there; the reference loop then runs
    the whole run again, and the observer ignores the samples it has already seen.

    ``blocks``: an observer given every sample of each chunk at once, ``blocks.take_block(k0, w, y, u)``
    (``w``: the joint states ``[x; s]`` at samples ``k0 .. k1``, one more than the chunk's, rebuilt by
    :func:`~vdcgraph.simulation.lifted.block_states`; ``y``, ``u``: the chunk's measurements and commands).
    After a divergence the reference loop calls it step by step from step 0 (it starts over then)."""
    from vdcgraph.simulation import lifted

    sys = lifted.joint_system(P, C, load_G, n_log)
    if sys is None:
        return None
    n = meas_log.shape[0]
    n_y, n_u = sys.n_meas, sys.n_u
    # v = [r, n, d]: only the inputs that are not 0 over the whole run are lifted (the others cost nothing);
    # each part is scanned where it is (no copy of the whole v: a long run's inputs are tens of MB)
    parts = [(ref.reshape(n, -1), 0)]  # (columns, their first column in v)
    if noise is not None:
        parts.append((noise, sys.n_ref))
    if sys.n_load:
        parts.append((load_values, sys.n_ref + n_y))
    cols = np.concatenate([o + np.flatnonzero(np.any(P_ != 0.0, axis=0)) for P_, o in parts])
    L = lifted.block_length(sys.n, sys.H.shape[0], cols.size)
    if chunked is not None:  # blocks of the logger's shape period: its shape steps are block starts
        L = int(min(128, max(1, getattr(chunked, "every", L))))
    # Lifting costs about L (n_z + n_v) n^2 + 2 log2(L) n^3 multiply-adds (the powers of Phi); a reference
    # step about 10 us: a run too short to pay for it stays on the reference loop.
    setup = (L * (sys.H.shape[0] + cols.size) * sys.n**2 + 2 * math.log2(L) * sys.n**3) / 2e9  # [s]
    if short_to_reference and n * 1e-5 < setup:
        return None
    lf = lifted.lift(sys, cols, L)
    if not lf.finite:
        return None
    n_pad = -(-n // lf.L) * lf.L
    Vu = np.zeros((n_pad, cols.size))
    j = 0
    for P_, o in parts:
        c = cols[(cols >= o) & (cols < o + P_.shape[1])] - o
        Vu[:n, j: j + c.size] = P_[:, c]
        j += c.size
    Gu = np.ascontiguousarray(sys.Gam[:, cols])

    def step_one(w: np.ndarray, k: int) -> np.ndarray:
        return sys.Phi @ w + Gu @ Vu[k]

    out = np.empty((n, lf.n_z))
    from vdcgraph.analysis.stability import blas_threads

    def finite(k0: int, k1: int) -> bool:
        y, u = out[k0:k1, :n_y], out[k0:k1, n_y : n_y + n_u]
        finite_u = np.ones(k1 - k0, dtype=bool) if n_u == 0 else (np.abs(u[:, 0]) < math.inf) & (np.abs(u[:, -1]) < math.inf)
        return bool((finite_u & (np.abs(y).max(axis=1, initial=0.0) < limit)).all())  # NaN compares False

    on_chunk = None
    if chunked is not None:
        n_p = sys.n_plant
        PhiT, GuT = np.ascontiguousarray(sys.Phi.T), np.ascontiguousarray(Gu.T)

        def on_chunk(k0: int, k1: int, W: np.ndarray) -> None:
            if not finite(k0, k1):
                raise _Diverged
            meas_log[k0:k1] = out[k0:k1, :n_y]
            ctrl_log[k0:k1] = out[k0:k1, n_y + n_u :]
            k = np.asarray(chunked.wants_steps(k0, k1), dtype=np.int64)
            if not k.size:
                return
            # Every wanted sample's state at once, stepped on (L1) from its block start: one product per
            # offset into the block for the samples that far in (not one Python step per sample).
            j, d = np.divmod(k - k0, lf.L)
            Wk = W[j]
            for i in range(int(d.max())):
                sel = np.flatnonzero(d > i)
                Wk[sel] = Wk[sel] @ PhiT + Vu[k[sel] - d[sel] + i] @ GuT
            S1 = Wk @ PhiT[:, n_p:] + Vu[k] @ GuT[:, n_p:]  # the controller state after the step
            z = out[k]
            chunked.take(k, Wk[:, :n_p], S1, z[:, :n_y], z[:, n_y : n_y + n_u])

    if blocks is not None:  # (the chunks are the plain run's: the same arithmetic, to the last bit)
        jm = lifted.joint_map(P, C)
        R_all = ref.reshape(n, -1)

        def on_chunk(k0: int, k1: int, W: np.ndarray) -> None:
            if not finite(k0, k1):
                raise _Diverged
            meas_log[k0:k1] = out[k0:k1, :n_y]
            ctrl_log[k0:k1] = out[k0:k1, n_y + n_u :]
            m = W.shape[0] * lf.L
            Yp, Up, Rp = np.zeros((m, n_y)), np.zeros((m, n_u)), np.zeros((m, R_all.shape[1]))
            Yp[: k1 - k0] = out[k0:k1, :n_y]
            Up[: k1 - k0] = out[k0:k1, n_y : n_y + n_u]
            Rp[: k1 - k0] = R_all[k0:k1]
            w = lifted.block_states(jm, W, Yp, Up, Rp, lf.L)[: k1 - k0 + 1]
            blocks.take_block(k0, w, Yp[: k1 - k0], Up[: k1 - k0])

    try:
        with interrupts.polling(), blas_threads(sys.n):
            k_end, snaps = lifted.run(lf, np.concatenate([x, s]), Vu, n, out, stop=interrupts.requested,
                                      progress=progress, snapshot_every=snapshot_every, n_plant=sys.n_plant,
                                      step_one=step_one, on_chunk=on_chunk)
    except _Diverged:
        return None
    if not finite(0, k_end):
        return None
    meas_log[:k_end] = out[:k_end, :n_y]
    ctrl_log[:k_end] = out[:k_end, n_y + n_u :]
    return k_end, snaps


def _numba_available() -> bool:
    """numba imports (it and its LLVM may also fail to load for want of memory)."""
    try:
        import numba  # noqa: F401
    except (ImportError, OSError, MemoryError):
        return False
    return True


class _Diverged(Exception):
    """A chunk of a fast run tripped the divergence guard (the reference loop runs the run again)."""


def _structured_loop(P: Any, C: Any, x: np.ndarray, s: np.ndarray, ref: np.ndarray, noise: np.ndarray | None,
                     load_G: np.ndarray | None, load_values: np.ndarray, meas_log: np.ndarray,
                     ctrl_log: np.ndarray, limit: float, progress: Any,
                     snapshot_every: int | None) -> tuple[int, list[Any]] | None:
    """A closed loop too large to lift: the plant's response batched over blocks in its modal basis, the
    controller's matrix sparse, compiled (:mod:`vdcgraph.simulation.modal_blocks`; without numba the
    reference loop's sample with the sparse controller, :func:`vdcgraph.simulation.lifted.run_structured`);
    None where it does not apply or trips the guard."""
    from vdcgraph.simulation import lifted, modal_blocks

    n = meas_log.shape[0]
    u_log = np.empty((n, len(P.input_names)))
    mb = modal_blocks.modal_blocks(P, C, load_G) if _numba_available() else None
    if mb is not None:  # the plant's response batched per block in its modal basis, compiled: (B1)-(B3)
        from vdcgraph.analysis.stability import blas_threads

        with interrupts.polling(), blas_threads(0):
            k_end, snaps = modal_blocks.run(mb, x.copy(), s.copy(), ref, noise, load_values, meas_log, ctrl_log,
                                            u_log, stop=interrupts.requested, progress=progress,
                                            snapshot_every=snapshot_every)
    else:
        J = lifted.joint_map(P, C)
        if J is None:
            return None
        with interrupts.polling():
            k_end, snaps = lifted.run_structured(J, x.copy(), s.copy(), ref, noise, load_G, load_values, meas_log,
                                                 ctrl_log, u_log, stop=interrupts.requested, progress=progress,
                                                 snapshot_every=snapshot_every)
    y, u = meas_log[:k_end], u_log[:k_end]
    finite_u = np.ones(k_end, dtype=bool) if u.shape[1] == 0 else (np.abs(u[:, 0]) < math.inf) & (np.abs(u[:, -1]) < math.inf)
    if not (finite_u & (np.abs(y).max(axis=1, initial=0.0) < limit)).all():
        return None
    return k_end, snaps


def _step_loop(P: Any, C: Any, x: np.ndarray, s: np.ndarray, ref: np.ndarray, noise: np.ndarray | None,
               sensors: Any, load_G: np.ndarray | None, load_values: np.ndarray, loads_in_step: bool,
               meas_log: np.ndarray, ctrl_log: np.ndarray, limit: float, dt: float, observer: Any,
               progress: Any, snapshot_every: int | None, snaps_k: list[int], snaps_x: list[np.ndarray],
               snaps_s: list[np.ndarray]) -> tuple[int, bool, float | None, str]:
    """The reference loop, one sample at a time: ``(k_end, interrupted, diverged_at, why)``."""
    n = meas_log.shape[0]
    noisy = noise is not None
    report = max(1, n // 100)
    n_u = len(P.input_names)
    u_all = np.zeros(n_u + load_values.shape[1])
    u = np.zeros(n_u)
    measure, step, cstep = P.measure, P.step, C.step
    stop = interrupts.requested
    diverged_at: float | None = None
    why = ""
    k_end = n
    interrupted = False
    with interrupts.polling():
        for k in range(n):
            if stop() is not None:
                k_end, interrupted = k, True
                break
            y = measure(x)
            if noisy:
                y += noise[k]  # type: ignore[index]
                sensors.quantize(y)
            meas_log[k] = y
            cstep(s, y, ref[k], u, ctrl_log[k])
            commands_finite = u.size == 0 or (abs(u[0]) < math.inf and abs(u[-1]) < math.inf)
            if not (commands_finite and abs(y).max() < limit):  # NaN compares False: caught here too
                diverged_at = k * dt
                why = "non-finite command" if not np.isfinite(u).all() else "exploding deflection"
                k_end = k
                break
            if observer is not None:
                observer(k, x, s, y, u)
            if snapshot_every and k % snapshot_every == 0:
                snaps_k.append(k)
                snaps_x.append(x.copy())
                snaps_s.append(s.copy())
            if loads_in_step:
                u_all[:n_u] = u
                u_all[n_u:] = load_values[k]
                step(x, u_all)
            else:
                step(x, u)
            if load_G is not None:
                x += load_G @ load_values[k]  # external loads: the plant feels them, the controller does not
            if progress is not None and k % report == 0:
                progress(k, n)
    return k_end, interrupted, diverged_at, why


@dataclass
class LiveRun:
    """What a streaming observer may read of a run in progress: the preallocated logs the loop fills.

    Row k of ``meas_log`` and ``ctrl_log`` is final once the observer has been called with k.
    """

    model: Any
    plant: Any
    controller: Any
    t: np.ndarray
    ref: np.ndarray
    meas_log: np.ndarray
    ctrl_log: np.ndarray
    names: tuple[str, ...] | list[str]

    def series(self, k0: int, k1: int) -> dict[str, np.ndarray]:
        """The result's time-series columns over steps ``k0 .. k1 - 1`` (views of the logs; the task's
        desired tip and tip error computed for the block)."""
        P = self.plant
        out = {name: self.meas_log[k0:k1, i] for i, name in enumerate(P.sensor_names)}
        out.update(_task_columns(self.model, P, self.t[k0:k1], self.ref[k0:k1], out, self.controller))
        for i, name in enumerate(self.names):
            out[name] = self.ctrl_log[k0:k1, i]
        return out


class _Pacer:
    """Observer holding the loop to ``factor`` x real time: every ~5 ms of simulated time it sleeps until
    the wall clock has caught up (checking every step would cost a clock read per step for nothing)."""

    def __init__(self, factor: float, dt: float) -> None:
        if not (factor > 0 and math.isfinite(factor)):
            raise ValueError(f"realtime must be a positive factor (got {factor})")
        self.every = max(1, round(0.005 / dt))
        self.wall_per_step = dt / factor  # [s of wall time per step]
        self.t0 = 0.0

    def __call__(self, k: int, x: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray) -> None:
        if k % self.every:
            return
        now = time.perf_counter()
        if k == 0:
            self.t0 = now
            return
        ahead = self.t0 + k * self.wall_per_step - now
        if ahead > 0:
            time.sleep(ahead)


def _chain(*observers: Any) -> Any:
    """One observer calling each given one in turn (None when none is given: the loop skips the call)."""
    obs = [o for o in observers if o is not None]
    if len(obs) <= 1:
        return obs[0] if obs else None

    def chained(k: int, x: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray) -> None:
        for o in obs:
            o(k, x, s, y, u)

    return chained


def _disturbances(model: Any, P: Any, t: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """The plant's response matrix to every declared external load and the loads' held samples
    ``[f_1, m_1, f_2, m_2, ...]`` at the control instants (``None`` when there are none, or when the plant
    takes them as extra inputs of its step: the large-motion plant)."""
    loads = getattr(model, "disturbances", None) or {}
    if not loads:
        return None, np.zeros((t.size, 0))
    from vdcgraph.control.open_loop import sample_signal

    values = []
    for load in loads.values():
        values += [sample_signal(load.force, t), sample_signal(load.moment, t)]
    if getattr(P, "takes_loads", False):  # a nonlinear plant applies them inside its step, as held inputs
        return None, np.column_stack(values)
    blocks = []
    for load in loads.values():
        name, _, port = load.port.rpartition(".")
        blocks.append(P.load_input(model.index(name), port))
    return np.hstack(blocks), np.column_stack(values)


def _task_columns(model: Any, P: Any, t: np.ndarray, ref: np.ndarray, series: dict[str, np.ndarray],
                  C: Any) -> dict[str, np.ndarray]:
    """Desired tip position and tip error (desired minus measured) for a VDC run; with a large-motion
    controller, the desired tip position in the plane and the tip error as the distance to it [m]."""
    if model.controller.type == "open_loop":
        return {}
    desired_tip = getattr(C, "desired_tip", None)
    if desired_tip is not None:  # large motion: the tip's distance from its desired position in the plane
        ee = model.of_type("end_effector")[0].name
        x_d, y_d = desired_tip(ref)
        return {"y_d": ref[:, 0].copy(), "tip_x_d": x_d, "tip_y_d": y_d,
                "tip_error": np.hypot(x_d - series[f"{ee}.x"], y_d - series[f"{ee}.y"])}
    tip_name = _tip_link_prefix(P) + "yl"
    return {"y_d": ref[:, 0].copy(), "tip_error": ref[:, 0] - series[tip_name]}


def _tip_link_prefix(P: Any) -> str:
    """Sensor-name prefix of the link that carries the end effector (the last link in graph order)."""
    if "yl" in P.sensor_names:
        return ""
    return [n for n in P.sensor_names if n.endswith(".yl")][-1][: -len("yl")]


def _pose_summary(model: Any, series: dict[str, np.ndarray]) -> dict[str, Any]:
    """Large motion: the plant formulation, and each end effector's final pose and its excursion."""
    out: dict[str, Any] = {"plant_model": model.plant.model}
    for ee in model.of_type("end_effector"):
        cols = [series.get(f"{ee.name}.{q}") for q in ("x", "y", "angle")]
        if any(c is None or c.size == 0 for c in cols):
            continue
        out[f"final_{ee.name}_pose"] = [float(c[-1]) for c in cols]  # [m, m, rad]
        out[f"max_{ee.name}_travel"] = float(np.hypot(cols[0] - cols[0][0], cols[1] - cols[1][0]).max())  # [m]
    return out


def _peak(a: np.ndarray) -> float:
    return float(np.abs(a).max()) if a.size else 0.0


def _summary(model: Any, t: np.ndarray, series: dict[str, np.ndarray], wall: float,
             diverged_at: float | None, why: str, duration: float, dt: float, inputs: tuple[str, ...],
             tip_prefix: str) -> dict[str, Any]:
    tip_angle = series.get(tip_prefix + "ypl", np.zeros(0))
    out: dict[str, Any] = {
        "robot": Path(model.source_path).name if model.source_path else model.name,
        "robot_name": model.name,
        "robot_sha256": model.source_hash,
        "duration": duration,
        "dt": dt,
        "steps": int(t.size),
        "wall_time": wall,
        "diverged": diverged_at is not None,
        "diverged_at": diverged_at,
        "diverged_reason": why or None,
    }
    if "tip_error" in series:
        e = series["tip_error"]
        out["final_tip_error"] = float(e[-1]) if e.size else None
        out["max_tip_error"] = _peak(e)
    out["max_tip_angle"] = _peak(tip_angle)
    # Peaks of every actuator command the plant takes (f_B is absent on a pivot, both on a clamp).
    for name in inputs:
        if name in series:
            out[f"peak_{name}"] = _peak(series[name])
    return out
