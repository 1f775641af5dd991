"""Rerun recordings of a run: moving beam shapes, time series, the robot file, a ready layout.

Nothing here imports ``rerun`` at module level (nor argparse: the command line's ``--rerun*`` flags live in
:mod:`vdcgraph.cli`, which passes their values to :func:`open_live`).

While a run is computed, ``simulate(model, rerun=stream)`` streams it (block by block, the same entities
as below: :mod:`vdcgraph.viz.rerun_live`); that is what the command line's flags do. A finished run is
logged with :func:`log_run`.

From Python, always with an explicit stream (no global recording)::

    import rerun as rr, vdcgraph
    from vdcgraph.viz import rerun_log

    model = vdcgraph.load_robot("paper_system1")
    every = rerun_log.snapshot_every(model.simulation.dt)   # shapes at 60 Hz of simulated time
    result = vdcgraph.simulate(model, duration=5.0, snapshot_every=every)
    stream = rr.RecordingStream("vdcgraph")
    stream.save("run.rrd")
    rerun_log.log_run(result, stream)
    stream.disconnect()

or ``stream, finish = rerun_log.open_stream(save="run.rrd", spawn=False, serve=False, connect=None,
name=model.name)``, then ``log_run(result, stream)`` and ``finish()``.

What a recording holds (timelines ``sim_time``, a duration, and ``step``, a sequence):

The robot is laid out along the global x by walking its graph (base at x = 0, a link over
``[x0, x0 + orientation * length]``, a rigid body over its tip offsets, joints of zero length; see
:func:`vdcgraph.viz.shapes.layout`) and a point is drawn at ``(x_undeformed, w_global)``.

``/robot/<link>/actual``, ``/robot/<link>/required``, ``/robot/<link>/frame``
    For every flexible link: LineStrips2D of the actual field (plant), the required field (controller)
    and the actual base frame line, at ``rate_hz`` of simulated time. Lateral deviations from the base
    frame r(X) = w_B + theta_B X (the motion of the base's port: the rigid motion the base gives the
    whole robot) are magnified by the deflection scale, one affine map for the whole picture, so joint
    angles and rigid-body motions are magnified too and connected parts stay connected (see
    :mod:`vdcgraph.viz.shapes`); the factor is in the labels, in the scale bar ``/robot/scale_bar``, in
    ``/model/notes`` and as ``deflection_scale`` on ``/robot``.
``/robot/<joint>/marker``, ``/robot/<joint>/angle``
    For every revolute joint: a Points2D at its displaced position, labelled ``q = ... rad`` (true value)
    at every frame, and a LineStrips2D of the tangents of its B and T sides (the kink is scale × q).
``/robot/<body>/body``, ``/robot/<body>/axis``
    For every rigid body: a Boxes2D over its extent (tip offsets, B, ``length``) centred on its displaced
    centre (labels: w_B, theta_B), and its centre line turned by theta_B (magnified; boxes cannot turn).
``/robot/<end effector>/actual``, ``/robot/<end effector>/desired``
    Points2D of the actual tip and the desired tip y_d (same magnification about the base frame, so the
    gap between them is the tip error times the scale).
``/robot/<base>/body``, ``/robot/<base>/force``, ``/robot/<base>/moment``, ``/robot/<base>/moment_head``
    The base as a box, f_B as an arrow, m_B as an arc (length proportional to the values; the values
    are in the labels).
``/series/<name>``
    Scalars at every step, one entity per CSV column (``link.yl`` becomes ``/series/link/yl``,
    ``joint.q`` ``/series/joint/q``, ``joint.tau`` ``/series/joint/tau``); cut power flows under
    ``/series/power/...`` when the run has them. The plots: tip error, tip position and angle (of the
    end-effector link), base force and moment, joint angles and torques; tabs for the rest.
``/model/source``, ``/model/parameters``, ``/model/notes``
    Static text documents; the subsystem parameters also as values on ``/robot/<subsystem>``.

Screen coordinates: +y of the robot is drawn **up** (Rerun's 2D views have y down, so the logged
points are ``(x, -y_display)``; see :func:`to_screen`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any
from urllib.parse import quote

__all__ = [
    "DEFAULT_RATE_HZ",
    "RerunSession",
    "from_screen",
    "log_finished",
    "log_run",
    "open_live",
    "open_stream",
    "snapshot_every",
    "to_screen",
]

DEFAULT_RATE_HZ = 60.0
APPLICATION_ID = "vdcgraph"
FLUSH_TIMEOUT = 30.0
"""Seconds ``finish`` waits for a viewer or server to take the recording before giving up."""


class RerunError(RuntimeError):
    """The recording could not be delivered (viewer or server unreachable, server failed to start)."""

_BLUE = (31, 119, 180)
_ORANGE = (255, 127, 14)
_GREEN = (44, 160, 44)
_RED = (214, 39, 40)
_PURPLE = (148, 103, 189)
_GREY = (140, 140, 140)
_BROWN = (140, 86, 75)

# Series grouped into plots: (title, [series names (last part)]). Any other series goes to "other".
_PLOTS = [
    ("Tip error y_d - y(l) [m]", ["tip_error"]),
    ("Tip position [m]", ["yl", "y_d"]),
    ("Tip angle y'(l) [rad]", ["ypl"]),
    ("Base force [N]", ["f_B", "f_Br"]),
    ("Base moment [N m]", ["m_B", "m_Br"]),
]
_JOINT_PLOTS = [
    ("Joint angles q [rad]", ["q", "q_r"]),
    ("Joint torques [N m]", ["tau", "tau_r"]),
]
_TABS = [
    ("Base motion", ["y0", "yp0", "y_r0", "yp_r0"]),
    ("Required velocities", ["yd_r0", "ydp_r0", "yd_rl", "ydp_rl"]),
    ("Tip wrench law (49)-(50)", ["f_Tr", "m_Tr", "int_ef", "int_em"]),
    ("Joint velocities [rad/s]", ["qd_r"]),
    ("Rigid bodies", ["w", "theta", "f", "m"]),
    ("Link ends", ["y0", "yp0", "yl", "ypl"]),
]
_LABELS = {
    "tip_error": "tip error", "yl": "y(l) actual", "y_d": "y_d desired", "ypl": "y'(l)",
    "f_B": "f_B applied", "f_Br": "f_Br required", "m_B": "m_B applied", "m_Br": "m_Br required",
    "y0": "y(0)", "yp0": "y'(0)", "y_r0": "y_r(0)", "yp_r0": "y_r'(0)",
    "yd_r0": "v_r(0)", "ydp_r0": "w_r(0)", "yd_rl": "v_r(l)", "ydp_rl": "w_r(l)",
    "f_Tr": "f_Tr required [N]", "m_Tr": "m_Tr required [N m]", "int_ef": "int e_f [m]", "int_em": "int e_m [rad]",
    "q": "q actual", "q_r": "q_r required", "qd_r": "qd_r required", "tau": "tau applied",
    "tau_r": "tau_r required", "w": "w(B)", "theta": "theta(B)", "f": "f applied", "m": "m applied",
}
_PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
            (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
_COLORS = {"tip_error": _RED, "yl": _BLUE, "y_d": _GREEN, "ypl": _BLUE, "f_B": _BLUE, "f_Br": _ORANGE,
           "m_B": _BLUE, "m_Br": _ORANGE, "y0": _BLUE, "yp0": _PURPLE, "y_r0": _ORANGE, "yp_r0": _BROWN}


# ------------------------------------------------------------------------------------------- helpers


def snapshot_every(dt: float, rate_hz: float = DEFAULT_RATE_HZ) -> int:
    """``snapshot_every`` to pass to ``simulate`` for shapes at ``rate_hz`` of simulated time."""
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0 (got {rate_hz})")
    return max(1, round(1.0 / (rate_hz * float(dt))))


def to_screen(y: Any) -> Any:
    """Lateral robot coordinate -> Rerun 2D coordinate (Rerun's y axis points down)."""
    return -y


def from_screen(v: Any) -> Any:
    """Inverse of :func:`to_screen`."""
    return -v


def _series_path(name: str) -> str:
    if "power" in name.lower():
        return "/series/power/" + name.replace(".", "/")
    return "/series/" + name.replace(".", "/")


def _fmt(v: float) -> str:
    return f"{v:.4g}"


def _params_values(params: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if not dataclasses.is_dataclass(params):
        return out
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool) or v is None:
            continue
        if isinstance(v, (int, float, str)):
            out[f.name] = v
        elif dataclasses.is_dataclass(v):
            out[f.name] = str(v)
    return out


def _fields_md(obj: Any) -> str:
    """``key = value unit`` of a (section or parameter) dataclass, one markdown bullet each."""
    if not dataclasses.is_dataclass(obj):
        return f"- {obj}\n"
    lines = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        unit = f.metadata.get("vdcgraph.field", {}).get("unit", "")
        if dataclasses.is_dataclass(v):
            text = "(" + ", ".join(f"{g.name}={getattr(v, g.name)}" for g in dataclasses.fields(v)) + ")"
        else:
            text = f"{v}" + (f" {unit}" if unit and isinstance(v, (int, float)) else "")
        lines.append(f"- `{f.name}` = {text}")
    return "\n".join(lines) + "\n"


def _parameters_md(model: Any) -> str:
    out = [f"# {model.name}", "", model.description or "", ""]
    names = [s.name for s in model.subsystems]
    out.append("## Subsystems")
    for s in model.subsystems:
        parent = names[s.parent] if s.parent >= 0 else "-"
        out += ["", f"### `{s.name}` ({s.type}, parent {parent})", _fields_md(s.params)]
    out.append("## Cuts")
    for c in model.cuts:
        out.append(f"- {c.index}: `{names[c.upstream]}.{c.upstream_port}` -> "
                   f"`{names[c.downstream]}.{c.downstream_port}`")
    for key in ("task", "controller", "plant", "sensors", "simulation"):
        section = getattr(model, key, None)
        if section is not None:
            out += ["", f"## {key}", _fields_md(section)]
    return "\n".join(out)


# ------------------------------------------------------------------------------------------- logging


def log_run(result: Any, stream: Any, *, rate_hz: float = DEFAULT_RATE_HZ,
            deflection_scale: float | None = None, rederive: bool = True) -> None:
    """Log a finished run into a ``rerun.RecordingStream`` (see the module docstring for the layout).

    Parameters
    ----------
    result : vdcgraph.simulation.SimulationResult
        A run of ``vdcgraph.simulate``. Without snapshots (``simulate(..., snapshot_every=K)``) the run is
        computed again with them (``rederive``; the same run, checked sample by sample), so that the
        actual and required shapes are exact.
    stream : rerun.RecordingStream
        Where to log; its sinks are the caller's business (:func:`open_stream` sets them up).
    rate_hz : float
        Shapes per second of simulated time (scalars are logged at every step).
    deflection_scale : float, optional
        Magnification of lateral deviations from the base frame; default: a round factor making the
        largest deflection about 10 % of the robot length.
    rederive : bool
        False: log a run without snapshots as it is: the actual shapes are the cubics through the
        measured ends and no required shape is drawn (a warning and ``/model/notes`` say so).

    A large-motion run (``plant: {model: large_motion}``) is drawn in its true geometry instead
    (:mod:`vdcgraph.viz.large_motion_view`).
    """
    import numpy as np
    import rerun as rr

    from vdcgraph.viz.shapes import auto_deflection_scale, robot_frames

    model = result.model
    if getattr(model.plant, "model", "small_motion") == "large_motion":
        from vdcgraph.viz.large_motion_view import log_large_motion_run

        log_large_motion_run(result, stream, rate_hz=rate_hz, deflection_scale=deflection_scale)
        return
    if rederive and not result.snapshots:
        result = _with_snapshots(result, rate_hz)
    frames = robot_frames(result, rate_hz)
    scale = float(deflection_scale) if deflection_scale else auto_deflection_scale(frames)
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"deflection_scale must be a positive number (got {deflection_scale})")
    bounds = _log_robot(rr, np, stream, result, frames, scale)
    plots = _log_series(rr, np, stream, result, frames)
    _log_static(rr, stream, result, frames, scale, rate_hz)
    stream.send_blueprint(_blueprint(model, scale, bounds, plots), make_active=True, make_default=True)


