"""The actuated base: the root of every robot graph (docs/theory.md section 4, "Actuated base").

The base drives the base port B of the first link through its own tip port ``T``. Which of the lateral
force f_B and the moment m_B it controls is set by ``actuation``:

- ``free``: force and moment (the paper's free-floating space system); gains ``k_fB`` and ``k_mB``;
- ``pivot``: moment only, on a fixed pivot (y(0) = 0); gain ``k_mB``;
- ``clamped``: nothing actuated (y(0) = y'(0) = 0); no gains.

Its behaviour (:class:`BaseBehaviour`): it takes f_B, m_B (as actuated); in the plant its port's rows are
new coordinates (free) or empty (fixed); in the solver it sets the base law (51)-(52) and the release of
required values on a pivot or a clamp (:mod:`vdcgraph.control.solver`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from vdcgraph.description.schema import Context, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["ACTUATIONS", "TYPE", "BaseBehaviour", "BaseParams"]

ACTUATIONS = ("free", "pivot", "clamped")
_GAINS = {"free": ("k_fB", "k_mB"), "pivot": ("k_mB",), "clamped": ()}


@dataclass(frozen=True, kw_only=True)
class BaseParams:
    """Parameters of the actuated base.

    Parameters
    ----------
    actuation : {"free", "pivot", "clamped"}
        What the base controls: force and moment, moment only, or nothing. Default ``"free"``.
    k_fB : float or None
        Force damping gain of the base law, f_B = f_Br + k_fB (yd_r(0) - yd(0)) [N s/m] >= 0.
        Required for ``free``, absent (``None``) otherwise.
    k_mB : float or None
        Moment damping gain, m_B = m_Br + k_mB (yd_r'(0) - yd'(0)) [N m s/rad] >= 0.
        Required for ``free`` and ``pivot``, absent (``None``) for ``clamped``.
    """

    actuation: str = param("str", default="free", choices=ACTUATIONS, doc="what the base controls")
    k_fB: float | None = param("float", default=None, ge=0, unit="N s/m", doc="base force damping gain")
    k_mB: float | None = param("float", default=None, ge=0, unit="N m s/rad", doc="base moment damping gain")


def _check(values: dict, node: YMap, path: str, ctx: Context) -> None:
    wanted = _GAINS[values["actuation"]]
    for gain in ("k_fB", "k_mB"):
        given = gain in node.items
        if gain in wanted and not given:
            ctx.error(node, f"{path}.{gain}",
                      f"{path} is missing the required key '{gain}' "
                      f"(needed for actuation '{values['actuation']}')", prefix=False)
        elif gain not in wanted and given:
            ctx.error(node.items[gain], f"{path}.{gain}",
                      f"has no meaning for actuation '{values['actuation']}' "
                      f"(it takes {', '.join(wanted) or 'no gains'}); remove it")


class BaseBehaviour(Behaviour):
    """The actuated base: its actuators' inputs, its port's coordinates, the base law of the solver."""

    sensor_order = 2
    input_order = 0
    bare_inputs = True  # "f_B", "m_B": the names of the seed paper's single link
    units: ClassVar[dict[str, str]] = {"f_B": "N", "m_B": "N m", "x": "m", "y": "m", "phi": "rad", "vx": "m/s", "vy": "m/s",
             "omega": "rad/s"}
    has_law = True
    large_motion_law = True

    def large_motion_sensors(self, params: BaseParams) -> tuple[str, ...]:
        return ("x", "y", "phi", "vx", "vy", "omega")  # pose and twist of its port

    def inputs(self, params: BaseParams) -> tuple[str, ...]:
        return {"free": ("f_B", "m_B"), "pivot": ("m_B",), "clamped": ()}[params.actuation]

    def plant_coordinates(self, params: Any, elements: int) -> tuple[int, int]:
        k = {"free": 2, "pivot": 1}.get(getattr(params, "actuation", "free"), 0)
        return k, k

    def assemble(self, sub: Any, kit: Any) -> None:
        a = sub.params.actuation
        w = kit.new() if a == "free" else {}
        th = kit.new() if a in ("free", "pivot") else {}
        kit.rigid(len(w) + len(th))
        for port in sub.tip_ports:
            kit.port(sub, port, (w, th))
        # The force does virtual work on y(0), the moment on y'(0) (docs/theory.md section 1).
        if a == "free":
            kit.input(sub, "f_B", w)
        if a != "clamped":
            kit.input(sub, "m_B", th)

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        p = sub.params
        kit.base(actuation=p.actuation, k_fB=float(p.k_fB or 0.0), k_mB=float(p.k_mB or 0.0))
        return None

    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        out = []
        carried = [kit.through_welds(c) for c in sub.children]
        if not any(c.type_info.massive for c in carried):
            names = sorted({c.type for c in carried})
            out.append((f"subsystems.{sub.name}", "the base must carry a flexible link or a rigid body "
                                                  f"(it carries {', '.join(names) or 'nothing'})"))
        a = sub.params.actuation
        hosts = [s for s in kit.subsystems if kit.behaviour(s).hosts_appendages]
        if a != "free" and hosts:
            out.append((f"subsystems.{sub.name}.actuation",
                        f"a {a} base with rigid bodies is not in the solver yet "
                        f"(bodies: {', '.join(b.name for b in hosts)}); use actuation: free"))
        if a == "clamped" and not any(s.type_info.moves is not None and s.type_info.moves(s.params)
                                      for s in kit.subsystems if s.index != sub.index):
            out.append((f"subsystems.{sub.name}.actuation", "a clamped base needs an actuated (unlocked) "
                                                            "revolute joint to move the robot"))
        return out


TYPE = SubsystemType(
    name="base",
    params=BaseParams,
    base_port=None,
    tip_ports=(Port("T", required=True, doc="drives the base port of the first subsystem"),),
    root="must",
    moves=lambda p: p.actuation != "clamped",
    leaf="never",
    doc="actuated base (root of the robot)",
    check=_check,
    behaviour=BaseBehaviour(),
)
