"""The power-flow audit of a robot graph: links, revolute joints, rigid bodies (issue 6, multi-link part).

Applies to every controller whose source is the graph solver (:class:`vdcgraph.control.solver.GraphVDC`,
series propagation). What a run keeps (:class:`GraphRecorder`, a ``simulate`` observer): the plant's modal
state ``x_k`` and the held command ``u_k``; from the controller's state after sample k and the reference
row, the solver's own required port rows ``(w, theta, f, m)`` (jets) of every node and the local tip jets of
every link, re-derived with the solver's ``_propagate`` exactly as its ``step`` and ``required_fields`` do.

Views of a port (docs/theory.md section 1 and 4). Every subsystem sees the required velocity and wrench at its ports:

* a flexible link: its required field (the series from its tip jets, at the plant's nodes, value, slope
  and their exact time derivatives), on one consistent discretization: the link's own Hermite mass and
  stiffness ``Ml, Kl``; the field's generalized force ``R = Ml zdd_r + Kl z_r`` gives its required base
  wrench (base rows), tip wrench (minus the tip rows) and its interior residual (the rest);
  ``nu = 1/2 ed^T Ml ed + 1/2 e^T Kl e``;
* a revolute joint: the solver's rows of what follows it (``V_rB2``: derivative 1 of (w, theta);
  ``F_r = (f, m)``), and on its base side ``V_rT1 = V_rB2 - (0, qd_r)`` with the law's ``qd_r``;
* a rigid body: the solver's ``V_rB`` (derivative 1), ``F_rB`` and ``V_rTi = U_i V_rB``, ``F_rTi`` the
  solver's rows of its children; ``nu = 1/2 e^T M_B e``, ``e = V_rB - V_B``;
* the base actuator and the end effector: the controller's log.

Actual values, from the plant's physics only: port velocities from the port rows, port wrenches from each
link's own equation: ``P_l = Ml zdd_l + Kl z_l + g_l`` (non-zero on its port rows only), where the modal
damping force is split over the structure by mass, ``g = M Phi diag(2 zeta omega) qd`` (link l's share
``Ml T_l Phi diag(2 zeta omega) qd``). With ``zdd = Phi (b u - 2 zeta omega qd - omega^2 q)`` this is
``P_l = (Kl T_l Phi - Ml T_l Phi diag(omega^2)) q + Ml T_l Phi b u``: linear in ``(q, u)``. At a joint the
moment it gives equals the motor torque, at a rigid cut both sides get the same wrench (to round-off).

Integration over each hold interval: products of required (smooth, linear inside an interval) quantities
with plant quantities are exact (closed-form interval integrals of every mode: ``int q``, ``int tau q``,
per mode from an augmented matrix exponential); products of two plant quantities (the actual power at an
internal port, a link's share of the damping power) by Simpson's rule on the exact mid-interval state;
what that quadrature misses is measured against the exact energy balance of each link and reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

__all__ = ["FlowStore", "GraphFlows", "GraphRecorder", "RowMap", "compute_graph_flows", "is_graph_controller"]

Array = NDArray[np.float64]


def _source(controller: Any) -> Any:
    """The graph solver behind a controller: the compiled one's source, a damped one's inner solver (its
    damping paths are an active term of the ports they act on: :func:`damping_paths`)."""
    src = getattr(controller, "source", controller)
    return getattr(src, "inner", src) if damping_paths(controller) else src


def damping_paths(controller: Any) -> dict[str, str]:
    """The damping paths of a controller (``controller.damping``, :mod:`vdcgraph.control.damping`): per
    channel, the actuator input its output ``d`` is added to (``f_B``, ``m_B``, ``<joint>.tau``); none: {}.

    In the power-flow argument a path is an *active* element at the port of its input: the command there is
    the VDC law's plus ``d``, so ``F - F_r = -(k e + d)``; the audit subtracts ``d`` in the law's identity and
    books ``-int (V_r - V) . d dt`` (the work of ``d`` on the velocity error) as the path's own energy."""
    src = getattr(controller, "source", controller)
    block = getattr(src, "block", None)
    if block is None or not hasattr(src, "inner"):
        return {}
    return dict(zip(block.channels, block.inputs))


class _Replay:
    """The laws' filtered velocity errors, recomputed from the measurements in step order.

    ``e_k = lowpass^order(v_r,k - o (m_k - m_k-1) / dT)`` (the measured velocity of step 0 is taken as
    0, as the controller's first step does; x+ = a x + (1 - a) u per stage, from rest). The filter states
    and the last measurement carry over from one block of a run to the next (``k0``: the block's first
    step); a block may repeat the last steps of the one before (their values are given again).
    """

    def __init__(self) -> None:
        self.state: dict[str, dict[str, Any]] = {}

    def __call__(self, key: str, k0: int, h: float, vr: Array, meas: Array, o: float, pole: float | None,
                 order: int) -> Array:
        n = vr.size
        st = self.state.setdefault(key, {"done": k0, "prev": None, "zi": None, "out": np.zeros(0), "out0": k0})
        new = st["done"] - k0  # index in this block of the first step not replayed yet
        if new < 0 or k0 < st["out0"]:
            raise ValueError(f"the blocks of a run must come in order (block at {k0}, replayed up to {st['done']})")
        if new < n:
            m = meas[new:]
            prev = meas[new - 1] if new > 0 else st["prev"]
            vd = np.empty(m.size)
            vd[1:] = np.diff(m) / h
            vd[0] = 0.0 if prev is None else (m[0] - prev) / h
            e = vr[new:] - o * vd
            if pole is not None:
                import scipy.signal  # here: importing it costs a second, and a live viewer needs only the flows

                zi = st["zi"] if st["zi"] is not None else np.zeros((order, 1))
                zf = np.zeros_like(zi)
                for i in range(order):
                    e, zf[i] = scipy.signal.lfilter([1.0 - pole], [1.0, -pole], e, zi=zi[i])
                st["zi"] = zf
            st["out"] = np.concatenate([st["out"], e])
            st["prev"] = m[-1]
            st["done"] = k0 + n
        out = st["out"][k0 - st["out0"]: k0 - st["out0"] + n]
        keep = 16  # the next block starts a few steps back at most
        if st["out"].size > keep:
            st["out0"] += st["out"].size - keep
            st["out"] = st["out"][-keep:]
        return out


def is_graph_controller(controller: Any) -> bool:
    from vdcgraph.control.solver import GraphVDC

    return isinstance(_source(controller), GraphVDC)


def solver_rows(src: Any, s: Array, ref: Array) -> tuple[Array, list[Any], dict[str, Array], list[Array]]:
    """The solver's required rows after a step, re-derived from its state ``s`` and the reference row:
    ``(root rows, per-node base-port rows, per-link local tip jets, per-joint q_r jets)`` (series)."""
    return src.required_rows(s, ref)


@dataclass
class GraphData:
    dt: float
    t: Array
    x: Array
    u: Array
    reps: Array  # (n, n_nodes, 4, J), NaN where a node has no rows (end effector)
    tips: dict[str, Array]  # link -> (n, 4, J)
    qr: Array  # (n, n_joints, J)
    log: dict[str, Array] = field(default_factory=dict)
    fields: dict[str, Array] = field(default_factory=dict)  # marching: link -> (n, n_dof) z_r on the plant's nodes
    k0: int = 0  # the run's step of sample 0 (a block of a longer run)


def _march_projector(ln: Any, mesh: Any) -> Array:
    """Stored march field (N + 1 node values) -> the plant's local Hermite DOFs (value, slope per node), by
    a not-a-knot cubic spline: O(dx^4), far below the march's own O(dx)."""
    xn = np.linspace(0.0, mesh.length, mesh.n_elements + 1)
    val, slope = not_a_knot_spline_maps(ln.length, ln.N, xn)
    P = np.zeros((2 * xn.size, ln.N + 1))
    P[0::2] = val
    P[1::2] = slope
    return P


