"""Compiled (numba) kernel of the modal-block engine (:mod:`vdcgraph.simulation.modal_blocks`).

Importing this module needs numba; the runner falls back to the numpy sample loop
(:func:`vdcgraph.simulation.lifted.run_structured`) without it.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["run_blocks"]

_JIT = {"cache": True, "nogil": True, "fastmath": {"reassoc", "contract"}}


@numba.njit(**_JIT)
def _axpy_rows(ptr: NDArray[np.int32], idx: NDArray[np.int32], val: NDArray[np.float64], XT: NDArray[np.float64],
               col0: int, OT: NDArray[np.float64]) -> None:
    """``OT = A XT[col0:]`` for a CSR ``A`` and a block of columns (samples) ``XT``: vector operations over the
    block's samples instead of one product per sample."""
    w = OT.shape[1]
    acc = np.empty(w)
    for r in range(ptr.size - 1):
        acc[:] = 0.0
        for p in range(ptr[r], ptr[r + 1]):
            a = val[p]
            x = XT[col0 + idx[p]]
            for t in range(w):
                acc[t] += a * x[t]
        OT[r] = acc


@numba.njit(**_JIT)
def run_blocks(nb: int, L: int, q: NDArray[np.float64], qd: NDArray[np.float64], s: NDArray[np.float64],
               PhiST: NDArray[np.float64], cz_ptr: NDArray[np.int32], cz_idx: NDArray[np.int32],
               cz_val: NDArray[np.float64], P11: NDArray[np.float64], P12: NDArray[np.float64],
               P21: NDArray[np.float64], P22: NDArray[np.float64], c: NDArray[np.float64], d: NDArray[np.float64],
               Hflat: NDArray[np.float64], GT: NDArray[np.float64], m_ptr: NDArray[np.int32],
               m_idx: NDArray[np.int32], m_val: NDArray[np.float64], Du: NDArray[np.float64],
               cu: NDArray[np.int64], r_ptr: NDArray[np.int32],
               r_idx: NDArray[np.int32], r_val: NDArray[np.float64], l_ptr: NDArray[np.int32],
               l_idx: NDArray[np.int32], l_val: NDArray[np.float64], refs: NDArray[np.float64],
               noise: NDArray[np.float64], dload: NDArray[np.float64], y_out: NDArray[np.float64],
               v_out: NDArray[np.float64], log_out: NDArray[np.float64], s_out: NDArray[np.float64],
               x_starts: NDArray[np.float64]) -> None:
    """March ``nb`` blocks of ``L`` samples of (B1)-(B3) (:mod:`vdcgraph.simulation.modal_blocks`); ``q``,
    ``qd``, ``s`` advance in place. ``m_*`` is the CSR of ``M[:ns, :ns+n_y]`` (the controller's state rows),
    ``Du`` the command rows ``M[ns:ns+n_u, cu]`` on the columns ``cu`` they touch (dense: a third of them are
    nonzero, and a dense product vectorizes), ``r_*`` of ``M[:ns+n_u, ns+n_y:]``
    (the reference's columns), ``l_*`` of the log rows ``M[ns+n_u:]``. Rows ``k`` of ``refs``, ``noise``,
    ``dload`` (external loads) are the chunk's samples; ``y_out``, ``v_out`` (``[u; d]``), ``log_out`` are
    written, and when they have rows ``s_out[k]`` (the controller state sample k starts from) and
    ``x_starts[b]`` (``[q; qd]`` at block b's start)."""
    nm = q.size
    nS = PhiST.shape[1]
    ny = y_out.shape[1]
    ns = s.size
    nin = GT.shape[0]
    nu = nin - dload.shape[1]
    nrow = m_ptr.size - 1
    ncu = cu.size
    zu = np.empty(ncu)
    nr = refs.shape[1]
    ZT = np.empty((ns + ny + nr, L))  # the block's controller inputs [s; y; r], one column per sample
    RT = np.empty((ns + nu, L))       # the reference's part of [s+; u]
    LT = np.empty((log_out.shape[1], L))
    keep_s = s_out.shape[0] > 0
    Q = np.empty((L, nm))
    z = np.empty(ns + ny)
    V = np.empty((L, nin))
    qn = np.empty(nm)
    qdn = np.empty(nm)
    has_noise = noise.shape[0] > 0
    keep_x = x_starts.shape[0] > 0
    for b in range(nb):
        k0 = b * L
        if keep_x:
            x_starts[b, :nm] = q
            x_starts[b, nm:] = qd
        for j in range(L):  # free response of the modal positions over the block                      (B1)
            for i in range(nm):
                Q[j, i] = P11[j, i] * q[i] + P12[j, i] * qd[i]
        Y = Q @ PhiST  # (L, nS): at the sensed coordinates, one matrix product for the block
        for j in range(L):
            for i in range(nr):
                ZT[ns + ny + i, j] = refs[k0 + j, i]
        _axpy_rows(r_ptr, r_idx, r_val, ZT, ns + ny, RT)
        for j in range(L):
            k = k0 + j
            for r in range(ny):  # y = Cz_S z_S (+ noise)
                acc = 0.0
                for p in range(cz_ptr[r], cz_ptr[r + 1]):
                    acc += cz_val[p] * Y[j, cz_idx[p]]
                if has_noise:
                    acc += noise[k, r]
                y_out[k, r] = acc
                z[ns + r] = acc
                ZT[ns + r, j] = acc
            for r in range(ns):
                z[r] = s[r]
                ZT[r, j] = s[r]
            if keep_s:
                s_out[k] = s
            for r in range(nrow):  # s+ = M[s, (s, y)] [s; y] + M[s, r] r (four partial sums)       (B2)
                a0 = 0.0
                a1 = 0.0
                a2 = 0.0
                a3 = 0.0
                p0 = m_ptr[r]
                p1 = m_ptr[r + 1]
                p = p0
                while p + 3 < p1:
                    a0 += m_val[p] * z[m_idx[p]]
                    a1 += m_val[p + 1] * z[m_idx[p + 1]]
                    a2 += m_val[p + 2] * z[m_idx[p + 2]]
                    a3 += m_val[p + 3] * z[m_idx[p + 3]]
                    p += 4
                while p < p1:
                    a0 += m_val[p] * z[m_idx[p]]
                    p += 1
                s[r] = RT[r, j] + ((a0 + a1) + (a2 + a3))
            for i in range(ncu):  # u = M[u, (s, y)] [s; y] + M[u, r] r
                zu[i] = z[cu[i]]
            for r in range(nu):
                acc = 0.0
                for i in range(ncu):
                    acc += Du[r, i] * zu[i]
                acc += RT[ns + r, j]
                V[j, r] = acc
                v_out[k, r] = acc
            for r in range(nu, nin):
                V[j, r] = dload[k, r - nu]
                v_out[k, r] = V[j, r]
            if j < L - 1:  # this sample's inputs move the block's later sensor values (Markov terms)
                nl = L - 1 - j
                F = Hflat[: nl * nS] @ V[j]
                for m in range(nl):
                    for i in range(nS):
                        Y[j + 1 + m, i] += F[m * nS + i]
        _axpy_rows(l_ptr, l_idx, l_val, ZT, 0, LT)  # the log rows of the block's samples
        for j in range(L):
            for i in range(LT.shape[0]):
                log_out[k0 + j, i] = LT[i, j]
        GV = V @ GT  # (L, nm): modal forces of the block's inputs                                      (B3)
        for i in range(nm):
            qn[i] = P11[L, i] * q[i] + P12[L, i] * qd[i]
            qdn[i] = P21[L, i] * q[i] + P22[L, i] * qd[i]
        for j in range(L):
            m = L - 1 - j
            for i in range(nm):
                qn[i] += c[m, i] * GV[j, i]
                qdn[i] += d[m, i] * GV[j, i]
        q[:] = qn
        qd[:] = qdn
