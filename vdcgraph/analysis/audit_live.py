"""The audit's port flows p and stored energies nu at sampled steps of a run in progress (for live viewers).

The audit (:mod:`.audit_flows`, :mod:`.audit_graph`) needs every sample of a finished run. A viewer needs
the flows at its shape steps only, while the run goes. At a sampled step k the audit's quantities depend
on the samples ``k - 1 .. k + 2`` alone (centred differences of the required fields; the single-link
audit's flow of step k is its exact integral over ``[t_k, t_k+1]`` divided by dT), so
:class:`SampledFlows` keeps those four samples (the audit's own rows: plant state, command, required
field or solver rows) around each sampled step and, per block, calls the audit's ``compute_flows`` /
``compute_graph_flows`` on the windows laid end to end. Each window's second row is then exactly what
the audit computes at step k from the whole run; what the functions compute across two windows is not
used. No formula of the audit is repeated here.

Names are the audit's (``audit_series.csv``): ``p.<subsystem>.<port>`` [W] and ``nu.<subsystem>`` [J].
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["WINDOW", "SampledFlows"]

Array = NDArray[np.float64]

WINDOW = 4
"""Samples kept around a sampled step k: k - 1, k, k + 1, k + 2."""


class SampledFlows:
    """Port flows and stored energies of the audit at the steps ``k = every, 2 every, ...`` of a run.

    Parameters
    ----------
    model, plant, controller :
        Of the run (a controller the audit knows: the graph solver; for several links, series propagation).
    ref : ndarray
        The controller's reference rows of the whole run (``controller.reference(t)``).
    every : int
        Sampled steps are the multiples of ``every`` (>= WINDOW), from ``every`` on.

    Raises
    ------
    NotImplementedError
        For a run the audit does not handle (say so, and draw no flows).
    """

    def __init__(self, model: Any, plant: Any, controller: Any, ref: Array, every: int) -> None:
        from vdcgraph.analysis.audit import uses_graph_audit

        if getattr(model, "disturbances", None):
            raise NotImplementedError("the audit does not model external loads")
        if model.controller.type != "vdc":
            raise NotImplementedError("the audit needs a VDC controller")
        if every < WINDOW:
            raise NotImplementedError(f"flows need sampled steps at least {WINDOW} steps apart (got {every})")
        self.model, self.plant, self.controller = model, plant, controller
        self.ref = ref
        self.every = int(every)
        self.dt = float(model.simulation.dt)
        self.graph = uses_graph_audit(model, plant, controller)
        if self.graph:
            from vdcgraph.analysis.audit_graph import _source, solver_rows

            src = _source(controller)
            if src.method != "series":
                raise NotImplementedError("the multi-link audit needs propagation: series")
            self._src = src
            self._solver_rows = solver_rows
        else:
            from vdcgraph.analysis.audit_flows import field_projector

            self._project = field_projector(controller, plant)
        self._rows: dict[int, tuple[Any, ...]] = {}
        self._done = 0  # sampled steps below this are computed

    def wants(self, k: int) -> bool:
        """Whether step ``k`` is in the window of a sampled step."""
        return (k + 1) % self.every < WINDOW

    def record(self, k: int, x: Array, s: Array, u: Array) -> None:
        """Keep the audit's row of step ``k`` (call after the controller's step, as its recorders are)."""
        if self.graph:
            _, reps, tips, qr = self._solver_rows(self._src, s, self.ref[k])
            self._rows[k] = (x.copy(), u.copy(), [None if r is None else np.array(r) for r in reps],
                             {n: np.array(v) for n, v in tips.items()}, [np.array(q) for q in qr])
        else:
            self._rows[k] = (x.copy(), u.copy(), self._project(k, s, self.ref[k]))

    def compute(self, k_end: int, series: Any) -> tuple[NDArray[np.int64], dict[str, Array]]:
        """The flows of every sampled step whose window ends before ``k_end`` and is not computed yet.

        ``series(k0, k1)`` gives the run's time series over steps ``k0 .. k1 - 1`` (the controller log the
        audit reads). Returns the steps and ``{name: values}``.
        """
        e = self.every
        first = max(e, -(-self._done // e) * e)
        ks = [k for k in range(first, k_end - WINDOW + 2, e)
              if all(j in self._rows for j in range(k - 1, k + WINDOW - 1))]
        if not ks:
            return np.zeros(0, dtype=np.int64), {}
        self._done = ks[-1] + 1
        rows = [j for k in ks for j in range(k - 1, k + WINDOW - 1)]
        if len(ks) == 1:
            rows = rows + rows  # the audit wants five samples or more: a second copy of the window
        lo = rows[0]
        log = {name: np.asarray(v)[np.asarray(rows) - lo] for name, v in series(lo, rows[-1] + 1).items()}
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # across two windows the functions compute nonsense, unused
            out = self._graph(rows, log) if self.graph else self._single(rows, log)
        for k in [j for j in self._rows if j < ks[-1] + WINDOW - 1]:
            del self._rows[k]
        n = len(ks)
        return np.asarray(ks, dtype=np.int64), {name: v[: WINDOW * n : WINDOW] for name, v in out.items()}

    # The flows' sample i is the data's sample i + 1 (the audit drops the first and last): a window's
    # step k (its row 1) is at i = WINDOW * j.

    def _single(self, rows: list[int], log: dict[str, Array]) -> dict[str, Array]:
        from vdcgraph.analysis.audit import SINGLE_LINK_FLOWS
        from vdcgraph.analysis.audit_flows import AuditData, compute_flows

        R = [self._rows[j] for j in rows]
        data = AuditData(dt=self.dt, t=np.asarray(rows) * self.dt, x=np.array([r[0] for r in R]),
                         u=np.array([r[1] for r in R]), zr=np.array([r[2] for r in R]), log=log)
        f = compute_flows(self.model, self.plant, self.controller, data)
        out = {f"p.{k}": np.concatenate([f.W[k], [np.nan]]) / self.dt for k in SINGLE_LINK_FLOWS}
        out["nu.link"] = f.nu
        return out

    def _graph(self, rows: list[int], log: dict[str, Array]) -> dict[str, Array]:
        from vdcgraph.analysis.audit_graph import GraphData, compute_graph_flows

        src = self._src
        R = [self._rows[j] for j in rows]
        n, J = len(rows), src.J
        reps = np.full((n, len(src.nodes), 4, J), np.nan)
        for i, r in enumerate(R):
            for m, rep in enumerate(r[2]):
                if rep is not None:
                    reps[i, m] = rep
        tips = {ln.name: np.array([r[3][ln.name] for r in R]) for ln in src.links}
        qr = np.array([r[4] for r in R]).reshape(n, len(src.joints), J)
        data = GraphData(dt=self.dt, t=np.asarray(rows) * self.dt, x=np.array([r[0] for r in R]),
                         u=np.array([r[1] for r in R]), reps=reps, tips=tips, qr=qr, log=log)
        f = compute_graph_flows(self.model, self.plant, self.controller, data)
        out = {f"p.{k}": v for k, v in f.p.items()}
        out.update({f"nu.{k}": v for k, v in f.nu.items()})
        return out
