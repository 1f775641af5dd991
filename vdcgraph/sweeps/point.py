"""Computing one point of a sweep: what runs on a Dask worker (or in the driver, serially).

:func:`run_point` never raises for a problem of the point itself (an invalid value drawn at random, a
robot the solver refuses, a diverged run): the point's row carries the error message instead, so one bad
point never ends a sweep.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Job", "OUTPUT_COLUMNS", "output_columns", "run_point", "run_points"]


@dataclass(frozen=True)
class Job:
    """Everything a worker needs for one point (plain data: pickled to the worker).

    The robot travels as its YAML text (a few kB), not as a path: a worker of a remote cluster does not
    see the driver's files. Each worker process compiles a robot once (cached by the text's hash).
    """

    index: int
    robot_text: str
    robot_path: str
    overrides: Mapping[str, Any]
    compute: Mapping[str, Mapping[str, Any]]


_MODELS: dict[tuple[str, str], Any] = {}


def _base_model(job: Job) -> Any:
    key = (hashlib.sha256(job.robot_text.encode()).hexdigest(), job.robot_path)
    model = _MODELS.get(key)
    if model is None:
        from pathlib import Path

        from vdcgraph.graph.load import load_robot_text

        model = load_robot_text(job.robot_text, job.robot_path, base_dir=Path(job.robot_path).parent)
        _MODELS[key] = model
    return model


def output_columns(compute: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The fixed output columns of ``compute`` (simulate's ``peak_*`` ones depend on the robot: extra)."""
    cols: list[str] = []
    if "stability" in compute:
        cols += ["verdict", "spectral_radius", "growth_rate", "least_stable_where", "least_stable_hz",
                 "least_stable_zeta"]
        for k in range(1, int(compute["stability"].get("modes", 3)) + 1):
            cols += [f"mode{k}_open_loop_hz", f"mode{k}_hz", f"mode{k}_zeta"]
    if "simulate" in compute:
        cols += ["max_tip_error", "final_tip_error", "max_tip_angle", "diverged", "diverged_at"]
    if "audit" in compute:
        cols += ["audit_verdict", "audit_worst_check", "audit_worst_value"]
    return cols


OUTPUT_COLUMNS = output_columns({"stability": {"modes": 3}, "simulate": {}, "audit": {}})
"""Every fixed output column, in table order."""


def run_point(job: Job) -> dict[str, Any]:
    """Compute one point: its outputs, ``wall_time`` [s] and ``error`` (None when it went through)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"point": job.index}
    try:
        from vdcgraph.sweeps.spec import apply_overrides

        model = apply_overrides(_base_model(job), job.overrides)
        errors = []
        if "stability" in job.compute:
            row.update(_stability(model, int(job.compute["stability"].get("modes", 3))))
        want_sim, want_audit = "simulate" in job.compute, "audit" in job.compute
        if want_sim or want_audit:
            errors += _runs(model, job.compute, row)
        row["error"] = "; ".join(errors) or None
    except Exception as exc:  # one bad point must not end the sweep: its row says why
        msg = str(exc).replace("<override>: ", "").replace("\n", "; ")
        row["error"] = f"{type(exc).__name__}: {msg}" if not isinstance(exc, ValueError) else msg
    row["wall_time"] = time.perf_counter() - t0
    return row


def run_points(jobs: list[Job]) -> list[dict[str, Any]]:
    """:func:`run_point` for each job of a batch (one Dask task)."""
    return [run_point(job) for job in jobs]


def _stability(model: Any, modes: int) -> dict[str, Any]:
    from vdcgraph.analysis.stability import stability

    rep = stability(model, top=1, n_flexible=modes)
    radius = rep.spectral_radius
    out: dict[str, Any] = {
        "verdict": rep.verdict, "spectral_radius": radius,
        # ln(rho)/dT [1/s]: the growth rate of the least-stable closed-loop mode (< 0 decays)
        "growth_rate": math.log(radius) / rep.dt if radius > 0 else -math.inf,
    }
    e = rep.least_stable[0] if rep.least_stable else None
    out["least_stable_where"] = e.where if e else None
    out["least_stable_hz"] = e.frequency_hz if e else None
    out["least_stable_zeta"] = e.damping_ratio if e else None
    for k in range(modes):
        m = rep.flexible_modes[k] if k < len(rep.flexible_modes) else None
        out[f"mode{k + 1}_open_loop_hz"] = m["open_loop_hz"] if m else None
        out[f"mode{k + 1}_hz"] = m["closed_loop_hz"] if m else None
        out[f"mode{k + 1}_zeta"] = m["closed_loop_zeta"] if m else None
    return out


def _runs(model: Any, compute: Mapping[str, Mapping[str, Any]], row: dict[str, Any]) -> list[str]:
    """Simulate and/or audit; one run serves both when their durations agree. Returns error messages."""
    sim, aud = compute.get("simulate"), compute.get("audit")
    result = flows = None
    if aud is not None:
        from vdcgraph.analysis.audit import audit, record

        result, flows = record(model, aud.get("duration"))
        report = audit(model, aud.get("duration"), mesh_study=bool(aud.get("mesh_study", False)),
                       result_flows=(result, flows))
        row["audit_verdict"] = report.verdict
        worst = _worst_check(report.checks)
        row["audit_worst_check"] = worst.id if worst else None
        row["audit_worst_value"] = float(worst.value) if worst else None
        if sim is not None and sim.get("duration") != aud.get("duration"):
            result = None
    if sim is not None:
        if result is None:
            from vdcgraph.simulation import simulate

            result = simulate(model, sim.get("duration"))
        s = result.summary
        for key in ("max_tip_error", "final_tip_error", "max_tip_angle", "diverged", "diverged_at"):
            row[key] = s.get(key)
        row.update({k: v for k, v in s.items() if k.startswith(("peak_", "command_noise_rms_"))})
    if result is not None and result.diverged:
        return [f"diverged at t = {result.summary['diverged_at']:.4g} s ({result.summary['diverged_reason']})"]
    return []


def _worst_check(checks: list[Any]) -> Any:
    """The check with the worst verdict, and among those the largest value over its pass tolerance."""
    order = {"pass": 0, "warn": 1, "fail": 2}

    def badness(c: Any) -> tuple[int, float]:
        tol = (c.tolerance or {}).get("pass") or 1.0
        v = abs(c.value) / tol if math.isfinite(c.value) else math.inf
        return order.get(c.verdict, 0), v

    return max(checks, key=badness) if checks else None
