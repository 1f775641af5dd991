"""The sampled closed loop of a linear plant and a linear controller as one LTI map, stepped in blocks.

With the small-motion plant (exact zero-order hold of its modal oscillators, ``x+ = Ad x + Bd u``,
``y = C q``) and a controller compiled to one matrix (``[s+; u; log] = M [s; y; r]``,
:mod:`vdcgraph.control.linear`), one sample maps the joint state ``w = [x; s]`` and the known inputs
``v_k = [r_k; n_k; d_k]`` (reference, sensor noise, external loads) linearly:

    w_(k+1) = Phi w_k + Gam v_k,        z_k = H w_k + J v_k,        z = [y_measured; u; log]       (L1)

(docs/speed.md). Lifting (L1) over a block of L samples,

    w_(b+1) = Phi^L w_b + R V_b,        Z_b = O w_b + T V_b                                            (L2)

with ``O = [H; H Phi; ...; H Phi^(L-1)]``, ``R = [Phi^(L-1) Gam, ..., Gam]`` and T the block lower-triangular
Toeplitz matrix of the Markov parameters ``J, H Gam, H Phi Gam, ...``, leaves one small matrix-vector product
per *block* in Python and does the rest as matrix-matrix products over many blocks at once. It is the same
arithmetic as the step-by-step loop up to the order of the sums (round-off; a test runs both on every
bundled robot). The runner uses it only where (L1) holds exactly: no quantization, no observer, a linear
plant and controller; a run that trips the divergence guard is run again by the reference loop, so the
guard's semantics are the reference's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["JointMap", "JointSystem", "Lifted", "block_states", "joint_map", "joint_system", "lift", "run",
           "run_structured"]


@dataclass(frozen=True)
class JointSystem:
    """(L1) of a plant and a controller, dense.

    Attributes
    ----------
    Phi : ndarray, shape (n, n)
        One-sample map of ``w = [x_plant, s_controller]`` (what :func:`vdcgraph.analysis.stability.stability`
        certifies).
    Gam : ndarray, shape (n, n_v)
        Response of ``w_(k+1)`` to the inputs ``v_k = [r_k, n_k, d_k]``.
    H, J : ndarray, shapes (n_z, n), (n_z, n_v)
        Outputs ``z_k = [y_k + n_k, u_k, log_k]``.
    """

    Phi: NDArray[np.float64]
    Gam: NDArray[np.float64]
    H: NDArray[np.float64]
    J: NDArray[np.float64]
    n_plant: int
    n_meas: int
    n_u: int
    n_log: int
    n_ref: int
    n_noise: int
    n_load: int

    @property
    def n(self) -> int:
        return int(self.Phi.shape[0])


def controller_matrix(controller: Any, n_meas: int, n_u: int, n_log: int) -> NDArray[np.float64] | None:
    """``M`` of ``[s+; u; log] = M [s; y; r]`` for a controller known to be linear, else None.

    A :class:`~vdcgraph.control.linear.LinearController` has it; the open-loop driver (``u = r``) is
    probed (it has no state).
    """
    from vdcgraph.control.linear import LinearController, compile_linear
    from vdcgraph.control.open_loop import OpenLoop

    if isinstance(controller, LinearController):
        return controller.M
    if isinstance(controller, OpenLoop):
        return compile_linear(controller, n_meas=n_meas, n_u=n_u, n_log=n_log).M
    return None


def joint_system(plant: Any, controller: Any, load_G: NDArray[np.float64] | None = None,
                 n_log: int | None = None) -> JointSystem | None:
    """(L1) of ``plant`` and ``controller``, or None when either is not linear (the large-motion plant,
    the readable solver).

    Parameters
    ----------
    plant : vdcgraph.plant.Plant
        Has ``discrete_matrices()`` and the sensor matrix ``C`` (acting on the modal coordinates q).
    controller : LinearController or OpenLoop
    load_G : ndarray, shape (n_plant, n_load), optional
        ``x += load_G @ d_k`` after each plant step (external loads).
    n_log : int, optional
        Length of the controller's log row (default: what ``controller.log_names`` says).
    """
    if not (hasattr(plant, "discrete_matrices") and hasattr(plant, "C")) or getattr(plant, "takes_loads", False):
        return None
    from vdcgraph import control

    n_y, n_u = len(plant.sensor_names), len(plant.input_names)
    n_l = len(control.log_names(controller)) if n_log is None else n_log
    M = controller_matrix(controller, n_y, n_u, n_l)
    if M is None:
        return None
    Ad, Bd = plant.discrete_matrices()
    n_p = Ad.shape[0]
    ns, nr = int(controller.n_state), int(controller.n_ref)
    n_d = 0 if load_G is None else load_G.shape[1]
    Cy = np.zeros((n_y, n_p))
    Cy[:, : plant.C.shape[1]] = plant.C
    s_, u_ = slice(0, ns), slice(ns, ns + n_u)
    cs, cy, cr = slice(0, ns), slice(ns, ns + n_y), slice(ns + n_y, ns + n_y + nr)
    n, n_v, n_z = n_p + ns, nr + n_y + n_d, n_y + n_u + n_l
    # Outputs: y = Cy x + n;  [u; log] = M[., s] s + M[., y] y + M[., r] r                              (L1)
    H = np.zeros((n_z, n))
    J = np.zeros((n_z, n_v))
    H[:n_y, :n_p] = Cy
    J[:n_y, nr : nr + n_y] = np.eye(n_y)
    ul = slice(ns, ns + n_u + n_l)
    H[n_y:, :n_p] = M[ul, cy] @ Cy
    H[n_y:, n_p:] = M[ul, cs]
    J[n_y:, :nr] = M[ul, cr]
    J[n_y:, nr : nr + n_y] = M[ul, cy]
    # State: x+ = Ad x + Bd u (+ load_G d);  s+ = M[s, s] s + M[s, y] y + M[s, r] r                     (L1)
    Phi = np.zeros((n, n))
    Gam = np.zeros((n, n_v))
    Phi[:n_p, :n_p] = Ad + Bd @ H[n_y : n_y + n_u, :n_p]
    Phi[:n_p, n_p:] = Bd @ M[u_, cs]
    Gam[:n_p, : nr + n_y] = Bd @ J[n_y : n_y + n_u, : nr + n_y]
    if n_d:
        Gam[:n_p, nr + n_y :] = load_G
    Phi[n_p:, :n_p] = M[s_, cy] @ Cy
    Phi[n_p:, n_p:] = M[s_, cs]
    Gam[n_p:, :nr] = M[s_, cr]
    Gam[n_p:, nr : nr + n_y] = M[s_, cy]
    return JointSystem(Phi=Phi, Gam=Gam, H=H, J=J, n_plant=n_p, n_meas=n_y, n_u=n_u, n_log=n_l, n_ref=nr,
                       n_noise=n_y, n_load=n_d)


@dataclass(frozen=True)
class Lifted:
    """(L2): the joint system over blocks of ``L`` samples, for the inputs ``cols`` of v that are used."""

    L: int
    A_L: NDArray[np.float64]  # (n, n)      Phi^L
    Rt: NDArray[np.float64]   # (L n_v, n)  R^T
    Ot: NDArray[np.float64]   # (n, L n_z)  O^T
    Tt: NDArray[np.float64]   # (L n_v, L n_z) T^T
    cols: NDArray[np.intp]    # which columns of v the block matrices take
    n_z: int

    @property
    def finite(self) -> bool:
        return bool(np.isfinite(self.A_L).all() and np.isfinite(self.Ot).all() and np.isfinite(self.Rt).all()
                    and np.isfinite(self.Tt).all())


def block_length(n: int, n_z: int, n_v: int) -> int:
    """The L that minimizes a per-sample cost model of (L2): matrix-matrix work ``L n_z n_v`` (the Toeplitz
    product) against one Python-level product ``n^2`` (+ its fixed overhead, as ~2000 multiply-adds) per
    block; between 4 and 64."""
    L = math.sqrt((n * n + 2000.0) / max(n_z * max(n_v, 1), 1))
    return int(min(64, max(4, round(L))))


def lift(sys: JointSystem, cols: NDArray[np.intp], L: int | None = None) -> Lifted:
    """(L2) for the input columns ``cols`` of v (the others are zero over the whole run)."""
    Phi, H = sys.Phi, sys.H
    Gam, J = sys.Gam[:, cols], sys.J[:, cols]
    n, n_z, n_v = Phi.shape[0], H.shape[0], Gam.shape[1]
    L = block_length(n, n_z, n_v) if L is None else int(L)
    O = np.empty((L, n_z, n))        # H Phi^i
    G = np.empty((L, n, n_v))        # Phi^i Gam
    O[0], G[0] = H, Gam
    for i in range(1, L):
        O[i] = O[i - 1] @ Phi
        G[i] = Phi @ G[i - 1]
    A_L = np.linalg.matrix_power(Phi, L)
    # R = [Phi^(L-1) Gam, ..., Gam]: column block j of R is G[L-1-j].
    Rt = np.ascontiguousarray(G[::-1].transpose(0, 2, 1).reshape(L * n_v, n))
    # T: block (i, j) = J if i == j, H Phi^(i-j-1) Gam if i > j, else 0.
    markov = np.empty((L, n_z, n_v))
    markov[0] = J
    if L > 1:
        markov[1:] = np.einsum("zn,inv->izv", H, G[: L - 1])
    T = np.zeros((L, n_z, L, n_v))
    for d in range(L):
        for j in range(L - d):
            T[j + d, :, j, :] = markov[d]
    Tt = np.ascontiguousarray(T.reshape(L * n_z, L * n_v).T)
    Ot = np.ascontiguousarray(O.reshape(L * n_z, n).T)
    return Lifted(L=L, A_L=A_L, Rt=Rt, Ot=Ot, Tt=Tt, cols=np.asarray(cols, dtype=np.intp), n_z=n_z)


def run(lifted: Lifted, w0: NDArray[np.float64], V: NDArray[np.float64], n_steps: int, out: NDArray[np.float64],
        *, stop: Any = None, progress: Any = None, snapshot_every: int | None = None,
        n_plant: int = 0, step_one: Any = None,
        on_chunk: Any = None) -> tuple[int, list[tuple[int, NDArray[np.float64], NDArray[np.float64]]]]:
    """March (L2) over ``n_steps`` samples, writing ``z_k`` into ``out[k]``.

    Parameters
    ----------
    V : ndarray, shape (>= n_blocks * L, n_v)
        The used inputs v_k, zero-padded to whole blocks.
    out : ndarray, shape (n_steps, n_z)
    stop : callable, optional
        Polled about every 1000 samples; when it returns not None the run ends at that block boundary.
    progress : callable, optional
        ``progress(k, n_steps)``, about a hundred times.
    snapshot_every : int, optional
        Also return ``(k, x_k, s_(k+1))`` every this many samples, rebuilt from the block starts with
        ``step_one(w, k) -> w_(k+1)`` (the joint map (L1), one sample).
    on_chunk : callable, optional
        ``on_chunk(k0, k1, W)`` after each chunk's rows ``out[k0:k1]`` are written, with ``W`` the joint
        states at the chunk's block starts (``W[j]`` is ``w`` at sample ``k0 + j L``): what a streaming
        observer rebuilds the samples it wants from. It may raise to end the run.

    Returns
    -------
    k_end : int
        Samples computed (``n_steps`` unless stopped).
    snapshots : list
    """
    L, n_z = lifted.L, lifted.n_z
    n_blocks = -(-n_steps // L)
    report = max(1, n_steps // 100)
    per_chunk = max(1, min(n_blocks, 4096 // L, report // L))  # ~100 chunks: progress and stop requests
    w = np.array(w0, dtype=float)
    snaps: list[tuple[int, NDArray[np.float64], NDArray[np.float64]]] = []
    A_L, Rt, Ot, Tt = lifted.A_L, lifted.Rt, lifted.Ot, lifted.Tt
    next_report = 0
    for b0 in range(0, n_blocks, per_chunk):
        k0 = b0 * L
        if stop is not None and stop() is not None:
            return k0, snaps
        if progress is not None and k0 >= next_report:
            progress(k0, n_steps)
            next_report = k0 + report
        nb = min(per_chunk, n_blocks - b0)
        Vb = V[k0 : k0 + nb * L].reshape(nb, -1)
        F = Vb @ Rt                       # forced part of each block's end state       (L2)
        W = np.empty((nb + 1, w.size))
        W[0] = w
        for b in range(nb):
            np.dot(A_L, W[b], out=W[b + 1])
            W[b + 1] += F[b]
        Z = W[:nb] @ Ot                   # free response of each block's outputs          (L2)
        Z += Vb @ Tt                      # forced response
        k1 = min(n_steps, k0 + nb * L)
        out[k0:k1] = Z.reshape(nb * L, n_z)[: k1 - k0]
        if on_chunk is not None:
            on_chunk(k0, k1, W[:nb])
        if snapshot_every:
            for k in range(-(-k0 // snapshot_every) * snapshot_every, k1, snapshot_every):
                kb = k - k % L  # the start of k's block
                wk = W[(kb - k0) // L].copy()
                for j in range(kb, k):
                    wk = step_one(wk, j)
                snaps.append((k, wk[:n_plant].copy(), step_one(wk, k)[n_plant:].copy()))
        w = W[nb]
    return n_steps, snaps


@dataclass(frozen=True)
class JointMap:
    """(L1) without forming ``Phi``: the plant's decoupled 2x2 modal steps, its sensor and input matrices and
    the controller's matrix as a sparse (CSR) matrix. A product costs ``O(n_modes (n_meas + n_u) + nnz(M))``
    instead of ``n^2``: what a long chain needs (the spectrum by Arnoldi, the sparse engine).

    ``w = [q, qd, s]``; :meth:`matvec` is ``Phi w`` (zero inputs), :meth:`rmatvec` is ``Phi^T w``.
    """

    diag: NDArray[np.float64]  # (2, n_m)  [a11; a22]
    anti: NDArray[np.float64]  # (2, n_m)  [a12; a21]
    bd: NDArray[np.float64]    # (2 n_m, n_u)
    C: NDArray[np.float64]     # (n_y, n_m)
    M: Any                     # CSR, (ns + n_u + n_log, ns + n_y + n_r)
    Ms: Any                    # CSR rows of s+ and u: M[: ns + n_u]
    n_state_ctrl: int
    n_meas: int
    n_u: int

    @property
    def n_modes(self) -> int:
        return int(self.C.shape[1])

    @property
    def n(self) -> int:
        return 2 * self.n_modes + self.n_state_ctrl

    def matvec(self, w: NDArray[Any]) -> NDArray[Any]:
        """``Phi w``: the reference loop's sample at zero reference (measure, controller, plant)."""
        nm, ns, ny, nu = self.n_modes, self.n_state_ctrl, self.n_meas, self.n_u
        w = np.asarray(w).ravel()
        x, s = w[: 2 * nm], w[2 * nm :]
        y = self.C @ x[:nm]
        z = np.concatenate([s, y, np.zeros(self.Ms.shape[1] - ns - ny, dtype=w.dtype)])
        out = self.Ms @ z
        xs = x.reshape(2, nm)
        xn = (self.diag * xs + self.anti * xs[::-1]).ravel() + self.bd @ out[ns : ns + nu]
        return np.concatenate([xn, out[:ns]])

    def rmatvec(self, v: NDArray[Any]) -> NDArray[Any]:
        """``Phi^T v`` (for left eigenvectors)."""
        nm, ns, ny = self.n_modes, self.n_state_ctrl, self.n_meas
        v = np.asarray(v).ravel()
        vx, vs = v[: 2 * nm].reshape(2, nm), v[2 * nm :]
        gu = self.bd.T @ v[: 2 * nm]  # d/du of v . x+
        g = self.Ms.T @ np.concatenate([vs, gu])  # back through [s+; u] = Ms [s; y; r]
        gx = self.diag * vx + (self.anti * vx)[::-1]
        gx[0] += self.C.T @ g[ns : ns + ny]
        return np.concatenate([gx.ravel(), g[:ns]])


