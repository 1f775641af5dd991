"""Beam shapes of a finished run, ready for drawing (numpy only: no viewer is imported here).

A run keeps decimated snapshots of the plant state ``x`` and the controller state ``s``
(``simulate(..., snapshot_every=K)``). From them :func:`robot_frames` rebuilds, at the chosen rate,

* the **actual** field y(x) of every flexible link, from the plant's own field operator (exact, the
  same numbers the plant integrates),
* the **required** field y_r(x) of every link, from the controller (the graph solver's
  ``required_fields``),
* the global motion (w, theta) of every port (``plant.port_operator``): where the joints are and what
  angle they make, where the rigid bodies are and how they are turned,

all in robot coordinates (x along the undeformed robot, y lateral, metres).

**Layout.** The undeformed robot is laid out along the global x by walking the graph from the base
(:func:`layout`): the base's port is at x = 0; a flexible link occupies ``[x0, x0 + o * length]``
(``o`` its orientation, so a link with ``orientation: -1`` is drawn towards -x); a rigid body's tip
ports are at ``x_B + offset``; joints and end effectors have no length. The deflections are small (the
plant is a planar small-motion model), so a point of the robot is drawn at ``(x_undeformed, w_global)``;
a link's local lateral displacement is its global one, its local abscissa ``x`` is at ``x0 + o * x``.

**Deflection scale.** Deflections of millimetres on a metre-long link are invisible at true scale, so
drawings magnify them: the *display* of a lateral value ``y`` at abscissa ``X`` is::

    y_disp = r(X) + scale * (y - r(X)),      r(X) = w_B + theta_B X     (the actual base frame)

with ``(w_B, theta_B)`` the global motion of the base's port (for a single link on a base: its y(0)
and y'(0)). The rigid placement of the whole robot as the base carries it is shown at true scale;
everything measured from that frame -- elastic bending, joint rotations (a joint angle q is drawn as a
kink of slope ``scale * q``), rigid-body displacements, the required fields' offsets, the tip error --
is multiplied by ``scale``. The map is one affine map of the whole picture, so what is connected in the
robot stays connected in the drawing. :func:`undo_display` inverts it. Lengths along x are never scaled.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DEFAULT_POINTS",
    "BodyShapes",
    "Frames",
    "JointShapes",
    "LinkShapes",
    "auto_deflection_scale",
    "display",
    "layout",
    "nice_floor",
    "robot_frames",
    "undo_display",
]

DEFAULT_POINTS = 101
"""Points along a link where the actual field is drawn when the controller gives no nodes."""


@dataclass
class LinkShapes:
    """The shapes of one flexible link at the frame times.

    Attributes
    ----------
    name : str
        Subsystem name (entity ``/robot/<name>``).
    subsystem : int
        Index in ``model.subsystems``.
    x0 : float
        Global abscissa of the link's base on the undeformed robot [m].
    length : float
        Link length [m].
    x : ndarray, shape (n,)
        Local abscissae of the drawn points, 0..length [m].
    actual : ndarray, shape (m, n)
        Actual field y(x) at each frame [m] (lateral: the same in the local and the global frame).
    required : ndarray, shape (m, n) or None
        Required field y_r(x) at each frame [m] (None when the controller has none for this link).
    actual_exact : bool
        True when ``actual`` comes from the plant's field operator; False for the cubic through the
        measured end values (no snapshots were kept).
    orientation : int
        +1 or -1: the link's local x along or against the global x.
    """

    name: str
    subsystem: int
    x0: float
    length: float
    x: NDArray[np.float64]
    actual: NDArray[np.float64]
    required: NDArray[np.float64] | None
    actual_exact: bool
    orientation: int = 1

    @property
    def X(self) -> NDArray[np.float64]:
        """Global abscissae of the drawn points on the undeformed robot, ``x0 + orientation * x`` [m]."""
        return self.x0 + self.orientation * self.x


@dataclass
class JointShapes:
    """A revolute joint at the frame times.

    Attributes
    ----------
    name : str
    subsystem : int
    x : float
        Global abscissa on the undeformed robot [m].
    direction : int
        +1 or -1: the way the robot continues below the joint (the orientation of the next link).
    w : ndarray, shape (m,)
        Global lateral displacement of the joint [m].
    theta_B, theta_T : ndarray, shape (m,)
        Global slopes of its B and T ports [rad].
    locked : bool
    """

    name: str
    subsystem: int
    x: float
    direction: int
    w: NDArray[np.float64]
    theta_B: NDArray[np.float64]
    theta_T: NDArray[np.float64]
    locked: bool = False

    @property
    def q(self) -> NDArray[np.float64]:
        """Joint angle q = theta_T - theta_B [rad]."""
        return self.theta_T - self.theta_B


@dataclass
class BodyShapes:
    """A rigid body at the frame times.

    Attributes
    ----------
    name : str
    subsystem : int
    xB : float
        Global abscissa of its B port on the undeformed robot [m].
    lo, hi : float
        Its drawn extent along x relative to B [m] (the tip offsets, B itself and ``length``).
    w, theta : ndarray, shape (m,)
        Global motion of B [m, rad]; a point at offset s from B is at ``w + s * theta``.
    """

    name: str
    subsystem: int
    xB: float
    lo: float
    hi: float
    w: NDArray[np.float64]
    theta: NDArray[np.float64]

    @property
    def x_center(self) -> float:
        return self.xB + 0.5 * (self.lo + self.hi)

    def at(self, X: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Lateral position of the body's points at global abscissae ``X``, shape (m, len(X))."""
        s = np.atleast_1d(np.asarray(X, dtype=float)) - self.xB
        return self.w[:, None] + self.theta[:, None] * s[None, :]


