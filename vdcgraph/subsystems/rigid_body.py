"""A rigid body: a hub or payload with mass, inertia and named tip ports at given offsets.

docs/theory.md section 4, "Rigid body". Its motion is the velocity pair V_B = (v_B, w_B) of its base port B
(lateral velocity, angular velocity, global frame). A tip port i at the offset s_i along x from B moves
as V_Ti = U_i V_B with U_i = [[1, s_i], [0, 1]], and

    M_B Vd_B = F_B - sum_i U_i^T F_Ti,        M_B = [[m, m c], [m c, J_B]]

with c the centre-of-mass offset from B and J_B the inertia about B. Offsets may be negative (a port on
the -x side: hang a link with ``orientation: -1`` there). ``actuated: true`` adds a force f and a moment m
applied at B by the body's own actuators (thrusters and a reaction wheel), with the damping gains k_f, k_m
of its law F_B = F_Br + K_B (V_rB - V_B), K_B = diag(k_f, k_m).

Its behaviour (:class:`RigidBodyBehaviour`): it measures w, theta at B and, actuated, takes f, m there; in
the plant its mass block acts on the rows of B and its tips get the rows (w_B + s_i theta_B, theta_B); in the
solver it is a rigid-body law element (the required motion from the task child, released appendages,
F_rB = M_B Vd_rB + sum U^T F_rTi: ``GraphVDC._body`` in :mod:`vdcgraph.control.solver`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vdcgraph.description.schema import Context, MappingOf, fmt, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["TYPE", "RigidBodyBehaviour", "RigidBodyParams"]


@dataclass(frozen=True, kw_only=True)
class RigidBodyParams:
    """Parameters of a rigid body.

    Parameters
    ----------
    mass : float
        Mass m [kg] > 0.
    inertia : float
        Moment of inertia J_B about the base port B [kg m^2] > 0 (and > m c^2: M_B positive definite).
    com : float
        Centre-of-mass offset c from B along x [m]. Default 0.
    length : float
        Drawn length [m] >= 0 (no physics). Default 0.
    tips : dict of str to float
        Tip port names and their offsets s_i from B along x [m] (may be negative), at least one, in
        declaration order (the order of ``SubsystemSpec.tip_ports``).
    actuated : bool
        Whether the body applies its own force and moment at B. Default false.
    k_f, k_m : float or None
        Damping gains of an actuated body [N s/m], [N m s/rad] >= 0; required when ``actuated``, not
        allowed otherwise.
    """

    # Lower bounds keep the mass matrix invertible in doubles; offsets within 10 km like link lengths.
    mass: float = param("float", gt=0, ge=1e-12, unit="kg", doc="mass")
    inertia: float = param("float", gt=0, ge=1e-18, unit="kg m^2", doc="inertia about B")
    com: float = param("float", default=0.0, ge=-1e4, le=1e4, unit="m", doc="centre-of-mass offset from B along x")
    length: float = param("float", default=0.0, ge=0, le=1e4, unit="m", doc="drawn length")
    tips: dict = param(MappingOf("float", min_items=1, reserved=("B",), what="tip port name", ge=-1e4, le=1e4),
                       unit="m",
                       doc="tip ports: name -> offset from B along x")
    actuated: bool = param("bool", default=False, doc="force and moment actuated at B")
    k_f: float | None = param("float", default=None, ge=0, unit="N s/m", doc="force damping gain")
    k_m: float | None = param("float", default=None, ge=0, unit="N m s/rad", doc="moment damping gain")

    def offset(self, port: str) -> float:
        """Offset s_i [m] of a tip port from B."""
        return float(self.tips[port])


def _check(values: dict, node: YMap, path: str, ctx: Context) -> None:
    m, c, J = values["mass"], values["com"], values["inertia"]
    if m * c * c >= J:
        ctx.error(node.items.get("inertia", node), f"{path}.inertia",
                  f"must exceed mass * com^2 = {fmt(m * c * c)} kg m^2 (the inertia about B includes the "
                  f"parallel-axis term; got {fmt(J)})")
    for gain in ("k_f", "k_m"):
        given = gain in node.items
        if values["actuated"] and not given:
            ctx.error(node, f"{path}.{gain}", f"{path} is missing the required key '{gain}' "
                                              "(needed for an actuated body)", prefix=False)
        elif not values["actuated"] and given:
            ctx.error(node.items[gain], f"{path}.{gain}",
                      "has no meaning for a body that is not actuated; remove it or set actuated: true")


def _tips(params: RigidBodyParams) -> tuple[Port, ...]:
    return tuple(Port(name, doc=f"at s = {fmt(float(s))} m from B") for name, s in params.tips.items())


class RigidBodyBehaviour(Behaviour):
    """A rigid body: w, theta sensed at B; optionally f, m actuated there; hosts free appendages."""

    sensor_order = 3
    input_order = 3
    units: ClassVar[dict[str, str]] = {"w": "m", "theta": "rad", "f": "N", "m": "N m", "x": "m", "y": "m", "vx": "m/s", "vy": "m/s",
             "omega": "rad/s"}
    hosts_appendages = True
    has_law = True
    plot_tab = "Rigid bodies"

    def sensors(self, params: RigidBodyParams) -> tuple[str, ...]:
        return ("w", "theta")

    def large_motion_sensors(self, params: RigidBodyParams) -> tuple[str, ...]:
        return ("x", "y", "theta", "vx", "vy", "omega")  # pose and twist of B

    def inputs(self, params: RigidBodyParams) -> tuple[str, ...]:
        return ("f", "m") if params.actuated else ()

    def assemble(self, sub: Any, kit: Any) -> None:
        p = sub.params
        w_b, th_b = kit.base_rows(sub)
        m, c, J = float(p.mass), float(p.com), float(p.inertia)
        kit.mass((w_b, th_b), np.array([[m, m * c], [m * c, J]]))  # M_B on (w_B, theta_B)
        for port in sub.tip_ports:
            kit.port(sub, port, (kit.comb((1.0, w_b), (p.offset(port), th_b)), th_b))  # V_Ti = U_i V_B
        kit.sensor(sub, "w", w_b)
        kit.sensor(sub, "theta", th_b)
        if p.actuated:
            kit.input(sub, "f", w_b)
            kit.input(sub, "m", th_b)

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        p = sub.params
        return kit.body(mass=float(p.mass), inertia=float(p.inertia), com=float(p.com),
                        meas=(kit.sensor("w"), kit.sensor("theta")), actuated=bool(p.actuated),
                        k_f=float(p.k_f or 0.0), k_m=float(p.k_m or 0.0))

    def lever_arm(self, params: RigidBodyParams, port: str) -> float:
        return params.offset(port)

    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        if kit.on_task_path(sub):
            return []
        return [(f"subsystems.{sub.name}", "every rigid body must lie on the path from the base to "
                                           f"the end effector ({kit.end_effector.name}); this one is off it")]

    def tip_offset(self, params: RigidBodyParams, port: str) -> float:
        return params.offset(port)

    def ports_from_signals(self, sub: Any, base: Any, signal: Any) -> tuple[Any, dict[str, Any]]:
        w, th = signal("w"), signal("theta")
        own = None if w is None or th is None else np.stack([w, th])
        b = base if own is None else own
        if b is None:
            return None, {}
        return own, {port: np.stack([b[0] + sub.params.offset(port) * b[1], b[1]]) for port in sub.tip_ports}

    def draw(self, sub: Any, kit: Any) -> None:
        p = sub.params
        offs = [0.0] + [p.offset(port) for port in sub.tip_ports]
        lo, hi = min(offs), max(offs)
        if hi - lo < p.length:  # widened to the drawn length about the ports' centre
            c = 0.5 * (lo + hi)
            lo, hi = c - 0.5 * p.length, c + 0.5 * p.length
        kit.body(sub, lo, hi)


TYPE = SubsystemType(
    name="rigid_body",
    params=RigidBodyParams,
    base_port=Port("B", doc="reference point of the body"),
    tip_ports=(),
    root="never",
    leaf="may",
    doc="rigid body (hub, payload) with named tip ports, optionally actuated at B",
    check=_check,
    instance_tip_ports=_tips,
    massive=True,
    behaviour=RigidBodyBehaviour(),
)
