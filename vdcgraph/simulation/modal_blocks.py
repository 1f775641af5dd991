"""The closed loop of a long chain: the plant's response batched over blocks in its modal basis.

The small-motion plant is exact over the zero-order hold in its global modal basis: every mode i is a 2x2
step ``x_i+ = D_i x_i + [g1_i; g2_i] f_i`` with ``f = G [u; d]`` its modal force (``G = Phi^T B``, the external
loads' ``Phi^T`` port rows appended), and the sensors read ``y = C q = Cz_S (Phi_S q)``, ``Phi_S`` the mode
shapes at the few coordinates the sensors touch. In that basis the dynamics cost O(modes) per sample but
the sensor and input maps are dense: every mode moves every sensor, so a step costs about
``n_modes (n_S + n_in)`` multiply-adds (``n_S`` sensed coordinates, ``n_in`` inputs), quadratic in the number of
links. That is the least any exact realization of the sampled plant needs (an Euler-Bernoulli chain has no
finite propagation speed: its sampled input-output map couples every actuator to every sensor). What can
be won is the speed of those multiply-adds: over a block of L samples starting at ``k0`` (``P^j = D^j`` per
mode)

    q_(k0+j) = P^j_11 q_k0 + P^j_12 qd_k0 + sum_(i<j) c_(j-1-i) f_(k0+i),   c_m = P^m_11 g1 + P^m_12 g2      (B1)

so the free response of the whole block at the sensed coordinates is one matrix-matrix product
``[Phi_S (P^j_11 q + P^j_12 qd)]_j`` (BLAS-3, near the machine's peak instead of a memory-bound
matrix-vector product per sample), and the inputs of the block add their Markov terms
``H_m = Phi_S diag(c_m) G`` (``n_S x n_in``, m < L - 1) sample by sample as the controller produces them,

    [s+; u] = M[:, (s, y)] [s; y] + M[:, r] r,        the controller's matrix sparse (CSR)             (B2)

and at the block's end

    x_(k0+L) = P^L x_k0 + sum_j [c; d]_(L-1-j) f_(k0+j),   d_m = P^m_21 g1 + P^m_22 g2,                    (B3)

with the block's modal forces ``[f_(k0+j)]_j = G [v_(k0+j)]_j`` one more matrix-matrix product. The
controller's log rows are formed afterwards for many samples at once. Per sample that is
``n_modes (n_S + n_in)`` multiply-adds in matrix products, ``n_S n_in (L - 1) / 2`` for the Markov terms,
``nnz(M)`` for the controller and O(n_modes) elementwise: docs/speed.md.

The arithmetic is the reference loop's (:func:`vdcgraph.simulation.runner`) with the sums in another order:
round-off only (tests/simulation/test_modal_blocks.py runs both).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ModalBlocks", "modal_blocks", "run"]

BLOCK = 16
"""Samples per block: the matrix products' efficiency against the Markov terms' ``n_S n_in (L - 1) / 2``
(chain of 40 links, 1641 modes: 8.7, 10.9, 14.8 us per sample for the free response at L = 32, 16, 8)."""


@dataclass(frozen=True)
class ModalBlocks:
    """(B1)-(B3) of a small-motion plant and a linear controller, precomputed for blocks of ``L`` samples."""

    L: int
    PhiST: NDArray[np.float64]   # (n_modes, n_S)   Phi_S^T
    Cz: Any                      # CSR (n_y, n_S)
    P11: NDArray[np.float64]     # (L + 1, n_modes) the modal steps' powers
    P12: NDArray[np.float64]
    P21: NDArray[np.float64]
    P22: NDArray[np.float64]
    c: NDArray[np.float64]       # (L, n_modes)  (B1)
    d: NDArray[np.float64]       # (L, n_modes)  (B3)
    Hflat: NDArray[np.float64]   # ((L - 1) n_S, n_in) the Markov terms H_0, H_1, ... stacked
    GT: NDArray[np.float64]      # (n_in, n_modes)
    Mser: Any                    # CSR (ns, ns + n_y): the controller's state rows
    Du: NDArray[np.float64]      # (n_u, n_cu): its command rows on the columns cu they touch
    cu: NDArray[np.int64]
    Mr: Any                      # CSR (ns + n_u, n_r)
    Mlog: Any                    # CSR (n_log, ns + n_y + n_r)
    n_state_ctrl: int
    n_meas: int
    n_u: int
    n_load: int

    @property
    def n_modes(self) -> int:
        return int(self.GT.shape[1])


def modal_blocks(plant: Any, controller: Any, load_G: NDArray[np.float64] | None = None,
                 L: int = BLOCK) -> ModalBlocks | None:
    """(B1)-(B3) for ``plant`` and ``controller``, or None where they do not apply (not the small-motion
    modal plant, a controller that is not one matrix).

    Parameters
    ----------
    plant : vdcgraph.plant.Plant
    controller : LinearController or OpenLoop
    load_G : ndarray, shape (2 n_modes, n_load), optional
        ``x += load_G @ d_k`` after each step (the runner's external loads, :meth:`Plant.load_input`).
    L : int
        Samples per block.
    """
    from scipy import sparse

    from vdcgraph import control
    from vdcgraph.plant import Plant
    from vdcgraph.plant.modal import zoh
    from vdcgraph.simulation.lifted import controller_matrix

    if not isinstance(plant, Plant):
        return None
    n_y, n_u = len(plant.sensor_names), len(plant.input_names)
    M = controller_matrix(controller, n_y, n_u, len(control.log_names(controller)))
    if M is None:
        return None
    asm = plant.assembly
    nm, dt = plant.n_modes, plant.dt
    S = np.flatnonzero(np.any(asm.Cz != 0.0, axis=0))
    # The ZOH's input columns are g1 * G and g2 * G (vdcgraph.plant.modal.zoh): its g1, g2 per mode, read
    # back from them (exact to round-off), from zoh itself for a mode no input moves.
    G = plant.Phi.T @ asm.B
    z = plant._zoh
    gg = np.einsum("ij,ij->i", G, G)
    seen = gg > 0.0
    g1 = np.einsum("ij,ij->i", z.b1, G) / np.where(seen, gg, 1.0)
    g2 = np.einsum("ij,ij->i", z.b2, G) / np.where(seen, gg, 1.0)
    if not seen.all():
        unit = zoh(plant.omega[~seen], plant.zeta[~seen], np.ones((int((~seen).sum()), 1)), dt)
        g1[~seen], g2[~seen] = unit.b1[:, 0], unit.b2[:, 0]
    n_d = 0
    if load_G is not None and load_G.shape[1]:
        # load_G = [g1 G_l; g2 G_l]: G_l by least squares per mode (g1, g2 never both vanish for dt > 0).
        top, bot = load_G[:nm], load_G[nm:]
        Gl = (g1[:, None] * top + g2[:, None] * bot) / (g1 * g1 + g2 * g2)[:, None]
        if not np.allclose(np.vstack([g1[:, None] * Gl, g2[:, None] * Gl]), load_G, rtol=1e-12,
                           atol=1e-14 * max(float(np.abs(load_G).max()), 1e-300)):
            return None
        G = np.hstack([G, Gl])
        n_d = Gl.shape[1]
    P = np.empty((4, L + 1, nm))  # P^j = D^j per mode: [11, 12, 21, 22]
    P[:, 0] = [[1.0], [0.0], [0.0], [1.0]]
    for j in range(L):
        P[0, j + 1] = z.a11 * P[0, j] + z.a12 * P[2, j]
        P[1, j + 1] = z.a11 * P[1, j] + z.a12 * P[3, j]
        P[2, j + 1] = z.a21 * P[0, j] + z.a22 * P[2, j]
        P[3, j + 1] = z.a21 * P[1, j] + z.a22 * P[3, j]
    c = P[0, :L] * g1 + P[1, :L] * g2
    d = P[2, :L] * g1 + P[3, :L] * g2
    PhiS = plant.Phi[S]
    H = np.stack([PhiS @ (c[m][:, None] * G) for m in range(max(L - 1, 1))])
    ns = int(controller.n_state)
    cut = ns + n_u
    Mu = M[ns:cut, : ns + n_y]
    cu = np.flatnonzero(np.any(Mu != 0.0, axis=0)).astype(np.int64)
    return ModalBlocks(
        L=int(L), PhiST=np.ascontiguousarray(PhiS.T), Cz=sparse.csr_matrix(asm.Cz[:, S]),
        P11=P[0].copy(), P12=P[1].copy(), P21=P[2].copy(), P22=P[3].copy(), c=np.ascontiguousarray(c),
        d=np.ascontiguousarray(d), Hflat=np.ascontiguousarray(H.reshape(-1, G.shape[1])),
        GT=np.ascontiguousarray(G.T), Mser=sparse.csr_matrix(M[:ns, : ns + n_y]),
        Du=np.ascontiguousarray(Mu[:, cu]), cu=cu,
        Mr=sparse.csr_matrix(M[:cut, ns + n_y :]), Mlog=sparse.csr_matrix(M[cut:]), n_state_ctrl=ns,
        n_meas=n_y, n_u=n_u, n_load=n_d)


def _state_at(mb: ModalBlocks, xb: NDArray[np.float64], V: NDArray[np.float64], j: int) -> NDArray[np.float64]:
    """``[q; qd]`` j samples into a block from its start ``xb`` and its inputs ``V[:j]`` ((B1) and (B3))."""
    nm = mb.n_modes
    q = mb.P11[j] * xb[:nm] + mb.P12[j] * xb[nm:]
    qd = mb.P21[j] * xb[:nm] + mb.P22[j] * xb[nm:]
    for i in range(j):
        f = V[i] @ mb.GT
        q += mb.c[j - 1 - i] * f
        qd += mb.d[j - 1 - i] * f
    return np.concatenate([q, qd])


def run(mb: ModalBlocks, x: NDArray[np.float64], s: NDArray[np.float64], ref: NDArray[np.float64],
        noise: NDArray[np.float64] | None, load_values: NDArray[np.float64], meas_log: NDArray[np.float64],
        ctrl_log: NDArray[np.float64], u_log: NDArray[np.float64], *, stop: Any = None, progress: Any = None,
        snapshot_every: int | None = None) -> tuple[int, list[tuple[int, NDArray[np.float64], NDArray[np.float64]]]]:
    """March (B1)-(B3) over ``meas_log.shape[0]`` samples from the plant state ``x`` and controller state ``s``.

    Writes ``y_k`` (noise included) into ``meas_log``, the controller's log rows into ``ctrl_log`` and the
    commands into ``u_log`` (the caller's divergence guard reads them). ``stop`` is polled and ``progress``
    called about a hundred times; a chunk with a non-finite command ends the run there. Returns
    ``(k_end, snapshots)``, the snapshots ``(k, x_k, s_(k+1))`` every ``snapshot_every`` samples.
    """
    from vdcgraph.simulation.modal_kernel import run_blocks

    n = meas_log.shape[0]
    L, nm, ns, ny, nu = mb.L, mb.n_modes, mb.n_state_ctrl, mb.n_meas, mb.n_u
    refs = ref.reshape(n, -1)
    chunk = L * max(1, min(4096, max(n // 100, 256)) // L)  # ~100 chunks, none too short for its overhead
    q = np.array(x[:nm], dtype=float)
    qd = np.array(x[nm:], dtype=float)
    s = np.array(s, dtype=float)
    nin = mb.GT.shape[0]
    Y = np.empty((chunk, ny))
    Vo = np.empty((chunk, nin))
    Lo = np.empty((chunk, ctrl_log.shape[1]))
    no_rows = np.zeros((0, ny))
    snaps: list[tuple[int, NDArray[np.float64], NDArray[np.float64]]] = []
    cz, ms, mr, ml = mb.Cz, mb.Mser, mb.Mr, mb.Mlog
    R = np.zeros((chunk, refs.shape[1]))
    for k0 in range(0, n, chunk):
        if stop is not None and stop() is not None:
            return k0, snaps
        if progress is not None:
            progress(k0, n)
        k1 = min(n, k0 + chunk)
        m = k1 - k0
        nb = -(-m // L)
        w = nb * L
        R[:m] = refs[k0:k1]
        R[m:] = 0.0
        Nz = no_rows
        if noise is not None:
            Nz = np.zeros((w, ny))
            Nz[:m] = noise[k0:k1]
        D = np.zeros((w, mb.n_load))
        if mb.n_load:
            D[:m] = load_values[k0:k1]
        snap_here = bool(snapshot_every) and any(True for _ in range(-(-k0 // snapshot_every) * snapshot_every,
                                                                     k1, snapshot_every))
        Xs = np.empty((nb if snap_here else 0, 2 * nm))
        So = np.empty((w if snap_here else 0, ns))
        run_blocks(nb, L, q, qd, s, mb.PhiST, cz.indptr, cz.indices, cz.data, mb.P11, mb.P12, mb.P21, mb.P22,
                   mb.c, mb.d, mb.Hflat, mb.GT, ms.indptr, ms.indices, ms.data, mb.Du, mb.cu, mr.indptr, mr.indices, mr.data,
                   ml.indptr, ml.indices, ml.data, R[:w], Nz, D, Y[:w], Vo[:w], Lo[:w], So, Xs)
        meas_log[k0:k1] = Y[:m]
        u_log[k0:k1] = Vo[:m, :nu]
        ctrl_log[k0:k1] = Lo[:m]
        if snap_here:
            assert snapshot_every is not None
            for k in range(-(-k0 // snapshot_every) * snapshot_every, k1, snapshot_every):
                b, j = divmod(k - k0, L)
                xk = _state_at(mb, Xs[b], Vo[b * L : b * L + j], j)
                s_next = So[k + 1 - k0] if k + 1 - k0 < w else s
                snaps.append((k, xk, s_next.copy()))
        if not np.isfinite(Vo[:m, :nu]).all():
            return k1, snaps
    return n, snaps