@dataclass
class Frames:
    """Everything drawn in the robot view, at the frame steps ``k``.

    Attributes
    ----------
    k : ndarray of int, shape (m,)
        Step indices of the frames.
    t : ndarray, shape (m,)
        Their times [s].
    base_y, base_slope : ndarray, shape (m,)
        Actual global displacement [m] and slope [rad] of the base's port: the frame the display
        magnifies from (for one link on a base, its y(0) and y'(0)).
    links : list of LinkShapes
    source : str
        ``"snapshots"`` or ``"series"`` (no snapshots: cubic through the measured ends, no required field).
    notes : list of str
        Human-readable remarks (what could not be drawn and why).
    desired_tip : (x_tip, y_d) or None
        Global abscissa of the task's end effector [m] and the desired tip position y_d at each frame [m].
    joints, bodies : list of JointShapes, BodyShapes
    port_x : dict
        ``(subsystem index, port) -> x`` of the undeformed layout [m] (:func:`layout`).
    """

    k: NDArray[np.int64]
    t: NDArray[np.float64]
    base_y: NDArray[np.float64]
    base_slope: NDArray[np.float64]
    links: list[LinkShapes]
    source: str
    notes: list[str] = field(default_factory=list)
    desired_tip: tuple[float, NDArray[np.float64]] | None = None
    joints: list[JointShapes] = field(default_factory=list)
    bodies: list[BodyShapes] = field(default_factory=list)
    port_x: dict[tuple[int, str], float] = field(default_factory=dict)

    @property
    def x_range(self) -> tuple[float, float]:
        """Smallest and largest abscissa of the undeformed robot (the base at 0 included) [m]."""
        xs = [0.0] + list(self.port_x.values())
        for lk in self.links:
            xs += [lk.x0, lk.x0 + lk.orientation * lk.length]
        for b in self.bodies:
            xs += [b.xB + b.lo, b.xB + b.hi]
        return min(xs), max(xs)

    @property
    def total_length(self) -> float:
        """Extent of the undeformed robot along x [m] (1 when it has none)."""
        lo, hi = self.x_range
        return hi - lo if hi > lo else 1.0

    def reference(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """The base-frame line r(X) = w_B + theta_B X at every frame, shape (m, len(X))."""
        return self.base_y[:, None] + self.base_slope[:, None] * np.asarray(X, dtype=float)[None, :]

    def max_deflection(self) -> float:
        """Largest |y - r| over all frames: links (actual and required), joints, bodies, desired tip [m]."""
        worst = 0.0

        def see(d: NDArray[np.float64]) -> None:
            nonlocal worst
            d = np.abs(d)
            finite = d[np.isfinite(d)]
            if finite.size:
                worst = max(worst, float(finite.max()))

        for lk in self.links:
            r = self.reference(lk.X)
            for y in (lk.actual, lk.required):
                if y is not None and y.size:
                    see(y - r)
        for j in self.joints:
            see(j.w - self.reference(np.array([j.x]))[:, 0])
        for b in self.bodies:
            X = np.array([b.xB + b.lo, b.xB + b.hi])
            see(b.at(X) - self.reference(X))
        if self.desired_tip is not None:
            xt, yd = self.desired_tip
            see(yd - self.reference(np.array([xt]))[:, 0])
        return worst


def nice_floor(v: float) -> float:
    """The largest of 1, 2, 5 times a power of ten not above ``v`` (v > 0)."""
    e = math.floor(math.log10(v))
    for m in (5.0, 2.0, 1.0):
        c = m * 10.0**e
        if c <= v * (1 + 1e-12):
            return c
    return 10.0**e


def auto_deflection_scale(frames: Frames, fraction: float = 0.1) -> float:
    """A round factor (1, 2, 5 x 10^k, at least 1) making the largest deflection about ``fraction`` of the
    robot length (never more)."""
    d = frames.max_deflection()
    L = frames.total_length
    if not (d > 1e-12 * L) or not math.isfinite(d):
        return 1.0
    return max(1.0, nice_floor(fraction * L / d))


def display(y: NDArray[np.float64], ref: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """Magnified lateral value: ``ref + scale * (y - ref)``."""
    return ref + scale * (y - ref)


def undo_display(y_disp: NDArray[np.float64], ref: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """The true lateral value of a displayed one: ``ref + (y_disp - ref) / scale``."""
    return ref + (y_disp - ref) / scale


def _pick(k_all: NDArray[np.int64], want_every: int) -> NDArray[np.int64]:
    """Indices into ``k_all`` (sorted step numbers) spaced about ``want_every`` steps apart."""
    if k_all.size <= 1:
        return np.arange(k_all.size)
    spacing = int(np.median(np.diff(k_all)))
    stride = max(1, round(want_every / max(spacing, 1)))
    return np.arange(0, k_all.size, stride)


# ------------------------------------------------------------------------------------------- layout


def _orientation(sub: Any) -> int:
    return int(getattr(sub.params, "orientation", 1) or 1)


def layout(model: Any) -> dict[tuple[int, str], float]:
    """Global abscissa of every port of the undeformed robot: ``{(subsystem index, port): x}`` [m].

    The walk from the base (``model.base_to_tip``): the base's ports are at 0; a subsystem's base port is
    where the port it is cut to is; a tip port lies its type's ``behaviour.tip_offset`` further (a flexible
    link's ``o * length``, a rigid body's offset; 0 for joints and end effectors).
    """
    X: dict[tuple[int, str], float] = {}
    for idx in model.base_to_tip:
        sub = model.subsystems[int(idx)]
        if sub.base_cut < 0:
            for port in sub.tip_ports:
                X[(sub.index, port)] = 0.0
            continue
        cut = model.cuts[sub.base_cut]
        xb = X[(cut.upstream, cut.upstream_port)]
        X[(sub.index, sub.base_port)] = xb
        for port in sub.tip_ports:
            X[(sub.index, port)] = xb + float(sub.type_info.behaviour.tip_offset(sub.params, port))
    return X


def _children(model: Any, i: int) -> list[int]:
    return [s.index for s in model.subsystems if s.parent == i]


def _direction_below(model: Any, i: int) -> int:
    """Orientation of the first flexible link below subsystem ``i`` (+1 when there is none)."""
    todo = _children(model, i)
    while todo:
        c = model.subsystems[todo.pop(0)]
        if c.type_info.behaviour.beam:
            return _orientation(c)
        todo += _children(model, c.index)
    return 1


def _root_base(model: Any) -> Any:
    for s in model.subsystems:
        if s.base_cut < 0:
            return s
    return model.subsystems[0]


# ------------------------------------------------------------------------------------------- controller


def _takes_ref(fn: Any) -> bool:
    import inspect

    try:
        return len(inspect.signature(fn).parameters) >= 2
    except (TypeError, ValueError):
        return False


def _controller_fields(controller: Any, S: NDArray[np.float64] | None, model: Any, notes: list[str],
                       t: NDArray[np.float64] | None = None) -> dict[int, tuple[NDArray, NDArray]]:
    """Required fields by subsystem index: ``{i: (x_local_nodes, y_r (m, n))}``, each link's local frame.

    Uses ``controller.required_fields_many(S, R) -> {link name: (x_local, y_r (m, n))}`` (the graph solver,
    every link and frame at once) or else ``controller.required_fields(s, ref) -> {link name: (x_local,
    y_r)}`` frame by frame. ``ref`` is the row of ``controller.reference(t)`` of each frame (the series controllers'
    feed-forward). A controller that stores no field (``NotImplementedError``) gets a note instead.
    """
    if controller is None or S is None or S.size == 0:
        return {}
    R = None
    if t is not None and hasattr(controller, "reference"):
        R = controller.reference(np.asarray(t, dtype=float))
    try:
        many = getattr(controller, "required_fields_many", None)
        if many is not None:  # every frame at once (the graph solver)
            return {model.subsystem(key).index if isinstance(key, str) else int(key): (np.asarray(x, dtype=float), Y)
                    for key, (x, Y) in many(S, R).items()}
        if hasattr(controller, "required_fields"):
            fn = controller.required_fields
            rows = [fn(s, r) for s, r in zip(S, R)] if R is not None and _takes_ref(fn) else [fn(s) for s in S]
            out: dict[int, tuple[NDArray, NDArray]] = {}
            for key in rows[0]:
                i = model.subsystem(key).index if isinstance(key, str) else int(key)
                first = rows[0][key]
                if isinstance(first, tuple):
                    x = np.asarray(first[0], dtype=float)
                    Y = np.array([r[key][1] for r in rows], dtype=float)
                else:
                    Y = np.array([r[key] for r in rows], dtype=float)
                    x = np.linspace(0.0, float(model.subsystems[i].params.length), Y.shape[1])
                out[i] = (x, Y)
            return out
    except NotImplementedError as exc:
        notes.append(f"no required shape: {exc}")
        return {}
    if getattr(controller, "n_state", 0):
        notes.append("the controller exposes no required field: only the actual shapes are drawn")
    return {}


# ------------------------------------------------------------------------------------------- port motion


def _ports_from_plant(plant: Any, keys: Any, q: NDArray[np.float64]) -> dict[tuple[int, str], NDArray]:
    """Global (w, theta) of every port at every frame, shape (2, m), from the modal coordinates."""
    out = {}
    for key in keys:
        try:
            op = plant.port_operator(*key)
        except KeyError:
            continue
        out[key] = op @ q
    return out


def _series_for(result: Any, quantity: str, sub: Any) -> NDArray[np.float64] | None:
    """The measured series of one subsystem's quantity, named as the plant names it (graph.signals)."""
    from vdcgraph.graph.signals import sensor_index, sensor_names

    i = sensor_index(result.model).get((sub.index, quantity))
    return None if i is None else result.series.get(sensor_names(result.model)[i])


def _ports_from_series(result: Any, model: Any, k: NDArray[np.int64]) -> dict[tuple[int, str], NDArray]:
    """Global (w, theta) of every port that the measured signals determine, shape (2, m) each.

    Each type says how its ports move given its own signals (``behaviour.ports_from_signals``: a link's
    B and T from its y(0), y'(0), y(l), y'(l); a rigid body from its w, theta; a joint's T is its B turned
    by its q); the base's port is the base port of the first thing hanging on it that knows its own.
    """
    def signals_of(sub: Any) -> Any:
        def signal(quantity: str) -> NDArray[np.float64] | None:
            a = _series_for(result, quantity, sub)
            return None if a is None else np.asarray(a, dtype=float)[k]
        return signal

    def ports_of(sub: Any, base: NDArray | None) -> tuple[NDArray | None, dict[str, NDArray]]:
        return sub.type_info.behaviour.ports_from_signals(sub, base, signals_of(sub))

    out: dict[tuple[int, str], NDArray] = {}
    for idx in model.base_to_tip:
        sub = model.subsystems[int(idx)]
        if sub.base_cut < 0:
            for c in _children(model, sub.index):
                b = ports_of(model.subsystems[c], None)[0]
                if b is not None:
                    for port in sub.tip_ports:
                        out[(sub.index, port)] = b
                    break
            continue
        cut = model.cuts[sub.base_cut]
        up = out.get((cut.upstream, cut.upstream_port))
        own, tips = ports_of(sub, up)
        b = up if own is None else own
        if b is None:
            continue
        out[(sub.index, sub.base_port)] = b
        for port, motion in tips.items():
            out[(sub.index, port)] = motion
    return out


class _DrawKit:
    """What a type's ``behaviour.draw`` adds shapes with (joints and bodies; beams come from the meshes)."""

    def __init__(self, model: Any, px: dict, ports: dict, notes: list[str]) -> None:
        self.model, self.px, self.ports, self.notes = model, px, ports, notes
        self.joints: list[JointShapes] = []
        self.bodies: list[BodyShapes] = []

    def joint(self, sub: Any, *, locked: bool) -> None:
        """A hinge drawn at its B, turned by the slope jump from its B to its first tip port."""
        B, T = self.ports.get((sub.index, sub.base_port)), self.ports.get((sub.index, sub.tip_ports[0]))
        if B is None or T is None:
            self.notes.append(f"joint {sub.name}: its angle is not known from the run; not drawn")
            return
        self.joints.append(JointShapes(sub.name, sub.index, self.px[(sub.index, sub.base_port)],
                                       _direction_below(self.model, sub.index), B[0].copy(), B[1].copy(),
                                       T[1].copy(), locked))

    def body(self, sub: Any, lo: float, hi: float) -> None:
        """A rigid body drawn from ``lo`` to ``hi`` [m] about its B, moving with B."""
        B = self.ports.get((sub.index, sub.base_port))
        if B is None:
            self.notes.append(f"rigid body {sub.name}: its motion is not known from the run; not drawn")
            return
        self.bodies.append(BodyShapes(sub.name, sub.index, self.px[(sub.index, sub.base_port)], lo, hi,
                                      B[0].copy(), B[1].copy()))


def _joints_bodies(model: Any, px: dict, ports: dict, notes: list[str]
                   ) -> tuple[list[JointShapes], list[BodyShapes]]:
    kit = _DrawKit(model, px, ports, notes)
    for sub in model.subsystems:
        sub.type_info.behaviour.draw(sub, kit)
    return kit.joints, kit.bodies


def _base_frame(model: Any, ports: dict, m: int, notes: list[str]) -> tuple[NDArray, NDArray]:
    base = _root_base(model)
    for port in base.tip_ports:
        if (base.index, port) in ports:
            wb, thb = ports[(base.index, port)]
            return np.array(wb, dtype=float), np.array(thb, dtype=float)
    notes.append("the base's motion is not known from the run: magnified about y = 0")
    return np.zeros(m), np.zeros(m)


# ------------------------------------------------------------------------------------------- frames


def robot_frames(result: Any, rate_hz: float = 60.0) -> Frames:
    """The shapes of every flexible link, joint and rigid body of a run at about ``rate_hz`` of simulated
    time.

    From ``result.snapshots`` when the run kept them (exact actual fields and port motions, required
    fields); otherwise from the measured signals in ``result.series`` (each link's actual field drawn as
    the cubic Hermite curve through y(0), y'(0), y(l), y'(l); joints and bodies from their sensors; no
    required field), with a note and a warning saying so.
    """
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0 (got {rate_hz})")
    model = result.model
    dt = float(model.simulation.dt)
    every = max(1, round(1.0 / (rate_hz * dt)))
    px = layout(model)
    plant = result.plant
    snaps = result.snapshots or {}
    notes: list[str] = []
    n_t = int(np.asarray(result.t).size)
    if plant is not None and len(snaps.get("k", ())) > 0:
        k_all = np.asarray(snaps["k"], dtype=np.int64)
        keep = k_all < n_t
        sel = _pick(k_all[keep], every)
        k = k_all[keep][sel]
        Xs = np.asarray(snaps["x"])[keep][sel]
        Ss = np.asarray(snaps["s"])[keep][sel] if "s" in snaps and len(snaps["s"]) else None
        q = Xs[:, : plant.n_modes].T  # (n_modes, m)
        req = _controller_fields(result.controller, Ss, model, notes, np.asarray(result.t)[k])
        links = []
        for li, mesh in enumerate(plant.assembly.links):
            sub = model.subsystems[mesh.subsystem]
            if mesh.subsystem in req:
                x, Yr = req[mesh.subsystem]
            else:
                x, Yr = np.linspace(0.0, float(mesh.length), DEFAULT_POINTS), None
            Ya = (plant.field_operator(li, x) @ q).T
            links.append(LinkShapes(sub.name, sub.index, px.get((sub.index, sub.base_port), 0.0),
                                    float(mesh.length), x, Ya, Yr, True, int(mesh.orientation)))
        ports = _ports_from_plant(plant, px.keys(), q)
        source = "snapshots"
        if spacing_note := _spacing_note(k, every):
            notes.append(spacing_note)
    else:
        # No snapshots: the cubic through the measured end values, at the rate, no required field.
        k = np.arange(0, n_t, every, dtype=np.int64)
        from vdcgraph.fem.hermite import hermite_basis

        links = []
        for sub in model.subsystems:
            if not sub.type_info.behaviour.beam:
                continue
            ends = [_series_for(result, n, sub) for n in sub.type_info.behaviour.sensors(sub.params)]
            if any(e is None for e in ends):
                continue
            L = float(sub.params.length)
            x = np.linspace(0.0, L, DEFAULT_POINTS)
            E = np.stack([np.asarray(e)[k] for e in ends])  # (4, m), local frame
            Ya = (hermite_basis(x, L) @ E).T
            links.append(LinkShapes(sub.name, sub.index, px.get((sub.index, sub.base_port), 0.0), L, x, Ya,
                                    None, False, _orientation(sub)))
        ports = _ports_from_series(result, model, k)
        source = "series"
        msg = ("the run kept no snapshots (simulate(..., snapshot_every=K)): the actual shapes are the cubic "
               "curves through the measured end values y(0), y'(0), y(l), y'(l) and the required shapes are "
               "not drawn")
        notes.append(msg)
        warnings.warn(msg, stacklevel=2)
    y0, yp0 = _base_frame(model, ports, k.size, notes)
    joints, bodies = _joints_bodies(model, px, ports, notes)
    frames = Frames(k, np.asarray(result.t)[k], y0, yp0, links, source, notes, joints=joints, bodies=bodies,
                    port_x=px)
    frames.desired_tip = _desired_tip(result, model, frames)
    return frames


def _desired_tip(result: Any, model: Any, frames: Frames) -> tuple[float, NDArray[np.float64]] | None:
    """(abscissa, y_d at the frames) of the task's end effector, when the run has ``y_d``."""
    name = getattr(getattr(model, "task", None), "end_effector", None)
    if name is None or "y_d" not in result.series:
        return None
    try:
        ee = model.subsystem(name)
    except KeyError:
        return None
    x = frames.port_x.get((ee.index, ee.base_port))
    if x is None:
        for lk in frames.links:
            if lk.subsystem == ee.parent:
                x = float(lk.X[-1])
    if x is None:
        return None
    return float(x), np.asarray(result.series["y_d"], dtype=float)[frames.k]


def _spacing_note(k: NDArray[np.int64], every: int) -> str:
    if k.size > 1:
        got = int(np.median(np.diff(k)))
        if got > 2 * every:
            return (f"shapes every {got} steps: the run kept snapshots more sparsely than the requested "
                    f"rate (every {every} steps)")
    return ""