def _with_snapshots(result: Any, rate_hz: float) -> Any:
    """The same run with snapshots at ``rate_hz``, computed again from its model, plant and controller
    (deterministic: sensor noise is seeded); ``result`` itself when that run differs (a custom observer,
    ideal sensors) or cannot be made."""
    import dataclasses

    import numpy as np

    from vdcgraph.simulation import simulate

    s = result.summary
    if result.model is None or not result.t.size or s.get("interrupted"):
        return result
    try:
        again = simulate(result.model, float(result.t[-1] - result.t[0]) or float(s["dt"]), plant=result.plant,
                         controller=result.controller, snapshot_every=snapshot_every(float(s["dt"]), rate_hz))
    except Exception:
        return result
    same = again.t.size == result.t.size and all(
        np.array_equal(again.series[k], v, equal_nan=True) for k, v in result.series.items() if k in again.series)
    return dataclasses.replace(result, snapshots=again.snapshots) if same else result


def _time_columns(rr: Any, np: Any, t: Any, k: Any) -> list[Any]:
    return [rr.TimeColumn("step", sequence=np.asarray(k, dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.asarray(t, dtype=np.float64))]


def _strips(np: Any, X: Any, Y: Any) -> Any:
    """(m, n, 2) float32 points (X along the robot, Y already magnified) in screen coordinates."""
    m, n = Y.shape
    P = np.empty((m, n, 2), dtype=np.float32)
    P[:, :, 0] = X[None, :]
    P[:, :, 1] = to_screen(Y)
    return P


def _log_robot(rr: Any, np: Any, stream: Any, result: Any, frames: Any, scale: float, *, k0: int = 0,
               peaks: dict[str, float] | None = None, styles: bool = True) -> list[float]:
    """The robot view; returns the visual bounds [x0, x1, y0, y1] in screen coordinates (``[]`` with
    ``styles=False``).

    ``result`` may be a block of a run (its steps ``k0 ..``: the step timeline is offset by ``k0``);
    ``peaks`` keeps the largest |f_B|, |m_B| seen so far across blocks (the glyphs' lengths are relative
    to them), updated in place. ``styles=False`` skips the static styles (colours, radii, labels) that a
    first block has already logged: building them costs more than the block's columns.
    """
    from vdcgraph.viz.shapes import display

    model = result.model
    L = frames.total_length
    times = _time_columns(rr, np, frames.t, frames.k + k0)
    ys: list[Any] = []
    radius = rr.Radius.ui_points(2.0)
    thin = rr.Radius.ui_points(1.0)
    tag = f"deflection ×{scale:g}" if scale != 1 else "true scale"
    if styles:
        stream.log("/robot", rr.AnyValues(robot=model.name, deflection_scale=scale, shapes_from=frames.source),
                   static=True)
    for s in model.subsystems:
        values = _params_values(s.params)
        if values and styles:
            stream.log(f"/robot/{s.name}", rr.AnyValues(type=s.type, **values), static=True)
    tip_of: dict[int, tuple[Any, Any]] = {}
    for lk in frames.links:
        X = lk.X
        ref = frames.reference(X)
        base = f"/robot/{lk.name}"
        # The actual base frame line (what the magnification is measured from), two points per frame.
        ends = np.array([X[0], X[-1]])
        Yf = frames.reference(ends)
        if styles:
            stream.log(f"{base}/frame", rr.LineStrips2D.from_fields(
                colors=[_GREY], radii=thin, labels=[], draw_order=1.0), static=True)
        stream.send_columns(f"{base}/frame", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=_strips(np, ends, Yf)))
        Ya = display(lk.actual, ref, scale)
        ys.append(Ya)
        what = "actual y(x)" if lk.actual_exact else "actual y(x) (cubic through the measured ends)"
        if styles:
            stream.log(f"{base}/actual", rr.LineStrips2D.from_fields(
                colors=[_BLUE], radii=radius, labels=[f"{lk.name}: {what}, {tag}"], show_labels=False,
                draw_order=3.0), static=True)
        stream.send_columns(f"{base}/actual", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=_strips(np, X, Ya)))
        if lk.required is not None:
            Yr = display(lk.required, ref, scale)
            ys.append(Yr)
            if styles:
                stream.log(f"{base}/required", rr.LineStrips2D.from_fields(
                    colors=[_ORANGE], radii=radius, labels=[f"{lk.name}: required y_r(x), {tag}"],
                    show_labels=False, draw_order=2.0), static=True)
            stream.send_columns(f"{base}/required", indexes=times,
                                columns=rr.LineStrips2D.columns(strips=_strips(np, X, Yr)))
        tip_of[lk.subsystem] = (X[-1], Ya[:, -1])
    # End effectors: actual tip marker at the tip of their link; the task's one gets the desired tip.
    task_ee = getattr(getattr(model, "task", None), "end_effector", None)
    for s in model.subsystems:
        if not s.type_info.carries_task or s.parent not in tip_of:
            continue
        xt, yt = tip_of[s.parent]
        P = np.stack([np.full(yt.size, xt), to_screen(yt)], axis=1).astype(np.float32)
        if styles:
            stream.log(f"/robot/{s.name}/actual", rr.Points2D.from_fields(
                colors=[_BLUE], radii=rr.Radius.ui_points(5.0), labels=[f"{s.name}"], draw_order=4.0),
                static=True)
        stream.send_columns(f"/robot/{s.name}/actual", indexes=times,
                            columns=rr.Points2D.columns(positions=P))
        if s.name == task_ee and frames.desired_tip is not None:
            xd, yd = frames.desired_tip
            ydd = display(yd[:, None], frames.reference(np.array([xd])), scale)[:, 0]
            ys.append(ydd[:, None])
            Pd = np.stack([np.full(ydd.size, xd), to_screen(ydd)], axis=1).astype(np.float32)
            if styles:
                stream.log(f"/robot/{s.name}/desired", rr.Points2D.from_fields(
                    colors=[_GREEN], radii=rr.Radius.ui_points(6.0), labels=["desired tip y_d"], draw_order=5.0),
                    static=True)
            stream.send_columns(f"/robot/{s.name}/desired", indexes=times,
                                columns=rr.Points2D.columns(positions=Pd))
    x_lo, x_hi = frames.x_range
    hx, hy = 0.04 * L, 0.05 * L
    _log_joints(rr, np, stream, frames, scale, times, L, ys, styles)
    _log_bodies(rr, np, stream, frames, scale, times, hy, ys, styles)
    # Bases: a box, the force as an arrow, the moment as an arc (left of the robot, or at its port when
    # the robot extends on both sides of it).
    for s in model.subsystems:
        if s.base_cut >= 0:  # the root: the base
            continue
        cx = -hx if x_lo >= -1e-12 else 0.0
        cy = frames.base_y
        C = np.stack([np.full(cy.size, cx), to_screen(cy)], axis=1).astype(np.float32)
        if styles:
            stream.log(f"/robot/{s.name}/body", rr.Boxes2D.from_fields(
                half_sizes=[[hx, hy]], colors=[_GREY], radii=thin, labels=[s.name], draw_order=0.5), static=True)
        stream.send_columns(f"/robot/{s.name}/body", indexes=times, columns=rr.Boxes2D.columns(centers=C))
        f = _series_at(np, result, "f_B", frames.k)
        if f is not None:
            fmax = _peak(np, f, peaks, "f_B")
            ell = 0.2 * L * (f / fmax if fmax > 0 else f * 0)
            V = np.stack([np.zeros(f.size), to_screen(ell)], axis=1).astype(np.float32)
            ys.append((cy + ell)[:, None])
            if styles:
                stream.log(f"/robot/{s.name}/force", rr.Arrows2D.from_fields(
                    colors=[_RED], radii=rr.Radius.ui_points(2.5), draw_order=6.0), static=True)
            stream.send_columns(f"/robot/{s.name}/force", indexes=times, columns=rr.Arrows2D.columns(
                origins=C, vectors=V, labels=[f"f_B = {_fmt(v)} N" for v in f]))
        m = _series_at(np, result, "m_B", frames.k)
        if m is not None:
            mmax = _peak(np, m, peaks, "m_B")
            sweep = 1.5 * math.pi * (m / mmax if mmax > 0 else m * 0)  # counter-clockwise for m > 0
            r = 1.6 * hy
            u = np.linspace(0.0, 1.0, 24)
            ang = 0.5 * math.pi + sweep[:, None] * u[None, :]
            arc = np.empty((m.size, u.size, 2), dtype=np.float32)
            arc[:, :, 0] = cx + r * np.cos(ang)
            arc[:, :, 1] = to_screen(cy[:, None] + r * np.sin(ang))
            if styles:
                stream.log(f"/robot/{s.name}/moment", rr.LineStrips2D.from_fields(
                    colors=[_PURPLE], radii=rr.Radius.ui_points(2.5), draw_order=6.0), static=True)
            stream.send_columns(f"/robot/{s.name}/moment", indexes=times, columns=rr.LineStrips2D.columns(
                strips=arc, labels=[f"m_B = {_fmt(v)} N m" for v in m]))
            head = arc[:, -1, :] - arc[:, -2, :]
            norm = np.linalg.norm(head, axis=1, keepdims=True)
            head = np.where(norm > 0, head / np.where(norm > 0, norm, 1) * 0.25 * r, 0).astype(np.float32)
            if styles:
                stream.log(f"/robot/{s.name}/moment_head", rr.Arrows2D.from_fields(
                    colors=[_PURPLE], radii=rr.Radius.ui_points(2.5), draw_order=6.0), static=True)
            stream.send_columns(f"/robot/{s.name}/moment_head", indexes=times, columns=rr.Arrows2D.columns(
                origins=arc[:, -1, :] - head, vectors=head))
    # A scale bar: a round true length, drawn magnified, at the right of the robot.
    bar = _nice_length(0.08 * L / scale)
    xb = x_hi + 0.12 * L
    if styles:
        stream.log("/robot/scale_bar", rr.LineStrips2D(
            [[[xb, 0.0], [xb, to_screen(scale * bar)]]], colors=[(0, 0, 0)], radii=rr.Radius.ui_points(2.0),
            labels=[f"{_length_text(bar)} lateral (drawn ×{scale:g}); x at true scale"]), static=True)
    # Bounds in screen coordinates, with margins (a block after the first needs none: the view is set).
    if not styles:
        return []
    lo = min([float(np.nanmin(a, initial=np.inf, where=np.isfinite(a))) for a in map(np.asarray, ys)] + [0.0, -0.1 * L])
    hi = max([float(np.nanmax(a, initial=-np.inf, where=np.isfinite(a))) for a in map(np.asarray, ys)]
             + [scale * bar, 0.1 * L])
    pad = 0.15 * (hi - lo) + 0.05 * L
    return [min(x_lo, 0.0) - 2.5 * hx, x_hi + 0.3 * L, to_screen(hi + pad), to_screen(lo - pad)]


