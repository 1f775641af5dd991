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

Exception kept for backward compatibility: a robot whose only measured subsystem is one flexible link
(no unlocked joints, no rigid bodies) uses the bare names ``y0, yp0, yl, ypl``. This is the one place the
rule is written: the plant, the solver and the viewer find signals by ``(subsystem, quantity)``
(:func:`sensor_index`).

Each type says what it measures and takes, and the rank of its group
(:class:`~vdcgraph.subsystems.behaviour.Behaviour`: ``sensors``, ``large_motion_sensors``, ``inputs``,
``sensor_order``, ``input_order``); this module only orders and names them.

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

from vdcgraph.subsystems.flexible_link import LINK_SENSORS

__all__ = ["LINK_SENSORS", "Signal", "input_names", "input_signals", "large_motion_sensor_signals",
           "sensor_index", "sensor_names", "sensor_signals"]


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
        What its type measures or takes (``y0`` ... of a link, ``q``, ``tau`` of a joint, ``w, theta, f, m``
        of a body, ``f_B, m_B`` of the base): :meth:`~vdcgraph.subsystems.behaviour.Behaviour.sensors`.
    unit : str
    """

    name: str
    subsystem: int
    quantity: str
    unit: str


def _walk(model: Any, order: str, quantities: str) -> list[tuple[Any, Any, tuple[str, ...]]]:
    """``(subsystem, behaviour, quantities)`` of every subsystem that has some, grouped by the types' rank
    ``order`` then in ``base_to_tip`` order."""
    out = []
    for i in model.base_to_tip:
        sub = model.subsystems[int(i)]
        b = sub.type_info.behaviour
        qs = tuple(getattr(b, quantities)(sub.params))
        if qs:
            out.append((getattr(b, order), len(out), sub, b, qs))
    return [(sub, b, qs) for _, _, sub, b, qs in sorted(out, key=lambda r: (r[0], r[1]))]


def _bare(model: Any) -> int:
    """Index of the one subsystem whose signals go by bare names (a robot whose only measured subsystem is
    a single link: the module notes' exception), else -1."""
    measured = _walk(model, "sensor_order", "sensors")
    return measured[0][0].index if len(measured) == 1 and measured[0][1].beam else -1


def _signals(model: Any, quantities: str) -> tuple[Signal, ...]:
    bare = _bare(model)
    return tuple(Signal(q if sub.index == bare else f"{sub.name}.{q}", sub.index, q, b.units[q])
                 for sub, b, qs in _walk(model, "sensor_order", quantities) for q in qs)


def sensor_signals(model: Any) -> tuple[Signal, ...]:
    """The measured signals of ``model``, in the plant's (and the controller's) order."""
    return _signals(model, "sensors")


def large_motion_sensor_signals(model: Any) -> tuple[Signal, ...]:
    """The measured signals of ``model`` under the large-motion plant, in order (see the module notes)."""
    return _signals(model, "large_motion_sensors")


def input_signals(model: Any) -> tuple[Signal, ...]:
    """The actuator inputs of ``model``, in the plant's (and the controller's) order."""
    return tuple(Signal(q if b.bare_inputs else f"{sub.name}.{q}", sub.index, q, b.units[q])
                 for sub, b, qs in _walk(model, "input_order", "inputs") for q in qs)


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
