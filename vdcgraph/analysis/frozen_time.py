"""Frozen-time spectral radius of a large-motion closed loop along its trajectory (docs/theory.md 6b).

The large-motion plant is nonlinear, so it has no one-sample matrix: ``vdcgraph stability`` certifies
the robot's small-motion model (its linearization at rest). Along a run, this module *freezes* the loop
at chosen samples k: the plant's one-sample map ``x+ = f(x, u)`` and its measurement ``y = h(x)`` are
linearized about the run's (x_k, u_k) by central differences, joined with the controller's one matrix
(the pivot law of one link is linear in its state, the measurements and the reference; the chain law's
coefficients follow the desired joint angles, so its step is linearized by central differences too, about
the run's controller state, measurement and reference row at that sample), and the spectral radius of the
resulting closed-loop matrix is reported, with the controller's structural unit
eigenvalues set aside as in :mod:`vdcgraph.analysis.stability`.

**This is not a certificate of the time-varying loop**: a loop whose every frozen matrix is stable can
still be unstable when the matrices change fast enough. It shows how far the spinning, deflected robot
is from the certified one, and a run over the same trajectory (``simulate``) is what confirms it.

The differences use a step of 1e-6 (scaled by each coordinate's size) with the plant's implicit step
iterated to a tighter tolerance (1e-13 instead of 1e-8, or 1e-12, 1e-11 where a spinning chain's
iteration stalls above it) while it is linearized, so that the iteration's stopping error does not enter
the derivative.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.analysis.stability import _structural

__all__ = ["FrozenCurve", "controller_matrix", "frozen_time_radius", "frozen_closed_loop"]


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
def _tight_newton(plant: Any, tol: float = 1e-13) -> Iterator[None]:
    """Iterate the large-motion plant's implicit step to ``tol`` while linearizing it."""
    import vdcgraph.plant.large_motion as lm

    old = lm._NEWTON_TOL
    lm._NEWTON_TOL = tol
    try:
        yield
    finally:
        lm._NEWTON_TOL = old


def controller_matrix(controller: Any, s: NDArray[np.float64], y: NDArray[np.float64], ref: NDArray[np.float64],
                      rel_step: float = 1e-6) -> NDArray[np.float64]:
    """The controller's one-sample matrix ``[s+; u] = M [s; y]`` about ``(s, y)`` at the reference row ``ref``
    (central differences of its ``step``; exact for a law affine in s and y).

    Parameters
    ----------
    controller : object with ``step(s, y, ref, u)``, ``n_state``, ``input_names``
    s, y, ref : ndarray
        The state before the step, the measurements and the reference row of the sample.
    rel_step : float
        Step, times ``max(1, |.|)`` of each entry.
    """
    n_c, n_m, n_u = s.size, y.size, len(controller.input_names)
    M = np.zeros((n_c + n_u, n_c + n_m))

    def run(sv: NDArray[np.float64], yv: NDArray[np.float64]) -> NDArray[np.float64]:
        s2, u = sv.copy(), np.zeros(n_u)
        controller.step(s2, yv, ref, u)
        return np.concatenate([s2, u])

    z = np.concatenate([s, y])
    for i in range(z.size):
        h = rel_step * max(1.0, abs(z[i]))
        zp, zm = z.copy(), z.copy()
        zp[i] += h
        zm[i] -= h
        M[:, i] = (run(zp[:n_c], zp[n_c:]) - run(zm[:n_c], zm[n_c:])) / (2 * h)
    return M


def frozen_closed_loop(plant: Any, controller: Any, x: NDArray[np.float64], u: NDArray[np.float64],
                       rel_step: float = 1e-6, *, M: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """The closed-loop one-sample matrix of ``[x_plant, s_controller]`` frozen at the plant state ``x`` and
    held command ``u``.

    Parameters
    ----------
    plant : LargeMotionPlant
    controller : LinearController or a controller with ``n_state``
        A controller compiled to one matrix (``[s+; u; log] = M [s; y; r]``), or any controller when ``M``
        is given.
    x, u : ndarray
        The plant state and the command held over the sample.
    M : ndarray, optional
        The controller's ``[s+; u] = M [s; y]`` (:func:`controller_matrix`); default: ``controller.M``.
    rel_step : float
        Central-difference step, times ``max(1, |x_i|)`` (and ``max(1, |u_j|)``).
    """
    for tol in _TOLERANCES:
        try:
            return _frozen_closed_loop(plant, controller, x, u, rel_step, M, tol)
        except FloatingPointError:  # a spinning chain's stiff modes: the iteration stalls above 1e-13
            if tol == _TOLERANCES[-1]:
                raise
    raise AssertionError("unreachable")  # pragma: no cover


# Newton tolerances tried in turn while linearizing (the tightest that converges at every perturbed state).
_TOLERANCES = (1e-13, 1e-12, 1e-11)


def _frozen_closed_loop(plant: Any, controller: Any, x: NDArray[np.float64], u: NDArray[np.float64],
                        rel_step: float, M: NDArray[np.float64] | None, tol: float) -> NDArray[np.float64]:
    n_p, n_c, n_u = x.size, controller.n_state, u.size
    n_m = plant.measure(x).size
    Ax = np.zeros((n_p, n_p))
    Au = np.zeros((n_p, n_u))
    Cy = np.zeros((n_m, n_p))
    with _tight_newton(plant, tol):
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
    M = controller.M if M is None else M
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
    s_before: dict[int, NDArray[np.float64]] = {}
    compiled = hasattr(C, "M")
    ref = C.reference(np.arange(steps[-1] + 1) * dt)
    wanted = set(steps)

    def observer(k: int, x: NDArray[np.float64], s: NDArray[np.float64], y: NDArray[np.float64],
                 u: NDArray[np.float64]) -> None:
        if k + 1 in wanted:  # the state after step k is the state before step k + 1
            s_before[k + 1] = s.copy()
        if k in wanted:
            keep[k] = np.concatenate([x, u, y])

    s0 = C.initial_state(P.measure(P.initial_state()))
    simulate(model, duration=T, plant=P, controller=C, observer=observer)
    radius = []
    n_p = P.initial_state().size
    for k in steps:
        x, u, y = keep[k][:n_p], keep[k][n_p:n_p + len(C.input_names)], keep[k][n_p + len(C.input_names):]
        Mc = None if compiled else controller_matrix(C, s_before.get(k, s0), y, ref[k])
        A = frozen_closed_loop(P, C, x, u, M=Mc)
        lam = np.linalg.eigvals(A)
        live = np.ones(lam.size, dtype=bool)
        live[list(_structural(A, lam, n_p))] = False
        radius.append(float(np.abs(lam[live]).max()))
    return FrozenCurve(t=np.array(steps) * dt, radius=np.array(radius))
