"""The audit's port flows p and stored energies nu at sampled steps of a run in progress (for live viewers).

The audit (:mod:`.audit_graph`) streams every sample of a run. A viewer needs the flows at a few sampled
steps only (next to its shape steps), while the run goes. The audit's p and nu of a step depend on that step and its two neighbours alone
(centred differences of the required fields in time), so :class:`SampledFlows` keeps the audit's own rows
(plant state, command, controller state) of four steps around each sampled step and, per block, calls
:func:`~.audit_graph.compute_graph_flows` on the windows laid end to end, with the solver's rows from the
audit's probed :class:`~.audit_graph.RowMap` (one product per block). A window's sampled step is then
exactly what the audit computes there from the whole run (to 1e-10: the marching field's projection is
made inside a product as large as the audit's blocks, see :func:`_rows_product`); what the function
computes across two windows is not used. No formula of the audit is repeated here.

Series: the window is steps ``k - 1 .. k + 2`` and the flows are those of step k. Marching: the rows of a
step come from the controller state *before* it, so the window's rows are ``k .. k + 2`` (their states
before: ``k - 1 .. k + 1``) and the flows are those of step ``k + 1``.

Names are the audit's (``audit_series.npz``): ``p.<subsystem>.<port>`` [W] and ``nu.<subsystem>`` [J].
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["WINDOW", "SampledFlows"]

Array = NDArray[np.float64]

WINDOW = 4
"""Steps kept around a sampled step k: k - 1, k, k + 1, k + 2."""


class SampledFlows:
    """Port flows and stored energies of the audit around the steps ``every, 2 every, ...`` of a run: the
    windows start there (the sampled steps are ``k = j every + 1``, the marching's flows those of
    ``j every + 2``), so that a fast engine rebuilding its samples from block starts at those steps steps
    at most three samples on.

    Parameters
    ----------
    model, plant, controller :
        Of the run (the graph solver's controller, either propagation).
    ref : ndarray
        The controller's reference rows of the whole run (``controller.reference(t)``).
    every : int
        Windows start at the multiples of ``every`` (>= WINDOW), from ``every`` on.

    Raises
    ------
    NotImplementedError
        For a run the audit does not handle (say so, and draw no flows).
    """

    graph = False
    """Whether the flows are too costly to stream by default (a viewer asks for them then): no longer, a
    block costs a few matrix products per window (kept for the viewer's switch)."""

    def __init__(self, model: Any, plant: Any, controller: Any, ref: Array, every: int) -> None:
        from vdcgraph.analysis.audit_graph import RowMap, _source, is_graph_controller

        if getattr(model, "disturbances", None):
            raise NotImplementedError("the audit does not model external loads")
        if model.controller.type != "vdc" or not is_graph_controller(controller):
            raise NotImplementedError("the audit needs the graph solver's VDC controller")
        if every < WINDOW:
            raise NotImplementedError(f"flows need sampled steps at least {WINDOW} steps apart (got {every})")
        self.model, self.plant, self.controller = model, plant, controller
        self.ref = ref
        self.every = int(every)
        self.dt = float(model.simulation.dt)
        self._src = _source(controller)
        self.march = self._src.method == "marching"
        self._map = RowMap(self._src, len(plant.sensor_names))
        self._proj: dict[str, tuple[slice, Array]] = {}
        if self.march:
            from vdcgraph.analysis.audit_graph import _march_projector

            mesh_of = {m.subsystem: m for m in plant.assembly.links}
            for ln in self._src.links:
                self._proj[ln.name] = (self._src.blocks[f"{ln.name}.Y1"],
                                       _march_projector(ln, mesh_of[model.index(ln.name)]))
        self._ctx: dict[str, Any] = {}  # the quadrature's constants and field operators, shared by the blocks
        self._rows: dict[int, tuple[Array, Array, Array]] = {}
        self._done = 0  # sampled steps below this are computed

    def wants(self, k: Any) -> Any:
        """Whether step ``k`` (an int or an array of them) is in the window of a sampled step."""
        return k % self.every < WINDOW

    def record(self, k: int, x: Array, s: Array, u: Array) -> None:
        """Keep the audit's row of step ``k`` (call after the controller's step, as its recorder is)."""
        self._rows[k] = (x.copy(), u.copy(), s[: self._src.n_state].copy())  # the solver's state

    def record_many(self, k: NDArray[np.int64], X: Array, S: Array, U: Array) -> None:
        """:meth:`record` of the steps ``k`` at once (row i of ``X``, ``S``, ``U``: step ``k[i]``)."""
        S = S[:, : self._src.n_state]
        for i, j in enumerate(k.tolist()):
            self._rows[j] = (X[i], U[i], S[i])

    def compute(self, k_end: int, series: Any) -> tuple[NDArray[np.int64], dict[str, Array]]:
        """The flows of every sampled step whose window ends before ``k_end`` and is not computed yet.

        ``series(k0, k1)`` gives the run's time series over steps ``k0 .. k1 - 1`` (the controller log the
        audit reads). Returns the steps and ``{name: values}``.
        """
        from vdcgraph.analysis.audit_graph import GraphData, compute_graph_flows

        e = self.every
        base = max(e + 1, self._done)
        first = base + (1 - base) % e  # the first sampled step (j e + 1) not computed yet
        ks = [k for k in range(first, k_end - WINDOW + 2, e)
              if all(j in self._rows for j in range(k - 1, k + WINDOW - 1))]
        if not ks:
            return np.zeros(0, dtype=np.int64), {}
        self._done = ks[-1] + 1
        # window rows (their states before the step, for the march: the row before)
        rows = [j for k in ks for j in (range(k, k + 3) if self.march else range(k - 1, k + WINDOW - 1))]
        W = len(rows) // len(ks)
        if len(ks) == 1:
            rows = rows + rows  # the audit wants a few samples more: a second copy of the window
        lo = rows[0]
        idx = np.asarray(rows) - lo
        log = {name: np.asarray(v)[idx] for name, v in series(lo, rows[-1] + 1).items()}
        X = np.array([self._rows[j][0] for j in rows])
        U = np.array([self._rows[j][1] for j in rows])
        S = np.array([self._rows[j][2] for j in rows])
        ref = self.ref[np.asarray(rows)]
        if self.march:
            before = np.array([self._rows[j - 1][2] for j in rows])
            y = np.column_stack([log[name] for name in self.plant.sensor_names])
            Z = np.hstack([before, y, ref])
        else:
            Z = np.hstack([S, ref])
        reps, tips, qr = self._map.rows(Z)
        tips = {ln.name: tips.get(ln.name, np.zeros((Z.shape[0], 4, self._src.J))) for ln in self._src.links}
        fields = {name: _rows_product(S[:, blk], P.T) for name, (blk, P) in self._proj.items()}
        data = GraphData(dt=self.dt, t=np.asarray(rows) * self.dt, x=X, u=U, reps=reps, tips=tips, qr=qr,
                         log=log, fields=fields)
        self._ctx.pop("replay", None)  # the laws' filters replay each call's rows afresh (not used here)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # across two windows the function computes nonsense, unused
            f = compute_graph_flows(self.model, self.plant, self.controller, data, self._ctx)
        for k in [j for j in self._rows if j < ks[-1] + WINDOW - 1]:
            del self._rows[k]
        out = {f"p.{k}": v for k, v in f.p.items()}
        out.update({f"nu.{k}": v for k, v in f.nu.items()})
        # The flows' sample i is the data's sample i + 1 (the audit drops the first and last): a window's
        # sampled step (its row 1) is at i = W * j.
        n = len(ks)
        steps = np.asarray(ks, dtype=np.int64) + (1 if self.march else 0)
        return steps, {name: v[: W * n: W] for name, v in out.items()}


def _rows_product(A: Array, B: Array, rows: int = 256) -> Array:
    """``A @ B`` computed as part of a product of at least ``rows`` rows (zero rows appended).

    The audit projects its blocks of 250-1000 steps at once; OpenBLAS takes another kernel for a few rows,
    whose last-bit differences the march's second differences in time (1 / dt^2) make 1e-7 of a link's
    port flow (paper_system1: 5e-7 to 1.3e-6 of the flows' peak, depending on how many windows a call
    holds; 6e-11 with the padded product, about 1 ms)."""
    if A.shape[0] >= rows:
        return A @ B
    Z = np.zeros((rows, A.shape[1]))
    Z[: A.shape[0]] = A
    return (Z @ B)[: A.shape[0]]
