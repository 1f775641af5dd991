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

__all__ = ["LargeMotionDrawing", "blueprint", "choose_scale", "log_large_motion_run", "log_notes",
           "snapshot_rows"]

_POINTS = 41


class LargeMotionDrawing:
    """The large-motion robot view, prepared once per run and logged block by block.

    A whole run (:func:`log_large_motion_run`) is one block; a live run
    (:class:`vdcgraph.viz.rerun_live.LiveLogger`) logs one block per fraction of a second, so the same
    entities fill as the run goes.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The compiled robot.
    plant : vdcgraph.plant.large_motion.LargeMotionPlant
        The plant whose states the snapshots are (it knows the links' shapes in the plane).
    scale : float
        Magnification of each link's bending about its chord (1: true scale).
    """

    def __init__(self, model: Any, plant: Any, scale: float) -> None:
        import numpy as np

        if not (scale > 0 and math.isfinite(scale)):
            raise ValueError(f"deflection_scale must be a positive number (got {scale})")
        self.model, self.plant, self.scale = model, plant, float(scale)
        self.tag = f"bending ×{scale:g} about each link's chord" if scale != 1 else "true scale"
        self.reach = float(sum(plant.link_lengths)) or 1.0
        self._links = [(i, name, np.linspace(0.0, length, _POINTS), np.array([0.0, length]))
                       for i, (name, length) in enumerate(zip(plant.link_names, plant.link_lengths))]
        links_by_sub = {name: i for i, name in enumerate(plant.link_names)}
        # What each subsystem draws (decided once, not per block): (kind, subsystem, link index or offsets).
        self._marks: list[tuple[str, Any, Any]] = []
        for s in model.subsystems:
            kind = _DRAWN_AS.get(s.type)
            if kind == "joint":
                up = model.subsystems[s.parent].name if s.parent is not None and s.parent >= 0 else None
                if up in links_by_sub:
                    self._marks.append((kind, s, links_by_sub[up]))
            elif kind == "body":
                offs = [0.0, *(float(s.params.offset(p)) for p in s.tip_ports)]
                self._marks.append((kind, s, (min(offs), max(offs))))
            elif kind is not None:
                self._marks.append((kind, s, None))

    def screen(self, P: Any) -> Any:
        """Plane coordinates to the viewer's (float32, up is +y on screen)."""
        import numpy as np

        from vdcgraph.viz import rerun_log as rl

        Q = np.asarray(P, dtype=np.float32).copy()
        Q[..., 1] = rl.to_screen(Q[..., 1])
        return Q

    def log_block(self, rr: Any, stream: Any, k: Any, t: Any, X: Any, series: dict[str, Any], *, k0: int = 0,
                  styles: bool = True) -> list[Any]:
        """Log the robot at snapshot steps ``k`` (times ``t`` [s], plant states ``X``, one row each).

        ``series`` holds the run's signals from step ``k0`` on (row ``k - k0`` is step ``k``); ``styles``
        logs the entities' static styles (the first block only). Returns the plane points drawn (for the
        view's bounds)."""
        import numpy as np

        from vdcgraph.viz import rerun_log as rl

        plant, scale, screen = self.plant, self.scale, self.screen
        times = rl._time_columns(rr, np, t, k)
        rows = np.asarray(k, dtype=np.int64) - k0
        thin = rr.Radius.ui_points(1.0)
        drawn: list[Any] = []
        for li, name, pts, ends in self._links:
            shapes = np.stack([plant.link_shape(x, li, pts, scale, about="chord") for x in X])
            frame = np.stack([plant.link_shape(x, li, ends, 0.0) for x in X])
            drawn.append(shapes.reshape(-1, 2))
            if styles:
                stream.log(f"/robot/{name}/shape", rr.LineStrips2D.from_fields(
                    colors=[rl._BLUE], radii=rr.Radius.ui_points(2.0), draw_order=3.0), static=True)
                stream.log(f"/robot/{name}/frame", rr.LineStrips2D.from_fields(
                    colors=[rl._GREY], radii=thin, draw_order=1.0), static=True)
            stream.send_columns(f"/robot/{name}/shape", indexes=times,
                                columns=rr.LineStrips2D.columns(strips=screen(shapes)))
            stream.send_columns(f"/robot/{name}/frame", indexes=times,
                                columns=rr.LineStrips2D.columns(strips=screen(frame)))

        def point(entity: str, xs: Any, ys: Any, labels: list[str], color: Any) -> None:
            if styles:
                stream.log(entity, rr.Points2D.from_fields(colors=[color], radii=rr.Radius.ui_points(5.0),
                                                           draw_order=4.0), static=True)
            stream.send_columns(entity, indexes=times,
                                columns=rr.Points2D.columns(positions=screen(np.stack([xs, ys], axis=1)),
                                                            labels=labels))

        def signal(s: Any, c: str) -> Any:
            return np.asarray(series[f"{s.name}.{c}"])[rows]

        for kind, s, arg in self._marks:
            if kind == "joint" and f"{s.name}.q" in series:
                length = np.array([plant.link_lengths[arg]])
                ends = np.stack([plant.link_shape(x, arg, length, 1.0)[0] for x in X])
                point(f"/robot/{s.name}/marker", ends[:, 0], ends[:, 1],
                      [f"q = {v:.4g} rad" for v in signal(s, "q")], rl._BROWN)
            elif kind == "body" and f"{s.name}.x" in series:
                bx, by, th = (signal(s, c) for c in ("x", "y", "theta"))
                lo, hi = arg
                c, sn = np.cos(th), np.sin(th)
                strips = np.stack([np.stack([bx + c * lo, by + sn * lo], axis=1),
                                   np.stack([bx + c * hi, by + sn * hi], axis=1)], axis=1)
                drawn.append(strips.reshape(-1, 2))
                if styles:
                    stream.log(f"/robot/{s.name}/axis", rr.LineStrips2D.from_fields(
                        colors=[rl._PURPLE], radii=rr.Radius.ui_points(4.0), draw_order=2.0), static=True)
                stream.send_columns(f"/robot/{s.name}/axis", indexes=times,
                                    columns=rr.LineStrips2D.columns(strips=screen(strips)))
            elif kind == "base" and f"{s.name}.x" in series:
                bx, by, ph = (signal(s, c) for c in ("x", "y", "phi"))
                point(f"/robot/{s.name}/marker", bx, by, [f"phi = {v:.4g} rad" for v in ph], rl._GREY)
            elif kind == "tip" and f"{s.name}.x" in series:
                tx, ty, ta = (signal(s, c) for c in ("x", "y", "angle"))
                point(f"/robot/{s.name}/actual", tx, ty,
                      [f"({a:.4g}, {b:.4g}) m, {c:.4g} rad" for a, b, c in zip(tx, ty, ta)], rl._GREEN)
                drawn.append(np.stack([tx, ty], axis=1))
        return drawn

    def log_paths(self, rr: Any, stream: Any, series: dict[str, Any]) -> list[Any]:
        """Each end effector's whole path (static), from a run's full series; returns the points."""
        import numpy as np

        from vdcgraph.viz import rerun_log as rl

        out = []
        for kind, s, _ in self._marks:
            if kind == "tip" and f"{s.name}.x" in series:
                P = np.stack([np.asarray(series[f"{s.name}.x"]), np.asarray(series[f"{s.name}.y"])], axis=1)
                stream.log(f"/robot/{s.name}/path", rr.LineStrips2D([self.screen(P)], colors=[rl._GREEN],
                                                                    radii=rr.Radius.ui_points(1.0),
                                                                    draw_order=0.5), static=True)
                out.append(P)
        return out

    def bounds(self, points: list[Any] | None = None, centre: tuple[float, float] = (0.0, 0.0)) -> list[float]:
        """Initial view bounds [x0, x1, y0, y1] in screen coordinates: the points drawn (padded by a tenth
        of the reach), or, for a live run whose motion is not known yet, the reach around ``centre``."""
        import numpy as np

        from vdcgraph.viz import rerun_log as rl

        pad = 0.1 * self.reach
        if points:
            P = np.concatenate(points)
        else:
            r = self.reach
            P = np.array([[centre[0] - r, centre[1] - r], [centre[0] + r, centre[1] + r]])
        xs, ys = P[:, 0], rl.to_screen(P[:, 1])
        return [float(xs.min()) - pad, float(xs.max()) + pad, float(ys.min()) - pad, float(ys.max()) + pad]


