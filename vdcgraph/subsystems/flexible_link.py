"""A flexible link: a planar Euler-Bernoulli beam (docs/theory.md section 2).

Lateral deflection y(x, t), 0 <= x <= length, base port ``B`` at x = 0 and tip port ``T`` at x = length.
The controller discretizes the beam into ``sections`` sections for the tip-to-base propagation of the
required field; the plant's finite-element mesh is set separately (``plant.elements``).

Where its physics lives: the Hermite element matrices in :mod:`vdcgraph.fem.hermite`, their assembly
into the robot's plant in :mod:`vdcgraph.plant.assembly`. Its VDC law: the tip-to-base march (40)-(46) in
:mod:`vdcgraph.control.marching`, the flatness series in :mod:`vdcgraph.control.series`, both driven per
link by :mod:`vdcgraph.control.solver` (and, for the seed's single link, :mod:`vdcgraph.control.controller`).
"""

from __future__ import annotations

from dataclasses import dataclass

from vdcgraph.description.limits import MAX_SECTIONS
from vdcgraph.description.schema import Context, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType

__all__ = ["TYPE", "FlexibleLinkParams"]


@dataclass(frozen=True, kw_only=True)
class FlexibleLinkParams:
    """Parameters of a flexible link.

    Parameters
    ----------
    rho : float
        Mass per unit length [kg/m] > 0.
    EI : float
        Bending stiffness [N m^2] > 0.
    length : float
        Length l [m] > 0.
    sections : int
        Number N of sections of the controller's spatial discretization, >= 2. Default 100.
    k_v : float
        Distributed velocity gain of the link law [N s/m^2] >= 0. Default 0 (the paper's setting).
    orientation : int
        +1 (default): the link's local x runs along the global +x from its base port; -1: it points the
        other way (e.g. hung from a rigid body's port at a negative offset). The lateral displacement is
        the same in both frames; slopes and bending moments flip sign: y'_global = orientation * y'_local.
    """

    # Lower bounds keep the element matrices (rho h, EI / h^3 with h = length / elements) far from
    # underflow and overflow; upper ones are the schema's MAX_MAGNITUDE.
    rho: float = param("float", gt=0, ge=1e-6, unit="kg/m", doc="mass per unit length")
    EI: float = param("float", gt=0, ge=1e-6, unit="N m^2", doc="bending stiffness")
    length: float = param("float", gt=0, ge=1e-3, le=1e4, unit="m", doc="link length")
    sections: int = param("int", default=100, ge=2, le=MAX_SECTIONS, doc="controller sections N")
    k_v: float = param("float", default=0.0, ge=0, unit="N s/m^2", doc="distributed velocity gain")
    orientation: int = param("int", default=1, ge=-1, le=1, doc="+1 along global x, -1 against it")


def _check(values: dict, node: YMap, path: str, ctx: Context) -> None:
    if values["orientation"] == 0:
        ctx.error(node.items.get("orientation", node), f"{path}.orientation", "must be +1 or -1 (got 0)")


TYPE = SubsystemType(
    name="flexible_link",
    params=FlexibleLinkParams,
    base_port=Port("B", doc="x = 0"),
    tip_ports=(Port("T", doc="x = length; may stay free"),),
    root="never",
    leaf="may",
    doc="flexible Euler-Bernoulli link",
    check=_check,
    massive=True,
)
