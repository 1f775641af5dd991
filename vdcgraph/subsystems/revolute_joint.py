"""A revolute joint: a massless actuated hinge between the tip of one subsystem and the base of the next.

docs/theory.md section 4, "Revolute joint". Across the joint the lateral displacement and the wrench pass
unchanged; the slope jumps by the joint angle q::

    y_T = y_B,    y'_T = y'_B + q,    F_T = F_B,    m_B = m_T = tau

(all in the global frame, see docs/format.md "Frames"). The motor torque ``tau`` is the generalized force
on q: equal and opposite moments on the two sides. The law is tau = tau_r + k_q (qd_r - qd) with
qd_r = qd_d + lambda_q (q_d - q); q_d(t) comes from ``task.joints`` (hold at 0 when not given).

``locked: true`` makes the joint a rigid cut (q = 0, no actuator, no sensor).

Its law lives in :mod:`vdcgraph.control.solver` (``GraphVDC.step``, the joint loop); its hinge
coordinate and torque input in :mod:`vdcgraph.plant.assembly`; the check of its virtual power in
:mod:`vdcgraph.analysis.audit_graph`.
"""

from __future__ import annotations

from dataclasses import dataclass

from vdcgraph.description.schema import Context, param
from vdcgraph.description.sections import BASE_DAMPER, BaseDamper, FilteredDamper
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType

__all__ = ["TYPE", "RevoluteJointParams"]


@dataclass(frozen=True, kw_only=True)
class RevoluteJointParams:
    """Parameters of a revolute joint.

    Parameters
    ----------
    k_q : float or None
        Velocity gain of the joint law, tau = tau_r + k_q (qd_r - qd) [N m s/rad] >= 0. Required unless
        ``locked`` (ignored then).
    lambda_q : float or None
        Angle-error gain of the required joint velocity, qd_r = qd_d + lambda_q (q_d - q) [1/s] >= 0.
        Required unless ``locked`` (ignored then).
    damper : BackwardDifferenceDamper or FilteredDamper
        What the joint damper acts on (the same choices as ``controller.base_damper``). Default filtered,
        order 4, cutoff 10 Hz.
    locked : bool
        A locked joint is a rigid cut: no hinge, no actuator, no sensor. Default false.
    """

    k_q: float | None = param("float", default=None, ge=0, unit="N m s/rad", doc="joint velocity gain")
    lambda_q: float | None = param("float", default=None, ge=0, unit="1/s", doc="joint angle-error gain")
    damper: BaseDamper = param(BASE_DAMPER, default=FilteredDamper(), doc="joint damper")
    locked: bool = param("bool", default=False, doc="rigid cut instead of a hinge")


def _check(values: dict, node: YMap, path: str, ctx: Context) -> None:
    if values["locked"]:
        return
    for gain in ("k_q", "lambda_q"):
        if values[gain] is None:
            ctx.error(node, f"{path}.{gain}", f"{path} is missing the required key '{gain}' "
                                              "(needed for an unlocked joint)", prefix=False)


TYPE = SubsystemType(
    name="revolute_joint",
    params=RevoluteJointParams,
    base_port=Port("B", doc="on the upstream side (parent's tip)"),
    tip_ports=(Port("T", doc="on the downstream side: slope = B's slope + q"),),
    root="never",
    leaf="may",
    doc="massless actuated revolute joint (hinge angle q, motor torque tau)",
    check=_check,
    joint=True,
    moves=lambda p: not p.locked,
)
