"""Compiled (numba) kernels of the large-motion plant: its dynamics and its per-period propagator.

The same arithmetic as :meth:`vdcgraph.plant.large_motion.LargeMotionPlant.dynamics` (the pure-numpy
reference, which documents the formulation) and :func:`vdcgraph.plant.oscillator.split_modes` /
:func:`~vdcgraph.plant.oscillator.oscillator_step`, over flat arrays packed once at compile time
(:func:`pack`). At these sizes (a few dozen coordinates) numpy's per-call overhead, not arithmetic, is the
cost of the plant; compiled, an evaluation of the dynamics takes a few microseconds instead of ~40.
tests/plant/test_large_motion.py checks that both paths agree to round-off.

Importing this module needs numba; :mod:`vdcgraph.plant.large_motion` falls back to numpy without it.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["Packed", "dynamics", "midpoint", "pack", "propagator"]

_JIT = {"cache": True, "nogil": True, "fastmath": False}

Packed = tuple[Any, ...]
_OP_CODES = {"link": 0, "joint": 1, "body": 2}  # the op tags of LargeMotionPlant._ops


def pack(plant: Any) -> Packed:
    """The plant's structure as flat arrays for :func:`dynamics` (order fixed by that function)."""
    links = plant._links
    kmax = max([L.c1 - L.c0 for L in links], default=1)
    nl = max(len(links), 1)
    # Each op of the recursion as (kind code, input port, output port, row in its kind's table); the kind
    # codes are the plant's own op tags (a link, a joint, a rigid body), not subsystem types.
    rows = {id(L): i for i, L in enumerate(links)} | {id(B): i for i, B in enumerate(plant._bodies)}
    op_kind = [_OP_CODES[kind] for kind, _ in plant._ops]
    op_in = [obj.port_in for _, obj in plant._ops]
    op_out = [getattr(obj, "port_out", -1) for _, obj in plant._ops]
    op_ref = [rows.get(id(obj), -1) for _, obj in plant._ops]
    bodies = plant._bodies
    li = np.zeros((nl, 3), dtype=np.int64)  # c0, c1, tip_read
    lf = np.zeros((nl, 5))  # sign, length, mass, Sx, Jx
    lv = np.zeros((nl, 3, kmax))  # s, xs, tip
    lG = np.zeros((nl, kmax, kmax))
    for i, L in enumerate(links):
        k = L.c1 - L.c0
        li[i] = L.c0, L.c1, int(L.tip_read)
        lf[i] = L.sign, L.modes.length, L.modes.mass, L.Sx, L.Jx
        lv[i, 0, :k], lv[i, 1, :k], lv[i, 2, :k] = L.modes.s, L.modes.xs, L.modes.tip
        lG[i, :k, :k] = L.modes.G
    nb = max(len(bodies), 1)
    bM = np.zeros((nb, 3, 3))
    bmc = np.zeros(nb)
    brange = np.zeros((nb, 2), dtype=np.int64)
    bport, boff = [], []
    for i, B in enumerate(bodies):
        bM[i], bmc[i] = B.Mb, B.mc
        brange[i] = len(bport), len(bport) + len(B.ports_out)
        for pt, off in B.ports_out:
            bport.append(pt)
            boff.append(off)
    kinds = {"col": 0, "moment": 1, "force": 2}
    inp_kind = np.array([kinds[k] for k, _ in plant._inputs], dtype=np.int64)
    inp_where = np.array([w for _, w in plant._inputs], dtype=np.int64)
    port, cx, cy, _ = plant._root
    ints = np.array([port, cx, cy, int(plant.centrifugal_stiffening)], dtype=np.int64)
    return (np.ascontiguousarray(plant._a), ints, np.array(op_kind, dtype=np.int64), np.array(op_in, dtype=np.int64),
            np.array(op_out, dtype=np.int64), np.array(op_ref, dtype=np.int64), li, lf, lv, lG, bM, bmc, brange,
            np.array(bport, dtype=np.int64), np.array(boff, dtype=float), inp_kind, inp_where)


