"""The names and order of the measured signals and of the actuator inputs of a robot.

Both the plant (which produces the measurements and takes the inputs) and the controller (which reads
the one and writes the other) follow this order; neither imports the other, both import this module.
Everything is deterministic from the compiled :class:`~vdcgraph.graph.model.Model`.

Sensors, in this order:

1. every ``flexible_link`` in ``model.base_to_tip`` order: ``<link>.y0, <link>.yp0, <link>.yl, <link>.ypl``
   (y(0) [m], y'(0) [rad], y(l) [m], y'(l) [rad], in the link's *local* frame: its own x, orientation
   applied, so y' is d/dx_local);
2. every unlocked ``revolute_joint`` in ``base_to_tip`` order: ``<joint>.q`` [rad] (hinge angle: the slope
   of the joint's T minus the slope of its B, global frame);
3. every ``rigid_body`` in ``base_to_tip`` order: ``<body>.w`` [m], ``<body>.theta`` [rad] (lateral
   displacement and rotation of its port B, global frame).

Exception kept for backward compatibility: a robot with exactly one flexible link and no joints or rigid
bodies uses the bare names ``y0, yp0, yl, ypl``.

With ``plant: {model: large_motion}`` the plant measures instead
(:func:`large_motion_sensor_signals`): the link signals above in each link's *body* frame (its tangent frame
at the base, so y(0) = y'(0) = 0 by construction and y(l), y'(l) are the tip deflection and slope);
``<joint>.q, <joint>.qd`` [rad, rad/s]; the base's pose and twist ``<base>.x, .y, .phi, .vx, .vy, .omega``
(position of its port [m] and angle [rad] in the fixed frame, velocity [m/s] in the base frame, angular
rate [rad/s]); the same six for every rigid body at its port B (``theta`` for the angle); and the pose of
every end effector ``<ee>.x, .y, .angle`` (tip position [m] and tangent angle [rad], fixed frame).

Inputs, in this order:

1. the base: ``free`` -> ``f_B`` [N], ``m_B`` [N m]; ``pivot`` -> ``m_B``; ``clamped`` -> none
   (generalized forces on the global displacement and slope of the base's port T);
2. every unlocked ``revolute_joint`` in ``base_to_tip`` order: ``<joint>.tau`` [N m] (motor torque, the
   generalized force on its q: equal and opposite moments on the two sides);
3. every actuated ``rigid_body`` in ``base_to_tip`` order: ``<body>.f`` [N], ``<body>.m`` [N m] (force and
   moment applied at its port B, global frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["LINK_SENSORS", "Signal", "input_names", "input_signals", "large_motion_sensor_signals",
           "sensor_index", "sensor_names", "sensor_signals"]

LINK_SENSORS = ("y0", "yp0", "yl", "ypl")
"""Per-link measured quantities, in order: y(0), y'(0), y(l), y'(l) (local frame)."""

_UNITS = {"y0": "m", "yp0": "rad", "yl": "m", "ypl": "rad", "q": "rad", "w": "m", "theta": "rad",
          "f_B": "N", "m_B": "N m", "tau": "N m", "f": "N", "m": "N m", "qd": "rad/s", "x": "m", "y": "m",
          "phi": "rad", "vx": "m/s", "vy": "m/s", "omega": "rad/s", "angle": "rad"}
_POSE_TWIST = ("x", "y", "phi", "vx", "vy", "omega")
_BODY_POSE_TWIST = ("x", "y", "theta", "vx", "vy", "omega")
_TIP_POSE = ("x", "y", "angle")


@dataclass(frozen=True)
class Signal:
    """One measured signal or actuator input.

    Attributes
    ----------
    name : str
        ``"<subsystem>.<quantity>"`` (or the bare quantity, see the module notes).
    subsystem : int
        Index of the subsystem in ``model.subsystems``.
    quantity : str
        ``y0, yp0, yl, ypl`` (link), ``q`` (joint angle), ``w, theta`` (body B), ``f_B, m_B`` (base),
        ``tau`` (joint torque), ``f, m`` (body actuators).
    unit : str
    """

    name: str
    subsystem: int
    quantity: str
    unit: str


def _ordered(model: Any, type_name: str) -> list[Any]:
    return [model.subsystems[int(i)] for i in model.base_to_tip if model.subsystems[int(i)].type == type_name]


def _unlocked(sub: Any) -> bool:
    return not bool(getattr(sub.params, "locked", False))


def _link_signals(model: Any) -> tuple[list[Signal], list[Any], list[Any]]:
    """Every link's ``y0, yp0, yl, ypl`` (bare names for a lone link: the module notes' one exception), and
    the unlocked joints and the rigid bodies, in base-to-tip order."""
    links = _ordered(model, "flexible_link")
    joints = [j for j in _ordered(model, "revolute_joint") if _unlocked(j)]
    bodies = _ordered(model, "rigid_body")
    bare = len(links) == 1 and not joints and not bodies
    out = [Signal(q if bare else f"{s.name}.{q}", s.index, q, _UNITS[q]) for s in links for q in LINK_SENSORS]
    return out, joints, bodies


def sensor_signals(model: Any) -> tuple[Signal, ...]:
    """The measured signals of ``model``, in the plant's (and the controller's) order."""
    out, joints, bodies = _link_signals(model)
    for s in joints:
        out.append(Signal(f"{s.name}.q", s.index, "q", "rad"))
    for s in bodies:
        for q in ("w", "theta"):
            out.append(Signal(f"{s.name}.{q}", s.index, q, _UNITS[q]))
    return tuple(out)


def large_motion_sensor_signals(model: Any) -> tuple[Signal, ...]:
    """The measured signals of ``model`` under the large-motion plant, in order (see the module notes)."""
    out, joints, bodies = _link_signals(model)
    for s in joints:
        for q in ("q", "qd"):
            out.append(Signal(f"{s.name}.{q}", s.index, q, _UNITS[q]))
    root = model.subsystems[model.root]
    for q in _POSE_TWIST:
        out.append(Signal(f"{root.name}.{q}", root.index, q, _UNITS[q]))
    for s in bodies:
        for q in _BODY_POSE_TWIST:
            out.append(Signal(f"{s.name}.{q}", s.index, q, _UNITS[q]))
    for s in _ordered(model, "end_effector"):
        for q in _TIP_POSE:
            out.append(Signal(f"{s.name}.{q}", s.index, q, _UNITS[q]))
    return tuple(out)


def input_signals(model: Any) -> tuple[Signal, ...]:
    """The actuator inputs of ``model``, in the plant's (and the controller's) order."""
    out: list[Signal] = []
    root = model.subsystems[model.root]
    actuation = getattr(root.params, "actuation", "clamped") if root.type == "base" else "clamped"
    if actuation == "free":
        out.append(Signal("f_B", root.index, "f_B", "N"))
    if actuation in ("free", "pivot"):
        out.append(Signal("m_B", root.index, "m_B", "N m"))
    for s in _ordered(model, "revolute_joint"):
        if _unlocked(s):
            out.append(Signal(f"{s.name}.tau", s.index, "tau", "N m"))
    for s in _ordered(model, "rigid_body"):
        if s.params.actuated:
            out.append(Signal(f"{s.name}.f", s.index, "f", "N"))
            out.append(Signal(f"{s.name}.m", s.index, "m", "N m"))
    return tuple(out)


def sensor_index(model: Any) -> dict[tuple[int, str], int]:
    """Position of every measured signal by ``(subsystem index, quantity)``: the one way to find a signal
    (the bare-name exception of the module notes is applied by :func:`sensor_signals` only)."""
    return {(s.subsystem, s.quantity): i for i, s in enumerate(sensor_signals(model))}


def sensor_names(model: Any) -> tuple[str, ...]:
    """Names of the measured signals, in order (see the module notes)."""
    return tuple(s.name for s in sensor_signals(model))


def input_names(model: Any) -> tuple[str, ...]:
    """Names of the actuator inputs, in order (see the module notes)."""
    return tuple(s.name for s in input_signals(model))
