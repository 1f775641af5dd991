"""The end effector: the free tip of a link that carries the task (the seed paper's (47)-(50)).

It has only a base port ``B`` (attached to a link's tip) and must be a leaf. Its gains shape the required
tip velocities from the tracking errors of the desired tip position y_d(l, t) and tip angle (47)-(48), and
the required tip wrench from the tip's velocity errors (49)-(50): a damper plus an integral term that
removes steady errors (a constant load at the tip, a model error).

The law itself is :func:`required_tip_wrench` below; the solver's tip law element calls it
(:mod:`vdcgraph.control.solver`), and the audit reads its accompanying function :func:`tip_nu`. Its
behaviour (:class:`EndEffectorBehaviour`): no plant coordinates (a massless free tip, unless the plant
section gives it a payload the controller does not know of); it must sit at the tip of a beam.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vdcgraph.description.schema import param
from vdcgraph.subsystems import Port, SubsystemType
from vdcgraph.subsystems.behaviour import Behaviour

__all__ = ["TYPE", "EndEffectorBehaviour", "EndEffectorParams", "required_tip_wrench", "tip_nu"]


@dataclass(frozen=True, kw_only=True)
class EndEffectorParams:
    """Parameters of the end effector (the seed paper's Table 1 names them).

    Parameters
    ----------
    lambda_f : float
        Position-error gain of the required tip lateral velocity (47),
        yd_r(l) = yd_d(l) + lambda_f (y_d(l) - y(l)) [1/s] >= 0.
    lambda_m : float
        Angle-error gain of the required tip angular velocity (48),
        yd_r'(l) = yd_d'(l) + lambda_m (y_d'(l) - y'(l)) [1/s] >= 0 (the desired tip angle is 0).
    k_fv, k_fI : float
        Velocity and integral gains of the required tip force (49),
        f_Tr = k_fv (yd_r(l) - yd(l)) + k_fI int (yd_r(l) - yd(l)) dt  [N s/m, N/m] >= 0. Default 0.
    k_mv, k_mI : float
        Velocity and integral gains of the required tip moment (50),
        m_Tr = k_mv (yd_r'(l) - yd'(l)) + k_mI int (yd_r'(l) - yd'(l)) dt  [N m s, N m] >= 0. Default 0.
    """

    lambda_f: float = param("float", ge=0, unit="1/s", doc="tip position-error gain (47)")
    lambda_m: float = param("float", ge=0, unit="1/s", doc="tip angle-error gain (48)")
    k_fv: float = param("float", default=0.0, ge=0, unit="N s/m", doc="tip force velocity gain (49)")
    k_fI: float = param("float", default=0.0, ge=0, unit="N/m", doc="tip force integral gain (49)")
    k_mv: float = param("float", default=0.0, ge=0, unit="N m s", doc="tip moment velocity gain (50)")
    k_mI: float = param("float", default=0.0, ge=0, unit="N m", doc="tip moment integral gain (50)")


def required_tip_wrench(p: EndEffectorParams, e_f: float, e_m: float, int_f: float, int_m: float
                        ) -> tuple[float, float]:
    """The required tip wrench of (49)-(50).

    Parameters
    ----------
    p : EndEffectorParams
    e_f, e_m : float
        Tip velocity errors yd_r(l) - yd(l) [m/s] and yd_r'(l) - yd'(l) [rad/s] at this sample.
    int_f, int_m : float
        Their time integrals up to and including this sample [m, rad].

    Returns
    -------
    f_Tr, m_Tr : float
        Required tip force [N] and moment [N m]; they set the required field's tip values
        y_r'''(l) = f_Tr / EI and y_r''(l) = -m_Tr / EI (16).
    """
    return p.k_fv * e_f + p.k_fI * int_f, p.k_mv * e_m + p.k_mI * int_m


def tip_nu(p: EndEffectorParams, int_f: float, int_m: float) -> float:
    """The end effector's accompanying function [J]: the integral terms' 1/2 k_fI (int)^2 + 1/2 k_mI (int)^2.

    With it, d nu/dt = p_B - k_fv e_f^2 - k_mv e_m^2 (p_B: the virtual power the link's tip hands over),
    so the integral terms leave the stability argument unchanged (the seed paper, after (50)).
    """
    return 0.5 * (p.k_fI * int_f**2 + p.k_mI * int_m**2)


class EndEffectorBehaviour(Behaviour):
    """The task's tip: the law (47)-(50) in the solver; massless in the plant."""

    sensor_order = 4
    units: ClassVar[dict[str, str]] = {"x": "m", "y": "m", "angle": "rad"}
    has_law = True
    large_motion_law = True

    def large_motion_sensors(self, params: EndEffectorParams) -> tuple[str, ...]:
        return ("x", "y", "angle")  # tip position and tangent angle

    def assemble(self, sub: Any, kit: Any) -> None:
        # A massless free tip: no coordinates of its own. The plant's payload (plant.payload, payload_inertia:
        # unknown to the controller) is a point mass with rotary inertia at the tip, on the tip's rows.
        m, J = kit.payload(sub)
        if m or J:
            kit.mass(kit.base_rows(sub), np.array([[m, 0.0], [0.0, J]]))

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        return kit.tip(params=sub.params, law=required_tip_wrench)

    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        carrier = kit.welded_parent(sub)
        if carrier is None or not kit.behaviour(carrier).beam:
            got = carrier.type if carrier is not None else "nothing"
            return [(f"subsystems.{sub.name}", f"the end effector must sit at the tip of a flexible link "
                                               f"(it sits on a {got})")]
        return []


TYPE = SubsystemType(
    name="end_effector",
    params=EndEffectorParams,
    base_port=Port("B", doc="attached to a link tip"),
    tip_ports=(),
    root="never",
    leaf="must",
    doc="end effector (free tip carrying the task)",
    carries_task=True,
    behaviour=EndEffectorBehaviour(),
)