def _point_columns(np: Any, x: Any, y: Any) -> Any:
    """(m, 2) float32 screen positions of one point per frame (x fixed or per frame, y already displayed)."""
    return np.stack([np.broadcast_to(np.asarray(x, dtype=float), np.shape(y)), to_screen(y)],
                    axis=1).astype(np.float32)


def _log_joints(rr: Any, np: Any, stream: Any, frames: Any, scale: float, times: Any, L: float,
                ys: list[Any], styles: bool = True) -> None:
    """Each revolute joint: ``/robot/<joint>/marker`` (a point at its displaced position, labelled with
    its angle q at every frame) and ``/robot/<joint>/angle`` (short tangents of its B and T sides: the
    kink between them is the relative angle, drawn ×scale like everything measured from the base frame).
    """
    from vdcgraph.viz.shapes import display

    ell = 0.06 * L
    slope0 = frames.base_slope
    for j in frames.joints:
        ref = frames.reference(np.array([j.x]))[:, 0]
        yj = display(j.w, ref, scale)
        ys.append(yj[:, None])
        P = _point_columns(np, j.x, yj)
        q = j.q
        kind = "locked joint" if j.locked else "joint"
        if styles:
            stream.log(f"/robot/{j.name}/marker", rr.Points2D.from_fields(
                colors=[_BROWN], radii=rr.Radius.ui_points(4.5), show_labels=True, draw_order=4.5), static=True)
        stream.send_columns(f"/robot/{j.name}/marker", indexes=times, columns=rr.Points2D.columns(
            positions=P, labels=[f"{j.name}: q = {_fmt(v)} rad" for v in q]))
        strips = np.empty((yj.size, 3, 2), dtype=np.float32)
        d = float(j.direction)
        for n, (theta, sign) in enumerate(((j.theta_B, -1.0), (None, 0.0), (j.theta_T, 1.0))):
            if theta is None:
                strips[:, n, 0], strips[:, n, 1] = j.x, to_screen(yj)
                continue
            sd = slope0 + scale * (theta - slope0)  # displayed slope
            norm = np.sqrt(1.0 + sd * sd)
            strips[:, n, 0] = j.x + sign * d * ell / norm
            strips[:, n, 1] = to_screen(yj + sign * d * ell * sd / norm)
        if styles:
            stream.log(f"/robot/{j.name}/angle", rr.LineStrips2D.from_fields(
                colors=[_BROWN], radii=rr.Radius.ui_points(1.5), labels=[f"{kind} {j.name} (angle ×{scale:g})"],
                show_labels=False, draw_order=4.4), static=True)
        stream.send_columns(f"/robot/{j.name}/angle", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=strips))