_DRAWN_AS = {"revolute_joint": "joint", "rigid_body": "body", "base": "base", "end_effector": "tip"}
"""How the large-motion view draws each subsystem type (flexible links are drawn from the plant's links)."""


def choose_scale(series: dict[str, Any], reach: float, fraction: float = 0.05) -> float:
    """A round factor (at least 1) making the largest tip deflection about ``fraction`` of the reach [m]."""
    import numpy as np

    from vdcgraph.viz.shapes import nice_floor

    w = max((float(np.abs(v).max()) for name, v in series.items()
             if name.split(".")[-1] == "yl" and np.asarray(v).size), default=0.0)
    if not w > 0:
        return 1.0
    return max(1.0, nice_floor(fraction * reach / w))


def snapshot_rows(snapshot_k: Any, n_t: int, every: int) -> Any:
    """Positions of the snapshots to draw: those inside the run, thinned to about one per ``every`` steps."""
    import numpy as np

    k_all = np.asarray(snapshot_k, dtype=np.int64)
    keep = np.flatnonzero(k_all < n_t)
    stride = int(np.median(np.diff(k_all))) if k_all.size > 1 else 1
    return keep[::max(1, round(every / max(1, stride)))]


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
        Shapes per second of simulated time [Hz].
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
    reach = float(sum(plant.link_lengths)) or 1.0
    scale = float(deflection_scale) if deflection_scale else choose_scale(result.series, reach)
    drawing = LargeMotionDrawing(model, plant, scale)
    dt = float(model.simulation.dt)
    sel = snapshot_rows(snaps["k"], int(np.asarray(result.t).size), max(1, round(1.0 / (rate_hz * dt))))
    k = np.asarray(snaps["k"], dtype=np.int64)[sel]
    stream.log("/robot", rr.AnyValues(robot=model.name, deflection_scale=scale, shapes_from="snapshots",
                                      plant_model="large_motion"), static=True)
    drawn = drawing.log_block(rr, stream, k, np.asarray(result.t)[k], np.asarray(snaps["x"])[sel], result.series)
    drawn += drawing.log_paths(rr, stream, result.series)
    plots = rl._log_series(rr, np, stream, result)
    log_notes(rr, stream, result, scale, k.size, rate_hz)
    stream.send_blueprint(blueprint(model, drawing.tag, drawing.bounds(drawn), plots), make_active=True,
                          make_default=True)


def blueprint(model: Any, tag: str, bounds: list[float], plots: dict[str, list[str]]) -> Any:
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


def log_notes(rr: Any, stream: Any, result: Any, scale: float, n_frames: int, rate_hz: float) -> None:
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
