"""Frozen-time spectral radius of a large-motion closed loop along its trajectory (docs/theory.md 6b).

The large-motion plant is nonlinear, so it has no one-sample matrix: ``vdcgraph stability`` certifies
the robot's small-motion model (its linearization at rest). Along a run, this module *freezes* the loop
at chosen samples k: the plant's one-sample map ``x+ = f(x, u)`` and its measurement ``y = h(x)`` are
linearized about the run's (x_k, u_k) by central differences, joined with the controller's one matrix
(the large-motion VDC law is linear in its state, the measurements and the reference), and the spectral
radius of the resulting closed-loop matrix is reported, with the controller's structural unit
eigenvalues set aside as in :mod:`vdcgraph.analysis.stability`.

**This is not a certificate of the time-varying loop**: a loop whose every frozen matrix is stable can
still be unstable when the matrices change fast enough. It shows how far the spinning, deflected robot
is from the certified one, and a run over the same trajectory (``simulate``) is what confirms it.

The differences use a step of 1e-6 (scaled by each coordinate's size) with the plant's implicit step
iterated to a tighter tolerance (1e-13 instead of 1e-8) while it is linearized, so that the iteration's
stopping error does not enter the derivative.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.analysis.stability import _structural

__all__ = ["FrozenCurve", "frozen_time_radius", "frozen_closed_loop"]


@dataclass(frozen=True)
class FrozenCurve:
    """Spectral radius of the frozen closed loop at sample times.

    Attributes
    ----------
    t : ndarray
        Times [s].
    radius : ndarray
        Spectral radius per sample at each time (structural unit eigenvalues set aside).
    """

    t: NDArray[np.float64]
    radius: NDArray[np.float64]

    def text(self) -> str:
        lines = ["frozen-time spectral radius (NOT a certificate of the time-varying loop):"]
        lines += [f"  t = {t:6.3f} s   {r:.6f}" for t, r in zip(self.t, self.radius)]
        return "\n".join(lines)


@contextmanager
def _tight_newton(plant: Any) -> Iterator[None]:
    """Iterate the large-motion plant's implicit step to 1e-13 while linearizing it."""
    import vdcgraph.plant.large_motion as lm

    old = lm._NEWTON_TOL
    lm._NEWTON_TOL = 1e-13
    try:
        yield
    finally:
        lm._NEWTON_TOL = old


def frozen_closed_loop(plant: Any, controller: Any, x: NDArray[np.float64], u: NDArray[np.float64],
                       rel_step: float = 1e-6) -> NDArray[np.float64]:
    """The closed-loop one-sample matrix of ``[x_plant, s_controller]`` frozen at the plant state ``x`` and
    held command ``u``.

    Parameters
    ----------
    plant : LargeMotionPlant
    controller : LinearController
        A controller compiled to one matrix (``[s+; u; log] = M [s; y; r]``).
    x, u : ndarray
        The plant state and the command held over the sample.
    rel_step : float
        Central-difference step, times ``max(1, |x_i|)`` (and ``max(1, |u_j|)``).
    """
    n_p, n_c, n_m, n_u = x.size, controller.n_state, controller.n_meas, u.size
    Ax = np.zeros((n_p, n_p))
    Au = np.zeros((n_p, n_u))
    Cy = np.zeros((n_m, n_p))
    with _tight_newton(plant):
        for i in range(n_p):
            h = rel_step * max(1.0, abs(x[i]))
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            Cy[:, i] = (plant.measure(xp) - plant.measure(xm)) / (2 * h)
            plant.step(xp, u)
            plant.step(xm, u)
            Ax[:, i] = (xp - xm) / (2 * h)
        for j in range(n_u):
            h = rel_step * max(1.0, abs(u[j]))
            up, um = u.copy(), u.copy()
            up[j] += h
            um[j] -= h
            xp, xm = x.copy(), x.copy()
            plant.step(xp, up)
            plant.step(xm, um)
            Au[:, j] = (xp - xm) / (2 * h)
    M = controller.M
    Mss, Msy = M[:n_c, :n_c], M[:n_c, n_c:n_c + n_m]
    Mus, Muy = M[n_c:n_c + n_u, :n_c], M[n_c:n_c + n_u, n_c:n_c + n_m]
    return np.block([[Ax + Au @ Muy @ Cy, Au @ Mus], [Msy @ Cy, Mss]])


def frozen_time_radius(model: Any, times: Sequence[float], *, duration: float | None = None) -> FrozenCurve:
    """Frozen-time spectral radius of a large-motion VDC robot at ``times`` along its run.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        ``plant: {model: large_motion}``, ``controller: {type: vdc}``.
    times : sequence of float
        Where to freeze [s], within the run.
    duration : float, optional
        Length of the run [s]; default just past the last time.
    """
    from vdcgraph import control
    from vdcgraph.plant import build_plant
    from vdcgraph.simulation.runner import simulate

    dt = float(model.simulation.dt)
    steps = sorted({round(t / dt) for t in times})
    T = duration if duration is not None else (steps[-1] + 2) * dt
    P = build_plant(model)
    C = control.build(model)
    keep: dict[int, NDArray[np.float64]] = {}

    def observer(k: int, x: NDArray[np.float64], s: NDArray[np.float64], y: NDArray[np.float64],
                 u: NDArray[np.float64]) -> None:
        if k in steps:
            keep[k] = np.concatenate([x, u])

    simulate(model, duration=T, plant=P, controller=C, observer=observer)
    radius = []
    n_p = P.initial_state().size
    for k in steps:
        x, u = keep[k][:n_p], keep[k][n_p:]
        A = frozen_closed_loop(P, C, x, u)
        lam = np.linalg.eigvals(A)
        live = np.ones(lam.size, dtype=bool)
        live[list(_structural(A, lam, n_p))] = False
        radius.append(float(np.abs(lam[live]).max()))
    return FrozenCurve(t=np.array(steps) * dt, radius=np.array(radius))
