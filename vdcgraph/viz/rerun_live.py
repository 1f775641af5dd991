"""Streaming a run into Rerun while it is computed (``simulate(..., rerun=stream)``, ``simulate --rerun*``).

A :class:`LiveLogger` is a ``simulate`` observer. Per step it does almost nothing: at the shape rate
(default 60 Hz of simulated time) it copies the plant and controller states, and once per *block* of
simulated time (default 0.5 s) it logs the block: the shapes of every link, joint, rigid body, end
effector and base (the same entities and drawings as :func:`vdcgraph.viz.rerun_log.log_run`, one
``send_columns`` per entity and block) and every scalar of the block (one ``send_columns`` per series).
Sinks write as data arrives, so a ``.rrd`` file holds every block logged so far: a run stopped by Ctrl-C
or by a divergence leaves a valid recording up to that point, with the blueprint (sent with the first
block). At the end of the run the last, partial block is logged and the notes get the run's summary.

What is decided at the first block (and then kept, since logged points cannot be redrawn):

* the deflection scale (given, or :func:`~vdcgraph.viz.shapes.auto_deflection_scale` of the first block;
  while a robot starting at rest has not deflected yet, blocks are held back, at most
  :data:`SCALE_WAIT` seconds of simulated time);
* the robot view's initial bounds (the viewer can be zoomed).

The base force and moment glyphs are drawn relative to the largest value seen so far.

Nothing here imports ``rerun`` at module level; the logger imports it when it is made.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vdcgraph.viz.rerun_log import DEFAULT_RATE_HZ, snapshot_every

__all__ = ["DEFAULT_BLOCK", "SCALE_WAIT", "LiveLogger"]

DEFAULT_BLOCK = 0.5
"""Simulated seconds per logged block (the issue's 0.1-1 s: a viewer sees the run with this lag)."""

SCALE_WAIT = 2.0
"""Simulated seconds the first block may be held back while the robot has not deflected yet."""


class _StaticOnce:
    """A stream wrapper logging each static entity only the first time.

    The block loggers of :mod:`.rerun_log` log an entity's style (colour, radius, label) as static data
    next to its columns; for the second block on, re-sending the same style would only grow the file.
    """

    def __init__(self, stream: Any) -> None:
        self._stream = stream
        self._seen: set[str] = set()

    def log(self, path: str, *args: Any, static: bool = False, **kwargs: Any) -> None:
        if static:
            if path in self._seen:
                return
            self._seen.add(path)
        self._stream.log(path, *args, static=static, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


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
        Simulated time per logged block [s].
    deflection_scale : float, optional
        Magnification of lateral deviations from the base frame; default: chosen from the first block.

    Usage: ``simulate(model, rerun=LiveLogger(stream, rate_hz=30))`` or simply ``simulate(model,
    rerun=stream)``. ``simulate`` calls :meth:`start` before its loop, the logger every step and
    :meth:`finish` with the result.
    """

    def __init__(self, stream: Any, *, rate_hz: float = DEFAULT_RATE_HZ, block: float = DEFAULT_BLOCK,
                 deflection_scale: float | None = None) -> None:
        import rerun as rr

        if not (block > 0 and math.isfinite(block)):
            raise ValueError(f"block must be a positive number of seconds (got {block})")
        if deflection_scale is not None and not (deflection_scale > 0 and math.isfinite(deflection_scale)):
            raise ValueError(f"deflection_scale must be a positive number (got {deflection_scale})")
        self.rr = rr
        self.stream = stream
        self.rate_hz = float(rate_hz)
        self.block = float(block)
        self.scale = deflection_scale
        self.run: Any = None
        self.blocks = 0  # blocks logged so far
        self.frames = 0  # shape frames logged so far
        self._peaks: dict[str, float] = {}

    # -------------------------------------------------------------------------------- simulate's calls

    def start(self, run: Any) -> None:
        """Called by ``simulate`` before its loop with a :class:`~vdcgraph.simulation.runner.LiveRun`."""
        dt = float(run.model.simulation.dt)
        self.run = run
        self.every = snapshot_every(dt, self.rate_hz)
        self.block_steps = max(1, round(self.block / dt))
        self._k0 = 0  # first step not logged yet
        self._next = self.block_steps - 1  # step whose call logs the block
        self._sk: list[int] = []
        self._sx: list[np.ndarray] = []
        self._ss: list[np.ndarray] = []
        self._out = _StaticOnce(self.stream)

    def __call__(self, k: int, x: np.ndarray, s: np.ndarray, y: np.ndarray, u: np.ndarray) -> None:
        if k % self.every == 0:
            self._sk.append(k)
            self._sx.append(x.copy())
            self._ss.append(s.copy())
        if k >= self._next:
            self._log_block(k + 1, final=False)

    def finish(self, result: Any) -> None:
        """Called by ``simulate`` with the result: logs the last block and the summary."""
        if self.run is None:
            return
        self._log_block(int(result.t.size), final=True)
        if self.blocks:
            from vdcgraph.viz.rerun_log import _log_static

            frames = _Count(self.frames)
            _log_static(self.rr, self.stream, result, frames, self.scale or 1.0, self.rate_hz)

    # -------------------------------------------------------------------------------- blocks

    def _log_block(self, k1: int, *, final: bool) -> None:
        """Log steps ``k0 .. k1 - 1`` and the snapshots among them."""
        from vdcgraph.simulation.result import SimulationResult
        from vdcgraph.viz import rerun_log as rl
        from vdcgraph.viz.shapes import auto_deflection_scale, robot_frames

        rr, run, k0 = self.rr, self.run, self._k0
        self._next = k1 - 1 + self.block_steps
        n_snap = sum(1 for k in self._sk if k < k1)
        if k1 <= k0 or (n_snap == 0 and (not final or self.blocks == 0)):
            return
        snaps = {"k": np.asarray(self._sk[:n_snap], dtype=np.int64) - k0, "x": np.array(self._sx[:n_snap]),
                 "s": np.array(self._ss[:n_snap])} if n_snap else {}
        part = SimulationResult(t=run.t[k0:k1], series=run.series(k0, k1), summary={}, snapshots=snaps,
                                plant=run.plant, controller=run.controller, model=run.model)
        if n_snap == 0:  # the run's last steps, after its last shape: their scalars only
            rl._log_series(rr, np, self._out, part, None, k0=k0)
            self._k0 = k1
            return
        frames = robot_frames(part, self.rate_hz)
        first = self.blocks == 0
        if first and self.scale is None:
            L = frames.total_length
            if not final and frames.max_deflection() <= 1e-9 * L and k1 * float(run.model.simulation.dt) < SCALE_WAIT:
                return  # nothing has moved yet: wait for a deflection to choose the scale from
            self.scale = auto_deflection_scale(frames)
        bounds = rl._log_robot(rr, np, self._out, part, frames, float(self.scale), k0=k0, peaks=self._peaks)
        plots = rl._log_series(rr, np, self._out, part, frames, k0=k0)
        if first:
            rl._log_static(rr, self.stream, part, frames, float(self.scale), self.rate_hz)
            self.stream.send_blueprint(rl._blueprint(run.model, float(self.scale), bounds, plots),
                                       make_active=True, make_default=True)
        del self._sk[:n_snap], self._sx[:n_snap], self._ss[:n_snap]
        self._k0 = k1
        self.blocks += 1
        self.frames += int(frames.k.size)


class _Count:
    """What :func:`~vdcgraph.viz.rerun_log._log_static` reads of the frames for the notes of a streamed run."""

    def __init__(self, n: int) -> None:
        self.k = np.zeros(n, dtype=np.int64)
        self.source = "snapshots (streamed during the run)"
        self.notes: list[str] = []
