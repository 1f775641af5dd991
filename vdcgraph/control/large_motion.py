"""VDC of a flexible link whose frame turns through any angle (docs/theory.md section 6b).

The large-motion plant (``plant: {model: large_motion}``) measures each link's deflection in its body
frame, tangent at the base (``w(0) = w'(0) = 0``), and the frame's angle phi of any size. The link's law in
that frame (section 6b) is the seed paper's law (12) with the frame's required angular acceleration as a
known distributed inertial load ``-rho x phi_r,tt``; lifting the body-frame field by the frame's rigid
motion, ``Y_r(x) = x phi_r + y_r(x)``, turns it into the law of today's solver exactly, with the same
tip values, base wrench and accompanying function. So the large-motion controller is today's graph
solver (:mod:`vdcgraph.control.solver`, series or marching) acting on the *lifted* measurements

    Y(0) = 0,  Y'(0) = phi,  Y(l) = l phi + w(l),  Y'(l) = phi + w'(l),

with the tip task as the arc length of the tip along its circle (``y_d = l theta_d``). The lift is exact
in phi (no small-angle approximation anywhere: the frame may turn by any angle) and drops only the spin
terms of the body-frame equation (the centrifugal softening ``rho omega^2 w`` and the stiffening
``(N w')'``), of relative size ``(omega / omega_1)^2`` (section 6b, measured there).

Supported (``vdcgraph.graph.limits``, rule 8): a pivot base carrying one flexible link (orientation +1)
with the end effector at its tip. The chain with joints whose frames translate (two links) needs the
frame-to-frame maps U of section 6b and is refused with a located error until it exists.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.control.large_chain import ChainLargeVDC, build_chain_controller
from vdcgraph.control.linear import LinearController, compile_linear
from vdcgraph.control.solver import GraphVDC, build_graph_solver

__all__ = ["LargeMotionVDC", "build_large_motion_controller", "lift_matrix"]


def lift_matrix(model: Any) -> NDArray[np.float64]:
    """The lift from the large-motion measurements to the lifted ones of today's solver.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        A pivot base carrying one flexible link (``graph.limits`` rule 8).

    Returns
    -------
    ndarray, shape (n_small, n_large)
        ``y_small = L y_large``: the lifted ``Y(0) = 0`` [m], ``Y'(0) = phi`` [rad],
        ``Y(l) = l phi + w(l)`` [m], ``Y'(l) = phi + w'(l)`` [rad] (section 6b).
    """
    from vdcgraph.graph import signals

    small = signals.sensor_signals(model)
    large = signals.large_motion_sensor_signals(model)
    at = {(s.subsystem, s.quantity): i for i, s in enumerate(large)}
    root = model.subsystems[model.root]
    link = next(s for s in model.subsystems if s.type == "flexible_link")
    i_phi = at[(root.index, "phi")]
    L = np.zeros((len(small), len(large)))
    for r, s in enumerate(small):
        if s.quantity == "y0":
            continue  # the pin holds the base: Y(0) = 0
        if s.quantity == "yp0":
            L[r, i_phi] = 1.0
        elif s.quantity == "yl":
            L[r, i_phi] = float(link.params.length)
            L[r, at[(link.index, "yl")]] = 1.0
        elif s.quantity == "ypl":
            L[r, i_phi] = 1.0
            L[r, at[(link.index, "ypl")]] = 1.0
        else:  # pragma: no cover - graph.limits rule 8 admits a single link on a pivot only
            raise NotImplementedError(f"no lift for the measurement {s.name!r}")
    return L


@dataclass
class LargeMotionVDC:
    """Readable large-motion VDC step: lift the measurements (section 6b), then today's solver.

    Attributes
    ----------
    inner : GraphVDC
        Today's readable solver of the same robot (its small-motion signal layout).
    L : ndarray
        :func:`lift_matrix`.
    length : float
        The link's length l [m] (the task's arc radius).
    """

    inner: GraphVDC
    L: NDArray[np.float64]
    length: float

    def __post_init__(self) -> None:
        self.n_meas = self.L.shape[1]
        self.input_names = self.inner.input_names
        self.log_names = self.inner.log_names

    @property
    def n_state(self) -> int:
        return self.inner.n_state

    @property
    def n_ref(self) -> int:
        return self.inner.n_ref

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """The solver's reference rows: the tip's arc length along its circle, ``l theta_d(t)`` [m]."""
        return self.inner.reference(t)

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        """At rest, from the lifted measurements."""
        return self.inner.initial_state(self.L @ meas)

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """One sample: ``inner.step`` on the lifted measurements ``L y``."""
        self.inner.step(s, self.L @ meas, ref, u, log)

    def desired_tip(self, ref: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Desired tip position in the plane [m] from reference rows: on the circle of radius l about the
        pin (at the origin; the plant starts straight along +x), at the angle ``y_d / l``."""
        theta = ref[:, 0] / self.length
        return self.length * np.cos(theta), self.length * np.sin(theta)


def build_large_motion_controller(model: Any, dT: float, *, compiled: bool = True
                                  ) -> LargeMotionVDC | LinearController | ChainLargeVDC:
    """The large-motion VDC controller of a robot (``plant: {model: large_motion}``, ``controller: vdc``).

    A pivot base with one link: today's solver on the lifted measurements (this module). A pivot base
    carrying a chain of links and joints: the chain law of :mod:`vdcgraph.control.large_chain` (its
    coefficients vary with the desired joint angles, so it is not compiled to one matrix).

    Parameters
    ----------
    model : vdcgraph.graph.Model
    dT : float
        Control period [s].
    compiled : bool
        Compile the (linear) readable step of the pivot law to one matrix (default) or return it.
    """
    if sum(bool(s.type_info.behaviour.beam) for s in model.subsystems) > 1:  # a chain (rule 8)
        return build_chain_controller(model, dT)
    inner = build_graph_solver(model, dT)
    link = next(s for s in model.subsystems if s.type == "flexible_link")
    ctrl = LargeMotionVDC(inner=inner, L=lift_matrix(model), length=float(link.params.length))
    if not compiled:
        return ctrl
    return compile_linear(ctrl, n_meas=ctrl.n_meas, n_u=len(ctrl.input_names), n_log=len(ctrl.log_names))