def _log_bodies(rr: Any, np: Any, stream: Any, frames: Any, scale: float, times: Any, hy: float,
                ys: list[Any], styles: bool = True) -> None:
    """Each rigid body: ``/robot/<body>/body`` (a box over its extent, centred on its displaced centre
    line; boxes cannot turn) and ``/robot/<body>/axis`` (its centre line from end to end, turned by its
    rotation theta_B, drawn ×scale)."""
    from vdcgraph.viz.shapes import display

    for b in frames.bodies:
        X = np.array([b.xB + b.lo, b.x_center, b.xB + b.hi])
        Y = display(b.at(X), frames.reference(X), scale)  # (m, 3)
        ys.append(Y)
        C = _point_columns(np, b.x_center, Y[:, 1])
        half = [max(0.5 * (b.hi - b.lo), 0.5 * hy), 0.6 * hy]
        if styles:
            stream.log(f"/robot/{b.name}/body", rr.Boxes2D.from_fields(
                half_sizes=[half], colors=[_PURPLE], radii=rr.Radius.ui_points(1.5), show_labels=False,
                draw_order=2.5), static=True)
        stream.send_columns(f"/robot/{b.name}/body", indexes=times, columns=rr.Boxes2D.columns(
            centers=C, labels=[f"{b.name}: w = {_fmt(w)} m, theta = {_fmt(t)} rad"
                               for w, t in zip(b.w, b.theta)]))
        if styles:
            stream.log(f"/robot/{b.name}/axis", rr.LineStrips2D.from_fields(
                colors=[_PURPLE], radii=rr.Radius.ui_points(2.0), labels=[f"{b.name} (rotation ×{scale:g})"],
                show_labels=False, draw_order=2.6), static=True)
        stream.send_columns(f"/robot/{b.name}/axis", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=_strips(np, X[[0, 2]], Y[:, [0, 2]])))


