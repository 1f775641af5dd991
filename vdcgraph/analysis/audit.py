"""The power-flow audit: each piece of the VDC stability argument checked on a run (issue 6).

docs/theory.md section 1: every subsystem i has ``d nu_i/dt = -s_i + p_B,i - sum p_T,i`` with
``p = (V_r - V) . (F_r - F)``; interior cuts cancel, the outer ports (actuated base, end effector) are
dissipative, so ``sum nu`` does not increase. The audit computes every term from the plant's true state
and the controller's required field on one consistent discretization (:mod:`.audit_flows`) and checks:

``cut``      both sides of a rigid cut see the same required wrench and the same virtual power
             (upstream ``p_T`` = downstream ``p_B``);
``budget``   per subsystem, ``nu(t) - nu(0)`` against the integral of ``-s + p_B - sum p_T``, relative to
             the power scale (the integral of the absolute values of those terms);
``outer``    the flows at the outer ports are dissipative (non-positive net energy into the nu's);
``global``   ``sum nu`` is non-increasing within the budget residual.

Every check has a verdict (pass / warn / fail), its number, its tolerances and a reason. Residuals are
explained by their cause: *mesh* (the march's O(dx): the audit re-runs at 2N and reports the ratio),
*truncation* (the plant drops modes the controller's field bends in), *interior* (the field is not a beam
on the plant's mesh). Usage::

    report = audit(model, duration=6.0)
    report.verdict, report.checks
    report.write("runs/audit")            # audit.json, report.md, report.html

Single-link robots of the paper's controllers (:mod:`.audit_flows`, :func:`evaluate`) and every robot
graph of the graph solver (:mod:`.audit_graph`, :func:`evaluate_graph`: flexible links, revolute joints,
rigid bodies, free appendages, pivot bases). A graph run adds the ``joint`` checks: ``joint.<j>.law``
(at every sample, ``p_B2 - p_T1`` equals the law's ``-k_q e_q (qd_r - qd)``, ``e_q`` the law's filtered
velocity error recomputed from the measured angle) and ``joint.<j>.dissipation`` (that term's net
energy into the nu's is not positive beyond the tolerance).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdcgraph.analysis.audit_graph import GraphFlows
from vdcgraph.errors import ConfigError, Location

if TYPE_CHECKING:
    from vdcgraph.graph.model import Model

__all__ = ["CAUSES", "NOISE_FLOOR", "TOLERANCES", "AuditReport", "Check", "audit", "audit_run_dir", "record"]

#: Tolerances of the checks (relative; see each check's reason for what it is relative to).
TOLERANCES: dict[str, dict[str, float]] = {
    # |F_r upstream - F_r downstream| / max |F_r|, per component, worst
    "cut_wrench": {"pass": 0.01, "warn": 0.10},
    # |V_r upstream - V_r downstream| / the robot's largest required velocity, per component, worst
    "cut_velocity": {"pass": 0.01, "warn": 0.10},
    # max_t |int p_T(up) - int p_B(down)| / power scale of the downstream subsystem
    "cut_power": {"pass": 0.02, "warn": 0.25},
    # max_t |nu(t) - nu(0) - int(-s + p_B - p_T)| / power scale
    "budget": {"pass": 0.02, "warn": 0.25},
    # net energy an outer port puts into the nu's / its gross flow  (<= 0 is dissipative)
    "outer": {"pass": 0.02, "warn": 0.25},
    # max rise of sum nu beyond what the budget residual allows / power scale
    "global": {"pass": 0.02, "warn": 0.25},
    # joint law identity: max_k |(p_B2 - p_T1) - (-k_q e_q (qd_r - qd))| / max_k (|p_B2| + |p_T1|). A wrong sign
    # or gain is of order 1; the series meets it to 1e-14, the compiled march to about 4e-8 (its round-off).
    "joint_law": {"pass": 1e-6, "warn": 1e-2},
    # base law identity: max_k |(F - F_r) - k e| / max_k |F - F_r| (e recomputed from the measurements). A wrong
    # sign or gain is of order 1; the compiled march amplifies its round-off to about 1e-5 (paper_system1).
    "base_law": {"pass": 1e-6, "warn": 1e-2},
    # joint dissipation: net energy the joint puts into the nu's / its gross flow  (<= 0 is dissipative)
    "joint": {"pass": 0.02, "warn": 0.25},
}

#: The causes a warn or fail may name, each with its remedy (what makes it go away). "unexplained" is a
#: failure of the audit itself: a residual it cannot attribute, to be investigated.
CAUSES: dict[str, str] = {
    "truncated plant": "the plant keeps fewer modes than the mesh has: the controller's field bends in modes the "
                       "plant drops (plant.flexible_modes: all)",
    "spatial discretization": "the controller's field is not a beam solution on the plant's mesh: O(dx) for a "
                              "march, the series' truncation for a series (a larger N or K; see the mesh study)",
    "jet filter": "the series field takes the tip's required values through the jet filter, the end effector's "
                  "(47)-(50) are unfiltered (a higher controller.jet_cutoff)",
    "sampled damper not passive": "a damper on sampled (backward-difference, low-passed) velocity errors is not "
                                  "passive at every instant (a smaller dT, an unfiltered damper; stability rests on "
                                  "the certificate)",
    "held-command staircase": "the command is held over dT while the required wrench moves (a smaller dT)",
    "time discretization": "the law sums its errors at the samples, the check integrates their interpolation "
                           "(a smaller dT)",
    "released tip values": "a tip value the controller releases by design: a free tip's F_rT = 0 (its required "
                           "field's tip wrench is not zero on the plant's mesh), or the tip slope a pivot or clamped "
                           "base releases so that the base's constrained values are zero (the end effector's slope "
                           "rate is not the field's); no remedy needed",
    "trajectory corners": "where a rest-to-rest move starts and ends the desired motion is C^3, fewer derivatives "
                          "than a series field of order K >= 2 takes (2K, 2K + 1 for its rate): the field jumps there "
                          "in one sample, which the controller never differentiates but the check's interpolation "
                          "sees as a one-interval impulse; away from those intervals the check passes (series_order 1 "
                          "removes it, at the price of the series' own truncation)",
    "round-off": "the flows are below the run's numerical noise floor (1e-9 of its power scale)",
    "unexplained": "not one of the above: a broken law or a bug (investigate)",
}

#: Flows whose gross energy is below this share of the run's power scale cannot fail (round-off).
NOISE_FLOOR = 1e-9

_ORDER = {"pass": 0, "warn": 1, "fail": 2}


def _named(c: Check, cause: str) -> Check:
    """Give a warn or fail its cause (one of :data:`CAUSES`) and remedy; a pass keeps the mechanism its
    residual has (``details["mechanism"]``: what the global check names when this port's flow is its rise)."""
    c.details["mechanism"] = cause
    if c.verdict != "pass":
        c.cause = cause
        c.details["remedy"] = CAUSES[cause]
    return c


@dataclass
class Check:
    """One check of the audit."""

    id: str
    kind: str  # cut | budget | outer | global
    item: str  # the cut, subsystem or port it is about
    verdict: str
    value: float
    tolerance: dict[str, float]
    reason: str
    details: dict[str, Any] = field(default_factory=dict)
    cause: str = ""  # one of CAUSES when the verdict is warn or fail


def _verdict(value: float, tol: dict[str, float]) -> str:
    if not np.isfinite(value):
        return "fail"
    return "pass" if value <= tol["pass"] else ("warn" if value <= tol["warn"] else "fail")


def _worst(verdicts: list[str]) -> str:
    return max(verdicts, key=_ORDER.__getitem__) if verdicts else "pass"


@dataclass
class AuditReport:
    """The audit of one run: checks, the numbers behind them and the time series for the report."""

    robot: str
    meta: dict[str, Any]
    checks: list[Check]
    series: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    @property
    def verdict(self) -> str:
        return _worst([c.verdict for c in self.checks])

    @property
    def exit_code(self) -> int:
        return 1 if self.verdict == "fail" else 0

    def check(self, id: str) -> Check:
        for c in self.checks:
            if c.id == id:
                return c
        raise KeyError(f"no check {id!r} (checks: {', '.join(c.id for c in self.checks)})")

    def failing(self) -> list[Check]:
        return [c for c in self.checks if c.verdict == "fail"]

    def to_dict(self) -> dict[str, Any]:
        return {"robot": self.robot, "verdict": self.verdict, "meta": _jsonable(self.meta),
                "tolerances": TOLERANCES, "noise_floor": NOISE_FLOOR, "causes": CAUSES,
                "checks": [_jsonable(asdict(c)) for c in self.checks]}

    def text(self) -> str:
        lines = [f"audit of {self.robot}: {self.verdict}"]
        if self.meta.get("scope"):
            lines += [f"  scope: {self.meta['scope']}", f"  not audited: {self.meta.get('not_audited', '')}"]
        for c in sorted(self.checks, key=lambda c: -_ORDER[c.verdict]):
            why = f"  [cause: {c.cause}]" if c.verdict != "pass" else ""
            shown = "info" if c.details.get("judged") is False else c.verdict  # reported, not judged
            lines.append(f"  {shown:4s}  {c.id:28s} {c.value:10.3g}{why}  {c.reason}")
        return "\n".join(lines)

    def write(self, out_dir: str | Path, series: bool = False) -> Path:
        """Write ``audit.json``, ``report.md`` and a self-contained ``report.html`` into ``out_dir``, and
        with ``series`` the time series behind the checks (``audit_series.npz``, compressed columns)."""
        from vdcgraph.analysis.report import write_report

        return write_report(self, Path(out_dir), series=series)


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else str(v)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


# ----------------------------------------------------------------------------------------- running


def _prepare(model: Any, controller: Any, plant: Any) -> tuple[Any, Any]:
    from vdcgraph import control
    from vdcgraph.plant import build_plant

    if model.controller.type != "vdc" and controller is None:
        raise ConfigError(f"{model.source_path or model.name}: the audit needs a VDC controller "
                          f"(controller.type is {model.controller.type})")
    try:
        P = plant if plant is not None else build_plant(model)
        C = controller if controller is not None else control.build(model)
    except NotImplementedError as exc:
        raise ConfigError(f"{model.source_path or model.name}: {exc}") from None
    return P, C


#: Numbers the streaming audit keeps per step and subsystem (the flows of its ports, their integrals,
#: nu and the budgets' series, and the evaluation's temporaries): measured about 40 on two_link_arm.
AUDIT_NUMBERS_PER_SUBSYSTEM = 60


def _check_audit_size(model: Any, T: float) -> None:
    """Refuse, before it starts, an audit whose run and flows would exceed the memory bound of a run."""
    from vdcgraph.description.limits import (
        MAX_RUN_BYTES,
        MAX_STEPS,
        plant_coordinates,
        run_bytes,
        steps,
        subsystem_table,
    )

    n = steps(T, float(model.simulation.dt)) if np.isfinite(T) and T > 0 else np.inf
    table = subsystem_table(model.subsystems)
    loads = len(getattr(model, "disturbances", None) or {})
    need = (run_bytes(n, table, plant_coordinates(table, int(model.plant.elements))[0], loads=loads)
            + 8.0 * n * AUDIT_NUMBERS_PER_SUBSYSTEM * len(table)) if n <= MAX_STEPS else np.inf
    if need > MAX_RUN_BYTES:
        raise ConfigError(f"{model.source_path or model.name}: an audit of {T:g} s ({n:g} steps) would record "
                          f"about {need / 2**30:.1f} GiB, more than the {MAX_RUN_BYTES / 2**30:g} GiB a run may "
                          "take; audit a shorter run (--duration)")


def record(model: Any, duration: float | None = None, *, controller: Any = None, plant: Any = None,
           progress: Any = None, engine: str = "auto") -> tuple[Any, GraphFlows]:
    """Simulate with the streaming audit observer (:class:`~.audit_graph.GraphRecorder`): ``(result, flows)``.

    ``progress(k, n)`` is called after every audited block. ``engine`` is ``simulate``'s: ``"auto"`` audits
    the run of the default engine (the lifted one gives the recorder whole chunks of states,
    :func:`vdcgraph.simulation.lifted.block_states`), ``"reference"`` the step-by-step loop's (the
    recorder called at every step: the definition the fast path is tested against)."""
    from vdcgraph.analysis.audit_graph import GraphRecorder, is_graph_controller
    from vdcgraph.simulation import simulate

    T = float(model.simulation.duration if duration is None else duration)
    _check_audit_size(model, T)
    P, C = _prepare(model, controller, plant)
    if not is_graph_controller(C):
        raise ConfigError(f"{model.source_path or model.name}: the audit needs the graph solver's controller "
                          f"(got {type(getattr(C, 'source', C)).__name__})")
    try:
        rec = GraphRecorder(model, P, C, T, progress=progress)
    except NotImplementedError as exc:
        raise ConfigError(f"{model.source_path or model.name}: {exc}") from None
    result = simulate(model, duration=T, plant=P, controller=C, observer=rec, engine=engine)
    if result.t.size < 5:
        raise ConfigError(f"the run is too short to audit ({result.t.size} samples; need 5)")
    return result, rec.finish(result)


def _refined(model: Any, coarser: bool = False) -> tuple[Any, str] | None:
    """The same robot one step finer in the controller's spatial discretization (the mesh study): a march
    at twice every link's sections, a series at one order more; with what changed, or None. ``coarser``:
    one step coarser instead (half the sections, one order less), for a robot whose finer run diverges."""
    import dataclasses
    import re

    from vdcgraph.graph.load import load_robot_text

    if model.controller.propagation == "series":
        K = int(model.controller.series_order)
        K2 = K - 1 if coarser else K + 1
        if K2 < 1:
            return None
        return model.with_overrides(controller={"series_order": K2}), f"K = {K2} (was {K})"
    text = model.source_text
    pat = re.compile(r"(^\s*sections:\s*)(\d+)", re.MULTILINE)
    if not pat.findall(text):
        return None

    def step(n: int) -> int:
        return max(n // 2, 1) if coarser else 2 * n

    fine = load_robot_text(pat.sub(lambda m: f"{m.group(1)}{step(int(m.group(2)))}", text),
                           model.source_path or "<mesh study>")
    sections = {k: getattr(model, k) for k in ("task", "controller", "plant", "sensors", "simulation")}
    N = [int(s_.params.sections) for s_ in model.of_type("flexible_link")]
    return dataclasses.replace(fine, **sections), (f"N = {', '.join(str(step(n)) for n in N)} "
                                                   f"(was {', '.join(map(str, N))})")


def audit(model: Model, duration: float | None = None, *, controller: Any = None, plant: Any = None,
          mesh_study: bool = True, result_flows: tuple[Any, GraphFlows] | None = None,
          progress: Any = None) -> AuditReport:
    """Simulate a robot and audit its power flows.

    Parameters
    ----------
    model : vdcgraph.graph.Model
    duration : float, optional
        Simulated time [s] (default: the model's).
    controller, plant : optional
        Prebuilt (e.g. mutated) controller / plant, as for :func:`~vdcgraph.simulate`.
    mesh_study : bool
        When a cut or budget residual is beyond the pass tolerance, re-run one step finer in the
        controller's spatial discretization (a march at 2N, a series at K + 1) and report how the
        residuals scale (a march's O(dx) halves).
    progress : callable, optional
        ``progress(k, n)`` after every audited block of the run.

    Examples
    --------
    >>> import vdcgraph
    >>> report = vdcgraph.audit(vdcgraph.load_robot("system1_robust"), 0.5, mesh_study=False)
    >>> sorted({c.kind for c in report.checks})        # per cut, per subsystem, outer ports, sum of nu
    ['budget', 'cut', 'global', 'outer']
    """
    if getattr(model, "disturbances", None):
        raise ConfigError("the audit takes the plant's motion from the commands alone and does not model external "
                          f"loads yet: audit a copy without 'disturbances' (got {', '.join(model.disturbances)})",
                          Location(str(model.source_path)), "disturbances")
    if getattr(model.plant, "model", "small_motion") == "large_motion" and result_flows is None:
        if controller is not None or plant is not None or model.controller.type != "vdc":
            raise ConfigError("the audit of a large-motion run (frames that turn, docs/theory.md section 6b) is the "
                              "audit of the bundled large-motion VDC law only (no prebuilt controller or "
                              "plant)", Location(str(model.source_path)), "plant.model")
        from vdcgraph.analysis.audit_large import audit_large_motion

        return audit_large_motion(model, duration)  # labelled: meta["scope"]
    result, flows = result_flows if result_flows is not None else record(model, duration, controller=controller,
                                                                        plant=plant, progress=progress)
    checks, series, numbers = evaluate_graph(flows)
    meta: dict[str, Any] = {
        "robot_name": model.name, "source": model.source_path, "robot_sha256": model.source_hash,
        "duration": float(result.t[-1]) if result.t.size else 0.0, "dt": flows.dt,
        "diverged": result.diverged, "diverged_at": result.summary.get("diverged_at"),
        "engine": result.summary.get("engine", "reference"),  # the simulation engine the audited run came from
        "propagation": model.controller.propagation, "plant_zeta": float(model.plant.zeta),
        "plant_modes": f"{flows.info['n_modes_plant']} of {flows.info['n_modes_mesh']}",
        "numbers": numbers,
    }
    if model.controller.propagation == "series":
        meta["series_order"] = int(model.controller.series_order)
    else:
        meta["sections"] = [int(s_.params.sections) for s_ in model.of_type("flexible_link")]
    if result.diverged:
        checks.append(Check("run.diverged", "global", "run", "fail", float(result.summary["diverged_at"]),
                            {}, f"the run diverged at t = {result.summary['diverged_at']:.4g} s "
                                f"({result.summary.get('diverged_reason')}); the checks cover the samples before"))
    meta["layout"] = series.pop("_layout", None)
    meta["tolerances_joint_law"] = TOLERANCES["joint_law"]
    if mesh_study and controller is None and plant is None and any(
            c.verdict != "pass" and c.kind in ("cut", "budget") for c in checks):
        _mesh_study(model, duration, checks, meta)
    return AuditReport(robot=model.name, meta=meta, checks=checks, series=series)


def _mesh_study(model: Any, duration: float | None, checks: list[Check], meta: dict[str, Any]) -> None:
    """Re-run one step finer (2N, K + 1) and compare; where the finer run diverges (a march's 2N can: the
    paper systems at N = 200), one step coarser (N / 2, K - 1) instead: a mismatch that is the mesh's then
    grows by as much as it would shrink the other way (the ratios are always finer / coarser)."""
    refined = _refined(model)
    if refined is None:
        return
    fine, what = refined
    try:
        res2, flows2 = record(fine, duration)
    except (ConfigError, NotImplementedError, ValueError):
        return
    coarse_of = None
    if res2.diverged:
        note = f"the refined run ({what}) diverged at t = {res2.summary.get('diverged_at'):.4g} s"
        coarse = _refined(model, coarser=True)
        res3 = None
        if coarse is not None:
            try:
                res3, flows3 = record(coarse[0], duration)
            except (ConfigError, NotImplementedError, ValueError):
                res3 = None
        if res3 is None or res3.diverged:
            meta["mesh_study"] = {"refined": what, "note": note + ": no study"}
            return
        what = f"{coarse[1]}, coarser: {note}"
        coarse_of = {c.id: c for c in evaluate_graph(flows3)[0]}
        flows2 = None
    by_id = coarse_of if coarse_of is not None else {c.id: c for c in evaluate_graph(flows2)[0]}
    study = {}
    for c in checks:
        c2 = by_id.get(c.id)
        if c2 is None or c.kind not in ("cut", "budget") or c.verdict == "pass":
            continue
        # absolute mismatches (the relative scale itself shrinks with N for a march)
        a1 = max(c.details.get("abs_J", 0.0), 1e-300)
        a2 = c2.details.get("abs_J", 0.0)
        w1 = max(c.details.get("wrench_rel_f", 0.0), c.details.get("wrench_rel_m", 0.0))
        w2 = max(c2.details.get("wrench_rel_f", 0.0), c2.details.get("wrench_rel_m", 0.0))
        # finer / coarser: this run against the refined one, or the coarser run against this one
        (af, ac), (wf, wc) = ((a2, a1), (w2, w1)) if coarse_of is None else ((a1, max(a2, 1e-300)), (w1, w2))
        ratio = af / ac
        entry = {"refined": what, "abs_J": a1, "abs_J2": a2, "ratio": ratio, "value": c.value, "value2": c2.value}
        if c.kind == "cut":
            entry |= {"wrench_rel": w1, "wrench_rel2": w2, "wrench_ratio": wf / max(wc, 1e-300)}
            ratio = max(ratio, entry["wrench_ratio"]) if w1 > TOLERANCES["cut_wrench"]["pass"] else ratio
        study[c.id] = entry
        c.details["mesh_study"] = entry
        there = f"at {what} the mismatch is " + (f"{ratio:.2f} x this one" if coarse_of is None else
                                                 f"{1.0 / max(ratio, 1e-300):.2f} x this one")
        if c.cause == "truncated plant":  # measured as such: the field's shape on modes the plant lacks
            c.reason += (f" With the mesh: {there}; the truncation it measures stays (the plant lacks the modes "
                         "the field bends in, whatever N).")
            continue
        if ratio < 0.75 and c.verdict == "fail" and (c.kind == "budget" or w1 <= TOLERANCES["cut_wrench"]["warn"]):
            c.verdict = "warn"  # consistent in the limit: a resolution residual, not a broken law
        if ratio < 0.75 and c.cause != "trajectory corners":  # a corner's jump is not the mesh's
            _named(c, "spatial discretization")
            c.reason += (f" Mesh-dependent: {there} (energy {a2:.3g} J vs {a1:.3g} J); refine the controller's "
                         "discretization to shrink it.")
        else:
            c.reason += f" Not mesh-dependent: {there}."
    meta["mesh_study"] = study


# ----------------------------------------------------------------------------------------- checks


def _cum(W: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(W)])


def _end_effector_budget(name: str, params: Any, integrals: np.ndarray, e: np.ndarray, Fr: np.ndarray,
                         h: float) -> tuple[Check, np.ndarray, np.ndarray, np.ndarray, float]:
    """The end effector's budget, in the law's own view (sampled velocity errors, as (49)-(50) use them).

    nu = 1/2 k_fI (int e_f)^2 + 1/2 k_mI (int e_m)^2 (the seed paper, after (50)) against the integral of
    p_B - s with p_B = e . F_r and s = k_fv e_f^2 + k_mv e_m^2 (e: the law's tip velocity errors).
    How the same port looks with the plant's exact tip motion is the outer check's business: there the
    tip damper is a sampled damper on backward differences, not passive near the Nyquist frequency.

    Returns the check, nu per sample, the law's contribution to d(sum nu)/dt per interval (-s, as the
    law computes it: the outer check's ``held`` view), the residual (cumulated) and the power scale.
    """
    from vdcgraph.subsystems.end_effector import tip_nu

    nu = tip_nu(params, integrals[:, 0], integrals[:, 1])
    trap = lambda a: 0.5 * h * (a[:-1] + a[1:])  # noqa: E731
    W_B = trap(np.sum(e * Fr, axis=1))
    neg_s = -trap(params.k_fv * e[:, 0] ** 2 + params.k_mv * e[:, 1] ** 2)
    res = (nu - nu[0]) - _cum(W_B + neg_s)
    law = -W_B + np.diff(nu)
    scale = float(np.abs(W_B).sum() + np.abs(neg_s).sum() + nu.max() - nu.min())
    if scale <= 1e-300:
        return (Check(f"budget.{name}", "budget", name, "pass", 0.0, TOLERANCES["budget"],
                      "no tip wrench law (k_fv = k_fI = k_mv = k_mI = 0): nu = 0 and no flow."),
                nu, law, res, 0.0)
    b = float(np.abs(res).max() / scale)
    v = _verdict(b, TOLERANCES["budget"])
    reason = (f"nu (1/2 k_fI (int e_f)^2 + 1/2 k_mI (int e_m)^2 of (49)-(50)) matches the integral of -s + p_B, "
              f"s = k_fv e_f^2 + k_mv e_m^2, in the law's sampled view to {100 * b:.3g} % of the power scale "
              f"({float(np.abs(res).max()):.3g} J; nu peaks at {float(nu.max()):.3g} J).")
    if v != "pass":
        reason += (" Cause: time discretization: the integral sums the errors at the samples, the check "
                   "integrates their linear interpolation (halve dT to halve it).")
    return (_named(Check(f"budget.{name}", "budget", name, v, b, TOLERANCES["budget"], reason,
                         {"abs_J": float(np.abs(res).max()), "nu_max_J": float(nu.max()), "power_scale_J": scale,
                          "int_p_B_J": float(W_B.sum()), "int_minus_s_J": float(neg_s.sum()), "scale_J": scale}),
                   "time discretization"),
            nu, law, res, scale)


def _phases(c: np.ndarray, t: np.ndarray, move_end: float | None) -> dict[str, dict[str, float]]:
    """Net and gross energy of a flow (per interval, starting at ``t``) in the phases of the run: ``move``
    (until the task's trajectory ends) and ``settle`` (after)."""
    out = {}
    for name, sel in (("move", t < move_end), ("settle", t >= move_end)) if move_end is not None else ():
        if sel.any():
            g = float(np.abs(c[sel]).sum())
            out[name] = {"net_J": float(c[sel].sum()), "gross_J": g,
                         "ratio": float(c[sel].sum()) / g if g > 0 else 0.0, "t0": float(t[sel][0]),
                         "t1": float(t[sel][-1])}
    return out


def _path_check(cid: str, item: str, c: np.ndarray, channels: Any = ()) -> Check:
    """The energy a damping path (``controller.damping``) puts into the nu's at its port, ``-int (V_r - V) . d
    dt`` per interval ``c``: reported with its sign, not judged. A path is an active element in parallel to the
    VDC law, outside its passivity argument (docs/damping.md): the closed loop's stability with it rests on the
    certificate over the plant set, so its check passes whatever its sign."""
    net, gross = float(c.sum()), float(np.abs(c).sum())
    on = f" ({', '.join(channels)})" if channels else ""
    reason = (f"the damping paths{on} at {item} put {net:.3g} J into the nu's (gross {gross:.3g} J, "
              f"{100 * net / gross if gross > 0 else 0.0:.3g} %): -int (V_r - V) . d dt, d the paths' held output. "
              "An active term, booked as the paths' own (the law's identity and its port check exclude it); not part "
              "of the passivity argument: stability with the paths rests on the certificate (vdcgraph stability).")
    return Check(cid, "path", item, "pass", net / gross if gross > 0 else 0.0, {"pass": math.inf, "warn": math.inf},
                 reason, {"net_J": net, "gross_J": gross, "scale_J": gross, "mechanism": "damping path"})


def _outer_check(cid: str, item: str, what: str, c: np.ndarray, held: np.ndarray | None, tol: dict[str, float],
                 damping_J: float, filtered: bool = False, law_error: float | None = None,
                 gains: tuple[float, ...] = (), released: bool = False) -> Check:
    """Dissipativity of one flow's contribution ``c`` (per interval) to d(sum nu)/dt."""
    c_ = _outer_verdict(cid, item, what, c, held, tol, damping_J, filtered, law_error, gains, released)
    c_.details["scale_J"] = float(np.abs(c).sum())
    return c_


def _outer_verdict(cid: str, item: str, what: str, c: np.ndarray, held: np.ndarray | None, tol: dict[str, float],
                   damping_J: float, filtered: bool, law_error: float | None, gains: tuple[float, ...],
                   released: bool) -> Check:
    gross = float(np.abs(c).sum())
    net = float(c.sum())
    if gross <= 1e-300:
        return Check(cid, "outer", item, "pass", 0.0, tol, f"no virtual power at the {what}.")
    cum = _cum(c)
    ratio = net / gross
    rise = float((cum - np.minimum.accumulate(cum)).max() / gross)
    details: dict[str, Any] = {"net_J": net, "gross_J": gross, "max_transient_injection_rel": rise}
    reason = (f"net energy into the nu's {net:.3g} J = {100 * ratio:.3g} % of the gross flow {gross:.3g} J "
              f"(largest transient injection {100 * rise:.3g} %).")
    v = _verdict(ratio, tol)
    if held is not None:
        g_law = float(np.abs(held).sum()) or 1e-300
        r_law = float(held.sum()) / g_law
        zoh = net - float(held.sum())
        details |= {"law_net_J": float(held.sum()), "law_gross_J": g_law, "law_ratio": r_law, "zoh_J": zoh}
        reason += (f" The law on its sampled values: {100 * r_law:.3g} % of its gross flow; the held "
                   f"command's staircase against the moving required wrench adds {zoh:.3g} J (ZOH).")
        if law_error is not None:
            details["law_identity_error"] = law_error
            reason += (f" The command is F_r + k e (e: the law's filtered velocity errors, recomputed from the "
                       f"measurements) to {law_error:.3g} relative.")
        broken = law_error is not None and _verdict(law_error, TOLERANCES["base_law"]) == "fail"
        negative = [g for g in gains if g < 0.0]
        # what a positive net flow of a port that applies its law comes from
        cause = "sampled damper not passive" if filtered or abs(zoh) < abs(float(held.sum())) else \
            "held-command staircase"
        if broken:
            v, cause = "fail", "unexplained"
            reason += f" The {what} does not apply its law: a wrong sign or gain of its damper."
        elif negative:
            v, cause = "fail", "unexplained"
            reason += f" The {what} law's damper gain is {negative[0]:.3g} < 0: a damper of the wrong sign."
        elif _verdict(r_law, tol) == "fail" and not filtered:
            v, cause = "fail", "unexplained"
            reason += f" The {what} law injects energy: its damper acts with the wrong sign or lags too much."
        elif _verdict(r_law, tol) == "fail" or (filtered and v == "fail"):
            # The command is its law's (identity checked) with positive gains: what the flow shows is the
            # filter's phase and the sampling, whatever the window (a 2 s run of the move shows 97 %, 6 s 6 %).
            v = "warn"
            cause = "sampled damper not passive"
            reason += (" The law's damper acts through low-passes on sampled velocity errors: a filtered, sampled "
                       "damper is not passive (docs/theory.md section 3b); its command is its law's with positive "
                       f"gains. The plant's damping acts on the errors with {damping_J:.3g} J meanwhile; stability "
                       "rests on the certificate.")
        elif v != "pass":
            v = "warn"
            reason += (" The sampled port is not passive (docs/theory.md section 3, 3b: a sampled damper cannot be); the "
                       f"plant's damping acts on the errors with {damping_J:.3g} J meanwhile.")
        return _named(Check(cid, "outer", item, v, ratio, tol, reason, details), cause)
    if released:
        if v == "pass":
            return _named(Check(cid, "outer", item, v, ratio, tol, reason, details), "released tip values")
        v = "warn"
        reason += (" The port is a free tip: the controller releases its required wrench (F_rT = 0), the required "
                   "field's own tip wrench on the plant's mesh is not zero, and the flow is theirs.")
        return _named(Check(cid, "outer", item, v, ratio, tol, reason, details), "released tip values")
    if v == "fail":
        reason += f" The {what} injects energy: its required wrench law has the wrong sign."
    return _named(Check(cid, "outer", item, v, ratio, tol, reason, details), "unexplained")


def evaluate_graph(f: Any) -> tuple[list[Check], dict[str, np.ndarray], dict[str, float]]:
    """The checks of a graph run (links, joints, rigid bodies) from its :class:`~.audit_graph.GraphFlows`."""
    W, p, h = f.W, f.p, f.dt
    checks: list[Check] = []
    numbers: dict[str, float] = {}
    series: dict[str, Any] = {"t": f.t}
    physical = float(np.abs(W["plant.actuator_work"]).sum()) or 1.0
    numbers["physical_power_scale_J"] = physical

    # ---- per subsystem budgets (links and rigid bodies)
    corner = W.get("trajectory.corner", np.zeros(f.t.size - 1)) > 0.5  # intervals at a corner of the motion
    scales: dict[str, float] = {}
    residuals: dict[str, np.ndarray] = {}
    for sub in f.subsystems:
        name = sub["name"]
        nu = f.nu[name]
        WB, WT = W[sub["B"]], sum((W[t] for t in sub["T"]), np.zeros_like(W[sub["B"]]))
        neg_s = W[sub["damping"]]
        rhs = WB - WT + neg_s
        scale = float(np.abs(WB).sum() + sum(np.abs(W[t]).sum() for t in sub["T"]) + np.abs(neg_s).sum()
                      + nu.max() - nu.min()) or 1.0
        scales[name] = scale
        res = (nu - nu[0]) - _cum(rhs)
        residuals[name] = res
        parts = {k: _cum(W[v]) for k, v in sub["explained"].items()}
        rest = res - sum(parts.values())
        rel = {k: float(np.abs(v).max() / scale) for k, v in parts.items()} | {
            "time_discretization": float(np.abs(rest).max() / scale)}
        b = float(np.abs(res).max() / scale)
        v = _verdict(b, TOLERANCES["budget"])
        b_smooth = _off_corners(res, corner, scale)
        what = "1/2 ed^T Ml ed + 1/2 e^T Kl e on the plant's Hermite space" if sub["kind"] == "link" else \
            "1/2 e^T M_B e, e = V_rB - V_B"
        reason = (f"nu ({what}) matches the integral of -s + p_B - sum p_T to {100 * b:.3g} % of the power scale "
                  f"({float(np.abs(res).max()):.3g} J; nu peaks at {float(nu.max()):.3g} J).")
        cause = max(rel, key=rel.__getitem__)
        reason += {"interior": " What remains is the interior residual: the truncated series is not a beam solution "
                               f"on the plant's mesh (interior force up to {sub.get('max_interior_force', 0.0):.3g} N)"
                               if sub["kind"] == "link" else
                               " What remains is the body's required acceleration (the jets' derivative 2) against "
                               "the rate of its required velocity (derivative 1)",
                   "truncation": " What remains is the truncation: the plant cannot take the controller's shape",
                   "time_discretization": " What remains is round-off and the interval interpolation of the "
                                          "required values"}[cause] + f" ({100 * rel[cause]:.3g} %)."
        reason += (" -s (the plant's modal damping acting on the error, the subsystem's mass share) is the remainder "
                   "of the exact energy balance.")
        budget_cause = {"interior": "spatial discretization", "truncation": "truncated plant",
                        "time_discretization": "unexplained"}[cause]
        checks.append(Check(f"budget.{name}", "budget", name, v, b, TOLERANCES["budget"], reason,
                            {"explained_" + k: val for k, val in rel.items()}
                            | {"abs_J": float(np.abs(res).max()), "nu_max_J": float(nu.max()),
                               "rel_physical": float(np.abs(res).max()) / physical, "power_scale_J": scale,
                               "int_p_B_J": float(WB.sum()), "int_p_T_J": float(WT.sum()),
                               "int_minus_s_J": float(neg_s.sum()), "scale_J": scale}))
        _named(checks[-1], budget_cause)
        if v != "pass" and _verdict(b_smooth, TOLERANCES["budget"]) == "pass":
            _at_corners(checks[-1], b_smooth, f.t, corner)
        series[f"nu.{name}"] = nu
        series[f"budget.{name}.residual"] = res
        series[f"budget.{name}.rhs"] = _cum(rhs)
        series[f"W.{name}.damping"] = _cum(neg_s)
        for k, v_ in parts.items():
            series[f"budget.{name}.{k}"] = v_

    # ---- joints: the law's identity and its dissipation
    jscale = {}
    for j in f.joints:
        name = j["name"]
        dp = p[j["T"]] - p[j["B"]]  # p_B2 - p_T1: the joint's tip port is link 2's base, its base port link 1's tip
        # a damping path on the joint's torque adds d to tau: its term -d (qd_r - qd) is the path's, not the law's
        path_p = -j["d"] * (j["qd_r"] - j["qd"]) if j.get("d") is not None else None
        law = -j["k_q"] * j["e_q"] * (j["qd_r"] - j["qd"]) + (0.0 if path_p is None else path_p)
        ideal = -j["k_q"] * (j["qd_r"] - j["qd"]) ** 2
        flow = float(np.max(np.abs(p[j["T"]]) + np.abs(p[j["B"]]))) or 1e-300
        err = float(np.abs(dp - law).max() / flow)
        v = _verdict(err, TOLERANCES["joint_law"])
        jet = float(np.abs(j["qd_r_jet"] - j["qd_r"]).max())
        reason = (f"p_B2 - p_T1 equals -k_q e_q (qd_r - qd) (e_q: the law's filtered velocity error, recomputed from "
                  f"the measured angle) to {err:.3g} of the flows' scale {flow:.3g} W at every sample.")
        if v != "pass":
            ratio = float(np.dot(dp, law) / max(np.dot(law, law), 1e-300))
            reason += (f" The flows at the joint are {ratio:.3g} x the law's term: the torque the joint applies is not "
                       "tau_r + k_q e_q (a wrong sign or gain of its damper, or tau_r is not m_rB2).")
        law_ok = v == "pass"
        cid = f"cut.{j['up']}->{name}->{j['down']}"
        checks.append(Check(cid, "cut", cid[4:], v, err, TOLERANCES["joint_law"], reason,
                            {"flow_scale_W": flow, "max_abs_error_W": float(np.abs(dp - law).max()),
                             "moment_physics_vs_tau_Nm": float(np.abs(j["m_physics"] - j["tau"]).max()),
                             "qd_r_jets_vs_law_rad_s": jet, "qd_r_max_rad_s": float(np.abs(j["qd_r"]).max()),
                             "scale_J": float(np.sum(np.abs(p[j["T"]]) + np.abs(p[j["B"]])) * h)}))
        _named(checks[-1], "unexplained")  # a joint whose torque is not its law's
        c = (dp if path_p is None else dp - path_p)[:-1] * h  # energy the joint's law puts into the nu's per interval
        if path_p is not None:
            checks.append(_path_check(f"damping.{name}", name, path_p[:-1] * h))
        gross = float(np.abs(c).sum())
        net = float(c.sum())
        cum = _cum(c)
        ratio = net / gross if gross > 1e-300 else 0.0
        rise = float((cum - np.minimum.accumulate(cum)).max() / gross) if gross > 1e-300 else 0.0
        v = _verdict(ratio, TOLERANCES["joint"])
        jcause = "unexplained"
        int_ideal = float(ideal[:-1].sum() * h)
        reason = (f"p_B2 - p_T1 puts {net:.3g} J into the nu's = {100 * ratio:.3g} % of its gross flow {gross:.3g} J "
                  f"(largest transient injection {100 * rise:.3g} %); the ideal -k_q (qd_r - qd)^2 would be "
                  f"{int_ideal:.3g} J.")
        if v != "pass":
            if not law_ok or j["k_q"] < 0.0:
                v = "fail"
                reason += (" The flow is not the law's term (see the cut across the joint): the joint injects energy."
                           if not law_ok else f" The law's gain k_q = {j['k_q']:.3g} < 0: a damper of the wrong sign.")
            elif j["filtered"]:
                v = "warn"
                jcause = "sampled damper not passive"
                reason += (f" The flow is the law's own term, but e_q is the velocity error through the damper's "
                           f"{j['order']} low-passes: above their cutoff its phase turns the product's sign (a filtered, "
                           "sampled damper cannot be passive: docs/theory.md section 3b); the closed loop's stability rests on the "
                           "certificate and the plant's damping, not on this port.")
            else:
                v = "fail"
                reason += " An unfiltered joint damper makes this -k_q (qd_r - qd)^2 <= 0: the joint injects energy."
        jscale[name] = gross
        checks.append(Check(f"joint.{name}.dissipation", "joint", name, v, ratio, TOLERANCES["joint"], reason,
                            {"net_J": net, "gross_J": gross, "max_transient_injection_rel": rise,
                             "ideal_J": int_ideal, "scale_J": gross,
                             "phases": _phases(c, f.t[:-1], f.info.get("move_end"))}))
        _named(checks[-1], jcause)
        series[f"p.joint.{name}"] = dp
        series[f"p.joint.{name}.law"] = law

    # ---- cuts
    fmax = np.zeros(2)
    for cut in f.cuts:
        for key in (cut["up"], cut["down"]):
            fmax = np.maximum(fmax, f.ports[key]["max_F"])
    numbers["wrench_scale"] = fmax.tolist()
    vmax = np.zeros(2)
    for cut in f.cuts:
        for key in (cut["up"], cut["down"]):
            vmax = np.maximum(vmax, f.ports[key]["max_Vr"])
    numbers["velocity_scale"] = vmax.tolist()
    sub_of = {}
    for sub in f.subsystems:
        sub_of[sub["B"]] = sub["name"]
        for t in sub["T"]:
            sub_of[t] = sub["name"]
    cut_mismatch = []
    for cut in f.cuts:
        up, dn = cut["up"], cut["down"]
        U, D, X = f.ports[up], f.ports[dn], f.ports[cut["id"]]
        # Relative to the robot's wrench scale (the largest actual wrench at any cut, per component): a port
        # whose own wrenches are tiny (a free-floating tip) is not judged on the ratio of two small numbers;
        # its energy is the power check's.
        mag = np.maximum(np.maximum(np.maximum(U["max_Fr"], D["max_Fr"]), U["max_F"]), fmax)
        mag = np.maximum(mag, 1e-300)
        errs = [float(X["max_dFr"][i] / mag[i]) for i in range(2)]
        wr = max(errs)
        dW = _cum(W[up]) - _cum(W[dn])
        cut_mismatch.append(np.abs(dW))
        scale = max([scales.get(sub_of.get(k, ""), 0.0) for k in (up, dn)]
                    + [float(np.abs(W[up]).sum() + np.abs(W[dn]).sum())]) or 1.0
        pw = float(np.abs(dW).max() / scale)
        vmag = np.maximum(vmax, 1e-300)  # the robot's velocity scale (the largest required velocity at a cut)
        verr = [float(X["max_dVr"][i] / vmag[i]) for i in range(2)]
        # The tip slope a pivot or clamped base releases: the end effector's required slope rate is not the
        # field's by design (the controller solves that value so that y(0) = 0 holds): not judged, reported.
        released = cut["down_type"] == "end_effector" and bool(f.info.get("tip_slope_released"))
        judged = verr[:1] if released else verr
        v = _worst([_verdict(wr, TOLERANCES["cut_wrench"]), _verdict(pw, TOLERANCES["cut_power"]),
                    _verdict(max(judged), TOLERANCES["cut_velocity"])])
        comp = ("f", "m")[int(np.argmax(errs))]
        reason = (f"required wrench seen by the two sides differs by {100 * wr:.3g} % (worst: {comp}); required "
                  f"velocity by {100 * max(judged):.3g} %; their virtual power flows by {100 * pw:.3g} % of the power scale.")
        rel_cause = None
        if released and _verdict(verr[1], TOLERANCES["cut_velocity"]) != "pass":
            reason += (f" The required slope rates differ by {100 * verr[1]:.3g} %: the tip's required slope is released "
                       "(the controller solves it so that the base's constrained values are zero), the end effector's "
                       "(47) slope rate is not the field's by design; not judged.")
            if v == "pass":
                v, rel_cause = "warn", "released tip values"
        if cut["down_type"] == "revolute_joint":
            reason += (" The joint's side uses the law's qd_r, the link's field the rate of its q_r jets (filtered): "
                       f"they differ by {100 * verr[1]:.3g} % of the required slope rate.")
        ccause = "spatial discretization" if f.info.get("propagation") == "marching" else "unexplained"
        if v != "pass" and wr > 0.5:
            ccause = "unexplained"
            reason += (f" The {up} side's required {comp} is not the {dn} side's: a wrong required wrench in the "
                       "controller (sign or gain) at this port.")
        elif v != "pass" and rel_cause is None and cut["down_type"] == "end_effector" \
                and f.info.get("propagation") == "series":
            # A known cause, not a broken law: the series field takes its tip values through the jet filter
            # (f_c), the end effector's (47)-(50) are the unfiltered ones. tests/analysis/test_audit_graph.py
            # shows the mismatch shrink as jet_cutoff rises.
            v = "warn"
            ccause = "jet filter"
            reason += (" Cause: the jet filter: the series field takes the tip's required velocity and wrench "
                       f"through the jet filter (cutoff {f.info.get('jet_cutoff', 0.0):g} Hz), the end "
                       "effector's (47)-(50) are unfiltered; a higher jet_cutoff shrinks it.")
        ccause = rel_cause or ccause
        checks.append(Check(f"cut.{cut['id']}", "cut", cut["id"], v, max(wr, pw, max(verr)), {**TOLERANCES["cut_wrench"]},
                            reason, {"wrench_rel_f": errs[0], "wrench_rel_m": errs[1], "velocity_rel": verr,
                                     "power_rel": pw, "abs_J": float(np.abs(dW).max()),
                                     "rel_physical": float(np.abs(dW).max()) / physical,
                                     "int_p_up_J": float(W[up].sum()), "int_p_down_J": float(W[dn].sum()),
                                     "scale_J": scale}))
        _named(checks[-1], ccause)
        if v != "pass" and corner.any():
            wr_s = max(float(X["max_dFr_smooth"][i] / mag[i]) for i in range(2))
            pw_s = _off_corners(dW, corner, scale)
            if _worst([_verdict(wr_s, TOLERANCES["cut_wrench"]), _verdict(pw_s, TOLERANCES["cut_power"]),
                       _verdict(max(verr), TOLERANCES["cut_velocity"])]) == "pass":
                checks[-1].details["wrench_rel_off_corners"] = wr_s
                _at_corners(checks[-1], max(wr_s, pw_s), f.t, corner)
        for key in (up, dn):
            series[f"p.{key}"] = p[key]
            series[f"W.{key}"] = _cum(W[key])
    checks.append(Check("budget.massless", "budget", "base, joints", "pass", 0.0, TOLERANCES["budget"],
                        "massless: nu = 0; their port flows are their dissipation (see outer and joint)."))
    nu_ee = np.zeros(f.t.size)
    for o in f.outer:
        if "end_effector" in o:
            ee_check, nu_ee, law, res_ee, sc = _end_effector_budget(
                o["end_effector"], o["params"], o["integrals"], o["velocity_error"], o["Fr"], h)
            checks.append(ee_check)
            W[f"{o['port']}.held"] = law
            o["held"] = f"{o['port']}.held"
            o["stored"] = np.diff(nu_ee)
            residuals[o["end_effector"]] = res_ee
            scales[o["end_effector"]] = sc
            series[f"nu.{o['end_effector']}"] = nu_ee

    # ---- outer ports
    damping_J = float(sum(W[s_["damping"]].sum() for s_ in f.subsystems))
    for o in f.outer:
        c = o["sign"] * W[o["port"]] + o.get("stored", 0.0)
        if o.get("path"):  # the damping paths' own work at this port: booked as theirs, the law checked without it
            checks.append(_path_check(f"damping.{o['port']}", o["port"], W[o["path"]], o.get("path_channels", ())))
            checks[-1].details["work_on_plant_J"] = float(W[f"{o['port']}.path_on_plant"].sum())
            c = c - W[o["path"]]
            series[f"W.{o['path']}"] = _cum(W[o["path"]])
        held = W.get(o["held"]) if o.get("held") else None
        checks.append(_outer_check(f"outer.{o['port']}", o["port"], o["what"], c, held, TOLERANCES["outer"], damping_J,
                                   filtered=bool(o.get("filtered")),
                                   law_error=(o["max_law_error"] / max(o["max_law_magnitude"], 1e-300)
                                              if "max_law_error" in o else None),
                                   gains=o.get("gains", ()), released="free tip" in o["what"]))
        checks[-1].details["phases"] = _phases(c, f.t[:-1], f.info.get("move_end"))
        series[f"p.{o['port']}"] = p[o["port"]]
        series[f"W.{o['port']}"] = _cum(W[o["port"]])

    # ---- global
    nu_tot = sum(f.nu[s_["name"]] for s_ in f.subsystems) + nu_ee
    allowance = sum(np.abs(r) for r in residuals.values()) + sum(cut_mismatch)
    scale = sum(scales.values()) + sum(jscale.values())
    excess = (nu_tot - nu_tot[0]) - allowance
    rise = float(max(0.0, excess.max()) / scale)
    v = _verdict(rise, TOLERANCES["global"])
    outer_in = _cum(sum(o["sign"] * W[o["port"]] + o.get("stored", 0.0) for o in f.outer))
    joints_in = _cum(sum((p[j["T"]] - p[j["B"]])[:-1] * h for j in f.joints)) if f.joints else np.zeros(1)
    reason = (f"sum nu rises at most {100 * rise:.3g} % of the power scale above nu(0) beyond the budget and cut "
              f"residuals (sum nu peaks at {float(nu_tot.max()):.3g} J).")
    damp_in = _cum(sum(W[s_["damping"]] for s_ in f.subsystems))
    unexplained = float(max(0.0, ((nu_tot - nu_tot[0]) - allowance - outer_in - joints_in - damp_in).max()) / scale)
    if v != "pass":
        reason += (f" The outer ports put in {outer_in.max():.3g} J at most, the joints {joints_in.max():.3g} J, the "
                   f"plant's damping acting on the errors {damp_in.max():.3g} J; beyond them sum nu rises "
                   f"{100 * unexplained:.3g} %.")
        gcause = "unexplained"
        if _verdict(unexplained, TOLERANCES["global"]) == "pass":
            v = "warn"
            # the port with the largest (transient) injection names the cause (its own verdict may be a pass)
            def injection(c: Check) -> float:
                return c.details.get("max_transient_injection_rel", 0.0) * c.details.get("gross_J", 0.0)

            ports_ = [c for c in checks if c.kind in ("outer", "joint") and injection(c) > 0.0]
            worst = max(ports_, key=injection, default=None)
            gcause = worst.details.get("mechanism", "unexplained") if worst is not None else "unexplained"
            if worst is not None:
                reason += f" The largest injection is at {worst.item} ({injection(worst):.3g} J at its peak)."
            reason += (" The rise comes from the non-passive sampled ports (see outer and joint), not from an interior "
                       "cut: the argument's interior holds, its outer ports are not passive (stability rests on "
                       "the certificate).")
        else:
            v = "fail"
            reason += " Not explained by the ports: an interior inconsistency."
    checks.append(_named(Check("global.nu", "global", "robot", v, rise, TOLERANCES["global"], reason,
                               {"nu_start_J": float(nu_tot[0]), "nu_max_J": float(nu_tot.max()),
                                "nu_end_J": float(nu_tot[-1]), "outer_max_in_J": float(outer_in.max()),
                                "joints_max_in_J": float(joints_in.max()), "unexplained_rise_rel": unexplained,
                                "scale_J": scale}), gcause if v != "pass" else "unexplained"))
    numbers |= {"power_scale_J": scale, "nu_max_J": float(nu_tot.max()), "nu_end_J": float(nu_tot[-1])}
    series["nu.total"] = nu_tot
    series["_layout"] = {"cuts": [(c["id"], c["up"], c["down"]) for c in f.cuts],
                         "budgets": [s_["name"] for s_ in f.subsystems], "joints": [j["name"] for j in f.joints],
                         "outer": [o["port"] for o in f.outer]}
    _noise_floor(checks, scale)
    return checks, series, numbers


def _off_corners(res: np.ndarray, corner: np.ndarray, scale: float) -> float:
    """A cumulated residual (per sample) without its increments in the intervals at the desired motion's
    corners (:func:`~.audit_graph._corners`), relative to ``scale``."""
    if not corner.any():
        return float(np.abs(res - res[0]).max() / scale)
    inc = np.diff(res)
    return float(np.abs(_cum(np.where(corner, 0.0, inc))).max() / scale)


def _at_corners(c: Check, off: float, t: np.ndarray, corner: np.ndarray) -> None:
    """A check beyond its pass tolerance only through the intervals at the trajectory's corners: a warn whose
    cause is named (:data:`CAUSES` "trajectory corners")."""
    times = sorted({round(float(x), 3) for x in t[:-1][corner]})
    groups = [x for i, x in enumerate(times) if i == 0 or x - times[i - 1] > 0.01]
    c.verdict = "warn"
    c.details["value_off_corners"] = off
    c.details["corner_times_s"] = groups
    c.reason += (f" Without the {int(corner.sum())} intervals at the corners of the desired motion (t = "
                 f"{', '.join(f'{x:g}' for x in groups)} s: where the rest-to-rest move starts and ends) it is "
                 f"{100 * off:.3g} %, a pass: the series field (order >= 2) takes derivatives of the move it does "
                 "not have there and jumps in one sample.")
    _named(c, "trajectory corners")


def _noise_floor(checks: list[Check], run_scale: float) -> None:
    """A check whose own scale (the gross flow through its port or budget) is below :data:`NOISE_FLOOR` of
    the run's power scale compares round-off with round-off: it passes, saying so."""
    floor = NOISE_FLOOR * run_scale
    for c in checks:
        sc = c.details.get("scale_J")
        if c.verdict != "pass" and sc is not None and sc < floor:
            c.reason += (f" Its flows ({sc:.3g} J gross) are below the run's noise floor ({NOISE_FLOOR:g} of its "
                         f"power scale {run_scale:.3g} J): round-off, not a verdict.")
            c.details["was"] = c.verdict
            c.verdict = "pass"
            c.cause = "round-off"
            c.details["remedy"] = CAUSES["round-off"]


# ----------------------------------------------------------------------------------------- saved runs


def audit_run_dir(run_dir: str | Path, *, mesh_study: bool = True) -> AuditReport:
    """Audit a run saved by ``simulate --out``: re-derive it from its ``robot.yaml`` and check that the
    re-run reproduces its ``timeseries.csv`` (to CSV precision) before auditing it.

    Every file is read defensively: regular files under a size limit, UTF-8, ``summary.json`` a JSON
    object whose ``robot_sha256`` is the hash of the text of ``robot.yaml`` (see
    :func:`~vdcgraph.description.loader.source_hash`; a BOM is not part of it) and whose ``duration`` is
    a finite number of seconds > 0 within the robot's limits, ``timeseries.csv`` a header and rows of
    numbers. Any problem is one ConfigError line naming the file, raised before the re-run starts.
    """
    from vdcgraph.description.loader import decode_source, read_bytes_limited, source_hash
    from vdcgraph.graph.load import load_robot_text

    d = Path(run_dir)
    files = {n: d / n for n in ("robot.yaml", "summary.json", "timeseries.csv")}
    if not files["timeseries.csv"].exists() and (d / "timeseries.npz").is_file():  # simulate --format npz
        files["timeseries.csv"] = d / "timeseries.npz"
    missing = [n for n, p in files.items() if not p.is_file()]
    if missing:
        raise ConfigError(f"{d}: not a saved run (missing {', '.join(missing)})")
    text = decode_source(read_bytes_limited(files["robot.yaml"], str(files["robot.yaml"]), what="robot file"),
                         str(files["robot.yaml"]))
    summary = _read_summary(files["summary.json"])
    sha = summary.get("robot_sha256")
    if not isinstance(sha, str):
        raise ConfigError(f"{files['summary.json']}: robot_sha256 must be the hex SHA-256 of robot.yaml "
                          f"(got {_short(sha)})")
    if sha != source_hash(text):
        raise ConfigError(f"{d}: robot.yaml (sha256 {source_hash(text)[:12]}) is not the description this run "
                          f"was made from (summary.json says {sha[:12]})")
    model = load_robot_text(text, str(files["robot.yaml"]))
    duration = summary.get("duration")
    try:  # a JSON integer of 400 digits does not fit a float
        seconds = float(duration) if isinstance(duration, (int, float)) and not isinstance(duration, bool) \
            else math.nan
    except OverflowError:
        seconds = math.inf
    if not (math.isfinite(seconds) and seconds > 0):
        raise ConfigError(f"{files['summary.json']}: duration must be a finite number of seconds > 0 "
                          f"(got {_short(duration)})")
    duration = seconds
    model = model.with_overrides(origin=f"{files['summary.json']}: duration {duration:g}",
                                 simulation={"duration": float(duration)})
    header, data = _read_csv(files["timeseries.csv"], model)
    engine = summary.get("engine", "reference")  # runs saved before the fast engines used the reference loop
    if engine not in ("reference", "lifted", "structured"):
        raise ConfigError(f"{files['summary.json']}: engine must be reference, lifted or structured "
                          f"(got {_short(engine)})")
    # the audit follows the saved run's engine where it can (the lifted one hands it whole chunks of states)
    result, flows = record(model, float(duration), engine="reference" if engine == "reference" else "auto")
    if result.summary.get("engine") == engine:
        _compare_csv(files["timeseries.csv"], header, data, result)
        engine_gap = 0.0
    else:  # reproduced by its own engine, then audited on another engine's run of the same robot
        from vdcgraph.simulation import simulate

        _compare_csv(files["timeseries.csv"], header, data, simulate(model, float(duration), engine=engine))
        engine_gap = max((float(np.abs(result.series[name] - data[:, j]).max())
                          / max(float(np.abs(data[:, j]).max()), 1e-300)
                          for j, name in enumerate(header) if name in result.series), default=0.0)
    report = audit(model, float(duration), mesh_study=mesh_study, result_flows=(result, flows))
    report.meta["run_dir"] = str(d)
    report.meta["saved_engine"] = engine
    report.meta["engine_gap"] = engine_gap  # largest |audited - saved| / max|saved| over the columns
    return report


def _short(value: Any) -> str:
    text = repr(value) if isinstance(value, (int, float)) else json.dumps(value)
    return text if len(text) <= 40 else text[:40] + "..."


def _read_summary(path: Path) -> dict[str, Any]:
    from vdcgraph.description.loader import read_bytes_limited

    raw = read_bytes_limited(path, str(path), what="summary.json")
    try:
        value = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") \
            from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: is not JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except ValueError:  # an integer beyond Python's 4300-digit limit
        raise ConfigError(f"{path}: is not a summary (a number of thousands of digits)") from None
    except RecursionError:
        raise ConfigError(f"{path}: is not a summary (nested too deeply)") from None
    if not isinstance(value, dict):
        kind = {list: "a list", str: "a string", type(None): "null", bool: "a boolean"}.get(type(value), "a number")
        raise ConfigError(f"{path}: must be the JSON object simulate writes (got {kind})")
    return value


def _read_csv(path: Path, model: Any) -> tuple[list[str], np.ndarray]:
    """The header and the rows of a saved timeseries.csv (or timeseries.npz), refused in one line if it is not
    one."""
    import os
    import stat

    from vdcgraph.description.limits import steps

    st = os.stat(path)
    n = steps(model.simulation.duration, model.simulation.dt)
    if path.suffix == ".npz":
        limit = int(n * 8 * 400) + (1 << 20)  # doubles, a few hundred columns at most
        if not stat.S_ISREG(st.st_mode) or st.st_size > limit:
            raise ConfigError(f"{path}: is not a regular file of at most {limit} bytes "
                              f"(a run of {math.floor(n)} samples)")
        try:
            with np.load(path, allow_pickle=False) as z:
                header = list(z.files)
                cols = [np.asarray(z[name], dtype=float) for name in header]
            if len({c.shape for c in cols}) > 1 or any(c.ndim != 1 for c in cols):
                raise ValueError("columns of different shapes")
        except Exception as exc:  # a bad zip, a pickled object, a non-numeric array: one line
            raise ConfigError(f"{path}: is not the archive simulate --format npz writes "
                              f"({str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__})") from None
        return header, np.column_stack(cols) if cols else np.zeros((0, 0))
    # %.12g values are at most 19 characters and a comma; a few hundred columns at most
    limit = int(n * 20 * 400) + (1 << 20)
    if not stat.S_ISREG(st.st_mode) or st.st_size > limit:
        raise ConfigError(f"{path}: is not a regular file of at most {limit} bytes "
                          f"(a run of {math.floor(n)} samples)")
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            header = fh.readline().strip().split(",")
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: is not UTF-8 text (byte 0x{exc.object[exc.start]:02x})") from None
    except ValueError as exc:
        raise ConfigError(f"{path}: is not a table of numbers ({str(exc).splitlines()[0][:120]})") from None
    if data.size and data.shape[1] != len(header):
        raise ConfigError(f"{path}: {data.shape[1]} values per row but {len(header)} column names")
    return header, data


def _compare_csv(path: Path, header: list[str], data: np.ndarray, result: Any) -> None:
    if data.shape[0] != result.t.size:
        raise ConfigError(f"{path}: {data.shape[0]} samples, but re-running the robot gives {result.t.size}: "
                          "the run was not made from this robot.yaml (or with other options)")
    for j, name in enumerate(header):
        ref = result.t if name == "t" else result.series.get(name)
        if ref is None:
            raise ConfigError(f"{path}: column {name!r} is not produced by re-running the robot")
        # savetxt writes %.12g: relative 5e-12 of each value, plus a floor for values near zero
        tol = 1e-11 * np.abs(ref) + 1e-11 * max(float(np.abs(ref).max()), 1e-300)
        # written as "not within": a NaN (or inf) in the file compares False to everything, so it fails
        bad = ~(np.abs(data[:, j] - ref) <= tol)
        if bad.any():
            i = int(np.argmax(bad))
            raise ConfigError(f"{path}: column {name!r} differs from the re-run at t = {result.t[i]:.6g} s "
                              f"({data[i, j]:.12g} vs {ref[i]:.12g}): the run was made with other options "
                              "(e.g. --plant-modes) or another version, and cannot be re-derived")
