"""Modal form of the assembled plant and its exact zero-order-hold discretization.

Each mode i obeys ``q_i'' + 2 zeta_i omega_i q_i' + omega_i^2 q_i = phi_i^T B u``. With ``u`` held over a
sample (the controller's zero-order hold) a 2x2 oscillator has an exact discrete solution, so the
plant integrates the converged beam without any time-discretization error: the only approximations are
the finite-element mesh and, if asked for, the modal truncation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Modes", "ZOH", "modes", "zoh"]


@dataclass(frozen=True)
class Modes:
    """Mass-normalized modes: ``Phi^T M Phi = I``, ``Phi^T K Phi = diag(omega^2)``.

    Attributes
    ----------
    omega : ndarray
        Natural frequencies [rad/s], ascending; the rigid-body modes are exactly 0.
    Phi : ndarray, shape (n_z, n_modes)
        Mode shapes in the assembly's coordinates.
    n_rigid : int
        Number of rigid-body (zero-frequency) modes.
    """

    omega: NDArray[np.float64]
    Phi: NDArray[np.float64]
    n_rigid: int


def modes(M: NDArray[np.float64], K: NDArray[np.float64], n_rigid: int | None = None) -> Modes:
    """Solve the generalized eigenproblem ``K phi = omega^2 M phi``.

    The ``n_rigid`` lowest modes are rigid-body (mechanism) modes; when not given (the structure knows it:
    :attr:`~vdcgraph.plant.assembly.Assembly.n_rigid`), eigenvalues below ``1e4 eps * max eigenvalue``
    count as rigid. (A relative threshold as loose as ``sqrt(eps)`` would take the first flexible modes of
    a long, finely meshed chain for rigid ones: the spread of its eigenvalues exceeds 1e10.) The rigid
    eigenvectors are re-orthonormalized (in the M inner product) and the flexible ones made M-orthogonal to
    them, so that a flexible mode carries no momentum to round-off.
    """
    import scipy.linalg  # here, not at import: a cached model (vdcgraph.simulation.cache) never needs scipy

    lam, Phi = scipy.linalg.eigh(K, M)
    if n_rigid is None:
        tol = 1e4 * np.finfo(float).eps * max(float(lam[-1]), 1.0)
        n_rigid = int((lam < tol).sum())
    rigid = np.arange(lam.size) < n_rigid
    lam = np.where(rigid, 0.0, lam)
    if n_rigid:
        R = Phi[:, :n_rigid]
        # M-orthonormalize the rigid block (Cholesky of its Gram matrix).
        G = R.T @ M @ R
        L = np.linalg.cholesky(G)
        R = np.linalg.solve(L, R.T).T
        F = Phi[:, n_rigid:]
        F = F - R @ (R.T @ M @ F)
        # Re-normalize the flexible modes after the projection.
        F = F / np.sqrt(np.einsum("ij,ij->j", F, M @ F))
        Phi = np.hstack([R, F])
    return Modes(omega=np.sqrt(lam), Phi=Phi, n_rigid=n_rigid)


@dataclass(frozen=True)
class ZOH:
    """Exact zero-order-hold step of decoupled modal oscillators.

    ``q+ = a11 q + a12 qd + b1 u`` and ``qd+ = a21 q + a22 qd + b2 u`` elementwise per mode.
    """

    a11: NDArray[np.float64]
    a12: NDArray[np.float64]
    a21: NDArray[np.float64]
    a22: NDArray[np.float64]
    b1: NDArray[np.float64]  # (n_modes, n_inputs)
    b2: NDArray[np.float64]

    @property
    def diag(self) -> NDArray[np.float64]:
        """(2, n): ``[a11; a22]``."""
        return self._diag

    @property
    def anti(self) -> NDArray[np.float64]:
        """(2, n): ``[a12; a21]``, multiplying ``[qd; q]``."""
        return self._anti

    @property
    def bd(self) -> NDArray[np.float64]:
        """(2 n, n_inputs): ``[b1; b2]``."""
        return self._bd

    def __post_init__(self) -> None:
        object.__setattr__(self, "_diag", np.vstack([self.a11, self.a22]))
        object.__setattr__(self, "_anti", np.vstack([self.a12, self.a21]))
        object.__setattr__(self, "_bd", np.vstack([self.b1, self.b2]))

    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Dense ``(Ad, Bd)`` of the state ``x = [q, qd]`` (for analysis, not for the loop)."""
        n = self.a11.size
        Ad = np.block([[np.diag(self.a11), np.diag(self.a12)], [np.diag(self.a21), np.diag(self.a22)]])
        Bd = np.vstack([self.b1, self.b2])
        assert Ad.shape == (2 * n, 2 * n)
        return Ad, Bd


def zoh(omega: NDArray[np.float64], zeta: NDArray[np.float64], G: NDArray[np.float64], dt: float) -> ZOH:
    """Discretize modal oscillators exactly under a zero-order hold.

    Parameters
    ----------
    omega : ndarray
        Natural frequencies [rad/s].
    zeta : ndarray
        Modal damping ratios [-] (0 for rigid modes).
    G : ndarray, shape (n_modes, n_inputs)
        Modal input matrix ``Phi^T B``.
    dt : float
        Hold period [s].
    """
    import scipy.linalg

    n = omega.size
    a = np.zeros((4, n))
    gamma = np.zeros((2, n))
    for i in range(n):
        w, z = float(omega[i]), float(zeta[i])
        A = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * z * w, 1.0], [0.0, 0.0, 0.0]])
        E = scipy.linalg.expm(A * dt)
        a[:, i] = E[0, 0], E[0, 1], E[1, 0], E[1, 1]
        gamma[:, i] = E[0, 2], E[1, 2]
    return ZOH(a11=a[0], a12=a[1], a21=a[2], a22=a[3], b1=gamma[0][:, None] * G, b2=gamma[1][:, None] * G)