def _nice_length(v: float) -> float:
    from vdcgraph.viz.shapes import nice_floor

    return nice_floor(v) if v > 0 and math.isfinite(v) else 1.0


def _length_text(v: float) -> str:
    if v >= 1:
        return f"{v:g} m"
    if v >= 1e-3:
        return f"{v * 1e3:g} mm"
    return f"{v * 1e6:g} µm"


def _peak(np: Any, a: Any, peaks: dict[str, float] | None, name: str) -> float:
    """Largest finite |a| (0 for none), at least ``peaks[name]``, which it then becomes."""
    finite = np.abs(a[np.isfinite(a)]) if a.size else a
    v = max(float(finite.max()) if finite.size else 0.0, (peaks or {}).get(name, 0.0))
    if peaks is not None:
        peaks[name] = v
    return v


def _series_at(np: Any, result: Any, name: str, k: Any) -> Any:
    a = result.series.get(name)
    return None if a is None else np.asarray(a, dtype=float)[k]


def _series_groups(model: Any, frames: Any, names: list[str]) -> list[tuple[str, list[str]]]:
    """{plot title: series names}: the main plots, then the tabs (each name in the first that takes it).

    With several links the tip plots take the end-effector link's ``yl``/``ypl``, the base motion the
    link on the base's ``y0``/``yp0`` (when it is one); every other link end goes to "Link ends".
    """
    subs = {s.name: s for s in model.subsystems}
    task_ee = getattr(getattr(model, "task", None), "end_effector", None)
    tip_link = root_link = None
    if task_ee in subs and subs[task_ee].parent >= 0:
        tip_link = model.subsystems[subs[task_ee].parent].name
    for s in model.subsystems:
        if s.type_info.behaviour.beam and s.parent >= 0 and model.subsystems[s.parent].base_cut < 0:
            root_link = s.name
    groups: list[tuple[str, list[str]]] = []
    used: set[str] = set()

    def owner(nm: str) -> str | None:
        return nm.rsplit(".", 1)[0] if "." in nm else None

    def takes(title: str, short: str, nm: str) -> bool:
        own = owner(nm)
        if own is None:
            return True
        tab = subs[own].type_info.behaviour.plot_tab if own in subs else None  # where its type's signals go
        if title.startswith("Tip "):
            return own == tip_link
        if title == "Base motion":
            return own == root_link
        if title.startswith("Joint"):
            return tab == "Joint"
        if title in ("Rigid bodies", "Link ends"):
            return tab == title
        return True

    for title, shorts in _PLOTS + _JOINT_PLOTS + _TABS:
        group = [nm for nm in names if nm not in used and "power" not in nm.lower()
                 and nm.rsplit(".", 1)[-1] in shorts and takes(title, nm.rsplit(".", 1)[-1], nm)]
        if group:
            groups.append((title, group))
            used.update(group)
    power = [nm for nm in names if nm not in used and "power" in nm.lower()]
    if power:
        groups.append(("Cut power flows [W]", power))
        used.update(power)
    other = [nm for nm in names if nm not in used]
    if other:
        groups.append(("Other", other))
    return groups


