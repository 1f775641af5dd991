"""A rigid body: a hub or payload with mass, inertia and named tip ports at given offsets.

docs/theory.md section 4, "Rigid body". Its motion is the velocity pair V_B = (v_B, w_B) of its base port B
(lateral velocity, angular velocity, global frame). A tip port i at the offset s_i along x from B moves
as V_Ti = U_i V_B with U_i = [[1, s_i], [0, 1]], and

    M_B Vd_B = F_B - sum_i U_i^T F_Ti,        M_B = [[m, m c], [m c, J_B]]

with c the centre-of-mass offset from B and J_B the inertia about B. Offsets may be negative (a port on
the -x side: hang a link with ``orientation: -1`` there). ``actuated: true`` adds a force f and a moment m
applied at B by the body's own actuators (thrusters and a reaction wheel), with the damping gains k_f, k_m
of its law F_B = F_Br + K_B (V_rB - V_B), K_B = diag(k_f, k_m).

Its law (the required motion from the task child, released appendages, F_rB = M_B Vd_rB + sum U^T F_rTi)
lives in ``GraphVDC._body`` (:mod:`vdcgraph.control.solver`); its mass block and tip rows in
:mod:`vdcgraph.plant.assembly`.
"""

from __future__ import annotations

from dataclasses import dataclass

from vdcgraph.description.schema import Context, MappingOf, fmt, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType

__all__ = ["TYPE", "RigidBodyParams"]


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
)
