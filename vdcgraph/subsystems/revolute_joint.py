"""A revolute joint: a massless actuated hinge between the tip of one subsystem and the base of the next.

docs/theory.md section 4, "Revolute joint". Across the joint the lateral displacement and the wrench pass
unchanged; the slope jumps by the joint angle q::

    y_T = y_B,    y'_T = y'_B + q,    F_T = F_B,    m_B = m_T = tau

(all in the global frame, see docs/format.md "Frames"). The motor torque ``tau`` is the generalized force
on q: equal and opposite moments on the two sides. The law is tau = tau_r + k_q (qd_r - qd) with
qd_r = qd_d + lambda_q (q_d - q); q_d(t) comes from ``task.joints`` (hold at 0 when not given).

``locked: true`` makes the joint a rigid cut (q = 0, no actuator, no sensor).

Its behaviour (:class:`RevoluteJointBehaviour`): it measures q and takes tau; in the plant it adds the
hinge coordinate q to the slope of its T; in the solver it is a one-coordinate joint law element on the
slope (axis 1 of the port rows (w, theta, f, m): ``y'_rT = y'_rB + q_r``, ``tau_r = m_rB`` of what follows).
The check of its virtual power is in :mod:`vdcgraph.analysis.audit_graph`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vdcgraph.description.schema import Context, param
from vdcgraph.description.sections import BASE_DAMPER, BaseDamper, FilteredDamper
from vdcgraph.description.yaml_source import YMap
from vdcgraph.subsystems import Port, SubsystemType
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["TYPE", "RevoluteJointBehaviour", "RevoluteJointParams"]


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


class RevoluteJointBehaviour(Behaviour):
    """A hinge on the slope (or a weld when locked): q sensed, tau actuated."""

    sensor_order = 1
    input_order = 1
    units: ClassVar[dict[str, str]] = {"q": "rad", "qd": "rad/s", "tau": "N m"}
    has_law = True
    large_motion_law = True  # the chain law of vdcgraph.control.large_chain (docs/theory.md section 6b)
    plot_tab = "Joint"

    def rigid_cut(self, params: RevoluteJointParams) -> bool:
        return bool(params.locked)

    def sensors(self, params: RevoluteJointParams) -> tuple[str, ...]:
        return () if params.locked else ("q",)

    def large_motion_sensors(self, params: RevoluteJointParams) -> tuple[str, ...]:
        return () if params.locked else ("q", "qd")

    def inputs(self, params: RevoluteJointParams) -> tuple[str, ...]:
        return () if params.locked else ("tau",)

    def plant_coordinates(self, params: Any, elements: int) -> tuple[int, int]:
        return (0, 0) if getattr(params, "locked", False) else (1, 1)

    def assemble(self, sub: Any, kit: Any) -> None:
        w_b, th_b = kit.base_rows(sub)
        if sub.params.locked:
            t_rows = (w_b, th_b)  # a rigid cut
        else:
            q = kit.new()
            kit.rigid(1)
            kit.hinge(sub, q)
            t_rows = (w_b, kit.comb((1.0, th_b), (1.0, q)))  # y'_T = y'_B + q
            kit.sensor(sub, "q", q)
            kit.input(sub, "tau", q)  # tau: the generalized force on q
        for port in sub.tip_ports:
            kit.port(sub, port, t_rows)

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        p = sub.params
        if p.locked:
            return kit.weld()
        return kit.joint(axis=1, k_q=float(p.k_q), lambda_q=float(p.lambda_q), damper=p.damper,
                         meas=(kit.sensor("q"),))

    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        # The damper's low-pass is sampled at the control period, like controller.base_damper's.
        cutoff = getattr(sub.params.damper, "cutoff", None)
        nyquist = 0.5 / kit.dt
        if sub.params.locked or cutoff is None or cutoff < nyquist:
            return []
        return [(f"subsystems.{sub.name}.damper.cutoff", f"must be below the Nyquist frequency 1/(2 dt) = "
                                                         f"{nyquist:g} Hz (got {cutoff:g})")]

    def ports_from_signals(self, sub: Any, base: Any, signal: Any) -> tuple[Any, dict[str, Any]]:
        if base is None:
            return None, {}
        q = signal("q")
        if q is None and sub.params.locked:
            q = np.zeros(np.shape(base)[1])
        if q is None:
            return None, {}
        return None, {port: np.stack([base[0], base[1] + q]) for port in sub.tip_ports}

    def draw(self, sub: Any, kit: Any) -> None:
        kit.joint(sub, locked=bool(sub.params.locked))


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
    behaviour=RevoluteJointBehaviour(),
)
