"""Floating-frame quantities of a Hermite beam clamped in its own frame.

A flexible link in large planar motion is described in a body frame attached at its base port, with the
frame's x axis along the beam's tangent there (the *tangent* or *clamped* frame): the deflection w(x, t)
in that frame satisfies w(0) = w'(0) = 0. Its elastic coordinates are the amplitudes eta of the
clamped-free modes of the link's Hermite mesh, w(x) = Psi(x) eta (mass-normalized:
``int rho Psi^T Psi dx = I``, ``int EI Psi''^T Psi'' dx = diag(omega^2)``).

The rigid-elastic coupling of the kinetic energy needs a few integrals of the mode shapes, computed here
by Gauss quadrature that is exact for the cubic shape functions:

- ``s = int rho Psi dx``          (first moment of the deflection: ``int rho w dx = s . eta``) [kg^(1/2) m]
- ``xs = int rho x Psi dx``        (its moment about the base: ``int rho x w dx = xs . eta``)
- ``G = int rho (l^2 - x^2)/2 Psi'^T Psi' dx``: the geometric stiffness of the centrifugal axial force
  of a unit spin about the base, N(x) = rho omega^2 (l^2 - x^2) / 2 [kg m].

Both the plant and (later) the controller may use this module; neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vdcgraph.fem.hermite import field_matrix, hermite_basis, link_matrices

__all__ = ["ClampedModes", "clamped_modes"]

# 4-point Gauss-Legendre on [0, 1]: exact for polynomials of degree 7 (the integrand of G is degree 6).
_GX, _GW = np.polynomial.legendre.leggauss(4)
_GX = 0.5 * (_GX + 1.0)
_GW = 0.5 * _GW


@dataclass(frozen=True)
class ClampedModes:
    """Clamped-free modes of one link and their floating-frame integrals.

    Attributes
    ----------
    length : float
        Link length l [m].
    n_elements : int
        Hermite elements of the mesh the modes come from.
    omega : ndarray, shape (k,)
        Clamped-free natural frequencies [rad/s], ascending.
    V : ndarray, shape (2 * n_elements, k)
        Mode shapes as nodal DOFs ``(w_1, theta_1, ..., w_n, theta_n)`` (node 0 clamped).
    s, xs : ndarray, shape (k,)
        ``int rho Psi dx`` and ``int rho x Psi dx``.
    G : ndarray, shape (k, k)
        ``int rho (l^2 - x^2)/2 Psi'^T Psi' dx``: centrifugal geometric stiffness per unit spin squared.
    tip, tip_slope : ndarray, shape (k,)
        ``Psi(l)`` and ``Psi'(l)``: the tip deflection [m] and slope [rad] of each mode.
    mass : float
        ``rho l`` [kg].
    """

    length: float
    n_elements: int
    omega: NDArray[np.float64]
    V: NDArray[np.float64]
    s: NDArray[np.float64]
    xs: NDArray[np.float64]
    G: NDArray[np.float64]
    tip: NDArray[np.float64]
    tip_slope: NDArray[np.float64]
    mass: float

    def field(self, x: NDArray[np.float64], derivative: int = 0) -> NDArray[np.float64]:
        """``(len(x), k)``: the modes' deflection (or its x-derivative) at points ``x`` in [0, l] [m]."""
        return field_matrix(self.length, self.n_elements, x, derivative)[:, 2:] @ self.V


def clamped_modes(rho: float, EI: float, length: float, n_elements: int, n_modes: int | None = None) -> ClampedModes:
    """Clamped-free modes of a uniform Hermite beam and the integrals of the floating frame.

    Parameters
    ----------
    rho : float
        Mass per unit length [kg/m].
    EI : float
        Bending stiffness [N m^2].
    length : float
        Link length [m].
    n_elements : int
        Number of equal Hermite elements.
    n_modes : int, optional
        Modes kept (the lowest); default all ``2 * n_elements``.

    Returns
    -------
    ClampedModes
    """
    n_el = int(n_elements)
    h = length / n_el
    M, K = link_matrices(rho, EI, length, n_el)
    # Clamp node 0 (w(0) = w'(0) = 0 in the tangent frame).
    M, K = M[2:, 2:], K[2:, 2:]
    import scipy.linalg  # here, not at import: a cached model (vdcgraph.simulation.cache) never needs scipy

    lam, V = scipy.linalg.eigh(K, M)
    k = V.shape[1] if n_modes is None else min(int(n_modes), V.shape[1])
    lam, V = lam[:k], V[:, :k]
    # Fix each mode's sign: positive tip deflection (reproducible, independent of LAPACK).
    V = V * np.where(V[-2] < 0.0, -1.0, 1.0)

    # Gauss quadrature element by element on the full (unclamped) DOF vector, then drop node 0.
    xg = (np.arange(n_el)[:, None] + _GX[None, :]).ravel() * h
    wg = np.tile(_GW * h, n_el)
    N0 = field_matrix(length, n_el, xg, 0)[:, 2:] @ V
    N1 = field_matrix(length, n_el, xg, 1)[:, 2:] @ V
    s = rho * (wg @ N0)
    xs = rho * ((wg * xg) @ N0)
    axial = rho * 0.5 * (length**2 - xg**2)
    G = N1.T @ ((wg * axial)[:, None] * N1)
    end = hermite_basis(np.array([h]), h, 0)[0], hermite_basis(np.array([h]), h, 1)[0]
    tip = end[0][2] * V[-2] + end[0][3] * V[-1]
    tip_slope = end[1][2] * V[-2] + end[1][3] * V[-1]
    return ClampedModes(length=float(length), n_elements=n_el, omega=np.sqrt(np.maximum(lam, 0.0)), V=V, s=s,
                        xs=xs, G=0.5 * (G + G.T), tip=tip, tip_slope=tip_slope, mass=float(rho * length))