def joint_map(plant: Any, controller: Any) -> JointMap | None:
    """The structured (L1) of a small-motion plant and a linear controller, or None (as :func:`joint_system`)."""
    if not (hasattr(plant, "discrete_matrices") and hasattr(plant, "C")) or getattr(plant, "takes_loads", False):
        return None
    from scipy import sparse

    from vdcgraph import control

    n_y, n_u = len(plant.sensor_names), len(plant.input_names)
    M = controller_matrix(controller, n_y, n_u, len(control.log_names(controller)))
    if M is None:
        return None
    Ad, Bd = plant.discrete_matrices()
    nm = plant.C.shape[1]
    idx = np.arange(nm)
    diag = np.vstack([Ad[idx, idx], Ad[nm + idx, nm + idx]])
    anti = np.vstack([Ad[idx, nm + idx], Ad[nm + idx, idx]])
    ns = int(controller.n_state)
    Mc = sparse.csr_matrix(M)
    return JointMap(diag=diag, anti=anti, bd=np.ascontiguousarray(Bd), C=np.ascontiguousarray(plant.C), M=Mc,
                    Ms=sparse.csr_matrix(M[: ns + n_u]), n_state_ctrl=ns, n_meas=n_y, n_u=n_u)


def run_structured(J: JointMap, x: NDArray[np.float64], s: NDArray[np.float64], ref: NDArray[np.float64],
                   noise: NDArray[np.float64] | None, load_G: NDArray[np.float64] | None,
                   load_values: NDArray[np.float64], meas_log: NDArray[np.float64], ctrl_log: NDArray[np.float64],
                   u_log: NDArray[np.float64], *, stop: Any = None, progress: Any = None,
                   snapshot_every: int | None = None) -> tuple[int, list[tuple[int, NDArray[np.float64], NDArray[np.float64]]]]:
    """The reference loop's sample with the controller's matrix sparse (:class:`JointMap`), the divergence
    guard left to the caller (``u_log``): for closed loops too large to lift. ``x`` and ``s`` are advanced in
    place. Returns ``(k_end, snapshots)`` as :func:`run`."""
    nm, ns, ny, nu = J.n_modes, J.n_state_ctrl, J.n_meas, J.n_u
    n = meas_log.shape[0]
    nr = J.M.shape[1] - ns - ny
    z = np.zeros(ns + ny + nr)
    z[:ns] = s
    y = z[ns : ns + ny]
    r = z[ns + ny :]
    xs = x.reshape(2, nm)
    q = xs[0]
    cross = np.empty_like(xs)
    bu = np.empty(2 * nm)
    diag, anti, bd, C, M = J.diag, J.anti, J.bd, J.C, J.M
    report = max(1, n // 100)
    refs = ref.reshape(n, -1)
    snaps: list[tuple[int, NDArray[np.float64], NDArray[np.float64]]] = []
    for k in range(n):
        if k % 1024 == 0 and stop is not None and stop() is not None:
            s[:] = z[:ns]
            return k, snaps
        np.dot(C, q, out=y)
        if noise is not None:
            y += noise[k]
        r[:] = refs[k]
        out = M @ z  # [s+; u; log]
        meas_log[k] = y
        ctrl_log[k] = out[ns + nu :]
        u = out[ns : ns + nu]
        u_log[k] = u
        z[:ns] = out[:ns]
        if snapshot_every and k % snapshot_every == 0:
            snaps.append((k, x.copy(), out[:ns].copy()))
        np.multiply(anti, xs[::-1], out=cross)
        xs *= diag
        xs += cross
        np.dot(bd, u, out=bu)
        x += bu
        if load_G is not None:
            x += load_G @ load_values[k]
        if progress is not None and k % report == 0:
            progress(k, n)
    s[:] = z[:ns]
    return n, snaps


def block_states(J: JointMap, W: NDArray[np.float64], Y: NDArray[np.float64], U: NDArray[np.float64],
                 R: NDArray[np.float64], L: int) -> NDArray[np.float64]:
    """The joint state ``w_k = [x_k; s_k]`` at every sample of a chunk of :func:`run`, from its block starts.

    Inside a block the plant steps on the commands the run computed (``x+ = Ad x + Bd u``: its decoupled 2x2
    modal steps) and the controller on the measurements and references (``s+ = Ms [s; y; r]``): the
    reference loop's own recursions, restarted from the lifted engine's state at every block start, so that
    round-off does not carry from one block to the next. One matrix product per sample index of a block,
    for all the chunk's blocks at once.

    Parameters
    ----------
    J : JointMap
        Of the run's plant and controller.
    W : ndarray, shape (nb, n)
        The joint states at the chunk's block starts (``on_chunk``'s ``W``).
    Y, U, R : ndarray, shapes (nb L, n_y), (nb L, n_u), (nb L, n_r)
        The chunk's measurements (as the controller saw them), commands and reference rows (zero-padded
        past the run's end).
    L : int
        Block length [samples].

    Returns
    -------
    ndarray, shape (nb L + 1, n)
        ``w`` at the chunk's samples and at the sample after its last (the next chunk's first).
    """
    nb, n = W.shape
    nm, ns, ny = J.n_modes, J.n_state_ctrl, Y.shape[1]
    Ms = J.Ms[:ns].toarray().T  # (ns + n_y + n_r, ns): s+ = [s, y, r] Ms (rows of all blocks at once)
    # sample index i of every block: contiguous (nb, .) rows
    X = np.empty((L + 1, nb, 2 * nm))
    Z = np.empty((L + 1, nb, Ms.shape[0]))  # [s_i, y_i, r_i] of every block
    X[0] = W[:, : 2 * nm]
    Z[0, :, :ns] = W[:, 2 * nm:]
    Z[:L, :, ns: ns + ny] = Y.reshape(nb, L, ny).transpose(1, 0, 2)
    Z[:L, :, ns + ny:] = R.reshape(nb, L, -1).transpose(1, 0, 2)
    BU = (U @ J.bd.T).reshape(nb, L, 2 * nm).transpose(1, 0, 2)
    d_q, d_v = J.diag[0], J.diag[1]
    a_q, a_v = J.anti[0], J.anti[1]
    for i in range(L):
        x, xn = X[i], X[i + 1]
        np.multiply(x[:, :nm], d_q, out=xn[:, :nm])
        xn[:, :nm] += a_q * x[:, nm:]
        np.multiply(x[:, nm:], d_v, out=xn[:, nm:])
        xn[:, nm:] += a_v * x[:, :nm]
        xn += BU[i]
        Z[i + 1, :, :ns] = Z[i] @ Ms
    flat = np.empty((nb * L + 1, n))
    fv = flat[:-1].reshape(nb, L, n)
    fv[:, :, : 2 * nm] = X[:L].transpose(1, 0, 2)
    fv[:, :, 2 * nm:] = Z[:L, :, :ns].transpose(1, 0, 2)
    flat[-1, : 2 * nm] = X[L, -1]
    flat[-1, 2 * nm:] = Z[L, -1, :ns]
    return flat