def not_a_knot_spline_maps(length: float, n: int, x: Array) -> tuple[Array, Array]:
    """The not-a-knot cubic spline through values at ``n + 1`` equally spaced points of ``[0, length]``, as
    two linear maps: values at the points ``x`` and first derivatives there, each ``(x.size, n + 1)``.

    The same spline as ``scipy.interpolate.CubicSpline(..., bc_type="not-a-knot")`` (tested), written out
    so that an audit or a live view of a marching robot does not import scipy.interpolate (0.16 s of CPU
    in a fresh process). From the second derivatives M at the points (uniform spacing h):
    M_{i-1} + 4 M_i + M_{i+1} = 6 (y_{i-1} - 2 y_i + y_{i+1}) / h^2 inside, and a continuous third
    derivative at the second and the last-but-one points (M_0 - 2 M_1 + M_2 = 0, likewise at the end).

    Parameters
    ----------
    length : float
        Length of the interval [m].
    n : int
        Number of spline intervals (>= 3).
    x : ndarray
        Where to evaluate, within [0, length] [m].
    """
    if n < 3:
        raise ValueError(f"a not-a-knot spline needs at least 4 points (got {n + 1})")
    h = length / n
    A = np.zeros((n + 1, n + 1))
    B = np.zeros((n + 1, n + 1))
    i = np.arange(1, n)
    A[i, i - 1], A[i, i], A[i, i + 1] = 1.0, 4.0, 1.0
    B[i, i - 1], B[i, i], B[i, i + 1] = 6.0 / h**2, -12.0 / h**2, 6.0 / h**2
    A[0, :3] = (1.0, -2.0, 1.0)
    A[n, n - 2:] = (1.0, -2.0, 1.0)
    K = np.linalg.solve(A, B)  # values -> second derivatives
    x = np.asarray(x, dtype=float)
    j = np.clip(np.floor(x / h).astype(int), 0, n - 1)
    a, b = (j + 1) * h - x, x - j * h  # distances to the interval's right and left ends
    r = np.arange(x.size)
    E0 = np.zeros((x.size, n + 1))
    E1 = np.zeros((x.size, n + 1))
    E0[r, j], E1[r, j + 1] = 1.0, 1.0  # y_j, y_{j+1}
    Mj, Mj1 = E0 @ K, E1 @ K
    val = (Mj * (a**3 / (6 * h) - a * h / 6)[:, None] + Mj1 * (b**3 / (6 * h) - b * h / 6)[:, None]
           + E0 * (a / h)[:, None] + E1 * (b / h)[:, None])
    slope = (Mj * (-a**2 / (2 * h) + h / 6)[:, None] + Mj1 * (b**2 / (2 * h) - h / 6)[:, None]
             + (E1 - E0) / h)
    return val, slope


class RowMap:
    """The solver's required rows of a step as one linear map, probed once (the compiled controller is
    itself one matrix: :func:`vdcgraph.control.linear.compile_linear`).

    Series: rows after step k from ``(s_k, ref_k)`` (:meth:`GraphVDC.required_rows`). Marching: from
    ``(s_k-1, y_k, ref_k)``, the state before the step and its inputs (:meth:`GraphVDC.required_rows_of_step`).
    The rows are every node's base-port rows (``(n_nodes, 4, J)``, NaN where a node has none), every
    link's local tip jets and every joint's q_r jets. A solver that is not linear (checked on a random
    probe) is called step by step instead.
    """

    def __init__(self, src: Any, n_meas: int) -> None:
        self.src = src
        self.march = src.method == "marching"
        self.ns, self.ny, self.nr = src.n_state, (n_meas if self.march else 0), src.n_ref
        self.J = src.J
        z0 = np.zeros(self.ns + self.ny + self.nr)
        reps, tips, _ = self._call_raw(z0)
        self.with_rows = [i for i, r in enumerate(reps) if r is not None]
        self.tip_links = list(tips)
        c0 = self._call(z0)
        n_in = z0.size
        M = np.zeros((c0.size, n_in))
        with np.errstate(all="ignore"):
            for i in range(n_in):
                z0[i] = 1.0
                M[:, i] = self._call(z0) - c0
                z0[i] = 0.0
            rng = np.random.default_rng(0)
            z = rng.standard_normal(n_in)
            lin = c0 + M @ z
            ok = np.all(np.isfinite(lin)) and np.allclose(self._call(z), lin, rtol=1e-9,
                                                          atol=1e-9 * max(1.0, float(np.abs(lin).max())))
        self.M, self.c0 = (M, c0) if ok else (None, None)

    def _call_raw(self, z: Array) -> tuple[list[Any], dict[str, Array], list[Array]]:
        s, y, ref = z[: self.ns], z[self.ns: self.ns + self.ny], z[self.ns + self.ny:]
        if self.march:
            _, reps, tips, qr, _ = self.src.required_rows_of_step(s, y, ref)
        else:
            _, reps, tips, qr = self.src.required_rows(s.copy(), ref)
        return reps, tips, qr

    def _call(self, z: Array) -> Array:
        reps, tips, qr = self._call_raw(z)
        parts = [np.asarray(reps[i], dtype=float).ravel() for i in self.with_rows]
        parts += [np.asarray(tips[k], dtype=float).ravel() for k in self.tip_links]
        parts += [np.asarray(q, dtype=float).ravel() for q in qr]
        return np.concatenate(parts) if parts else np.zeros(0)

    def rows(self, Z: Array) -> tuple[Array, dict[str, Array], Array]:
        """``Z`` (n, inputs) -> (reps, tips, qr) of the n steps."""
        n, J = Z.shape[0], self.J
        # the march: one product per step (not one for the block), so that a step's rows do not depend on the
        # block it is in, to the last bit (its second differences in time amplify round-off by 1 / dT^2)
        if self.M is None:
            out = np.array([self._call(z) for z in Z])
        elif self.march:
            out = np.array([self.M @ z for z in Z]) + self.c0
        else:
            out = Z @ self.M.T + self.c0
        reps = np.full((n, len(self.src.nodes), 4, J), np.nan)
        i = 0
        for k in self.with_rows:
            reps[:, k] = out[:, i: i + 4 * J].reshape(n, 4, J)
            i += 4 * J
        tips = {}
        for name in self.tip_links:
            tips[name] = out[:, i: i + 4 * J].reshape(n, 4, J)
            i += 4 * J
        nj = len(self.src.joints)
        qr = out[:, i: i + nj * J].reshape(n, nj, J)
        return reps, tips, qr


