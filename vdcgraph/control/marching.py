"""The paper's Section 4 algorithm: the required field of a flexible link, marched from tip to base.

The required field y_r solves ``rho y_r_tt + EI y_r'''' + k_v (y_r_t - y_t) = 0`` (12). Given its tip
values (y_r, y_r', y_r'', y_r''' at x = l) and the stored fields of the two previous samples, the
discrete algorithm marches it node by node from j = N to j = 0 with explicit backward Euler steps.
The printed (41)-(43) carry typos; this is the corrected form of docs/theory.md section 2.

For given histories the march is linear: the controllers built on it are compiled once into a single
matrix (:mod:`vdcgraph.control.linear`), so the 1 kHz loop never runs this node loop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["march", "march_known_motion"]


def _march(tip: NDArray[np.float64], N: int, dx: float,
           fourth: Callable[[int, float], float]) -> tuple[NDArray[np.float64], float, float, float]:
    """Explicit backward-Euler march (41)-(44) from node N to node 0; ``fourth(j, y_j)`` is y_r'''' there."""
    Y = np.empty(N + 1)
    y, yp, ypp, yppp = (float(v) for v in tip)
    for j in range(N, -1, -1):
        Y[j] = y
        if j == 0:
            break
        y4 = fourth(j, y)
        # (41)-(44), corrected: every right-hand side is taken at node j.
        y, yp, ypp, yppp = y - dx * yp, yp - dx * ypp, ypp - dx * yppp, yppp - dx * y4
    return Y, yp, ypp, yppp


def march(
    tip: NDArray[np.float64],
    Y1: NDArray[np.float64],
    Y2: NDArray[np.float64],
    yd_field: NDArray[np.float64],
    rho: float,
    EI: float,
    k_v: float,
    length: float,
    dT: float,
) -> tuple[NDArray[np.float64], float, float, float]:
    """March the required field from the tip (node N) to the base (node 0) at one sample k.

    Parameters
    ----------
    tip : ndarray, shape (4,)
        ``y_r(l), y_r'(l), y_r''(l), y_r'''(l)`` at sample k [m, -, 1/m, 1/m^2].
    Y1, Y2 : ndarray, shape (N + 1,)
        Stored required field at samples k-1 and k-2 [m], node j at x = j l / N.
    yd_field : ndarray, shape (N + 1,)
        Actual lateral velocity at the nodes [m/s] (used only when ``k_v > 0``).
    rho : float
        Mass per length [kg/m].
    EI : float
        Bending stiffness [N m^2].
    k_v : float
        Distributed damping gain of the virtual beam [N s/m^2].
    length : float
        Link length [m].
    dT : float
        Control period [s].

    Returns
    -------
    Y : ndarray, shape (N + 1,)
        Required field at sample k [m].
    yp0, ypp0, yppp0 : float
        y_r'(0), y_r''(0), y_r'''(0) at sample k.
    """
    N = Y1.size - 1

    def fourth(j: int, y: float) -> float:
        yd_r = (y - Y1[j]) / dT  # (45)
        ydd_r = (y - 2.0 * Y1[j] + Y2[j]) / dT**2  # (46)
        return -(rho * ydd_r + k_v * (yd_r - yd_field[j])) / EI  # (40)

    return _march(tip, N, length / N, fourth)


def march_known_motion(tip: NDArray[np.float64], ydd_r: NDArray[np.float64], EI: float, rho: float,
                       length: float) -> tuple[NDArray[np.float64], float, float, float]:
    """The spatial march alone, with the required accelerations at the nodes given (k_v = 0).

    This is the paper's march fed with exact data: its error is the O(dx) of explicit Euler,
    separate from the sideways amplification of the time-discrete :func:`march`.
    """
    N = ydd_r.size - 1
    return _march(tip, N, length / N, lambda j, y: -rho * ydd_r[j] / EI)  # (40)
