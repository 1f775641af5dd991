"""A baseline law to compare VDC with: rigid-body computed torque at a pivot (docs/theory.md section 6b).

The flexible link is treated as a rigid rod about the pin (inertia ``J = rho l^3 / 3``); the hub torque is

    m_B = J theta_d,tt + LP[ J (2 zeta_c w_c (theta_d,t - omega) + w_c^2 (theta_d - phi)) ],

on the measured hub angle phi and rate omega (collocated, but blind to the deflection: it tracks the tip
worse during the move; docs/large_motion.md, "Versus doing nothing", for what it leaves after it). LP is the robot's own ``controller.base_damper`` low-pass cascade (the VDC law filters
its hub velocity error the same way): unfiltered, a rate feedback at the massless pin excites the stiff
modes at every sample and the loop diverges at any useful gain. ``theta_d = y_d / l`` is the tip task of a
``plant: {model: large_motion}`` robot read as the hub angle. Not a VDC law: no stability certificate, no
audit; it exists to measure what the flexible law buys ("versus doing nothing", issue 15).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.solver import _cascade, _damper
from vdcgraph.control.trajectory import trajectory_jet

__all__ = ["RigidComputedTorque"]


@dataclass
class RigidComputedTorque:
    """Rigid-body computed torque for a pivot base carrying one flexible link (module notes).

    Attributes
    ----------
    trajectory : trajectory config
        The task's tip arc length y_d(t) [m].
    length, rho : float
        The link's length l [m] and mass per length [kg/m].
    i_phi, i_omega : int
        Positions of the hub angle [rad] and rate [rad/s] among the measurements.
    n_meas : int
        Number of measurements.
    w_c, zeta_c : float
        Closed-loop natural frequency [rad/s] and damping ratio of the rigid error dynamics.
    """

    trajectory: Any
    length: float
    rho: float
    i_phi: int
    i_omega: int
    n_meas: int
    pole: float | None = None  # the low-pass cascade's pole (None: no filter)
    order: int = 0
    w_c: float = 2.0
    zeta_c: float = 1.0
    input_names: tuple[str, ...] = ("m_B",)
    log_names: tuple[str, ...] = ("theta_d", "m_B")

    @property
    def inertia(self) -> float:
        """The rigid rod's inertia about the pin, rho l^3 / 3 [kg m^2]."""
        return self.rho * self.length**3 / 3.0

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rows of the desired tip arc length y_d [m] and its first two time derivatives."""
        return trajectory_jet(self.trajectory, t, 2).T.copy()

    @property
    def n_state(self) -> int:
        return self.order

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """At rest: the filter states at zero."""
        return np.zeros(self.order)

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """The hub torque of the module notes [N m]."""
        th, thd, thdd = ref[:3] / self.length
        e, ed = th - meas[self.i_phi], thd - meas[self.i_omega]
        fb = _cascade(s, slice(0, self.order), self.pole, 2.0 * self.zeta_c * self.w_c * ed + self.w_c**2 * e)
        u[0] = self.inertia * (thdd + fb)
        if log is not None:
            log[:] = th, u[0]

    def desired_tip(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Desired tip position in the plane [m]: on the circle of radius l, at the angle y_d / l."""
        theta = ref[:, 0] / self.length
        return self.length * np.cos(theta), self.length * np.sin(theta)

    @classmethod
    def of(cls, model: Any, **gains: float) -> RigidComputedTorque:
        """The law for a robot accepted by rule 8 of ``vdcgraph.graph.limits`` (pivot base, one link)."""
        from vdcgraph.graph import signals

        at = {(s.subsystem, s.quantity): i for i, s in enumerate(signals.large_motion_sensor_signals(model))}
        root = model.subsystems[model.root]
        link = next(s for s in model.subsystems if s.type == "flexible_link")
        pole, order = _damper(model.controller.base_damper, float(model.simulation.dt))
        return cls(trajectory=model.task.trajectory, length=float(link.params.length), rho=float(link.params.rho),
                   i_phi=at[(root.index, "phi")], i_omega=at[(root.index, "omega")], n_meas=len(at),
                   pole=pole, order=order, **gains)