class GraphRecorder:
    """``simulate`` observer auditing the run as it goes, block by block, in memory that does not grow with
    the run's raw data: per step it copies the plant state, the command and the controller state into a
    block buffer; every ``block`` steps the solver's rows of the block come from one product with the probed
    :class:`RowMap`, and :func:`compute_graph_flows` turns the block into flows that are appended to the
    run's (a few numbers per port and step). ``finish`` audits the last block and returns the run's flows.
    ``block`` (steps) defaults to 1e5 / the plant's modes, between 250 and 1000.

    Blocks overlap by the sample the centred time differences need on either side: the flows are those of
    one whole-run computation, block boundaries or not.
    """

    def __init__(self, model: Any, plant: Any, controller: Any, duration: float, block: int | None = None,
                 progress: Any = None) -> None:
        self.src = _source(controller)
        self.model, self.controller, self.plant = model, controller, plant
        self.march = self.src.method == "marching"
        self.dt = float(model.simulation.dt)
        self.n_total = int(np.floor(duration / self.dt + 1e-9)) + 1
        self.map = RowMap(self.src, len(plant.sensor_names))
        self.m = 1  # samples a block needs beyond its ends (centred differences)
        # a block's arrays are about 40 x its steps x the plant's modes numbers: a few MB
        self.block = int(block) if block else max(250, min(1000, int(1e5 / max(plant.n_modes, 1))))
        cap = self.block + 2 * self.m + 16
        self._X = np.zeros((cap, plant.n_state))
        self._U = np.zeros((cap, len(plant.input_names)))
        self._S = np.zeros((cap, self.src.n_state))
        self._SB = np.zeros((cap, self.src.n_state)) if self.march else None
        self._Y = np.zeros((cap, len(plant.sensor_names))) if self.march else None
        self._ns = self.src.n_state  # the solver's state (a damped controller's filters follow it)
        self._proj: dict[str, tuple[slice, Array]] = {}
        if self.march:
            mesh_of = {m.subsystem: m for m in plant.assembly.links}
            for ln in self.src.links:
                self._proj[ln.name] = (self.src.blocks[f"{ln.name}.Y1"],
                                       _march_projector(ln, mesh_of[model.index(ln.name)]))
        self._restart()
        self._run: Any = None
        self.progress = progress

    def _restart(self) -> None:
        self._b0 = 0  # the run's step of buffer row 0
        self._len = 0
        self._a = 1  # first sample of the next block's flows
        self._s_prev = None
        self.ctx: dict[str, Any] = {}
        self.store = FlowStore()

    def bind(self, run: Any) -> None:
        """Called by ``simulate`` before the loop with its :class:`~vdcgraph.simulation.runner.LiveRun`."""
        self._run = run

    def take_block(self, k0: int, w: Array, y: Array, u: Array) -> None:
        """The lifted engine's samples ``k0 .. k0 + n - 1`` at once (``simulate`` calls it per chunk):
        ``w`` the joint states ``[x; s]`` at ``k0 .. k0 + n`` (the controller state after sample k is the one
        before k + 1), ``y`` and ``u`` the measurements and commands (n rows). The same rows as ``n`` calls
        of the observer, audited block by block as they fill."""
        n_p = self.plant.n_state
        n = u.shape[0]
        done = 0
        while done < n:
            i = k0 + done - self._b0
            j = min(n - done, self._X.shape[0] - i)
            rows = slice(done, done + j)
            self._X[i: i + j] = w[rows, :n_p]
            self._U[i: i + j] = u[rows]
            self._S[i: i + j] = w[done + 1: done + j + 1, n_p: n_p + self._ns]
            if self.march:
                self._SB[i: i + j] = w[rows, n_p: n_p + self._ns]
                self._Y[i: i + j] = y[rows]
            self._len = i + j
            done += j
            while self._len - self.m - self._a + self._b0 >= self.block + 8:
                self._flush(self._a + self.block)
        if self.march:
            self._s_prev = w[n, n_p: n_p + self._ns].copy()

    def __call__(self, k: int, x: Array, s: Array, y: Array, u: Array) -> None:
        if k == 0 and (self._len or not self.store.empty):  # a re-run from the start (after a divergence)
            self._restart()
        i = k - self._b0
        self._X[i] = x
        self._U[i] = u
        self._S[i] = s[: self._ns]
        if self.march:
            if self._s_prev is None:
                self._s_prev = self.controller.initial_state(self.plant.measure(x))[: self._ns]
            self._SB[i] = self._s_prev
            self._Y[i] = y
            self._s_prev = s[: self._ns].copy()
        self._len = i + 1
        if self._len - self.m - self._a + self._b0 >= self.block + 8:
            self._flush(self._a + self.block)

    def _flush(self, e: int) -> None:
        """Audit the samples ``a .. e`` (flows of the intervals between them) and shift the buffer."""
        a, m, b0 = self._a, self.m, self._b0
        d0, d1 = a - m, e + m
        r = slice(d0 - b0, d1 - b0 + 1)
        t = np.arange(d0, d1 + 1) * self.dt
        ref = self._run.ref[d0: d1 + 1]
        if self.march:
            Z = np.hstack([self._SB[r], self._Y[r], ref])
        else:
            Z = np.hstack([self._S[r], ref])
        reps, tips, qr = self.map.rows(Z)
        tips = {ln.name: tips.get(ln.name, np.zeros((Z.shape[0], 4, self.src.J))) for ln in self.src.links}
        fields = {name: self._S[r, blk] @ P.T for name, (blk, P) in self._proj.items()}
        data = GraphData(dt=self.dt, t=t, x=self._X[r], u=self._U[r], reps=reps, tips=tips, qr=qr,
                         log=self._run.series(d0, d1 + 1), fields=fields, k0=d0)
        f = compute_graph_flows(self.model, self.plant, self.controller, data, self.ctx)
        self.store.add(f)
        self._a = e
        keep = self._a - m - b0  # rows before the next block's first sample are no longer needed
        if keep > 0:
            for A in (self._X, self._U, self._S, self._SB, self._Y):
                if A is not None:
                    A[: self._len - keep] = A[keep: self._len]
            self._b0 += keep
            self._len -= keep
        if self.progress is not None:
            self.progress(e, self.n_total)

    def finish(self, result: Any) -> GraphFlows:
        """Audit what is left of the run (its last sample closes it) and return the whole run's flows."""
        last = min(self._b0 + self._len - 1, result.t.size - 1)  # the last step observed
        if last - 1 > self._a or self.store.empty:
            self._flush(last - 1)
        return self.store.flows()


class FlowStore:
    """The flows of a run, block after block: per-sample arrays (``p``, ``nu``) drop the block's first
    sample (the last one of the block before), per-interval ones (``W``) are appended as they are;
    ``max_*`` peaks are combined by their maximum, every other number is the first block's."""

    def __init__(self) -> None:
        self._parts: list[GraphFlows] = []

    @property
    def empty(self) -> bool:
        return not self._parts

    def add(self, f: GraphFlows) -> None:
        self._parts.append(f)

    def flows(self) -> GraphFlows:
        parts = self._parts
        if len(parts) == 1:
            return parts[0]
        n_s = [p.t.size for p in parts]

        def merge(vals: list[Any], key: str = "") -> Any:
            v0 = vals[0]
            if isinstance(v0, dict):
                return {k: merge([v[k] for v in vals], str(k)) for k in v0}
            if isinstance(v0, list):
                return [merge([v[i] for v in vals], key) for i in range(len(v0))]
            if isinstance(v0, np.ndarray) and v0.ndim >= 1 and not key.startswith("max_"):
                if v0.shape[0] == n_s[0]:  # per sample
                    return np.concatenate([v0] + [v[1:] for v in vals[1:]])
                if v0.shape[0] == n_s[0] - 1:  # per interval
                    return np.concatenate(vals)
                return v0
            if key.startswith("max_"):  # peaks (numbers, or per component)
                return np.maximum.reduce([np.asarray(v) for v in vals]) if np.ndim(v0) else max(vals)
            return v0

        m = merge([{"t": p.t, "nu": p.nu, "W": p.W, "p": p.p, "ports": p.ports, "subsystems": p.subsystems,
                    "joints": p.joints, "outer": p.outer} for p in parts])
        f0 = parts[0]
        return GraphFlows(t=m["t"], dt=f0.dt, nu=m["nu"], W=m["W"], p=m["p"], ports=m["ports"], cuts=f0.cuts,
                          subsystems=m["subsystems"], joints=m["joints"], outer=m["outer"], info=f0.info)


# ----------------------------------------------------------------------------------------- interval integrals


class _QuadConst:
    """What the interval integrals of one plant need that does not depend on the run: per mode, the
    exact propagators of the repeated integrals, of the mid-interval state and of the Gauss-Legendre nodes
    (matrix exponentials, computed once per audit and shared by every block of the run)."""

    def __init__(self, h: float, omega: Array, zeta: Array, b: Array, low: float = 0.05, gauss: int = 16) -> None:
        self.h, self.omega, self.zeta, self.b = h, omega, zeta, b
        nm = omega.size
        nI = 4  # repeated integrals I^(1..4) of q, on (q0, qd0, beta)
        self.c = np.zeros((nI, nm, 3))
        self.mid = np.zeros((nm, 2, 3))
        xg, wg = np.polynomial.legendre.leggauss(gauss)
        self.gw = 0.5 * h * wg
        self.gc = np.zeros((gauss, nm, 2, 3))
        # every mode's augmented generator at once (scipy's expm takes a stack of matrices)
        A = np.zeros((nm, 3 + nI, 3 + nI))
        A[:, 0, 1] = 1.0
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = -omega * omega, -2.0 * zeta * omega, 1.0
        A[:, 3, 0] = 1.0
        for j in range(1, nI):
            A[:, 3 + j, 2 + j] = 1.0
        self.c[:] = scipy.linalg.expm(A * h)[:, 3:, :3].transpose(1, 0, 2)
        self.mid[:] = scipy.linalg.expm(A * (0.5 * h))[:, :2, :3]
        A3 = A[:, :3, :3]
        for g, xi in enumerate(xg):
            self.gc[g] = scipy.linalg.expm(A3 * (0.5 * h * (xi + 1.0)))[:, :2]
        self.gauss_maps: dict[tuple[bytes, ...], Array] = {}  # _Quad._gauss_values' folded maps, by factor
        # int tau^k q = sum_j C(k, j) h^(k-j) (-1)^j j! I^(j+1)   (Cauchy: I^(n) = int (h-tau)^(n-1)/(n-1)! q):
        # the moments' coefficients on (q0, qd0, beta), per k and mode (used for the slow modes)
        from math import comb, factorial

        self.ck = np.array([sum(comb(k, j) * h ** (k - j) * (-1) ** j * factorial(j) * self.c[j] for j in range(k + 1))
                            for k in range(nI)])
        # modes Simpson resolves (omega h <= low) and the fast ones (integrated exactly against them)
        self.lo = omega * h <= low
        self.hi = ~self.lo
        self.gc_hi = self.gc[:, self.hi]


