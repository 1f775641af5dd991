"""Subsystem types a robot graph is built from, and their registry.

Each type lives in its own module, which declares its parameters (a frozen dataclass whose fields carry
their spec, see :func:`vdcgraph.description.schema.param`), its ports, where it may stand in the tree and
its behaviour (signals, plant contribution, VDC law element, solver limits, drawing: the protocol
:class:`~vdcgraph.subsystems.behaviour.Behaviour`), as a :class:`SubsystemType` named ``TYPE``. Registering
it is one line at the bottom of this file::

    register(revolute_joint.TYPE)

The loader, the graph builder, the signals, the plant assembly, the solver, the limits, the viewer and
``describe`` read everything they need from the type: adding a type never touches them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

from vdcgraph.description.schema import Spec
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["SUBSYSTEM_TYPES", "Behaviour", "Port", "SubsystemType", "register", "subsystem_type", "unregister"]


@dataclass(frozen=True)
class Port:
    """A named port of a subsystem.

    Parameters
    ----------
    name : str
        ``"B"`` for the base port, ``"T"`` (or ``"T1"``, ``"T2"`` ...) for tip ports.
    dim : int
        Size of the velocity and of the wrench vector at the port (2 here: lateral velocity and
        angular velocity [m/s, rad/s]; shear force and bending moment [N, N m]). docs/theory.md section 1.
    required : bool
        For a tip port: it must be connected (a base's ``T``). A link's ``T`` may stay free.
    doc : str
        What the port is.
    """

    name: str
    dim: int = 2
    required: bool = False
    doc: str = ""


Placement = Literal["must", "may", "never"]


@dataclass(frozen=True)
class SubsystemType:
    """A kind of subsystem: parameters, ports and its allowed place in the tree.

    Parameters
    ----------
    name : str
        The ``type:`` value in YAML.
    params : type
        Frozen dataclass of the parameters (fields declared with ``param``).
    base_port : Port or None
        The port through which the subsystem hangs from its parent; ``None`` for a type that can only be
        the root (the actuated base).
    tip_ports : tuple of Port
        Ports children hang from (empty for a leaf-only type such as an end effector).
    root : {"must", "may", "never"}
        Whether the type must / may / may not be the root of the tree.
    leaf : {"must", "may", "never"}
        Whether the type must / may / may not be a leaf.
    doc : str
        One-line description shown by ``describe`` and in error messages.
    check : callable, optional
        Cross-field rule ``check(values, node, path, ctx)`` on the parameter mapping.
    carries_task : bool
        Whether ``task.end_effector`` may name a subsystem of this type.
    instance_tip_ports : callable, optional
        ``instance_tip_ports(params) -> tuple of Port``: tip ports that depend on the instance's parameters
        (a rigid body's ``tips``). When given, ``tip_ports`` only documents them (it is usually empty) and
        every port query should pass the instance's ``params``.
    joint : bool
        Whether ``task.joints`` may give the subsystem a joint trajectory q_d(t).
    massive : bool
        Whether it has inertia of its own in the plant (a link, a body; not an end effector).
    moves : callable, optional
        ``moves(params) -> bool``: whether the instance adds plant coordinates of its own (a free base's
        w and theta, an unlocked joint's q). Something ``massive`` must hang below it, or the plant's mass
        matrix is singular; the tree checks refuse such a robot.
    behaviour : Behaviour
        Its signals, plant contribution, law element, limits and drawing (the protocol's defaults: none).
    """

    name: str
    params: type
    base_port: Port | None
    tip_ports: tuple[Port, ...] = ()
    root: Placement = "never"
    leaf: Placement = "may"
    doc: str = ""
    check: Callable[..., None] | None = None
    carries_task: bool = False
    instance_tip_ports: Callable[[Any], tuple[Port, ...]] | None = None
    joint: bool = False
    massive: bool = False
    moves: Callable[[Any], bool] | None = None
    behaviour: Behaviour = field(default_factory=Behaviour, compare=False)
    spec: Spec = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "spec", Spec.from_dataclass(self.params, check=self.check, doc=self.doc))

    def tips(self, params: Any = None) -> tuple[Port, ...]:
        """The tip ports of an instance with these ``params`` (the declared ones for a fixed-port type).

        For a type with per-instance ports and no (valid) ``params`` the result is empty.
        """
        if self.instance_tip_ports is None:
            return self.tip_ports
        if params is None or not dataclasses.is_dataclass(params):
            return ()
        return tuple(self.instance_tip_ports(params))

    def ports_of(self, params: Any = None) -> dict[str, Port]:
        """All ports of an instance by name, base first."""
        out = {self.base_port.name: self.base_port} if self.base_port is not None else {}
        out.update({p.name: p for p in self.tips(params)})
        return out

    @property
    def ports(self) -> dict[str, Port]:
        """All declared ports by name, base first (see :meth:`ports_of` for per-instance ports)."""
        return self.ports_of()

    def port_role(self, name: str, params: Any = None) -> str | None:
        """``"base"``, ``"tip"`` or None when the instance has no such port."""
        if self.base_port is not None and name == self.base_port.name:
            return "base"
        if any(p.name == name for p in self.tips(params)):
            return "tip"
        return None

    def ports_text(self, params: Any = None) -> str:
        parts = [f"{self.base_port.name} (base)"] if self.base_port is not None else []
        tips = self.tips(params)
        parts += [f"{p.name} (tip)" for p in tips]
        if self.instance_tip_ports is not None and not tips:
            parts.append("tips declared by its parameters")
        return ", ".join(parts) or "none"

    def units(self) -> dict[str, str]:
        return {name: f.unit for name, f in self.spec.fields.items()}


SUBSYSTEM_TYPES: dict[str, SubsystemType] = {}
"""Every known subsystem type by its YAML ``type`` name."""


def register(subsystem_type: SubsystemType, *, replace: bool = False) -> SubsystemType:
    """Make a type known to the loader (returns it, so it can be used as ``TYPE = register(...)``)."""
    if subsystem_type.name in SUBSYSTEM_TYPES and not replace:
        raise ValueError(f"subsystem type {subsystem_type.name!r} is already registered")
    SUBSYSTEM_TYPES[subsystem_type.name] = subsystem_type
    return subsystem_type


def unregister(name: str) -> None:
    """Forget a type (for tests that register a temporary one)."""
    SUBSYSTEM_TYPES.pop(name, None)


def subsystem_type(name: str) -> SubsystemType:
    return SUBSYSTEM_TYPES[name]


# ---- registration: one line per type module ------------------------------------------------------------
from vdcgraph.subsystems import base, end_effector, flexible_link, revolute_joint, rigid_body  # noqa: E402 (after the registry they use)

register(base.TYPE)
register(flexible_link.TYPE)
register(end_effector.TYPE)
register(revolute_joint.TYPE)
register(rigid_body.TYPE)