def rigid_two_link_torques(m: float, L: float, th: NDArray[np.float64], q: NDArray[np.float64]
                           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Closed-form inverse dynamics of two rigid rods on a pin (docs/theory.md section 6, "Rigid two-link").

    Rods of mass m [kg] and length L [m] (I = m L^2 / 3 about the own joint, h = m L^2 / 2); shoulder
    angle theta, elbow q:

        tau1 = (2I + m L^2 + 2h cos q) theta_tt + (I + h cos q) q_tt - h sin q (2 theta_t q_t + q_t^2),
        tau2 = (I + h cos q) theta_tt + I q_tt + h sin q theta_t^2.

    Parameters
    ----------
    m, L : float
        Each rod's mass [kg] and length [m].
    th, q : ndarray, shape (3, n)
        Angle, rate and acceleration of the shoulder and the elbow [rad, rad/s, rad/s^2].

    Returns
    -------
    tau1, tau2 : ndarray
        Shoulder and elbow torques [N m].
    """
    I, h = m * L**2 / 3.0, m * L**2 / 2.0
    c, s = np.cos(q[0]), np.sin(q[0])
    tau1 = (2 * I + m * L**2 + 2 * h * c) * th[2] + (I + h * c) * q[2] - h * s * (2 * th[1] * q[1] + q[1] ** 2)
    tau2 = (I + h * c) * th[2] + I * q[2] + h * s * th[1] ** 2
    return tau1, tau2


@dataclass
class RigidComputedTorqueTwoLink:
    """Rigid-body computed torque for two equal links on a pivot and an elbow (the chain of
    robots/two_link_large.yaml), blind to the deflection:
    ``tau = M(q_d) (qdd_d + LP[2 zeta_c w_c e_t + w_c^2 e]) + c(q_d, q_d,t)`` with the closed-form rigid
    two-link model (:func:`rigid_two_link_torques`), e the error of the measured hub angle and elbow, LP the
    robot's ``base_damper`` cascade on each joint's feedback. (The model is evaluated on the desired motion:
    with the measured rates in its Coriolis terms, rate feedback at the massless elbow excites the stiff
    modes at every sample and the plant's step fails within 4 s, even with w_c = 0.)

    Attributes
    ----------
    chain : ChainLargeVDC
        The VDC law of the same robot, for its reference rows (desired angles) and desired tip.
    """

    chain: Any
    mass: float
    length: float
    i_meas: tuple[int, int, int, int]  # hub angle, hub rate, elbow angle, elbow rate
    pole: float | None = None
    order: int = 0
    w_c: float = 5.0
    zeta_c: float = 1.0
    input_names: tuple[str, ...] = ("m_B", "elbow.tau")

    @property
    def log_names(self) -> tuple[str, ...]:
        return ("theta_d", "q_d") + self.input_names

    @property
    def n_state(self) -> int:
        return 2 * self.order

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.chain.reference(t)

    def desired_tip(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.chain.desired_tip(ref)

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros(self.n_state)

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        qd = self.chain.desired_angles(ref)  # (2, J): hub, elbow
        i_th, i_w, i_q, i_qd = self.i_meas
        y = (meas[i_th], meas[i_w]), (meas[i_q], meas[i_qd])
        acc = []
        for k in range(2):
            e, ed = qd[k, 0] - y[k][0], qd[k, 1] - y[k][1]
            blk = slice(k * self.order, (k + 1) * self.order)
            acc.append(qd[k, 2] + _cascade(s, blk, self.pole, 2.0 * self.zeta_c * self.w_c * ed + self.w_c**2 * e))
        th = np.array([[qd[0, 0]], [qd[0, 1]], [acc[0]]])
        q = np.array([[qd[1, 0]], [qd[1, 1]], [acc[1]]])
        t1, t2 = rigid_two_link_torques(self.mass, self.length, th, q)
        u[0], u[1] = t1[0], t2[0]
        if log is not None:
            log[:] = qd[0, 0], qd[1, 0], u[0], u[1]

    @classmethod
    def of(cls, model: Any, **gains: float) -> RigidComputedTorqueTwoLink:
        """The law for a pivot, two equal links and an elbow (robots/two_link_large.yaml)."""
        from vdcgraph.control.large_chain import build_chain_controller
        from vdcgraph.graph import signals

        dt = float(model.simulation.dt)
        chain = build_chain_controller(model, dt)
        at = {s.name: i for i, s in enumerate(signals.large_motion_sensor_signals(model))}
        root = model.subsystems[model.root].name
        joint = chain.joints[0].name
        ln = chain.links[0]
        pole, order = _damper(model.controller.base_damper, dt)
        return cls(chain=chain, mass=ln.rho * ln.length, length=ln.length,
                   i_meas=(at[f"{root}.phi"], at[f"{root}.omega"], at[f"{joint}.q"], at[f"{joint}.qd"]),
                   pole=pole, order=order, input_names=("m_B", f"{joint}.tau"), **gains)