def _columns(mask: NDArray[np.bool_]) -> slice | NDArray[np.intp] | None:
    """The columns a mask selects: a slice where they are one range (a view), else their indices; None if none."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return None
    return slice(int(idx[0]), int(idx[-1]) + 1) if idx[-1] - idx[0] + 1 == idx.size else idx


class _Quad:
    """Interval integrals on samples ``0 .. n_s-1`` (intervals between consecutive samples).

    A *smooth* factor is given by its samples (linear inside an interval); a *plant* factor by matrices
    ``(Lq, Lqd, Lu)`` acting on the modal state and the held command."""

    def __init__(self, const: _QuadConst, q: Array, qd: Array, u: Array) -> None:
        h, omega, zeta, b = const.h, const.omega, const.zeta, const.b
        self.h = h
        nI = 4
        mid = const.mid
        bu = u @ b.T  # modal input of every sample's held command
        q0, qd0, b0 = q[:-1], qd[:-1], bu[:-1]
        n1, nm = q0.shape
        self.Qs = Qs = np.empty((nI, n1, nm))  # int tau^k q over each interval, k = 0 .. 3
        # moments of qd: int tau^k qd = h^k q1 - [k = 0] q0 - k int tau^(k-1) q
        self.Ds = Ds = np.empty((nI, n1, nm))
        q1 = q[1:]
        np.subtract(q1, q0, out=Ds[0])
        # Fast modes (omega h > 1): the expm's small integral entries lose their relative precision there;
        # use the mode's equation instead, omega^2 int tau^k q = beta h^(k+1)/(k+1) - int tau^k (q'' + 2 zeta omega q').
        # (The modes come sorted by frequency: the slow and the fast ones are column ranges, views not copies.)
        slow, fast = _columns(omega * h <= 1.0), _columns(omega * h > 1.0)
        if slow is not None:
            ck = const.ck[:, slow]
            Qs[:, :, slow] = q0[:, slow] * ck[:, None, :, 0] + qd0[:, slow] * ck[:, None, :, 1] \
                + b0[:, slow] * ck[:, None, :, 2]
            for k in range(1, nI):
                Ds[k][:, slow] = h**k * q1[:, slow] - k * Qs[k - 1][:, slow]
        if fast is not None:
            w2 = omega[fast] ** 2
            zw = 2.0 * zeta[fast] * omega[fast]
            qb, va, vb, bf = q1[:, fast], qd0[:, fast], qd[1:, fast], b0[:, fast]
            D_prev = Ds[0][:, fast]
            for k in range(nI):
                if k:  # int tau^k q'
                    D = h**k * qb - k * Qs[k - 1][:, fast]
                    Ds[k][:, fast] = D
                else:
                    D = D_prev
                Dpp = h**k * vb - (va if k == 0 else k * D_prev)  # int tau^k q''
                Qs[k][:, fast] = (bf * (h ** (k + 1) / (k + 1)) - Dpp - zw * D) / w2
                D_prev = D
        self.Qm = list(Qs)
        self.Q0, self.Q1, self.Q2 = self.Qm[0], self.Qm[1], self.Qm[2]
        self.dq = Ds[0]
        self.q1 = q1
        self.Dm = list(Ds)
        self.D0, self.D1, self.D2 = self.Dm[0], self.Dm[1], self.Dm[2]
        self.qm = q0 * mid[:, 0, 0] + qd0 * mid[:, 0, 1] + b0 * mid[:, 0, 2]
        self.qdm = q0 * mid[:, 1, 0] + qd0 * mid[:, 1, 1] + b0 * mid[:, 1, 2]
        self.q, self.qd, self.u = q, qd, u
        self.gw = const.gw
        self._x0 = (q0, qd0, b0)
        self.lo, self.hi = const.lo, const.hi
        self._const = const
        self._z_hi: Array | None = None
        self._hi_moments: list[tuple[Array, Array]] | None = None  # (int tau^k q, int tau^k qd) of the fast modes
        self._proj: dict[tuple[int, int, int], tuple[Array, Array]] = {}  # sp's products, by map (see sp)

    def _gauss_values(self, L: tuple[Any, Any, Any]) -> Array:
        """A plant factor's fast-mode part at every Gauss node of every interval, ``(n, G, d)``: one product
        of the interval's start state with the node propagators folded into the factor."""
        if self._z_hi is None:
            self._z_hi = np.hstack([a[:, self.hi] for a in self._x0])
        C = self._const.gc_hi  # (G, nhi, 2, 3): (q, qd) at the node from (q0, qd0, beta)
        G, nhi = C.shape[0], C.shape[1]
        d = next(a.shape[0] for a in L[:2] if a is not None)
        # the folded map depends on the factor only: made once per run for each (the blocks rebuild their
        # port maps with the same values)
        key = tuple(b"-" if A is None else A.tobytes() for A in L[:2])
        M = self._const.gauss_maps.get(key)
        if M is None:
            M = np.zeros((3, nhi, G, d))
            for r, A in enumerate(L[:2]):
                if A is not None:
                    M += np.einsum("di,gij->jigd", A[:, self.hi], C[:, :, r, :])
            M = M.reshape(3 * nhi, G * d)
            self._const.gauss_maps[key] = M
        return (self._z_hi @ M).reshape(-1, G, d)

    # Smooth factors: samples (n_s, d), linear inside an interval, or polynomial coefficients in tau
    # (n_s - 1, degree + 1, d) as made by :meth:`lin` and :meth:`hermite`.
    def lin(self, A: Array) -> Array:
        if A.ndim == 3:
            return A
        return np.stack([A[:-1], (A[1:] - A[:-1]) / self.h], axis=1)

    def hermite(self, Z: Array, Zd: Array) -> Array:
        """Cubic through the samples with the given derivatives: the interval's exact C^1 interpolant."""
        h = self.h
        z0, z1, d0, d1 = Z[:-1], Z[1:], Zd[:-1], Zd[1:]
        return np.stack([z0, d0, (3.0 * (z1 - z0) / h - 2.0 * d0 - d1) / h,
                         (2.0 * (z0 - z1) / h + d0 + d1) / h**2], axis=1)

    @staticmethod
    def deriv(C: Array) -> Array:
        k = np.arange(1, C.shape[1])[None, :, None]
        return C[:, 1:] * k

    def _ss_terms(self, A: Array, G: Array) -> Array:
        """``sum_j int_0^h tau^(i + j) g_j`` against ``a_i``, per interval, degree i and component."""
        a, g = self.lin(A), self.lin(G)
        i, j = np.arange(a.shape[1])[:, None], np.arange(g.shape[1])[None, :]
        H = self.h ** (i + j + 1) / (i + j + 1)  # int_0^h tau^(i + j)
        return a * np.matmul(H, g)

    def ss(self, A: Array, G: Array) -> Array:
        return self._ss_terms(A, G).sum(axis=(1, 2))

    def ss_parts(self, A: Array, G: Array) -> Array:
        """:meth:`ss` per component ``(n - 1, d)``: sums of columns are the integrals of sub-products."""
        return self._ss_terms(A, G).sum(axis=1)

    def sp_qd_parts(self, A: Array, Lqd: Array) -> Array:
        """:meth:`sp` on the rates only, per component ``(n - 1, d)``."""
        a = self.lin(A)
        K, n1 = a.shape[1], a.shape[0]
        Y = (self.Ds[:K].reshape(K * n1, -1) @ Lqd.T).reshape(K, n1, -1)
        return np.einsum("nkd,knd->nd", a, Y)

    def sp(self, A: Array, Lq: Array | None = None, Lqd: Array | None = None, Lu: Array | None = None) -> Array:
        a = self.lin(A)
        K = a.shape[1]
        out = np.zeros(a.shape[0])
        n1 = a.shape[0]
        for w, (L, S) in enumerate(((Lq, self.Qs), (Lqd, self.Ds))):
            if L is not None:  # int tau^k (L x) for k < K, one product for every k
                # both sides of a cut use the same port maps: their products are made once per block (kept with
                # the map itself, so that its id is not reused while cached)
                key = (id(L), w, K)
                hit = self._proj.get(key)
                if hit is None or hit[0] is not L:
                    hit = (L, (S[:K].reshape(K * n1, -1) @ L.T).reshape(K, n1, -1))
                    self._proj[key] = hit
                out += np.einsum("nkd,knd->n", a, hit[1])
        if Lu is not None:
            k = np.arange(K)
            out += np.einsum("nkd,k,nd->n", a, self.h ** (k + 1) / (k + 1), self.u[:-1] @ Lu.T)
        return out

    def _val(self, L: tuple[Any, Any, Any], q: Array, qd: Array, u: Array) -> Array:
        Lq, Lqd, Lu = L
        out = 0.0
        if Lq is not None:
            out = out + q @ Lq.T
        if Lqd is not None:
            out = out + qd @ Lqd.T
        if Lu is not None:
            out = out + u @ Lu.T
        return out

    def _moments(self, L: tuple[Any, Any, Any], sel: Array) -> list[Array]:
        """int tau^k (L x restricted to the modes sel) over each interval, k = 0, 1, 2."""
        Lq, Lqd, _ = L
        if sel is self.hi:  # the fast modes' moments, gathered once per block
            if self._hi_moments is None:
                self._hi_moments = [(Qk[:, sel], Dk[:, sel]) for Qk, Dk in ((self.Q0, self.D0), (self.Q1, self.D1),
                                                                           (self.Q2, self.D2))]
            pairs = self._hi_moments
        else:
            pairs = [(Qk[:, sel], Dk[:, sel]) for Qk, Dk in ((self.Q0, self.D0), (self.Q1, self.D1), (self.Q2, self.D2))]
        out = []
        for Qk, Dk in pairs:
            v = 0.0
            if Lq is not None:
                v = v + Qk @ Lq[:, sel].T
            if Lqd is not None:
                v = v + Dk @ Lqd[:, sel].T
            out.append(v)
        return out

    def _part(self, L: tuple[Any, Any, Any], sel: Array, with_u: bool) -> tuple[Any, Any, Any]:
        Lq, Lqd, Lu = L
        return (None if Lq is None else Lq * sel, None if Lqd is None else Lqd * sel, Lu if with_u else None)

    def pp(self, L1: tuple[Any, Any, Any], L2: tuple[Any, Any, Any]) -> Array:
        """int (plant 1) . (plant 2) over each interval.

        Split into the slow part (modes with omega h <= 0.5, and the held command) and the fast modes:
        slow x slow by Simpson on the exact end and mid states; slow x fast with the slow factor as the
        parabola through those three values against the exact moments int tau^k x of the fast modes;
        fast x fast by Gauss-Legendre on the exact states at its nodes."""
        h = self.h
        u0 = self.u[:-1]
        # The held-command parts are constant over an interval: exact against the other factor's state part.
        out0 = np.zeros(u0.shape[0])
        for La, Lb in ((L1, L2), (L2, L1)):
            if La[2] is not None:
                ua = u0 @ La[2].T
                out0 += self.sp(np.stack([ua], axis=1), Lq=Lb[0], Lqd=Lb[1])
        if L1[2] is not None and L2[2] is not None:
            out0 += h * np.sum((u0 @ L1[2].T) * (u0 @ L2[2].T), axis=1)
        L1, L2 = (L1[0], L1[1], None), (L2[0], L2[1], None)
        if (L1[0] is None and L1[1] is None) or (L2[0] is None and L2[1] is None):
            return out0
        pts = ((self.q[:-1], self.qd[:-1]), (self.qm, self.qdm), (self.q[1:], self.qd[1:]))
        s1 = self._part(L1, self.lo, True)
        s2 = self._part(L2, self.lo, True)
        f1 = [self._val(s1, a, b_, u0) for a, b_ in pts]
        f2 = [self._val(s2, a, b_, u0) for a, b_ in pts]
        out = out0 + h / 6.0 * sum(w * np.sum(f1[i] * f2[i], axis=1) for i, w in enumerate((1.0, 4.0, 1.0)))
        if not self.hi.any():
            return out
        for fs, Lf in ((f1, L2), (f2, L1)):
            # parabola a + b tau + c tau^2 through (0, h/2, h)
            a_, m_, e_ = fs
            c2 = 2.0 * (a_ - 2.0 * m_ + e_) / (h * h)
            c1 = (e_ - a_) / h - c2 * h
            G = self._moments(Lf, self.hi)
            out = out + np.sum(a_ * G[0] + c1 * G[1] + c2 * G[2], axis=1)
        # fast x fast: Gauss-Legendre on the exact states at the nodes
        g1, g2 = self._gauss_values(L1), self._gauss_values(L2)
        return out + np.einsum("g,ngd,ngd->n", self.gw, g1, g2)