def _log_series(rr: Any, np: Any, stream: Any, result: Any, frames: Any = None, *, k0: int = 0,
                styles: bool = True) -> dict[str, list[str]]:
    """Every series at every step (one ``send_columns`` each); returns {plot title: [entity paths]}.

    ``result`` may be a block of a run starting at step ``k0``; ``styles=False``: no static styles."""
    n = int(np.asarray(result.t).size)
    times = _time_columns(rr, np, result.t, np.arange(k0, k0 + n, dtype=np.int64))
    names = list(result.series)
    owners = list(dict.fromkeys(nm.rsplit(".", 1)[0] for nm in names if "." in nm))
    paths: dict[str, str] = {}
    for name, values in result.series.items():
        path = _series_path(name)
        short = name.rsplit(".", 1)[-1]
        prefix = name.rsplit(".", 1)[0] + ": " if "." in name else ""
        label = prefix + _LABELS.get(short, name)
        if prefix:  # several subsystems share a plot: one colour each
            color = _PALETTE[owners.index(name.rsplit(".", 1)[0]) % len(_PALETTE)]
        else:
            color = _COLORS.get(short, _GREY)
        if styles:
            stream.log(path, rr.SeriesLines(names=[label], colors=[color], widths=[1.5]), static=True)
        stream.send_columns(path, indexes=times,
                            columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))
        paths[name] = path
    return {title: [paths[nm] for nm in group] for title, group in _series_groups(result.model, frames, names)}


def _log_static(rr: Any, stream: Any, result: Any, frames: Any, scale: float, rate_hz: float) -> None:
    model = result.model
    source = getattr(model, "source_text", "") or ""
    md = rr.MediaType.MARKDOWN
    stream.log("/model/source", rr.TextDocument(f"````yaml\n{source}\n````", media_type=md), static=True)
    stream.log("/model/parameters", rr.TextDocument(_parameters_md(model), media_type=md), static=True)
    summary = getattr(result, "summary", {}) or {}
    lines = [
        f"# {model.name}",
        "",
        (f"**Deflection scale ×{scale:g}**: in the robot view, lateral deviations from the actual base "
         f"frame (grey lines: through the base port's displacement w_B with its slope theta_B) are drawn "
         f"{scale:g} times larger; the base position, the base slope and all lengths along x are at "
         f"true scale. Everything else measured from that frame is magnified alike: bending, joint "
         f"angles (a kink of {scale:g} × q), rigid-body displacements and rotations, the required "
         f"fields. The desired tip is magnified about the same frame, so its gap to the actual tip is "
         f"{scale:g} × the tip error. Up is +y; the robot is laid out along x from its graph (base at "
         f"0, links along their orientation, rigid bodies over their tip offsets)."),
        "",
        f"- shapes: {frames.k.size} frames at about {rate_hz:g} Hz of simulated time, from {frames.source}",
        ("- blue: actual field y(x) (plant); orange: required field y_r(x) (controller); green: desired tip;"
         " red arrow: base force f_B; purple arc: base moment m_B (lengths relative to their peaks,"
         " values in the labels); brown points: joints (label: true angle q); purple boxes and lines:"
         " rigid bodies at their B motion"),
        "- scalars: every step, under /series",
    ]
    for note in frames.notes:
        lines.append(f"- note: {note}")
    if summary:
        lines += ["", "## Summary", ""]
        for key, v in summary.items():
            lines.append(f"- `{key}`: {v}")
    stream.log("/model/notes", rr.TextDocument("\n".join(lines), media_type=md), static=True)
    props = {k: v for k, v in summary.items() if isinstance(v, (int, float, str)) and not isinstance(v, bool)}
    props["deflection_scale"] = scale
    stream.send_property("vdcgraph", rr.AnyValues(**props))


