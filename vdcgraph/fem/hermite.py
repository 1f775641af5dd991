"""Hermite-cubic Euler-Bernoulli beam elements.

Each element of length ``h`` has the nodal degrees of freedom ``(w_a, theta_a, w_b, theta_b)``: lateral
displacement [m] and slope [rad] at its two ends. The shape functions interpolate ``w`` with a cubic,
which is exact for a static beam loaded at its nodes, so static deflections under end loads are exact
and natural frequencies converge at order h^4.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["element_stiffness", "element_mass", "hermite_basis", "field_matrix"]


def element_stiffness(EI: float, h: float) -> NDArray[np.float64]:
    """Bending stiffness matrix of one element.

    Parameters
    ----------
    EI : float
        Bending stiffness [N m^2].
    h : float
        Element length [m].

    Returns
    -------
    ndarray, shape (4, 4)
        ``K_e`` such that the strain energy is ``1/2 q^T K_e q`` [N/m, N, N m].
    """
    return (EI / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )


def element_mass(rho: float, h: float) -> NDArray[np.float64]:
    """Consistent mass matrix of one element.

    Parameters
    ----------
    rho : float
        Mass per unit length [kg/m].
    h : float
        Element length [m].

    Returns
    -------
    ndarray, shape (4, 4)
        ``M_e`` such that the kinetic energy is ``1/2 qd^T M_e qd``.
    """
    return (rho * h / 420.0) * np.array(
        [
            [156.0, 22 * h, 54.0, -13 * h],
            [22 * h, 4 * h * h, 13 * h, -3 * h * h],
            [54.0, 13 * h, 156.0, -22 * h],
            [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
        ]
    )


def link_matrices(rho: float, EI: float, length: float, n_elements: int
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mass and stiffness of a uniform link of ``n_elements`` equal Hermite elements, in its own nodal DOFs
    ``(w_0, theta_0, ..., w_n, theta_n)``.

    Parameters
    ----------
    rho : float
        Mass per length [kg/m].
    EI : float
        Bending stiffness [N m^2].
    length : float
        Link length [m].
    n_elements : int
        Number of elements.

    Returns
    -------
    M, K : ndarray, shape (2 n + 2, 2 n + 2)
        Consistent mass [kg, kg m, kg m^2] and stiffness [N/m, N, N m] matrices.
    """
    h = length / n_elements
    Me, Ke = element_mass(rho, h), element_stiffness(EI, h)
    nl = 2 * n_elements + 2
    M = np.zeros((nl, nl))
    K = np.zeros((nl, nl))
    for e in range(n_elements):
        s = slice(2 * e, 2 * e + 4)
        M[s, s] += Me
        K[s, s] += Ke
    return M, K


def hermite_basis(s: NDArray[np.float64] | float, h: float, derivative: int = 0) -> NDArray[np.float64]:
    """Hermite shape functions (or their x-derivatives) at local coordinates ``s`` in [0, h].

    Parameters
    ----------
    s : array_like
        Local coordinate(s) inside the element [m].
    h : float
        Element length [m].
    derivative : int
        0 for w, 1 for w', 2 for w'', 3 for w'''.

    Returns
    -------
    ndarray, shape (len(s), 4)
        Row i gives the weights of ``(w_a, theta_a, w_b, theta_b)`` for the requested quantity at s[i].
    """
    x = np.atleast_1d(np.asarray(s, dtype=float)) / h
    if derivative == 0:
        cols = [1 - 3 * x**2 + 2 * x**3, h * (x - 2 * x**2 + x**3), 3 * x**2 - 2 * x**3, h * (x**3 - x**2)]
    elif derivative == 1:
        cols = [(-6 * x + 6 * x**2) / h, 1 - 4 * x + 3 * x**2, (6 * x - 6 * x**2) / h, 3 * x**2 - 2 * x]
    elif derivative == 2:
        cols = [(-6 + 12 * x) / h**2, (-4 + 6 * x) / h, (6 - 12 * x) / h**2, (6 * x - 2) / h]
    elif derivative == 3:
        one = np.ones_like(x)
        cols = [12 * one / h**3, 6 * one / h**2, -12 * one / h**3, 6 * one / h**2]
    else:
        raise ValueError(f"derivative must be 0..3 (got {derivative})")
    return np.stack(cols, axis=1)


def field_matrix(length: float, n_elements: int, x: NDArray[np.float64], derivative: int = 0) -> NDArray[np.float64]:
    """Matrix mapping a uniform mesh's nodal DOFs to the field (or a derivative) at points ``x``.

    Parameters
    ----------
    length : float
        Beam length [m].
    n_elements : int
        Number of equal elements.
    x : array_like
        Points along the beam, 0 <= x <= length [m].
    derivative : int
        0..3, as in :func:`hermite_basis`.

    Returns
    -------
    ndarray, shape (len(x), 2 * (n_elements + 1))
        DOF order ``(w_0, theta_0, w_1, theta_1, ...)``.
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    h = length / n_elements
    elem = np.clip(np.floor(x / h).astype(int), 0, n_elements - 1)
    local = x - elem * h
    out = np.zeros((x.size, 2 * (n_elements + 1)))
    basis = hermite_basis(local, h, derivative)
    for i, e in enumerate(elem):
        out[i, 2 * e : 2 * e + 4] = basis[i]
    return out