# ----------------------------------------------------------------------------------------- flows


@dataclass
class View:
    """One subsystem's view of one port: required velocity and wrench samples (global frame), and
    optionally their interval polynomials (a link's C^1 field inside each interval)."""

    Vr: Array
    Fr: Array
    Vr_poly: Array | None = None
    Fr_poly: Array | None = None


@dataclass
class Port:
    """Actual velocity and wrench of a port, as plant maps (global frame)."""

    LV: Array  # (2, nm) on qd
    AF: Array  # (2, nm) on q
    CF: Array  # (2, n_u) on u


@dataclass
class GraphFlows:
    """Flows of one graph run on samples ``k = 1 .. n-2`` (energies per interval [J], powers per sample [W])."""

    t: Array
    dt: float
    nu: dict[str, Array]
    W: dict[str, Array]
    p: dict[str, Array]
    ports: dict[str, dict[str, Array]]
    cuts: list[dict[str, Any]]
    subsystems: list[dict[str, Any]]
    joints: list[dict[str, Any]]
    outer: list[dict[str, Any]]
    info: dict[str, Any]


def _port_flow(Q: _Quad, view: View, port: Port, V: Array, F: Array, actual: Array | None = None
               ) -> tuple[Array, Array, Array]:
    """Interval energies and per-sample powers of ``p = (V_r - V) . (F_r - F)``, and the interval energies
    of the actual power ``V . F`` (pass them back as ``actual`` for the other side of the same port)."""
    Vr = view.Vr if view.Vr_poly is None else view.Vr_poly
    Fr = view.Fr if view.Fr_poly is None else view.Fr_poly
    if actual is None:
        AF = port.AF if np.any(port.AF) else None
        zero_F = AF is None and not np.any(port.CF)
        actual = np.zeros(Q.dq.shape[0]) if zero_F else Q.pp((None, port.LV, None), (AF, None, port.CF))
    W = Q.ss(Vr, Fr) - Q.sp(Vr, Lq=port.AF, Lu=port.CF) - Q.sp(Fr, Lqd=port.LV) + actual
    p = np.sum((view.Vr - V) * (view.Fr - F), axis=1)
    return W, p, actual


def _port_peaks(V: Array, Vr: Array, F: Array, Fr: Array) -> dict[str, Array]:
    """What the checks keep of a port's samples: the peaks of |V|, |V_r|, |F|, |F_r| per component."""
    return {f"max_{k}": np.abs(v).max(axis=0) for k, v in (("V", V), ("Vr", Vr), ("F", F), ("Fr", Fr))}


def _deformation(Z: Array, xn: Array) -> Array:
    """Local Hermite DOFs (last axis: w_0, th_0, w_1, th_1, ...) minus the rigid motion through the base
    node's value and slope. The stiffness annihilates that rigid motion exactly; applying it only to the
    deformation keeps the strain terms free of the round-off of large rigid displacements (eps * |K| * |z|,
    comparable to nu itself on a free-floating robot)."""
    w0, t0 = Z[..., 0:1], Z[..., 1:2]
    out = Z.copy()
    out[..., 0::2] -= w0 + t0 * xn
    out[..., 1::2] -= t0
    return out


def _quad_form(A: Array, M: Array) -> Array:
    return 0.5 * np.sum((A @ M) * A, axis=1)


#: Continuous time derivatives of a rest-to-rest trajectory (the septic blend: position to jerk, C^3).
REST_TO_REST_SMOOTHNESS = 3


