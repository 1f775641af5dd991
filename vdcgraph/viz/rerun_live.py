"""Streaming a run into Rerun while it is computed (``simulate(..., rerun=stream)``, ``simulate --rerun*``).

A :class:`LiveLogger` is a ``simulate`` observer; the fast (lifted) engine hands it just the samples it
names (:meth:`LiveLogger.wants_steps`), as arrays, chunk by chunk (:meth:`LiveLogger.take`). Per step it does almost nothing: at the shape rate
(default 60 Hz of simulated time) it copies the plant and controller states, around every flow step
(10 Hz) it keeps the audit's rows, and once per *block* (0.25 s of wall time, at most 20 s of simulated
time) it logs the block: the shapes of every link, joint, rigid body, end
effector and base (the same entities and drawings as :func:`vdcgraph.viz.rerun_log.log_run`, one
``send_columns`` per entity and block), every scalar of the block (one ``send_columns`` per series) and
the audit's cut power flows p and stored energies nu (:mod:`vdcgraph.analysis.audit_live`) under
``/series/power/<subsystem>/<port>`` and ``/series/nu/<subsystem>``.
Sinks write as data arrives, so a ``.rrd`` file holds every block logged so far: a run stopped by Ctrl-C
or by a divergence leaves a valid recording up to that point, with the blueprint (sent with the first
block). At the end of the run the last, partial block is logged and the notes get the run's summary.

What is decided at the first block (and then kept, since logged points cannot be redrawn):

* the deflection scale (given, or :func:`~vdcgraph.viz.shapes.auto_deflection_scale` of the first block;
  while a robot starting at rest has not deflected yet, blocks are held back, at most
  :data:`SCALE_WAIT` seconds of simulated time);
* the robot view's initial bounds (the viewer can be zoomed).

The base force and moment glyphs are drawn relative to the largest value seen so far.

A large-motion run (``plant: {model: large_motion}``) streams the same way, drawn in the plane at true
geometry by :class:`vdcgraph.viz.large_motion_view.LargeMotionDrawing` (bending magnified about each
link's chord; the view's initial bounds are the robot's reach around its base, since the motion is not
known yet); the end effector's whole path is added at the end. It has no power flows yet (the audit does
not cover the large-motion plant).

Nothing here imports ``rerun`` at module level; the logger imports it when it is made.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from vdcgraph.viz.rerun_log import DEFAULT_RATE_HZ, snapshot_every

__all__ = ["DEFAULT_BLOCK", "DEFAULT_BLOCK_WALL", "FLOW_RATE_HZ", "SCALE_WAIT", "LiveLogger"]

DEFAULT_BLOCK = 20.0
"""Longest block [s of simulated time]. Each block costs a ``send_columns`` per entity (about 4 ms of CPU
for paper_system1, whose whole 60 s run takes 0.1 s): a fast run is logged in a few long blocks (its
60 s in 4-5 blocks, 0.05 s of CPU less than in 5 s blocks)."""

DEFAULT_BLOCK_WALL = 0.25
"""Longest block [s of wall time]: a slow or paced run is logged at least this often, so that a viewer
follows it within a fraction of a second."""

FLOW_RATE_HZ = 10.0
"""Power flows per second of simulated time [Hz] (every few shape steps: each costs the audit's work on
four samples)."""

SCALE_WAIT = 2.0
"""Simulated seconds the first block may be held back while the robot has not deflected yet."""


class LiveLogger:
    """``simulate`` observer streaming a run into a ``rerun.RecordingStream`` block by block.

    Parameters
    ----------
    stream : rerun.RecordingStream
        Where to log; its sinks (file, viewer, server) are the caller's (see
        :func:`vdcgraph.viz.rerun_log.open_stream`). No global recording is used.
    rate_hz : float
        Beam shapes per second of simulated time [Hz].
    block : float
        Longest block [s of simulated time].
    block_wall : float
        Longest block [s of wall time]. Blocks end at a shape step, when either limit is reached.
    deflection_scale : float, optional
        Magnification of lateral deviations from the base frame; default: chosen from the first block.
    flow_rate_hz : float
        Power flows per second of simulated time [Hz], one or two steps after shape steps (at most
        ``rate_hz``; their windows start at shape steps).
    flows : bool, optional
        Stream the audit's cut power flows p and stored energies nu at sampled steps. Default: for a
        single link on a free base (its audit is vectorized: milliseconds per block); for other robots
        only when asked, since the graph audit's interval machinery costs a fixed 0.5-5 s per call here
        (matrix exponentials of every mode), and they are then computed at most a tenth of the time.

    Usage: ``simulate(model, rerun=LiveLogger(stream, rate_hz=30))`` or simply ``simulate(model,
    rerun=stream)``. ``simulate`` calls :meth:`start` before its loop, the logger every step and
    :meth:`finish` with the result.
    """

    def __init__(self, stream: Any, *, rate_hz: float = DEFAULT_RATE_HZ, block: float = DEFAULT_BLOCK,
                 block_wall: float = DEFAULT_BLOCK_WALL, deflection_scale: float | None = None,
                 flows: bool | None = None, flow_rate_hz: float = FLOW_RATE_HZ) -> None:
        import rerun as rr

        if not (block > 0 and math.isfinite(block)):
            raise ValueError(f"block must be a positive number of seconds (got {block})")
        if deflection_scale is not None and not (deflection_scale > 0 and math.isfinite(deflection_scale)):
            raise ValueError(f"deflection_scale must be a positive number (got {deflection_scale})")
        self.rr = rr
        self.stream = stream
        self.rate_hz = float(rate_hz)
        self.block = float(block)
        self.block_wall = float(block_wall)
        self.want_flows = flows
        if not (flow_rate_hz > 0 and math.isfinite(flow_rate_hz)):
            raise ValueError(f"flow_rate_hz must be a positive number (got {flow_rate_hz})")
        self.flow_rate_hz = float(flow_rate_hz)
        self.scale = deflection_scale
        self.run: Any = None
        self.blocks = 0  # blocks logged so far
        self.frames = 0  # shape frames logged so far
        self.cost = dict.fromkeys(("start", "take", "blocks", "flows", "finish"), 0.0)
        """Wall time [s] this logger spent in the run's thread: ``start`` (the flows' set-up), ``take``
        (keeping the samples, blocks excluded), ``blocks`` (drawing and logging them, flows included),
        ``flows`` (computing and logging the flows), ``finish`` (the notes and summary)."""
        self._peaks: dict[str, float] = {}

    # -------------------------------------------------------------------------------- simulate's calls

    def start(self, run: Any) -> None:
        """Called by ``simulate`` before its loop with a :class:`~vdcgraph.simulation.runner.LiveRun`."""
        t0 = time.perf_counter()
        try:
            self._start(run)
        finally:
            self.cost["start"] += time.perf_counter() - t0

    def _start(self, run: Any) -> None:
        dt = float(run.model.simulation.dt)
        self.run = run
        self.every = snapshot_every(dt, self.rate_hz)
        self.block_steps = max(1, round(self.block / dt))
        self._k0 = 0  # first step not logged yet
        self._seen = -1  # last step seen
        self._next = self.block_steps - 1  # step whose call logs the block
        # The shape samples not logged yet, in pieces as they came: steps, plant and controller states.
        self._sk: list[np.ndarray] = []
        self._sx: list[np.ndarray] = []
        self._ss: list[np.ndarray] = []
        self._wall_next = time.perf_counter() + self.block_wall
        self.flow_note = ""
        self._flows: Any = None
        self._flow_paths: list[str] = []
        self._flow_next = 0.0  # wall clock before which no flows are computed (throttle)
        # The large-motion view draws the true geometry in the plane (its own drawing, made at the first
        # block once the scale is known).
        self._large: Any = None
        if getattr(run.model.plant, "model", "small_motion") == "large_motion":
            self._large = "pending"
            self.flow_note = "no power flows: the audit does not cover the large-motion plant yet"
            return
        try:
            from vdcgraph.analysis.audit_live import SampledFlows

            if self.want_flows is not False:
                thin = max(1, round(self.rate_hz / self.flow_rate_hz))  # every thin-th shape step
                self._flows = SampledFlows(run.model, run.plant, run.controller, run.ref, self.every * thin)
            if self._flows is not None and self._flows.graph and not self.want_flows:
                self._flows = None
                self.flow_note = ("no power flows streamed: the graph audit costs seconds per block "
                                  "(LiveLogger(stream, flows=True) or --rerun-flows streams them)")
        except NotImplementedError as exc:
            self._flows = None
            self.flow_note = f"no power flows: {exc}"

    def wants_steps(self, k0: int, k1: int) -> np.ndarray:
        """The steps of ``k0 .. k1 - 1`` this logger needs to see (sorted): the shape steps and the flows'
        windows. ``simulate``'s fast engine rebuilds just these samples and calls the logger with them."""
        k = np.arange(k0, k1)
        keep = k % self.every == 0
        if self._flows is not None:
            keep |= self._flows.wants(k)
        return k[keep]

    def __call__(self, k: int, x: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray) -> None:
        """One step of the reference loop (most steps are skipped at once; the others go to :meth:`take`)."""
        if k <= self._seen:  # a fast run that diverged is run again from the start: what was seen was logged
            return
        if k % self.every and (self._flows is None or not self._flows.wants(k)):  # most steps: nothing to keep
            self._seen = k
            return
        self.take(np.array([k]), x[None], s[None], y[None], u[None])

    def take(self, k: np.ndarray, X: np.ndarray, S: np.ndarray, Y: np.ndarray, U: np.ndarray) -> None:
        """Samples ``k`` (increasing) with the plant states ``X``, controller states after the step ``S``,
        measurements ``Y`` and commands ``U`` (row i: step ``k[i]``): ``simulate``'s fast engine hands
        over the samples :meth:`wants_steps` names this way, chunk by chunk. Logs a block when one is due.
        """
        t0 = time.perf_counter()
        new = k > self._seen  # a fast run that diverged is run again from the start: what was seen was logged
        if not new.all():
            k, X, S, U = k[new], X[new], S[new], U[new]
        if not k.size:
            return
        self._seen = int(k[-1])
        if self._flows is not None:
            w = self._flows.wants(k)
            if w.any():
                self._flows.record_many(k[w], X[w], S[w], U[w])
        shape = k % self.every == 0
        if shape.any():
            self._sk.append(k[shape])
            self._sx.append(X[shape])  # copies (boolean indexing): the caller may reuse its arrays
            self._ss.append(S[shape])
        t1 = time.perf_counter()
        self.cost["take"] += t1 - t0
        # A clock read per call (not per step) keeps slow and paced runs' blocks short.
        if shape.any() and (int(self._sk[-1][-1]) >= self._next or t1 >= self._wall_next):
            self._log_block(int(self._sk[-1][-1]) + 1, final=False)

    def finish(self, result: Any) -> None:
        """Called by ``simulate`` with the result: logs the last block and the summary."""
        if self.run is None:
            return
        self._log_block(int(result.t.size), final=True)
        t0 = time.perf_counter()
        if self._large is not None:
            self._finish_large(result)
        elif self.blocks:
            from vdcgraph.viz.rerun_log import _log_static

            frames = _Count(self.frames, [self.flow_note] if self.flow_note else [])
            _log_static(self.rr, self.stream, result, frames, self.scale or 1.0, self.rate_hz)
        self.cost["finish"] += time.perf_counter() - t0

    # -------------------------------------------------------------------------------- blocks

    def _log_block(self, k1: int, *, final: bool) -> None:
        """Log steps ``k0 .. k1 - 1`` and the snapshots among them."""
        t0 = time.perf_counter()
        try:
            self._block(k1, final)
        finally:
            self.cost["blocks"] += time.perf_counter() - t0

    def _block(self, k1: int, final: bool) -> None:
        from vdcgraph.simulation.result import SimulationResult
        from vdcgraph.viz import rerun_log as rl
        from vdcgraph.viz.shapes import auto_deflection_scale, robot_frames

        rr, run, k0 = self.rr, self.run, self._k0
        self._next = k1 - 1 + self.block_steps
        self._wall_next = time.perf_counter() + self.block_wall
        n_snap, sk, sx, ss = self._snaps_before(k1)
        if k1 <= k0 or (n_snap == 0 and (not final or self.blocks == 0)):
            return
        if self._large is not None:
            self._log_large_block(k0, k1, n_snap, final)
            return
        snaps = {"k": sk - k0, "x": sx, "s": ss} if n_snap else {}
        part = SimulationResult(t=run.t[k0:k1], series=run.series(k0, k1), summary={}, snapshots=snaps,
                                plant=run.plant, controller=run.controller, model=run.model)
        if n_snap == 0:  # the run's last steps, after its last shape: their scalars only
            rl._log_series(rr, np, self.stream, part, None, k0=k0, styles=False)
            self._k0 = k1
            return
        frames = robot_frames(part, self.rate_hz)
        first = self.blocks == 0
        if first and self.scale is None:
            L = frames.total_length
            if not final and frames.max_deflection() <= 1e-9 * L and k1 * float(run.model.simulation.dt) < SCALE_WAIT:
                return  # nothing has moved yet: wait for a deflection to choose the scale from
            self.scale = auto_deflection_scale(frames)
        # Styles (static colours, radii, labels) with the first block only.
        bounds = rl._log_robot(rr, np, self.stream, part, frames, float(self.scale), k0=k0, peaks=self._peaks,
                               styles=first)
        plots = rl._log_series(rr, np, self.stream, part, frames, k0=k0, styles=first)
        self._log_flows(k1, first, final)
        if first and self._flow_paths:
            plots["Cut power flows [W]"] = [p for p in self._flow_paths if p.startswith("/series/power/")]
            plots["Stored energies nu [J]"] = [p for p in self._flow_paths if p.startswith("/series/nu/")]
        if first:
            if self.flow_note:
                frames.notes.append(self.flow_note)
            rl._log_static(rr, self.stream, part, frames, float(self.scale), self.rate_hz)
            self.stream.send_blueprint(rl._blueprint(run.model, float(self.scale), bounds, plots),
                                       make_active=True, make_default=True)
        self._drop_snaps(n_snap)
        self._k0 = k1
        self.blocks += 1
        self.frames += int(frames.k.size)

    def _snaps_before(self, k1: int) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """The kept shape samples before step ``k1``: their number, steps, plant and controller states
        (the pieces merged into one first)."""
        if not self._sk:
            return 0, np.zeros(0, dtype=np.int64), np.zeros((0, 0)), np.zeros((0, 0))
        if len(self._sk) > 1:
            self._sk, self._sx, self._ss = ([np.concatenate(a)] for a in (self._sk, self._sx, self._ss))
        n = int(np.searchsorted(self._sk[0], k1))
        return n, self._sk[0][:n], self._sx[0][:n], self._ss[0][:n]

    def _drop_snaps(self, n: int) -> None:
        """Forget the first ``n`` kept shape samples (logged)."""
        if self._sk:
            self._sk, self._sx, self._ss = ([a[0][n:]] for a in (self._sk, self._sx, self._ss))

    def _log_large_block(self, k0: int, k1: int, n_snap: int, final: bool) -> None:
        """A block of a large-motion run: the plane drawing at its snapshots, its scalars."""
        from vdcgraph.simulation.result import SimulationResult
        from vdcgraph.viz import large_motion_view as lmv
        from vdcgraph.viz import rerun_log as rl

        rr, run = self.rr, self.run
        _, sk, sx, _ = self._snaps_before(k1)
        series = run.series(k0, k1)
        first = self.blocks == 0
        if first:
            reach = float(sum(run.plant.link_lengths)) or 1.0
            if self.scale is None:
                moved = any(name.endswith(".yl") and v.size and np.abs(v).max() > 0 for name, v in series.items())
                if not final and not moved and k1 * float(run.model.simulation.dt) < SCALE_WAIT:
                    return  # nothing has bent yet: wait for a deflection to choose the scale from
                self.scale = lmv.choose_scale(series, reach)
            self._large = lmv.LargeMotionDrawing(run.model, run.plant, float(self.scale))
            self.stream.log("/robot", rr.AnyValues(robot=run.model.name, deflection_scale=float(self.scale),
                                                   shapes_from="snapshots (streamed during the run)",
                                                   plant_model="large_motion"), static=True)
        drawing = self._large
        if n_snap:
            drawing.log_block(rr, self.stream, sk, run.t[sk], sx, series, k0=k0,
                              styles=first)
        part = SimulationResult(t=run.t[k0:k1], series=series, summary={}, snapshots={}, plant=run.plant,
                                controller=run.controller, model=run.model)
        plots = rl._log_series(rr, np, self.stream, part, None, k0=k0, styles=first)
        if first:
            # The first link's base port at the start: the motion turns about it.
            centre = (0.0, 0.0)
            if n_snap and run.plant.link_names:
                centre = tuple(run.plant.link_shape(sx[0], 0, np.array([0.0]), 0.0)[0])
            lmv.log_notes(rr, self.stream, part, float(self.scale), 0, self.rate_hz)
            self.stream.send_blueprint(lmv.blueprint(run.model, drawing.tag, drawing.bounds(centre=centre), plots),
                                       make_active=True, make_default=True)
        self._drop_snaps(n_snap)
        self._k0 = k1
        self.blocks += 1
        self.frames += n_snap

    def _finish_large(self, result: Any) -> None:
        """The end of a large-motion run: the tip's whole path, the notes with the summary."""
        from vdcgraph.viz import large_motion_view as lmv

        if not isinstance(self._large, lmv.LargeMotionDrawing):
            return
        self._large.log_paths(self.rr, self.stream, result.series)
        lmv.log_notes(self.rr, self.stream, result, float(self.scale or 1.0), self.frames, self.rate_hz)

    def _log_flows(self, k_end: int, styles: bool, final: bool) -> None:
        """The audit's p and nu at the sampled steps whose windows the logs now hold (their own timelines'
        rows: the sampled steps only, one after a shape step, two for the marching).

        Each call of the audit costs a fixed time (the mesh's modes; for the graph audit the matrix
        exponentials of every mode), so the flows are computed at most once per ten times the last
        call's cost: at most a tenth of the wall time, the rows waiting in between (the flows then lag
        the shapes a little)."""
        t0 = time.perf_counter()
        if self._flows is None or not (final or styles or t0 >= self._flow_next):
            return
        rr = self.rr
        ks, values = self._flows.compute(k_end, self.run.series)
        t1 = time.perf_counter()
        self._flow_next = t1 + 9.0 * (t1 - t0)
        if not ks.size:
            self.cost["flows"] += t1 - t0
            return
        from vdcgraph.viz.rerun_log import _PALETTE, _time_columns

        times = _time_columns(rr, np, ks * float(self.run.model.simulation.dt), ks)
        for i, (name, v) in enumerate(values.items()):
            kind, _, key = name.partition(".")
            path = ("/series/power/" if kind == "p" else "/series/nu/") + key.replace(".", "/")
            if styles:
                label = f"p {key} = (V_r - V).(F_r - F) [W]" if kind == "p" else f"nu {key} [J]"
                self.stream.log(path, rr.SeriesLines(names=[label], colors=[_PALETTE[i % len(_PALETTE)]],
                                                     widths=[1.5]), static=True)
                self._flow_paths.append(path)
            self.stream.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=v))
        self.cost["flows"] += time.perf_counter() - t0


class _Count:
    """What :func:`~vdcgraph.viz.rerun_log._log_static` reads of the frames for the notes of a streamed run."""

    def __init__(self, n: int, notes: list[str]) -> None:
        self.k = np.zeros(n, dtype=np.int64)
        self.source = "snapshots (streamed during the run)"
        self.notes = notes
