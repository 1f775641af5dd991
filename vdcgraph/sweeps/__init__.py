"""Sweeps: stability maps and Monte Carlo robustness over a robot's parameters, on Dask.

Public API
----------
sweep(spec, client=None, ...)     -> pyarrow.Table   (one row per point; see :func:`engine.sweep`)
load_sweep(path) / load_sweep_text(text)  -> SweepSpec (checked, with located errors)
apply_overrides(model, {"link.EI": 250.0})  -> Model   (dotted-path changes, re-validated)
read_results(out_dir)             -> pyarrow.Table   (what a sweep directory holds so far)
write_report(table, spec, out_dir) -> Path           (report.html with the pictures)

The sweep file format is described in ``docs/sweeps.md``. Dask and pyarrow are imported when a sweep
runs, matplotlib only by :func:`write_report`.
"""

from __future__ import annotations

from typing import Any

from vdcgraph.sweeps.engine import read_results, sweep
from vdcgraph.sweeps.spec import SweepSpec, apply_overrides, bundled_sweeps, load_sweep, load_sweep_text

__all__ = ["SweepSpec", "apply_overrides", "bundled_sweeps", "load_sweep", "load_sweep_text", "read_results",
           "sweep", "write_report"]


def write_report(table: Any, spec: SweepSpec, out: Any) -> Any:
    """Write ``report.html`` (self-contained) and the pictures as PNG into ``out``; returns its path."""
    from vdcgraph.sweeps.report import write_report as _write

    return _write(table, spec, out)