def _corners(src: Any, t: Array, h: float) -> tuple[Array, Array]:
    """Samples and intervals next to a *corner* of the desired motion, where the series field jumps.

    The series field of order K takes the desired tip motion's time derivatives up to 2K exactly (docs/theory.md
    section 3b: y_r carries a^(2n), n <= K), its rate up to 2K + 1. A rest-to-rest move is C^3
    (:data:`REST_TO_REST_SMOOTHNESS`; a sine's ramp is the same blend): for K >= 2 the field's value and rate jump where the move starts and ends,
    which the controller never differentiates (its rows come from the jets) but the audit's interval interpolation
    of the field and the centred difference of its rate see as an impulse in one interval. Returns boolean masks
    of the samples within 2 dT of a corner (the centred difference reaches one sample on either side) and of the
    intervals touching them. No corner for the march (it differentiates the field's values in time as the audit
    does) or for K = 1."""
    none = np.zeros(t.size, dtype=bool)
    if src.method != "series" or 2 * int(src.K) <= REST_TO_REST_SMOOTHNESS:
        return none, none[:-1]
    times = []
    for tr in [getattr(src, "trajectory", None)] + [getattr(j, "trajectory", None) for j in getattr(src, "joints", ())]:
        if tr is not None and hasattr(tr, "distance") and hasattr(tr, "duration"):  # a rest-to-rest blend
            times += [float(tr.start), float(tr.start) + float(tr.duration)]
        elif tr is not None and hasattr(tr, "ramp"):  # a sine switched on by the same blend (or a step)
            times += [float(tr.start), float(tr.start) + float(tr.ramp)]
    near = none.copy()
    for tc in times:
        near |= np.abs(t - tc) <= 2.0 * h + 1e-12
    return near, near[:-1] | near[1:]