def _blueprint(model: Any, scale: float, bounds: list[float], plots: dict[str, list[str]]) -> Any:
    import rerun.blueprint as rrb

    tag = f"deflection ×{scale:g}" if scale != 1 else "true scale"
    robot = rrb.Spatial2DView(
        name=f"{model.name}: shapes ({tag})", origin="/", contents=["+ /robot/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=bounds[0:2], y_range=sorted(bounds[2:4])),
    )
    docs = rrb.Tabs(
        rrb.TextDocumentView(name="Notes", origin="/model/notes"),
        rrb.TextDocumentView(name="Parameters", origin="/model/parameters"),
        rrb.TextDocumentView(name="Robot YAML", origin="/model/source"),
    )
    main_titles = [t for t, _ in _PLOTS + _JOINT_PLOTS if t in plots]
    rest = [t for t in plots if t not in main_titles]

    def view(title: str) -> Any:
        return rrb.TimeSeriesView(name=title, origin="/series", contents=["+ " + p for p in plots[title]],
                                  plot_legend=rrb.PlotLegend(visible=True))

    right = [view(t) for t in main_titles]
    if rest:
        right.append(rrb.Tabs(*[view(t) for t in rest]))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(robot, docs, row_shares=[3, 1]),
            rrb.Vertical(*right),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


# ------------------------------------------------------------------------------------------- streams


class RerunSession:
    """The ``finish`` callable of :func:`open_stream`: flushes the stream and closes its sinks.

    With a served web viewer, ``finish()`` prints nothing new but blocks until Ctrl-C (KeyboardInterrupt),
    then stops the server; ``finish(wait=False)`` stops it at once.

    Attributes
    ----------
    stream : rerun.RecordingStream
    web_url, grpc_url : str or None
        Of the served viewer (``serve=True``).
    process : subprocess.Popen or None
        The ``rerun`` server process (``serve=True``).
    """

    def __init__(self, stream: Any, process: subprocess.Popen | None = None, web_url: str | None = None,
                 grpc_url: str | None = None, log_file: Any = None, out: Any = None):
        self.stream = stream
        self.process = process
        self.web_url = web_url
        self.grpc_url = grpc_url
        self._log_file = log_file
        self._out = out
        self.closed = False

    def __call__(self, wait: bool = True) -> None:
        try:
            self._flush()
            if self.process is not None and wait:
                try:  # (the print inside: a Ctrl-C right after the line is seen ends serving like any other)
                    print(f"Serving the recording at {self.web_url} until Ctrl-C", file=self._out or sys.stdout,
                          flush=True)
                    while self.process.poll() is None:
                        time.sleep(0.2)
                except KeyboardInterrupt:
                    pass
        finally:
            self.close()

    def _flush(self) -> None:
        try:
            self.stream.flush(timeout_sec=FLUSH_TIMEOUT)
        except RuntimeError as exc:
            raise RerunError(f"rerun: the recording could not be delivered: {exc}") from exc

    def close(self) -> None:
        """Disconnect the stream and stop the server (idempotent; never raises for delivery)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.stream.disconnect()
        finally:
            if self.process is not None and self.process.poll() is None:
                self.process.terminate()
                try:
                    self.process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self.process.kill()
                    self.process.wait(timeout=5)
            if self._log_file is not None:
                self._log_file.close()


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _pick_port(preferred: int | None) -> int:
    if preferred and _port_free(preferred):
        return preferred
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rerun_cli() -> str:
    try:
        import rerun_cli

        exe = os.path.join(os.path.dirname(rerun_cli.__file__), "rerun" + (".exe" if os.name == "nt" else ""))
        if os.path.exists(exe):
            return exe
    except ImportError:
        pass
    exe = shutil.which("rerun")
    if exe is None:
        raise RerunError("the rerun viewer binary was not found (pip install rerun-sdk)")
    return exe


def _wait_listening(ports: list[int], proc: subprocess.Popen, timeout: float, log_path: str) -> None:
    deadline = time.monotonic() + timeout
    pending = list(ports)
    while pending:
        if proc.poll() is not None:
            with open(log_path, errors="replace") as fh:
                tail = fh.read()[-2000:]
            raise RerunError(f"the rerun server exited with status {proc.returncode}:\n{tail}")
        port = pending[0]
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.2):
                pending.pop(0)
                continue
        except OSError:
            pass
        if time.monotonic() > deadline:
            raise RerunError(f"the rerun server did not listen on 127.0.0.1:{port} within {timeout:g} s")
        time.sleep(0.05)


def _server_preexec() -> None:  # pragma: no cover - runs in the child between fork and exec
    import signal

    os.setsid()
    if sys.platform.startswith("linux"):
        import contextlib
        import ctypes

        with contextlib.suppress(OSError, AttributeError):  # PR_SET_PDEATHSIG = 1: SIGTERM when vdcgraph dies
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)


def serve_local(*, grpc_port: int | None = 9876, web_port: int | None = 9090,
                timeout: float = 20.0) -> tuple[subprocess.Popen, str, str, Any]:
    """Start ``rerun --serve-web`` bound to 127.0.0.1 only; returns (process, grpc_url, web_url, log file).

    The SDK's own ``serve_web_viewer`` binds 0.0.0.0 and cannot be told otherwise, hence the viewer
    binary with ``--bind 127.0.0.1``. A busy preferred port is replaced by a free one.
    """
    g = _pick_port(grpc_port)
    w = _pick_port(web_port)
    while w == g:
        w = _pick_port(None)
    log = tempfile.NamedTemporaryFile(
        "w+", prefix="vdcgraph-rerun-", suffix=".log", delete=True)
    cmd = [_rerun_cli(), "--serve-web", "--bind", "127.0.0.1", "--port", str(g), "--web-viewer-port", str(w)]
    # The server gets a session of its own: a terminal's Ctrl-C (SIGINT to the whole foreground group)
    # reaches only us, and we stop the server after the stream has disconnected from it, so that no
    # "transport error" lines are printed; on Linux it also dies with us if we are killed (no orphan).
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                            preexec_fn=_server_preexec if os.name == "posix" else None)
    try:
        _wait_listening([g, w], proc, timeout, log.name)
    except BaseException:
        proc.kill()
        proc.wait()
        log.close()
        raise
    grpc_url = f"rerun+http://127.0.0.1:{g}/proxy"
    web_url = f"http://127.0.0.1:{w}/?url={quote(grpc_url, safe='')}"
    return proc, grpc_url, web_url, log


def open_stream(*, save: str | None = None, spawn: bool = False, serve: bool = False,
                connect: str | None = None, name: str = "vdcgraph",
                serve_ports: tuple[int | None, int | None] = (9876, 9090),
                out: Any = None) -> tuple[Any, Callable[..., None]]:
    """A ``rerun.RecordingStream`` with the sinks of the command-line modes, and its ``finish``.

    Parameters
    ----------
    save : str, optional
        Write an ``.rrd`` recording to this path.
    spawn : bool
        Start the native viewer (or reuse the one listening on 9876) and stream to it.
    serve : bool
        Serve the web viewer and a gRPC stream on 127.0.0.1 only; ``finish()`` prints the URL and keeps
        serving until Ctrl-C.
    connect : str, optional
        Stream to a running viewer or server at this gRPC URL (``rerun+http://HOST:PORT/proxy``).
    name : str
        Recording name (the robot's name).
    serve_ports : (grpc, web)
        Preferred ports for ``serve`` (None or busy: a free one).
    out : file, optional
        Where ``finish`` prints the URL (default stdout).

    Several modes can be combined. Returns ``(stream, finish)``; ``finish`` is a :class:`RerunSession`.
    """
    import rerun as rr

    if not (save or spawn or serve or connect):
        raise ValueError("open_stream needs at least one of save, spawn, serve, connect")
    stream = rr.RecordingStream(APPLICATION_ID, make_default=False, make_thread_default=False)
    sinks: list[Any] = []
    proc = web_url = grpc_url = log = None
    if save:
        sinks.append(rr.sinks.FileSink(str(save)))
    if connect:
        sinks.append(rr.sinks.GrpcSink(connect))
    if spawn:
        port = 9876
        rr.spawn(port=port, connect=False, recording=stream)
        sinks.append(rr.sinks.GrpcSink(f"rerun+http://127.0.0.1:{port}/proxy"))
    if serve:
        proc, grpc_url, web_url, log = serve_local(grpc_port=serve_ports[0], web_port=serve_ports[1])
        sinks.append(rr.sinks.GrpcSink(grpc_url))
        print(f"Rerun web viewer: {web_url}", file=out or sys.stdout, flush=True)
    try:
        stream.set_sinks(*sinks)
        stream.send_recording_name(name)
    except BaseException:
        if proc is not None:
            proc.kill()
            proc.wait()
        raise
    return stream, RerunSession(stream, proc, web_url, grpc_url, log, out)


# ------------------------------------------------------------------------------------------- modes
# (the command line's --rerun* flags are declared in vdcgraph.cli; these take their values)


def open_live(name: str, *, save: str | None = None, spawn: bool = False, serve: bool = False,
              connect: str | None = None, rate_hz: float = DEFAULT_RATE_HZ,
              deflection_scale: float | None = None, flows: bool | None = None,
              out: Any = None) -> tuple[Any, RerunSession]:
    """A :class:`~vdcgraph.viz.rerun_live.LiveLogger` streaming to the sinks of :func:`open_stream`, and the
    session, for ``simulate(..., rerun=logger)``; call the session after the run (``finish``), or
    ``session.close()`` when the run is abandoned."""
    from vdcgraph.viz.rerun_live import LiveLogger

    stream, finish = open_stream(save=save, spawn=spawn, serve=serve, connect=connect, name=name, out=out)
    try:
        live = LiveLogger(stream, rate_hz=rate_hz, deflection_scale=deflection_scale, flows=flows)
    except BaseException:
        finish.close()
        raise
    return live, finish


def log_finished(result: Any, *, save: str | None = None, spawn: bool = False, serve: bool = False,
                 connect: str | None = None, rate_hz: float = DEFAULT_RATE_HZ,
                 deflection_scale: float | None = None, out: Any = None) -> None:
    """Log a finished run to the sinks of :func:`open_stream` and deliver it (:func:`log_run`, then ``finish``).

    Blocks until Ctrl-C with ``serve``. Raises :class:`RerunError` (a RuntimeError, one-line message) when a
    viewer or server cannot be reached within :data:`FLUSH_TIMEOUT`.
    """
    stream, finish = open_stream(save=save, spawn=spawn, serve=serve, connect=connect, name=result.model.name,
                                 out=out)
    try:
        log_run(result, stream, rate_hz=rate_hz, deflection_scale=deflection_scale)
    except BaseException:
        finish.close()
        raise
    finish()
