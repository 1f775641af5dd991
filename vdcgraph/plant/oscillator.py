"""Exact zero-order-hold propagation of a linear second-order system in its modes (pure functions).

The large-motion plant (:mod:`vdcgraph.plant.large_motion`) integrates the linear part of its dynamics,
M0 q_tt + D0 q_t + K q = G with G held over a step, exactly: in the M0-orthonormal modes q = Phi z of
(K, M0) every coordinate obeys

    z_tt + 2 zeta Omega z_t + Omega^2 z = g,        g = Phi^T G,

whose flow over a step h with g constant is a 2x2 linear map plus the response to g. The rigid modes
(Omega = 0) are the double integrator z1 = z0 + h z0_t + h^2/2 g. The small-motion plant computes the
same coefficients with a matrix exponential per mode (:func:`vdcgraph.plant.modal.zoh`); here they are
closed forms, vectorized over the modes, because the large-motion plant recomputes them every period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["OscillatorStep", "oscillator_step", "split_modes"]


@dataclass(frozen=True)
class OscillatorStep:
    """One step h of z_tt + 2 zeta Omega z_t + Omega^2 z = g (g held), per mode.

    ``z1 = a11 z0 + a12 z0_t + b1 g``, ``z1_t = a21 z0 + a22 z0_t + b2 g``.

    Attributes
    ----------
    a11, a12, a21, a22 : ndarray
        Free response [-, s, 1/s, -].
    b1, b2 : ndarray
        Response to a unit held force [s^2, s].
    """

    a11: NDArray[np.float64]
    a12: NDArray[np.float64]
    a21: NDArray[np.float64]
    a22: NDArray[np.float64]
    b1: NDArray[np.float64]
    b2: NDArray[np.float64]


def oscillator_step(omega: NDArray[np.float64], zeta: NDArray[np.float64] | float, h: float) -> OscillatorStep:
    """Exact step of damped oscillators under a held force (closed form, any damping).

    Parameters
    ----------
    omega : ndarray
        Undamped natural frequencies Omega >= 0 [rad/s]; Omega = 0 is a free mass (then zeta is ignored).
    zeta : ndarray or float
        Damping ratios >= 0 [-] (under-, critically and over-damped alike).
    h : float
        Step [s].

    Returns
    -------
    OscillatorStep

    Notes
    -----
    With sigma = zeta Omega and beta^2 = Omega^2 (1 - zeta^2), the free response is
    e^(-sigma h) [cos(beta h) + sigma s, s; -Omega^2 s, cos(beta h) - sigma s] with s = sin(beta h)/beta
    (cosh and sinh for beta^2 < 0, h at beta = 0); the held force adds b2 = e^(-sigma h) s and
    b1 = (1 - a11) / Omega^2, its numerator formed without cancellation (1 - e^(-sigma h) by expm1,
    1 - cos by 2 sin^2), so that a soft mode (Omega h << 1) keeps its digits.
    """
    w = np.asarray(omega, dtype=float)
    z = np.broadcast_to(np.asarray(zeta, dtype=float), w.shape)
    rigid = w == 0.0
    if z.max(initial=0.0) < 1.0:  # all under-damped: the common case, without the masked branches
        w_safe = np.where(rigid, 1.0, w)
        sig = z * w
        b = w * np.sqrt(1.0 - z * z)
        bh = b * h
        e = np.exp(-sig * h)
        esi = np.where(rigid, h, e * np.sin(bh) / np.where(rigid, 1.0, b))
        eco = e * np.cos(bh)
        num = -np.expm1(-sig * h) + e * (2.0 * np.sin(0.5 * bh) ** 2) - sig * esi
        b1 = np.where(rigid, 0.5 * h * h, num / (w_safe * w_safe))
        return OscillatorStep(a11=eco + sig * esi, a12=esi, a21=-(w * w) * esi, a22=eco - sig * esi, b1=b1, b2=esi)
    sig = np.where(rigid, 0.0, z * w)
    beta2 = w * w * (1.0 - z * z)
    under = beta2 >= 0.0
    b = np.sqrt(np.abs(beta2))
    bh = b * h
    e = np.exp(-sig * h)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Under-damped (and critical): e cos(bh), e sin(bh)/b; over-damped: the same with cosh, sinh; when
        # sigma h is large, as two decaying exponentials (sigma > b) so that neither overflows.
        ep = np.exp((b - sig) * h)
        em = np.exp(-(b + sig) * h)
        big = sig * h > 300.0
        sin_b = np.where(b > 0.0, np.sin(bh) / b, h)
        sinh_b = np.where(b > 0.0, np.where(big, (ep - em) / (2.0 * b), e * np.sinh(bh) / b), h)
        eco = np.where(under, e * np.cos(bh), np.where(big, 0.5 * (ep + em), e * np.cosh(bh)))
        esi = np.where(under, e * sin_b, sinh_b)
        # 1 - a11 = (1 - e) + e (1 - cos) - sigma e s, each term without cancellation.
        one_minus_cos = np.where(under, 2.0 * np.sin(0.5 * bh) ** 2, np.where(big, 0.0, -2.0 * np.sinh(0.5 * bh) ** 2))
        num = np.where(big, 1.0 - eco - sig * esi, -np.expm1(-sig * h) + e * one_minus_cos - sig * esi)
        b1 = np.where(rigid, 0.5 * h * h, num / np.where(rigid, 1.0, w * w))
    return OscillatorStep(a11=eco + sig * esi, a12=esi, a21=-(w * w) * esi, a22=eco - sig * esi, b1=b1, b2=esi)


def split_modes(M: NDArray[np.float64], k_elastic: NDArray[np.float64], n_rigid: int
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """M-orthonormal modes of (K, M) with K = diag(0, ..., 0, k_elastic): rigid coordinates first.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Symmetric positive definite mass matrix, its first ``n_rigid`` coordinates those without
        stiffness.
    k_elastic : ndarray, shape (n - n_rigid,)
        Positive stiffness of the other coordinates (a diagonal K) [N/m or N m/rad per coordinate].
    n_rigid : int
        Number of stiffness-free coordinates.

    Returns
    -------
    Phi : ndarray, shape (n, n)
        Modes as columns, ``Phi^T M Phi = I``: first the ``n_rigid`` rigid modes (they span the rigid
        coordinates: Phi is block upper triangular), then the flexible ones.
    omega : ndarray, shape (n,)
        Their natural frequencies [rad/s]: exactly 0 for the rigid modes.

    Notes
    -----
    The flexible modes are those of the elastic coordinates with the rigid ones condensed out (the Schur
    complement Ms = M_ee - M_er M_rr^-1 M_re), found as the eigenvalues 1/Omega^2 of
    K^-1/2 Ms K^-1/2: the flexibility form, accurate relative to the lowest (most important) mode. A
    flexible mode's rigid part is -M_rr^-1 M_re psi (it is M-orthogonal to every rigid motion).
    """
    # here, not at import: a cached model (vdcgraph.simulation.cache) never needs scipy
    from scipy.linalg import lapack

    n = M.shape[0]
    r = int(n_rigid)
    Phi = np.zeros((n, n))
    om = np.zeros(n)
    s = 1.0 / np.sqrt(k_elastic)
    # LAPACK directly: numpy.linalg's checks cost more than these small factorizations.
    if r:
        c, info = lapack.dpotrf(M[:r, :r], lower=1)  # M_rr = L L^T
        Linv, info2 = lapack.dtrtri(c, lower=1)
        if info or info2:
            raise np.linalg.LinAlgError("mass matrix of the rigid coordinates is not positive definite")
        Phi[:r, :r] = np.tril(Linv).T
        if r < n:
            R, _ = lapack.dpotrs(c, M[:r, r:], lower=1)
            Ms = M[r:, r:] - M[r:, :r] @ R
    elif r < n:
        Ms = M
    if r < n:
        mu, chi, info = lapack.dsyevd(s[:, None] * Ms * s[None, :])
        if info or mu[0] <= 0.0:
            raise np.linalg.LinAlgError("mass matrix of the elastic coordinates is not positive definite")
        w = 1.0 / np.sqrt(mu)
        Psi = chi * (s[:, None] * w[None, :])
        Phi[r:, r:] = Psi
        if r:
            Phi[:r, r:] = -(R @ Psi)
        om[r:] = w
    return Phi, om
