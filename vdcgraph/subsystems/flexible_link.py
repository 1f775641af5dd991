"""A flexible link: a planar Euler-Bernoulli beam (docs/theory.md section 2).

Lateral deflection y(x, t), 0 <= x <= length, base port ``B`` at x = 0 and tip port ``T`` at x = length.
The controller discretizes the beam into ``sections`` sections for the tip-to-base propagation of the
required field; the plant's finite-element mesh is set separately (``plant.elements``).

Its behaviour (:class:`FlexibleLinkBehaviour`): it measures y(0), y'(0), y(l), y'(l) in its local frame;
in the plant it is a chain of Hermite beam elements (:mod:`vdcgraph.fem.hermite`) whose base nodal pair is
its base port's rows (slope times ``orientation``); in the solver it is a beam law element: the tip-to-base
march (40)-(46) (:mod:`vdcgraph.control.marching`) or the flatness series (:mod:`vdcgraph.control.series`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vdcgraph.description.limits import MAX_SECTIONS
from vdcgraph.description.schema import Context, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["LINK_SENSORS", "TYPE", "FlexibleLinkBehaviour", "FlexibleLinkParams"]

LINK_SENSORS = ("y0", "yp0", "yl", "ypl")
"""Measured quantities, in order: y(0) [m], y'(0) [rad], y(l) [m], y'(l) [rad] (local frame)."""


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


class FlexibleLinkBehaviour(Behaviour):
    """A flexible beam: four end sensors, Hermite elements in the plant, a beam law element in the solver."""

    sensor_order = 0
    units: ClassVar[dict[str, str]] = {"y0": "m", "yp0": "rad", "yl": "m", "ypl": "rad"}
    beam = True
    has_law = True
    plot_tab = "Link ends"
    large_motion_law = True

    def sensors(self, params: FlexibleLinkParams) -> tuple[str, ...]:
        return LINK_SENSORS

    def large_motion_sensors(self, params: FlexibleLinkParams) -> tuple[str, ...]:
        return LINK_SENSORS  # in its body frame (vdcgraph.graph.signals)

    def plant_coordinates(self, params: Any, elements: int) -> tuple[int, int]:
        return 2 * elements, 0

    def assemble(self, sub: Any, kit: Any) -> None:
        # Nodal DOFs (w_0, theta_0, ..., w_n, theta_n) in the link's local frame: the base pair is the base
        # port's rows (lateral displacement shared, slope times the orientation), the rest new coordinates.
        p = sub.params
        o = int(p.orientation)
        w_b, th_b = kit.base_rows(sub)
        rows = [w_b, kit.comb((o, th_b))]
        for _ in range(kit.elements):
            rows.append(kit.new())
            rows.append(kit.new())
        kit.beam(sub, rows, length=float(p.length), rho=float(p.rho), EI=float(p.EI), orientation=o)
        for port in sub.tip_ports:
            kit.port(sub, port, (rows[-2], kit.comb((o, rows[-1]))))
        for name, row in zip(LINK_SENSORS, (rows[0], rows[1], rows[-2], rows[-1])):
            kit.sensor(sub, name, row)

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        p = sub.params
        return kit.beam(rho=float(p.rho), EI=float(p.EI), length=float(p.length), N=int(p.sections),
                        o=float(p.orientation), k_v=float(p.k_v), meas=tuple(kit.sensor(q) for q in LINK_SENSORS))

    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        out = []
        if not kit.on_task_path(sub):
            parent = kit.welded_parent(sub)
            if parent is None or not kit.behaviour(parent).hosts_appendages or sub.children:
                out.append((f"subsystems.{sub.name}", "a flexible link off the path to the end effector (a free "
                                                      "appendage) must hang directly on a rigid body and "
                                                      "carry nothing"))
        if float(sub.params.k_v) > 0.0 and kit.propagation != "marching":
            out.append((f"subsystems.{sub.name}.k_v", "must be 0 with propagation: series, which assumes it "
                                                      f"(k_v > 0 needs propagation: marching) (got {sub.params.k_v:g})"))
        return out

    def tip_offset(self, params: FlexibleLinkParams, port: str) -> float:
        return float(params.orientation) * float(params.length)

    def ports_from_signals(self, sub: Any, base: Any, signal: Any) -> tuple[Any, dict[str, Any]]:
        # Local slopes times the orientation are global ones (docs/format.md "Frames").
        o = float(sub.params.orientation)
        y0, yp0, yl, ypl = (signal(q) for q in LINK_SENSORS)
        own = None if y0 is None or yp0 is None else np.stack([y0, o * yp0])
        tips = {} if yl is None or ypl is None else {p: np.stack([yl, o * ypl]) for p in sub.tip_ports}
        return own, tips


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
    behaviour=FlexibleLinkBehaviour(),
)