def compute_graph_flows(model: Any, plant: Any, controller: Any, data: GraphData,
                        ctx: dict[str, Any] | None = None) -> GraphFlows:
    """The flows, budgets and port views of a graph run or of one block of it (module docstring).

    ``ctx`` carries what the blocks of one run share: the quadrature's constants, the field operators and
    the law replays' filter states (blocks must come in order, each starting where the last one's
    intervals end). The flows cover the data's samples ``1 .. n - 2``.
    """
    from vdcgraph.control.series import series_field_operator

    src = _source(controller)
    asm = plant.assembly
    h = data.dt
    ctx = {} if ctx is None else ctx
    march = src.method == "marching"
    reps = data.reps
    field_rates: dict[str, Array] = {}
    if march:
        # The march keeps values only (J = 1): the velocity and acceleration of every required row are
        # its centred first and second differences in time (the law's own (45)-(46) are backward ones: an
        # O(dT) shift); both need the samples next to a used one only.
        v = reps[..., 0]
        d2 = np.zeros_like(v)
        d2[1:-1] = (v[2:] - 2.0 * v[1:-1] + v[:-2]) / h**2
        reps = np.stack([v, np.gradient(v, h, axis=0), d2], axis=-1)
        field_rates = {k: np.gradient(f_, h, axis=0) for k, f_ in data.fields.items()}
    n = data.t.size
    if n < 3:
        raise ValueError("the audit needs a block of at least 3 samples")
    nm = plant.n_modes
    Phi, om, ze = plant.Phi, plant.omega, plant.zeta
    if "quad" not in ctx:
        ctx["quad"] = _QuadConst(h, om, ze, Phi.T @ asm.B)
    b = ctx["quad"].b
    Dq = 2.0 * ze * om
    nu_in = len(plant.input_names)
    sl = slice(1, n - 1)
    q, qd, u = data.x[sl, :nm], data.x[sl, nm:], data.u[sl]
    Q = _Quad(ctx["quad"], q, qd, u)
    replay = ctx.setdefault("replay", _Replay())
    L = data.log
    J = src.J
    by_name = {s_.name: s_ for s_ in model.subsystems}
    node_of = {nd.name: k for k, nd in enumerate(src.nodes)}

    def cd(A: Array) -> Array:  # centred difference on the used samples
        return (A[2:] - A[:-2]) / (2.0 * h)

    def sel(name: str) -> Array:
        c = np.zeros(nu_in)
        c[list(plant.input_names).index(name)] = 1.0
        return c

    nu: dict[str, Array] = {}
    W: dict[str, Array] = {}
    p: dict[str, Array] = {}
    ports: dict[str, dict[str, Array]] = {}
    views: dict[str, View] = {}  # "sub.port" -> that subsystem's view
    phys: dict[str, Port] = {}  # "sub.B" -> actual base wrench from the physics of what lies downstream
    own: dict[str, dict[str, Any]] = {}  # per link / body: its budget pieces
    traj = getattr(src, "trajectory", None)
    move_end = (float(getattr(traj, "start", 0.0)) + float(traj.duration)) if getattr(traj, "duration", None) else None
    corner_s, corner_i = _corners(src, data.t[sl], h)
    info: dict[str, Any] = {"n_modes_plant": nm, "n_modes_mesh": int(asm.M.shape[0]), "propagation": src.method,
                            "series_order": src.K, "jet_cutoff": src.cutoff, "move_end": move_end,
                            # a pivot or clamped base: the solver releases the tip's required slope (solved so
                            # that the constrained base values are zero), the end effector's (47) slope rate is
                            # not the field's by design
                            "tip_slope_released": bool(getattr(src, "_release", False))}

    # ---- flexible links: the required field on the plant's nodes, one Hermite discretization
    for mesh in asm.links:
        sub = model.subsystems[mesh.subsystem]
        nd = src.nodes[node_of[sub.name]]
        Ml, Kl = mesh.M, mesh.K  # the plant's own link matrices (one assembly, not a copy)
        nl = Ml.shape[0]
        xn = np.linspace(0.0, mesh.length, mesh.n_elements + 1)
        if ("link", sub.name) not in ctx:  # the link's plant maps: constants of the run, made by its first block
            Tphi = mesh.T @ Phi
            Tphi_d = _deformation(Tphi.T, xn).T
            # The plant's rigid modes carry no elastic force (omega = 0 is what it integrates); their computed
            # shapes strain by round-off (1e-13), which the stiffness would turn into spurious forces.
            Tphi_d[:, om == 0.0] = 0.0
            A_l = Kl @ Tphi_d - (Ml @ Tphi) * om**2  # plant: P_l = A_l q + C_l u (port rows only, to round-off)
            ctx[("link", sub.name)] = (Tphi, Tphi_d, A_l, Ml @ Tphi @ b, (Ml @ Tphi) * Dq)
        Tphi, Tphi_d, A_l, C_l, Lg = ctx[("link", sub.name)]
        if march:  # the stored field on the plant's nodes, its rate by centred differences
            zr_all = data.fields[sub.name]
            zdr_all = field_rates[sub.name]
        else:  # the series from the tip jets: value and exact rate
            if ("series", sub.name) not in ctx:
                P0 = np.zeros((nl, 4 * J))
                P1 = np.zeros((nl, 4 * J))
                for space in (0, 1):
                    P0[space::2] = series_field_operator(src.K, nd.rho, nd.EI, nd.length, xn, space, 0)
                    P1[space::2] = series_field_operator(src.K, nd.rho, nd.EI, nd.length, xn, space, 1)
                ctx[("series", sub.name)] = (P0, P1)
            P0, P1 = ctx[("series", sub.name)]
            tips = data.tips[sub.name].reshape(n, -1)
            zr_all, zdr_all = tips @ P0.T, tips @ P1.T
        zr, zdr = zr_all[sl], zdr_all[sl]
        zr_d = _deformation(zr, xn)  # what the stiffness sees
        # the field's acceleration at the samples: the centred difference of its exact rate (series), the
        # compact second difference of the stored field (march): both from the neighbouring samples alone
        acc = (zr_all[2:] - 2.0 * zr_all[1:-1] + zr_all[:-2]) / h**2 if march else cd(zdr_all)
        R = acc @ Ml + zr_d @ Kl  # the field's generalized force at the samples (for the views)
        # Inside an interval: the cubic through (z_r, zd_r) at both ends, so that d/dt of every energy
        # of the field is exact and nu's budget closes up to what the field is not (a beam on this mesh).
        zr_p = Q.hermite(zr, zdr)
        zdr_p = Q.deriv(zr_p)  # a quadratic in tau: three coefficients (no zero padding: every product skips it)
        zddr_p = Q.deriv(zdr_p)
        R_p = Q.hermite(zr_d, _deformation(zdr, xn)) @ Kl
        R_p[:, :2] += zddr_p @ Ml
        zdl = qd @ Tphi.T
        zl_d = q @ Tphi_d.T
        nu[sub.name] = _quad_form(zdr - zdl, Ml) + _quad_form(zr_d - zl_d, Kl)
        base, tip, inner = [0, 1], [nl - 2, nl - 1], list(range(2, nl - 2))
        G = np.diag([1.0, float(mesh.orientation)])  # local (w, slope | f, m) <-> global
        views[f"{sub.name}.B"] = View(zdr[:, base] @ G, R[:, base] @ G, zdr_p[:, :, base] @ G, R_p[:, :, base] @ G)
        views[f"{sub.name}.T"] = View(zdr[:, tip] @ G, -R[:, tip] @ G, zdr_p[:, :, tip] @ G, -R_p[:, :, tip] @ G)
        phys[f"{sub.name}.B"] = Port(G @ Tphi[base], G @ A_l[base], G @ C_l[base])
        # per Hermite DOF: the field's own power and its power against the plant's motion (interior: a subset)
        own_p = Q.ss_parts(zdr_p, R_p) - Q.sp_qd_parts(R_p, Tphi)
        W_int = own_p[:, inner].sum(axis=1)
        # Exact: d nu/dt = ed . (R - G_l),  G_l = Ml zdd + Kl z = A_l q + C_l u - Lg qd,  int zd . G_l = dE_l.
        E_l = _quad_form(zdl, Ml) + _quad_form(zl_d, Kl)
        exact = own_p.sum(axis=1) - Q.sp(zdr_p, Lq=A_l, Lqd=-Lg, Lu=C_l) + np.diff(E_l)
        # The plant's own interior force (zero on an all-mode plant; the truncation otherwise).
        Ai, Ci = A_l[inner], C_l[inner]
        trunc = plant.n_modes < asm.M.shape[0]
        W_tr = (-Q.sp(zdr_p[:, :, inner], Lq=Ai, Lu=Ci) + Q.pp((None, Tphi[inner], None), (Ai, None, Ci))) if trunc \
            else np.zeros(n - 3)
        own[sub.name] = {"kind": "link", "exact": exact, "interior": W_int, "truncation": W_tr,
                         "max_interior_force": float(np.abs(R[:, inner]).max()),
                         "max_plant_interior_force": float(np.abs(q @ Ai.T + u @ Ci.T).max()),
                         "tips": [f"{sub.name}.T"], "G": G}

    # ---- rigid bodies: the solver's view, nu = 1/2 e^T M_B e
    for k_nd, nd in enumerate(src.nodes):
        if nd.kind != "body":
            continue
        sub = by_name[nd.name]
        LB = asm.port_rows(sub.index, "B") @ Phi
        MB = np.array([[nd.mass, nd.mass * nd.com], [nd.mass * nd.com, nd.inertia]])
        VrB_all = reps[:, k_nd, 0:2, 1]
        VrB = VrB_all[sl]
        acc = reps[sl, k_nd, 0:2, 2]  # the solver's required acceleration (jet derivative 2)
        views[f"{nd.name}.B"] = View(VrB, reps[sl, k_nd, 2:4, 0])
        AF = (MB @ LB) * (-(om**2))
        CF = MB @ LB @ b
        tips_b = []
        for c in nd.children:
            child = src.nodes[c]
            U = np.array([[1.0, child.offset], [0.0, 1.0]])
            prt = next(cut.upstream_port for cut in model.cuts if cut.downstream == by_name[child.name].index)
            Fc = phys[f"{child.name}.B"]
            AF = AF + U.T @ Fc.AF
            CF = CF + U.T @ Fc.CF
            views[f"{nd.name}.{prt}"] = View(VrB @ U.T, reps[sl, c, 2:4, 0])
            tips_b.append(f"{nd.name}.{prt}")
        phys[f"{nd.name}.B"] = Port(LB, AF, CF)
        nu[nd.name] = _quad_form(VrB - qd @ LB.T, MB)
        Lg = (MB @ LB) * Dq
        MVdr = np.diff(VrB, axis=0)[:, None, :] / h @ MB  # per interval: M_B d/dt of the linear V_rB
        acc_p = Q.lin(acc) @ MB
        X = np.concatenate([MVdr, np.zeros_like(MVdr)], axis=1) - acc_p  # M_B (d/dt V_rB - required acceleration)
        W_int = Q.ss(VrB, X) - Q.sp(X, Lqd=LB)
        E_b = _quad_form(qd @ LB.T, MB)
        exact = (Q.ss(VrB, MVdr) - Q.sp(MVdr, Lqd=LB)
                 - Q.sp(VrB, Lq=(MB @ LB) * (-(om**2)), Lqd=-Lg, Lu=MB @ LB @ b) + np.diff(E_b))
        own[nd.name] = {"kind": "body", "exact": exact, "interior": W_int, "truncation": np.zeros(n - 3),
                        "tips": tips_b}

    # ---- joints: the solver's rows of what follows, V_rT1 = V_rB2 - (0, qd_r) with the law's qd_r
    joint_actual: dict[str, Port] = {}
    jinfo: dict[str, dict[str, Any]] = {}
    for nd in src.joints:
        sub = by_name[nd.name]
        c = nd.children[0]
        VrB2 = reps[sl, c, 0:2, 1]
        Fr = reps[sl, c, 2:4, 0]
        qdr = L[f"{nd.name}.qd_r"][sl]
        views[f"{nd.name}.B"] = View(VrB2 - np.column_stack([np.zeros_like(qdr), qdr]), Fr)
        views[f"{nd.name}.T"] = View(VrB2, Fr)
        Fa = phys[f"{src.nodes[c].name}.B"]
        # The moment through a massless joint is the motor torque (the hinge's generalized force, exactly);
        # the shear is the physics of what follows.
        AFj, CFj = Fa.AF.copy(), np.zeros_like(Fa.CF)
        AFj[1] = 0.0
        CFj[0] = Fa.CF[0]
        CFj[1] = sel(f"{nd.name}.tau")
        joint_actual[nd.name] = Port(asm.port_rows(sub.index, "T") @ Phi, AFj, CFj)
        hinge = ((asm.port_rows(sub.index, "T") - asm.port_rows(sub.index, "B")) @ Phi)[1]
        jinfo[nd.name] = {"qd": qd @ hinge, "m_physics": (q @ Fa.AF.T + u @ Fa.CF.T)[:, 1], "qd_r": qdr}

    # ---- base actuator and end effector: the controller's log (global frame)
    base_sub = model.subsystems[model.root]
    root_cut = next(cut for cut in model.cuts if cut.upstream == base_sub.index)
    bname = f"{base_sub.name}.{root_cut.upstream_port}"
    Vr_full = np.column_stack([L["yd_r0"], L["ydp_r0"]])
    # (45) is a backward difference, the mean velocity over [t_k-1, t_k]: re-centred on t_k it is the
    # centred difference of the controller's own stored base values (no new information).
    Vr_act = 0.5 * (Vr_full[1:-1] + Vr_full[2:]) if march else Vr_full[sl]
    Fr_act = np.column_stack([L["f_Br"], L["m_Br"]])[sl]
    views[bname] = View(Vr_act, Fr_act)
    ee = model.of_type("end_effector")[0]
    ee_cut = next(cut for cut in model.cuts if cut.downstream == ee.index)
    Gt = own[model.subsystems[ee_cut.upstream].name]["G"]
    tl = src.tip_link
    Vr_tip = np.column_stack([L["yd_rl"], L["ydp_rl"]])[sl]
    meas = np.column_stack([L[src.sensor_names[tl.meas[2]]], L[src.sensor_names[tl.meas[3]]]])
    vdm = np.vstack([np.zeros((1, 2)), np.diff(meas, axis=0) / h])[sl]
    Fr_tip = np.column_stack([L["f_Tr"], L["m_Tr"]])[sl]  # (49)-(50) as the controller applied them
    views[f"{ee.name}.B"] = View(Vr_tip @ Gt, Fr_tip @ Gt)

    # ---- the actual V and F of every cut (one Port per cut, used by both sides)
    cuts = []
    cut_actual: dict[str, Port] = {}
    zero_u = np.zeros((2, nu_in))
    zero_q = np.zeros((2, nm))
    for cut in model.cuts:
        up, dn = model.subsystems[cut.upstream], model.subsystems[cut.downstream]
        LV = asm.port_rows(up.index, cut.upstream_port) @ Phi
        if dn.type == "revolute_joint" and dn.name in joint_actual:
            a = Port(LV, joint_actual[dn.name].AF, joint_actual[dn.name].CF)
        elif up.type == "revolute_joint" and up.name in joint_actual:
            a = Port(LV, joint_actual[up.name].AF, joint_actual[up.name].CF)
        elif dn.type == "end_effector":
            a = Port(LV, zero_q, zero_u)
        elif up.type == "base" and base_sub.params.actuation == "free":
            a = Port(LV, zero_q, np.vstack([sel("f_B"), sel("m_B")]))
        elif up.type == "base" and base_sub.params.actuation == "pivot":
            f = phys[f"{dn.name}.B"]  # the pivot's reaction (no virtual work: y(0) = 0 on both sides)
            a = Port(LV, np.vstack([f.AF[0], np.zeros(nm)]), np.vstack([f.CF[0], sel("m_B")]))
        else:
            a = Port(LV, phys[f"{dn.name}.B"].AF, phys[f"{dn.name}.B"].CF)
        V = qd @ a.LV.T
        F = q @ a.AF.T + u @ a.CF.T
        up_key, dn_key = f"{up.name}.{cut.upstream_port}", f"{dn.name}.{dn.base_port}"
        actual = None
        for key in (up_key, dn_key):
            W[key], p[key], actual = _port_flow(Q, views[key], a, V, F, actual)
            ports[key] = _port_peaks(V, views[key].Vr, F, views[key].Fr)
            cut_actual[key] = a
        cid = f"{up_key}->{dn_key}"
        dFr = np.abs(views[up_key].Fr - views[dn_key].Fr)
        ports[cid] = {"max_dFr": dFr.max(axis=0), "max_dVr": np.abs(views[up_key].Vr - views[dn_key].Vr).max(axis=0),
                      # away from the trajectory's corners (where a series field of order K >= 2 jumps: _corners)
                      "max_dFr_smooth": dFr[~corner_s].max(axis=0) if (~corner_s).any() else np.zeros(2)}
        cuts.append({"id": cid, "up": up_key, "down": dn_key, "up_type": up.type, "down_type": dn.type})

    # ---- outer ports: base actuator, end effector, free tips
    outer = []
    a = cut_actual[bname]
    dX = Q.dq @ a.LV.T  # exact port displacement increments
    Fb = (q @ a.AF.T + u @ a.CF.T)[:-1]
    W["plant.actuator_work"] = np.sum(dX * Fb, axis=1)
    # Damping paths on the base's channels: their held outputs d are part of the command (and of Fb); the law's
    # own view excludes them, and their work on the velocity error, -int (V_r - V) . d, is booked as theirs.
    paths = damping_paths(controller)
    zero_n = np.zeros(sl.stop - sl.start)
    d_path = np.column_stack([L[f"damping.{c}"][sl] if paths.get(c) == i else zero_n
                              for c, i in (("f_B", "f_B"), ("m_B", "m_B"))]) if paths else np.zeros((n - 2, 2))
    d = Fr_act[:-1] - (Fb - d_path[:-1])
    W[f"{bname}.held"] = h * np.sum(Vr_act[:-1] * d, axis=1) - np.sum(dX * d, axis=1)
    if np.any(d_path):
        W[f"{bname}.path_on_plant"] = np.sum(dX * d_path[:-1], axis=1)  # the work d does on the plant itself
        W[f"{bname}.path"] = W[f"{bname}.path_on_plant"] - h * np.sum(Vr_act[:-1] * d_path[:-1], axis=1)
    # The base law's identity: F_r - F = -(k_fB e_f, k_mB e_m), the errors recomputed from the measurements.
    rm = src.root_meas
    errs = []
    for key, vr, meas_, o_, k_ in (("base.f", L["yd_r0"], L[src.sensor_names[rm[0]]], 1.0, src.k_fB),
                                   ("base.m", L["ydp_r0"], L[src.sensor_names[rm[1]]], src.root_o, src.k_mB)):
        errs.append(k_ * replay(key, data.k0, h, vr, meas_, o_, src.base_pole, src.base_order))
    law_F = np.column_stack(errs)[sl]
    applied = np.column_stack([L["f_B"] - L["f_Br"], L["m_B"] - L["m_Br"]])[sl] - d_path
    mask = np.array([base_sub.params.actuation == "free", base_sub.params.actuation != "clamped"])
    law_err = float(np.abs((applied - law_F)[:, mask]).max()) if mask.any() else 0.0
    law_mag = float(np.abs(applied[:, mask]).max()) if mask.any() else 0.0
    outer.append({"port": bname, "sign": 1.0, "what": f"base actuator ({base_sub.params.actuation})",
                  "held": f"{bname}.held", "filtered": src.base_pole is not None,
                  "gains": tuple(float(g) for g, m_ in zip((src.k_fB, src.k_mB), mask) if m_),
                  "max_law_error": law_err, "max_law_magnitude": law_mag,
                  "path": f"{bname}.path" if f"{bname}.path" in W else None,
                  "path_channels": [c for c in ("f_B", "m_B") if paths.get(c) == c]})
    outer.append({"port": f"{ee.name}.B", "sign": -1.0, "what": "end effector (49)-(50)", "end_effector": ee.name,
                  "params": src.tip, "velocity_error": Vr_tip - vdm, "Fr": views[f"{ee.name}.B"].Fr,
                  "integrals": np.column_stack([L["int_ef"], L["int_em"]])[sl]})
    for s_ in model.subsystems:
        if s_.type != "flexible_link":
            continue
        for prt, cidx in zip(s_.tip_ports, s_.tip_cuts):
            if cidx >= 0:
                continue
            key = f"{s_.name}.{prt}"
            a = Port(asm.port_rows(s_.index, prt) @ Phi, zero_q, zero_u)
            V = qd @ a.LV.T
            W[key], p[key], _ = _port_flow(Q, views[key], a, V, np.zeros_like(V))
            ports[key] = _port_peaks(V, views[key].Vr, np.zeros_like(V), views[key].Fr)
            outer.append({"port": key, "sign": -1.0,
                          "what": f"free tip of {s_.name} (released tip values; F_rT = 0 in the controller)"})

    # ---- budgets: -s is the remainder of the exact energy balance (the plant's damping acting on the
    # error, as in the single-link audit); the direct quadrature of it is kept for comparison
    subsystems = []
    for name, o in own.items():
        WB = W[f"{name}.B"]
        WT = sum((W[t] for t in o["tips"]), np.zeros(n - 3))
        W[f"{name}.interior"] = o["interior"]
        W[f"{name}.truncation"] = o["truncation"]
        W[f"{name}.damping"] = o["exact"] - (WB - WT) - o["interior"] - o["truncation"]
        entry = {"name": name, "kind": o["kind"], "B": f"{name}.B", "T": list(o["tips"]), "damping": f"{name}.damping",
                 "explained": {"interior": f"{name}.interior", "truncation": f"{name}.truncation"}}
        for k in ("max_interior_force", "max_plant_interior_force"):
            if k in o:
                entry[k] = o[k]
        subsystems.append(entry)

    joints = []
    # the q_r rows' rate: their jet's derivative 1 (series), the centred difference of the values (march)
    qr_rate = np.gradient(data.qr[..., 0], h, axis=0) if march else data.qr[..., 1]
    for nd in src.joints:
        ji = jinfo[nd.name]
        # The law's filtered velocity error, recomputed from the measured angle (not from the logged tau).
        err = replay(f"joint.{nd.name}", data.k0, h, L[f"{nd.name}.qd_r"], L[f"{nd.name}.q"], 1.0, nd.pole, nd.order)
        up_cut = model.cuts[by_name[nd.name].base_cut]
        dn_cut = next(c_ for c_ in model.cuts if c_.upstream == by_name[nd.name].index)
        joints.append({"name": nd.name, "B": f"{nd.name}.B", "T": f"{nd.name}.T", "k_q": nd.k_q, "e_q": err[sl],
                       "up": f"{model.subsystems[up_cut.upstream].name}.{up_cut.upstream_port}",
                       "down": f"{model.subsystems[dn_cut.downstream].name}.{dn_cut.downstream_port}",
                       "filtered": nd.pole is not None, "order": nd.order,
                       "qd_r": ji["qd_r"], "qd": ji["qd"], "tau": L[f"{nd.name}.tau"][sl],
                       "tau_r": L[f"{nd.name}.tau_r"][sl], "m_physics": ji["m_physics"],
                       "qd_r_jet": qr_rate[sl, nd.j],
                       "d": L[f"damping.{nd.name}"][sl] if nd.name in paths else None})
    W["trajectory.corner"] = corner_i.astype(float)
    return GraphFlows(t=data.t[sl], dt=h, nu=nu, W=W, p=p, ports=ports, cuts=cuts, subsystems=subsystems,
                      joints=joints, outer=outer, info=info)
