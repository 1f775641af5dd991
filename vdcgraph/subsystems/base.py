"""The actuated base: the root of every robot graph (docs/theory.md section 4, "Actuated base").

The base drives the base port B of the first link through its own tip port ``T``. Which of the lateral
force f_B and the moment m_B it controls is set by ``actuation``:

- ``free``: force and moment (the paper's free-floating space system); gains ``k_fB`` and ``k_mB``;
- ``pivot``: moment only, on a fixed pivot (y(0) = 0); gain ``k_mB``;
- ``clamped``: nothing actuated (y(0) = y'(0) = 0); no gains.

Its laws (51)-(52) and the release of required values on a pivot or a clamp are in
:mod:`vdcgraph.control.solver`; its plant rows (fixed or free coordinates, the actuator's generalized
forces) in :mod:`vdcgraph.plant.assembly`.
"""

from __future__ import annotations

from dataclasses import dataclass

from vdcgraph.description.schema import Context, param
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType

__all__ = ["ACTUATIONS", "TYPE", "BaseParams"]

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
)
