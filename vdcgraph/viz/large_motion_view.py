"""Rerun view of a large-motion run: the true geometry in the plane.

The rigid motion is drawn at true scale: every link's two ends, every joint, rigid body, base and tip are
where the plant puts them. Each link's bending is magnified in its own body frame: what is magnified is the
deviation of its deflection from the straight line through its two ends, w(x) - x/l w(l), so the ends stay
at their true places and the chain stays connected (see
:meth:`vdcgraph.plant.large_motion.LargeMotionPlant.link_shape`). The factor is in the view's title, on
``/robot`` and in the notes.

Entities (timelines ``sim_time`` and ``step``, as in :mod:`vdcgraph.viz.rerun_log`):

``/robot/<link>/shape``   LineStrips2D of each flexible link (from the plant's snapshots)
``/robot/<link>/frame``   its body frame's x axis (tangent at the base), a thin grey line of length l
``/robot/<joint>/marker`` Points2D at every unlocked joint, labelled with its angle q
``/robot/<body>/axis``    a rigid body's centre line over its tip offsets, turned by its angle
``/robot/<base>/marker``  the base's port
``/robot/<ee>/actual``    the tip (label: its pose) and ``/robot/<ee>/path`` its whole path (static)
``/series/...``           every signal at every step, as for the small-motion view
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["log_large_motion_run"]

_POINTS = 41


def _scale(result: Any, fraction: float = 0.05) -> float:
    """A round factor (at least 1) making the largest tip deflection about ``fraction`` of the robot reach."""
    import numpy as np

    from vdcgraph.viz.shapes import nice_floor

    plant = result.plant
    reach = sum(plant.link_lengths) or 1.0
    w = max((float(np.abs(v).max()) for name, v in result.series.items()
             if name.split(".")[-1] == "yl" and v.size), default=0.0)
    if not w > 0:
        return 1.0
    return max(1.0, nice_floor(fraction * reach / w))


def log_large_motion_run(result: Any, stream: Any, *, rate_hz: float = 60.0,
                         deflection_scale: float | None = None) -> None:
    """Log a large-motion run (with snapshots) into a ``rerun.RecordingStream``.

    Parameters
    ----------
    result : vdcgraph.simulation.SimulationResult
        A run of a ``plant: {model: large_motion}`` robot with snapshots
        (``simulate(..., snapshot_every=K)``: the shapes need the full plant state).
    stream : rerun.RecordingStream
    rate_hz : float
        Shapes per second of simulated time.
    deflection_scale : float, optional
        Magnification of the bending about each link's chord; default a round factor making the largest tip
        deflection about 5 % of the robot's reach.
    """
    import numpy as np
    import rerun as rr

    from vdcgraph.viz import rerun_log as rl

    model, plant = result.model, result.plant
    snaps = result.snapshots or {}
    if len(snaps.get("k", ())) == 0:
        raise ValueError("a large-motion run is drawn from the plant's snapshots: simulate it with "
                         "snapshot_every=K (the command line's --rerun options do)")
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0 (got {rate_hz})")
    scale = float(deflection_scale) if deflection_scale else _scale(result)
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"deflection_scale must be a positive number (got {deflection_scale})")
    dt = float(model.simulation.dt)
    every = max(1, round(1.0 / (rate_hz * dt)))
    k_all = np.asarray(snaps["k"], dtype=np.int64)
    n_t = int(np.asarray(result.t).size)
    keep = np.flatnonzero(k_all < n_t)
    step = max(1, round(every / max(1, int(np.median(np.diff(k_all))) if k_all.size > 1 else 1)))
    sel = keep[::step]
    k = k_all[sel]
    X = np.asarray(snaps["x"])[sel]
    t = np.asarray(result.t)[k]
    times = rl._time_columns(rr, np, t, k)
    tag = f"bending ×{scale:g} about each link's chord" if scale != 1 else "true scale"
    stream.log("/robot", rr.AnyValues(robot=model.name, deflection_scale=scale, shapes_from="snapshots",
                                      plant_model="large_motion"), static=True)

    def screen(P: Any) -> Any:
        Q = np.asarray(P, dtype=np.float32).copy()
        Q[..., 1] = rl.to_screen(Q[..., 1])
        return Q

    allpts: list[Any] = []
    thin = rr.Radius.ui_points(1.0)
    for li, (name, length) in enumerate(zip(plant.link_names, plant.link_lengths)):
        pts = np.linspace(0.0, length, _POINTS)
        shapes = np.stack([plant.link_shape(x, li, pts, scale, about="chord") for x in X])
        frame = np.stack([plant.link_shape(x, li, np.array([0.0, length]), 0.0) for x in X])
        allpts.append(shapes.reshape(-1, 2))
        stream.log(f"/robot/{name}/shape", rr.LineStrips2D.from_fields(colors=[rl._BLUE],
                                                                       radii=rr.Radius.ui_points(2.0),
                                                                       draw_order=3.0), static=True)
        stream.send_columns(f"/robot/{name}/shape", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=screen(shapes)))
        stream.log(f"/robot/{name}/frame", rr.LineStrips2D.from_fields(colors=[rl._GREY], radii=thin,
                                                                       draw_order=1.0), static=True)
        stream.send_columns(f"/robot/{name}/frame", indexes=times,
                            columns=rr.LineStrips2D.columns(strips=screen(frame)))

    def point(entity: str, xs: Any, ys: Any, labels: list[str], color: Any) -> None:
        P = screen(np.stack([xs, ys], axis=1))
        stream.log(entity, rr.Points2D.from_fields(colors=[color], radii=rr.Radius.ui_points(5.0),
                                                   draw_order=4.0), static=True)
        stream.send_columns(entity, indexes=times, columns=rr.Points2D.columns(positions=P, labels=labels))

    series = result.series
    links_by_sub = {name: i for i, name in enumerate(plant.link_names)}
    for s in model.subsystems:
        if s.type == "revolute_joint" and f"{s.name}.q" in series:
            up = model.subsystems[s.parent].name
            if up not in links_by_sub:
                continue
            li = links_by_sub[up]
            ends = np.stack([plant.link_shape(x, li, np.array([plant.link_lengths[li]]), 1.0)[0] for x in X])
            q = np.asarray(series[f"{s.name}.q"])[k]
            point(f"/robot/{s.name}/marker", ends[:, 0], ends[:, 1], [f"q = {v:.4g} rad" for v in q], rl._BROWN)
        elif s.type == "rigid_body" and f"{s.name}.x" in series:
            bx, by, th = (np.asarray(series[f"{s.name}.{c}"])[k] for c in ("x", "y", "theta"))
            offs = [0.0, *(float(s.params.offset(p)) for p in s.tip_ports)]
            lo, hi = min(offs), max(offs)
            c, sn = np.cos(th), np.sin(th)
            strips = np.stack([np.stack([bx + c * lo, by + sn * lo], axis=1),
                               np.stack([bx + c * hi, by + sn * hi], axis=1)], axis=1)
            allpts.append(strips.reshape(-1, 2))
            stream.log(f"/robot/{s.name}/axis", rr.LineStrips2D.from_fields(
                colors=[rl._PURPLE], radii=rr.Radius.ui_points(4.0), draw_order=2.0), static=True)
            stream.send_columns(f"/robot/{s.name}/axis", indexes=times,
                                columns=rr.LineStrips2D.columns(strips=screen(strips)))
        elif s.type == "base" and f"{s.name}.x" in series:
            bx, by, ph = (np.asarray(series[f"{s.name}.{c}"])[k] for c in ("x", "y", "phi"))
            point(f"/robot/{s.name}/marker", bx, by, [f"phi = {v:.4g} rad" for v in ph], rl._GREY)
        elif s.type == "end_effector" and f"{s.name}.x" in series:
            tx, ty, ta = (np.asarray(series[f"{s.name}.{c}"]) for c in ("x", "y", "angle"))
            point(f"/robot/{s.name}/actual", tx[k], ty[k],
                  [f"({a:.4g}, {b:.4g}) m, {c:.4g} rad" for a, b, c in zip(tx[k], ty[k], ta[k])], rl._GREEN)
            path = screen(np.stack([tx, ty], axis=1))
            stream.log(f"/robot/{s.name}/path", rr.LineStrips2D([path], colors=[rl._GREEN], radii=thin,
                                                                draw_order=0.5), static=True)
            allpts.append(np.stack([tx, ty], axis=1))
    plots = rl._log_series(rr, np, stream, result)
    _log_notes(rr, stream, result, scale, k.size, rate_hz)
    P = np.concatenate(allpts) if allpts else np.zeros((1, 2))
    reach = sum(plant.link_lengths) or 1.0
    pad = 0.1 * reach
    xs, ys = P[:, 0], rl.to_screen(P[:, 1])
    bounds = [float(xs.min()) - pad, float(xs.max()) + pad, float(ys.min()) - pad, float(ys.max()) + pad]
    stream.send_blueprint(_blueprint(model, tag, bounds, plots), make_active=True, make_default=True)


def _blueprint(model: Any, tag: str, bounds: list[float], plots: dict[str, list[str]]) -> Any:
    """The small-motion layout with the robot view titled for the large-motion drawing."""
    import rerun.blueprint as rrb

    robot = rrb.Spatial2DView(name=f"{model.name}: true geometry ({tag})", origin="/", contents=["+ /robot/**"],
                              visual_bounds=rrb.VisualBounds2D(x_range=bounds[0:2], y_range=sorted(bounds[2:4])))
    docs = rrb.Tabs(rrb.TextDocumentView(name="Notes", origin="/model/notes"),
                    rrb.TextDocumentView(name="Parameters", origin="/model/parameters"),
                    rrb.TextDocumentView(name="Robot YAML", origin="/model/source"))

    def view(title: str) -> Any:
        return rrb.TimeSeriesView(name=title, origin="/series", contents=["+ " + p for p in plots[title]],
                                  plot_legend=rrb.PlotLegend(visible=True))

    titles = list(plots)
    right = [view(t) for t in titles[:4]]
    if titles[4:]:
        right.append(rrb.Tabs(*[view(t) for t in titles[4:]]))
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(robot, docs, row_shares=[3, 1]), rrb.Vertical(*right),
                                        column_shares=[3, 2]),
                         rrb.TimePanel(timeline="sim_time"), rrb.SelectionPanel(state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"))


def _log_notes(rr: Any, stream: Any, result: Any, scale: float, n_frames: int, rate_hz: float) -> None:
    from vdcgraph.viz import rerun_log as rl

    model = result.model
    md = rr.MediaType.MARKDOWN
    stream.log("/model/source", rr.TextDocument(f"````yaml\n{model.source_text or ''}\n````", media_type=md),
               static=True)
    stream.log("/model/parameters", rr.TextDocument(rl._parameters_md(model), media_type=md), static=True)
    lines = [
        f"# {model.name} (large motion)",
        "",
        (f"**True geometry, bending ×{scale:g}**: the base, every joint, rigid body and tip, and both ends of "
         f"every link are drawn where they are. Each link's bending, the deviation of its deflection from the "
         f"straight line through its two ends (in its body frame), is drawn {scale:g} times larger. Grey: "
         f"each link's body frame x axis (tangent at its base); the true tip deflection is the gap between "
         f"its end and the link's tip, at true scale. Green: the tip and its path. Up is +y."),
        "",
        f"- shapes: {n_frames} frames at about {rate_hz:g} Hz of simulated time, from the plant's snapshots",
        "- scalars: every step, under /series",
    ]
    summary = getattr(result, "summary", {}) or {}
    if summary:
        lines += ["", "## Summary", ""] + [f"- `{key}`: {v}" for key, v in summary.items()]
    stream.log("/model/notes", rr.TextDocument("\n".join(lines), media_type=md), static=True)
    props = {key: v for key, v in summary.items() if isinstance(v, (int, float, str)) and not isinstance(v, bool)}
    props["deflection_scale"] = scale
    stream.send_property("vdcgraph", rr.AnyValues(**props))