@numba.njit(**_JIT)
def dynamics(q: NDArray[np.float64], v: NDArray[np.float64], a: NDArray[np.float64], ints: NDArray[np.int64],
             op_kind: NDArray[np.int64], op_in: NDArray[np.int64], op_out: NDArray[np.int64],
             op_ref: NDArray[np.int64], li: NDArray[np.int64], lf: NDArray[np.float64], lv: NDArray[np.float64],
             lG: NDArray[np.float64], bM: NDArray[np.float64], bmc: NDArray[np.float64], brange: NDArray[np.int64],
             bport: NDArray[np.int64], boff: NDArray[np.float64], inp_kind: NDArray[np.int64],
             inp_where: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(M, h, B) at (q, v): see ``LargeMotionPlant.dynamics``."""
    n = q.size
    npt = a.shape[0]
    phi = a @ q
    omega = a @ v
    A = np.zeros((npt, 2, n))
    cax = np.zeros(npt)
    cay = np.zeros(npt)
    port, cx, cy, cf = ints[0], ints[1], ints[2], ints[3]
    if cx >= 0:
        A[port, 0, cx] = 1.0
        A[port, 1, cy] = 1.0
    M = np.zeros((n, n))
    h = np.zeros(n)
    for i in range(op_kind.size):
        p = op_in[i]
        if op_kind[i] == 0:
            j = op_ref[i]
            c0, c1, tip_read = li[j, 0], li[j, 1], li[j, 2]
            k = c1 - c0
            sg, length, m, Sx, Jx = lf[j, 0], lf[j, 1], lf[j, 2], lf[j, 3], lf[j, 4]
            c, s = math.cos(phi[p]), math.sin(phi[p])
            w = omega[p]
            wl = sg * w
            eta = q[c0:c1]
            etat = v[c0:c1]
            sv, xs, tip = lv[j, 0, :k], lv[j, 1, :k], lv[j, 2, :k]
            Jf = np.zeros((3 + k, n))
            for col in range(n):
                Jf[0, col] = sg * (c * A[p, 0, col] + s * A[p, 1, col])
                Jf[1, col] = -s * A[p, 0, col] + c * A[p, 1, col]
                Jf[2, col] = sg * a[p, col]
            for r in range(k):
                Jf[3 + r, c0 + r] = 1.0
            cbx = sg * (c * cax[p] + s * cay[p])
            cby = -s * cax[p] + c * cay[p]
            Sw = 0.0
            r1 = 0.0
            Swt = 0.0
            wt = 0.0
            for r in range(k):
                Sw += sv[r] * eta[r]
                r1 += tip[r] * eta[r]
                Swt += sv[r] * etat[r]
                wt += tip[r] * etat[r]
            dvec = np.empty(k)
            ee = 0.0
            eet = 0.0
            for r in range(k):
                g = 0.0
                if cf:
                    for r2 in range(k):
                        g += lG[j, r, r2] * eta[r2]
                dvec[r] = g - eta[r]
                ee -= eta[r] * dvec[r]
                eet -= etat[r] * dvec[r]
            Mb = np.zeros((3 + k, 3 + k))
            Mb[0, 0] = m
            Mb[1, 1] = m
            Mb[0, 2] = -Sw
            Mb[2, 0] = -Sw
            Mb[1, 2] = Sx
            Mb[2, 1] = Sx
            Mb[2, 2] = Jx + ee
            for r in range(k):
                Mb[1, 3 + r] = sv[r]
                Mb[3 + r, 1] = sv[r]
                Mb[2, 3 + r] = xs[r]
                Mb[3 + r, 2] = xs[r]
                Mb[3 + r, 3 + r] = 1.0
            M += Jf.T @ (Mb @ Jf)
            hf = np.empty(3 + k)
            hf[0] = m * cbx - wl * wl * Sx - 2.0 * wl * Swt
            hf[1] = m * cby - wl * wl * Sw
            hf[2] = -Sw * cbx + Sx * cby + 2.0 * wl * eet
            for r in range(k):
                hf[3 + r] = wl * wl * dvec[r] + cby * sv[r]
            h += hf @ Jf
            r0 = sg * length
            Rx, Ry = c * r0 - s * r1, s * r0 + c * r1
            t = op_out[i]
            if tip_read:
                for col in range(n):
                    A[t, 0, col] = A[p, 0, col] - Ry * a[p, col]
                    A[t, 1, col] = A[p, 1, col] + Rx * a[p, col]
                for r in range(k):
                    A[t, 0, c0 + r] -= s * tip[r]
                    A[t, 1, c0 + r] += c * tip[r]
                cax[t] = cax[p] - w * w * Rx - 2.0 * w * wt * c
                cay[t] = cay[p] - w * w * Ry - 2.0 * w * wt * s
        elif op_kind[i] == 1:
            t = op_out[i]
            A[t] = A[p]
            cax[t] = cax[p]
            cay[t] = cay[p]
        else:
            j = op_ref[i]
            c, s = math.cos(phi[p]), math.sin(phi[p])
            w = omega[p]
            Jr = np.empty((3, n))
            for col in range(n):
                Jr[0, col] = c * A[p, 0, col] + s * A[p, 1, col]
                Jr[1, col] = -s * A[p, 0, col] + c * A[p, 1, col]
                Jr[2, col] = a[p, col]
            cb = np.array([c * cax[p] + s * cay[p], -s * cax[p] + c * cay[p], 0.0])
            Mb3 = bM[j]
            M += Jr.T @ (Mb3 @ Jr)
            hb = Mb3 @ cb
            hb[0] -= w * w * bmc[j]
            h += hb @ Jr
            for e in range(brange[j, 0], brange[j, 1]):
                pt, off = bport[e], boff[e]
                Rx, Ry = c * off, s * off
                for col in range(n):
                    A[pt, 0, col] = A[p, 0, col] - Ry * a[p, col]
                    A[pt, 1, col] = A[p, 1, col] + Rx * a[p, col]
                cax[pt] = cax[p] - w * w * Rx
                cay[pt] = cay[p] - w * w * Ry
    Bm = np.zeros((n, inp_kind.size))
    for j in range(inp_kind.size):
        wh = inp_where[j]
        if inp_kind[j] == 0:
            Bm[wh, j] = 1.0
        elif inp_kind[j] == 1:
            Bm[:, j] = a[wh]
        else:
            c, s = math.cos(phi[wh]), math.sin(phi[wh])
            for col in range(n):
                Bm[col, j] = c * A[wh, 1, col] - s * A[wh, 0, col]
    return M, h, Bm


@numba.njit(**_JIT)
def _oscillator(w: float, z: float, h: float) -> tuple[float, float, float, float, float]:
    """One mode of :func:`vdcgraph.plant.oscillator.oscillator_step`: (a11, a12, a21, a22, b1); b2 = a12."""
    if w == 0.0:
        return 1.0, h, 0.0, 1.0, 0.5 * h * h
    sig = z * w
    beta2 = w * w * (1.0 - z * z)
    e = math.exp(-sig * h)
    if beta2 >= 0.0:
        b = math.sqrt(beta2)
        bh = b * h
        esi = e * math.sin(bh) / b if b > 0.0 else e * h
        eco = e * math.cos(bh)
        num = -math.expm1(-sig * h) + e * 2.0 * math.sin(0.5 * bh) ** 2 - sig * esi
    else:
        b = math.sqrt(-beta2)
        bh = b * h
        if sig * h > 300.0:
            ep, em = math.exp((b - sig) * h), math.exp(-(b + sig) * h)
            esi, eco = (ep - em) / (2.0 * b), 0.5 * (ep + em)
            num = 1.0 - eco - sig * esi
        else:
            esi, eco = e * math.sinh(bh) / b, e * math.cosh(bh)
            num = -math.expm1(-sig * h) - e * 2.0 * math.sinh(0.5 * bh) ** 2 - sig * esi
    return eco + sig * esi, esi, -(w * w) * esi, eco - sig * esi, num / (w * w)


@numba.njit(**_JIT)
def propagator(M0: NDArray[np.float64], perm: NDArray[np.int64], n_rigid: int, kel: NDArray[np.float64],
               D: NDArray[np.float64], hs: float
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], bool]:
    """(F, P, Dr, S, damped): see ``LargeMotionPlant._propagator`` (rigid coordinates ``perm[:n_rigid]``)."""
    n = M0.shape[0]
    r = n_rigid
    Mp = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            Mp[i, j] = M0[perm[i], perm[j]]
    Phip = np.zeros((n, n))
    om = np.zeros(n)
    if r > 0:
        Lr = np.linalg.cholesky(Mp[:r, :r].copy())
        Phip[:r, :r] = np.linalg.inv(Lr).T
    if r < n:
        s = 1.0 / np.sqrt(kel)
        if r > 0:
            R = np.linalg.solve(Mp[:r, :r].copy(), Mp[:r, r:].copy())
            Ms = Mp[r:, r:] - np.ascontiguousarray(Mp[r:, :r]) @ np.ascontiguousarray(R)
        else:
            R = np.zeros((0, n))
            Ms = Mp.copy()
        ne = n - r
        for i in range(ne):
            for j in range(ne):
                Ms[i, j] *= s[i] * s[j]
        mu, chi = np.linalg.eigh(Ms)
        for j in range(ne):
            wj = 1.0 / math.sqrt(mu[j])
            om[r + j] = wj
            for i in range(ne):
                Phip[r + i, r + j] = chi[i, j] * s[i] * wj
        if r > 0:
            Phip[:r, r:] = -(np.ascontiguousarray(R) @ np.ascontiguousarray(Phip[r:, r:]))
    Phi = np.empty((n, n))
    for i in range(n):
        Phi[perm[i]] = Phip[i]
    W = Phi.T @ M0
    damped = False
    for i in range(n):
        if D[i] != 0.0:
            damped = True
    zeta = np.zeros(n)
    cmod = np.zeros(n)
    if damped:
        for j in range(n):
            acc = 0.0
            for i in range(n):
                acc += D[i] * Phi[i, j] * Phi[i, j]
            cmod[j] = acc
            if om[j] > 0.0:
                zeta[j] = acc / (2.0 * om[j])
    L1 = np.empty((2 * n, n))
    L2 = np.empty((2 * n, n))
    L3 = np.empty((2 * n, n))
    for j in range(n):
        a11, a12, a21, a22, b1 = _oscillator(om[j], zeta[j], hs)
        for i in range(n):
            L1[i, j] = Phi[i, j] * a11
            L1[n + i, j] = Phi[i, j] * a21
            L2[i, j] = Phi[i, j] * a12
            L2[n + i, j] = Phi[i, j] * a22
            L3[i, j] = Phi[i, j] * b1
            L3[n + i, j] = Phi[i, j] * a12
    F = np.empty((2 * n, 2 * n))
    F[:, :n] = L1 @ W
    F[:, n:] = L2 @ W
    P = L3 @ Phi.T
    Dr = np.zeros((n, n))
    S = np.zeros((n, n))
    if damped:
        CW = W.copy()
        for j in range(n):
            CW[j] *= cmod[j]
        Dr = -(W.T @ CW)
        for i in range(n):
            Dr[i, i] += D[i]
        S = np.linalg.inv(np.eye(n) + 0.5 * (P[n:] @ Dr))
    return F, P, Dr, S, damped


@numba.njit(**_JIT)
def iterate(x: NDArray[np.float64], u: NDArray[np.float64], M0: NDArray[np.float64], G0: NDArray[np.float64],
            F: NDArray[np.float64], P: NDArray[np.float64], Dr: NDArray[np.float64], S: NDArray[np.float64],
            damped: bool, hs: float, substeps: int, tol: float, maxit: int, rho_floor: float, packed: Packed
            ) -> tuple[NDArray[np.float64], bool]:
    """The substeps of ``LargeMotionPlant.step`` after its propagator: (new state, converged?)."""
    n = M0.shape[0]
    G = G0.copy()
    rho = 1.0
    qv0 = x.copy()
    Pv = np.ascontiguousarray(P[n:])
    Pq = np.ascontiguousarray(P[:n])
    SP = S @ Pv
    qv1 = np.empty(2 * n)
    for _ in range(substeps):
        q0 = qv0[:n].copy()
        v0 = qv0[n:].copy()
        free = F @ qv0
        if damped:
            free[n:] = S @ (free[n:] - 0.5 * (Pv @ (Dr @ v0)))
        prev = math.inf
        ok = False
        for _it in range(maxit):
            if damped:
                qv1[n:] = free[n:] + SP @ G
                qv1[:n] = free[:n] + Pq @ (G - 0.5 * (Dr @ (v0 + qv1[n:])))
            else:
                qv1[:] = free + P @ G
            q1 = qv1[:n]
            v1 = qv1[n:]
            M, h, Bm = dynamics(0.5 * (q0 + q1), 0.5 * (v0 + v1), *packed)
            Gn = Bm @ u - h - (M - M0) @ ((v1 - v0) / hs)
            dG = Gn - G
            G = Gn
            dv = (SP if damped else Pv) @ dG
            d = math.sqrt(dv @ dv)
            if prev < math.inf and prev > 0.0:
                rho = max(d / prev, rho_floor)
            if min(d, rho * d) <= tol * (1.0 + math.sqrt(v1 @ v1)):
                ok = True
                break
            prev = d
        if not ok:
            return qv0, False
        if damped:
            qv1[n:] = free[n:] + SP @ G
            qv1[:n] = free[:n] + Pq @ (G - 0.5 * (Dr @ (v0 + qv1[n:])))
        else:
            qv1[:] = free + P @ G
        qv0 = qv1.copy()
    return qv0, True


@numba.njit(**_JIT)
def midpoint(x: NDArray[np.float64], u: NDArray[np.float64], K: NDArray[np.float64], D: NDArray[np.float64],
             hs: float, substeps: int, tol: float, maxit: int, rho_floor: float, packed: Packed
             ) -> tuple[NDArray[np.float64], bool]:
    """The substeps of ``LargeMotionPlant.step`` with ``integrator: midpoint`` (the implicit midpoint rule,
    simplified Newton with ``M + hs/2 D + hs^2/4 K`` at the period's start): (new state, converged?)."""
    n = K.shape[0]
    q0 = x[:n].copy()
    v0 = x[n:].copy()
    M, h, Bm = dynamics(q0, v0, *packed)
    F = Bm @ u - K * q0 - D * v0 - h
    W = M.copy()
    for i in range(n):
        W[i, i] += 0.5 * hs * D[i] + 0.25 * hs * hs * K[i]
    Winv = np.linalg.inv(W)
    qf = q0.copy()
    vf = v0.copy()
    rho = 1.0
    for _ in range(substeps):
        F0 = F - K * (q0 - qf) - D * (v0 - vf)
        v1 = v0 + Winv @ (hs * F0 - 0.5 * hs * hs * (K * v0))
        prev = math.inf
        ok = False
        for _it in range(maxit):
            vsum = v0 + v1
            vf = 0.5 * vsum
            qf = q0 + (0.25 * hs) * vsum
            M, h, Bm = dynamics(qf, vf, *packed)
            F = Bm @ u - K * qf - D * vf - h
            dv = Winv @ (M @ (v1 - v0) - hs * F)
            v1 = v1 - dv
            d = math.sqrt(dv @ dv)
            if prev < math.inf:
                rho = max(d / prev, rho_floor)
            if min(d, rho * d) <= tol * (1.0 + math.sqrt(v1 @ v1)):
                ok = True
                break
            prev = d
        if not ok:
            return x.copy(), False
        q0 = q0 + 0.5 * hs * (v0 + v1)
        v0 = v1
    out = np.empty(2 * n)
    out[:n] = q0
    out[n:] = v0
    return out, True
