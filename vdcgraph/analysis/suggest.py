"""What to change when the certificate says *unstable*: advice from where the bad eigenvalue lives, and a
small certified search (``vdcgraph stability --suggest``).

The certificate (:mod:`vdcgraph.analysis.stability`) names, for each least-stable eigenvalue, the plant mode
or controller block with the largest participation. Where it lives says which knob acts on it:

* a **rigid-body mode** that grows at a few Hz: the velocity feedback (the base's ``k_fB``, ``k_mB``, a
  joint's ``k_q``, an actuated body's ``k_f``, ``k_m``) is too strong for the lag of the filters in its loop
  (the base damper's low-pass, the jet filter): lower the gains, or raise the damper's cutoff;
* a **flexible mode** below the Nyquist frequency: the same loop excites it: lower the gains, or lower the
  cutoffs (``controller.base_damper.cutoff``, ``controller.jet_cutoff``) so the loop stops reaching it;
* a high mode **near Nyquist, or aliased** (above it): the sampled dampers act about one sample late and
  feed such modes with negative damping (docs/theory.md section 3b): low-pass the dampers
  (``base_damper: filtered``), use the series instead of the march, and give the plant its physical
  damping: no sampled controller is stable on a perfectly undamped converged plant, so a ``plant.zeta`` of
  0 is a modelling omission (real structures: 0.001 to 0.1) rather than a knob;
* a **controller block** (the march's stored field, an integrator, a filter): the series instead of the
  march; halve the integral gains ``k_fI``, ``k_mI``; halve a filter's cutoff.

The search changes one knob family at a time (halving or doubling, or the switch named above), certifies
every candidate with the exact spectral radius, keeps the best, and goes on from it for at most
``rounds`` rounds; it stops at the first certified-stable robot. Every change is a dotted path of
:func:`vdcgraph.sweeps.spec.apply_overrides` (``base.k_fB``, ``controller.jet_cutoff``, ``plant.zeta``), so it
can be pasted into the robot file or into a sweep.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any

from vdcgraph.errors import ConfigError

if TYPE_CHECKING:
    from vdcgraph.analysis.stability import StabilityReport
    from vdcgraph.graph.model import Model

__all__ = ["Candidate", "Suggestion", "advice", "suggest"]

PHYSICAL_ZETA = 0.002
"""The damping ratio suggested for a plant declared undamped (the bundled robust robots' value)."""


@dataclass(frozen=True)
class Candidate:
    """One family of changes: dotted paths to new values, and why."""

    changes: dict[str, Any]
    why: str


@dataclass
class Suggestion:
    """What :func:`suggest` found.

    Attributes
    ----------
    diagnosis : list of str
        Where the bad eigenvalues live and which knob acts on them (:func:`advice`).
    changes : dict
        Dotted path -> new value, all rounds together (empty when nothing helped).
    steps : list of dict
        Per kept round: its changes, the reason, the spectral radius [-] and the verdict after it.
    spectral_radius : float
        Of the robot with ``changes`` [-] (per sample).
    verdict : str
        Its verdict: ``"stable"`` means the suggestion is certified.
    evaluated : int
        How many candidate robots were certified.
    """

    robot: str
    diagnosis: list[str]
    before: float
    changes: dict[str, Any] = field(default_factory=dict)
    old: dict[str, Any] = field(default_factory=dict)
    steps: list[dict[str, Any]] = field(default_factory=list)
    spectral_radius: float = math.nan
    verdict: str = "unstable"
    evaluated: int = 0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def text(self) -> str:
        lines = ["  what to change (from where the least-stable eigenvalues live):"]
        lines += [f"    - {d}" for d in self.diagnosis]
        if self.verdict == "stable":
            lines.append(f"  certified suggestion ({self.evaluated} candidate robots certified): spectral radius "
                         f"{self.before:.6f} -> {self.spectral_radius:.6f} per sample, STABLE with")
        elif self.changes:
            lines.append(f"  no certified-stable change found in {self.evaluated} candidates; the best reaches "
                         f"{self.spectral_radius:.6f} per sample ({self.verdict}) with")
        else:
            lines.append(f"  no change tried ({self.evaluated} candidates) lowered the spectral radius "
                         f"{self.before:.6f}")
        for path, value in self.changes.items():
            lines.append(f"    {path}: {_show(self.old.get(path))} -> {_show(value)}")
        if self.changes:
            lines.append("  (dotted paths: set them in the robot file, or try them in a sweep: docs/sweeps.md)")
        return "\n".join(lines)


def _show(v: Any) -> str:
    """A value as it is written in a robot file (``{type: filtered, order: 4, cutoff: 10}``)."""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_show(x)}" for k, x in v.items()) + "}"
    return str(v)


# ------------------------------------------------------------------------------------------ reading


def _gains(model: Any) -> dict[str, list[tuple[str, float]]]:
    """The velocity-feedback and law gains by family, as (dotted path, current value), found by parameter
    name (a base's k_fB, k_mB; a joint's k_q; an actuated body's k_f, k_m; an end effector's lambdas and
    integral gains)."""
    out: dict[str, list[tuple[str, float]]] = {"feedback": [], "lambda": [], "integral": []}
    for s in model.subsystems:
        p = s.params
        for key, family in (("k_fB", "feedback"), ("k_mB", "feedback"), ("k_q", "feedback"), ("k_f", "feedback"),
                            ("k_m", "feedback"), ("lambda_f", "lambda"), ("lambda_m", "lambda"),
                            ("k_fI", "integral"), ("k_mI", "integral")):
            v = getattr(p, key, None)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0:
                out[family].append((f"{s.name}.{key}", float(v)))
    return out


def _location(e: Any, dt: float) -> str:
    """``rigid``, ``aliased``, ``nyquist``, ``flexible``, ``march``, ``integrator``, ``filter`` or ``controller``."""
    w = e.where
    if w.startswith("plant mode"):
        if "(rigid)" in w:
            return "rigid"
        if "aliased" in w:
            return "aliased"
        return "nyquist" if e.frequency_hz > 0.4 / dt else "flexible"
    if "stored field" in w or "stored y_r" in w:
        return "march"
    if "integral" in w or "integrator" in w:
        return "integrator"
    if "filter" in w or "damper" in w or w.startswith("controller: jet"):
        return "filter"
    return "controller"


def _bad(report: Any) -> list[Any]:
    return [e for e in report.least_stable if e.magnitude > 1 - 1e-9]


def advice(model: Model, report: StabilityReport) -> list[str]:
    """Readable advice for the unstable (or marginal) eigenvalues of ``report``: which knob, which way.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The robot ``report`` certified.
    report : vdcgraph.analysis.stability.StabilityReport

    Returns
    -------
    list of str
        One line per place a bad eigenvalue lives (the worst first); empty when the loop is stable.
    """
    ctrl, plant, dt = model.controller, model.plant, report.dt
    gains = _gains(model)
    fb = ", ".join(p for p, _ in gains["feedback"]) or "the feedback gains"
    damper = getattr(ctrl, "base_damper", None)
    cutoff = getattr(damper, "cutoff", None)
    lines: list[str] = []
    seen: set[str] = set()
    for e in _bad(report):
        where = _location(e, dt)
        key = "high" if where in ("aliased", "nyquist") else where
        if key in seen:
            continue
        seen.add(key)
        head = f"{e.where}: |lambda| {e.magnitude:.6f}, {e.frequency_hz:.4g} Hz, grows {e.growth_rate:.3g} 1/s"
        if where == "rigid":
            lag = f"the base damper's {cutoff:g} Hz low-pass" if cutoff else "the damper's one-sample lag"
            lines.append(f"{head}: a rigid-body motion oscillates: the velocity feedback ({fb}) is too strong for "
                         f"the lag of {lag} and the {getattr(ctrl, 'jet_cutoff', 0):g} Hz jet filter: LOWER those "
                         f"gains" + (" or RAISE controller.base_damper.cutoff" if cutoff else ""))
        elif where in ("aliased", "nyquist"):
            parts = []
            if float(plant.zeta) < 1e-3:
                parts.append(f"plant.zeta is {float(plant.zeta):g}: no sampled controller is stable on an undamped "
                             f"converged plant; give the plant its physical damping (real structures 0.001 .. 0.1, "
                             f"e.g. {PHYSICAL_ZETA:g})")
            if getattr(damper, "type", "") == "backward_difference":
                parts.append("the dampers act on raw backward differences: LOW-PASS them "
                             "(controller.base_damper: filtered)")
            elif cutoff:
                parts.append(f"LOWER controller.base_damper.cutoff (now {cutoff:g} Hz)")
            if getattr(ctrl, "propagation", "") == "marching":
                parts.append("the march amplifies high frequencies: use controller.propagation: series")
            parts.append(f"or LOWER the feedback gains ({fb})")
            lines.append(f"{head}: a high mode fed by the sampled dampers' lag (docs/theory.md 3b): " + "; ".join(parts))
        elif where == "flexible":
            lines.append(f"{head}: the feedback loop excites a flexible mode: LOWER the feedback gains ({fb}) or "
                         "LOWER the cutoffs (controller.base_damper.cutoff, controller.jet_cutoff)"
                         + (f"; plant.zeta is {float(plant.zeta):g}: give the plant its physical damping"
                            if float(plant.zeta) < 1e-3 else ""))
        elif where == "march":
            lines.append(f"{head}: the march's stored field: use controller.propagation: series (the march is a "
                         "sideways problem that amplifies high frequencies, docs/theory.md section 3)")
        elif where == "integrator":
            ig = ", ".join(p for p, _ in gains["integral"]) or "the integral gains"
            lines.append(f"{head}: an integrator: LOWER the integral gains ({ig}) or the lambdas")
        else:
            lines.append(f"{head}: a controller block: LOWER its cutoff or the feedback gains ({fb})")
    return lines


# ------------------------------------------------------------------------------------------- search


def _scaled(pairs: list[tuple[str, float]], factor: float) -> dict[str, Any]:
    return {p: v * factor for p, v in pairs}


def _candidates(model: Any, report: Any, *, allow_zeta: bool) -> list[Candidate]:
    """The changes worth certifying for the worst bad eigenvalue's location, most likely first."""
    ctrl, plant = model.controller, model.plant
    gains = _gains(model)
    bad = _bad(report)
    if not bad:
        return []
    where = _location(bad[0], report.dt)
    damper = getattr(ctrl, "base_damper", None)
    cutoff = getattr(damper, "cutoff", None)
    nyquist = 0.5 / report.dt
    out: list[Candidate] = []
    zeta = (Candidate({"plant.zeta": PHYSICAL_ZETA}, "the plant's physical damping")
            if allow_zeta and float(plant.zeta) < 1e-3 else None)
    if where in ("aliased", "nyquist", "flexible") and zeta is not None:
        out.append(zeta)
    if where in ("aliased", "nyquist") and getattr(damper, "type", "") == "backward_difference":
        out.append(Candidate({"controller.base_damper": {"type": "filtered", "order": 4, "cutoff": 10.0}},
                             "low-passed dampers"))
    if where in ("aliased", "nyquist", "march") and getattr(ctrl, "propagation", "") == "marching":
        out.append(Candidate({"controller.propagation": "series"}, "the series instead of the march"))
    if gains["feedback"]:
        out.append(Candidate(_scaled(gains["feedback"], 0.5), "half the feedback gains"))
        out.append(Candidate(_scaled(gains["feedback"], 0.25), "a quarter of the feedback gains"))
    if cutoff:
        if where == "rigid" and 2 * cutoff < nyquist:
            out.append(Candidate({"controller.base_damper.cutoff": 2 * cutoff}, "less lag in the dampers"))
        elif where != "rigid":
            out.append(Candidate({"controller.base_damper.cutoff": 0.5 * cutoff}, "dampers that stop lower"))
    jet = getattr(ctrl, "jet_cutoff", None)
    if jet and getattr(ctrl, "propagation", "") == "series" and where in ("flexible", "filter"):
        out.append(Candidate({"controller.jet_cutoff": 0.5 * jet}, "a lower jet cutoff"))
    if where == "integrator" and gains["integral"]:
        out.append(Candidate(_scaled(gains["integral"], 0.5), "half the integral gains"))
    if gains["lambda"] and where in ("rigid", "integrator", "controller"):
        out.append(Candidate(_scaled(gains["lambda"], 0.5), "half the lambdas"))
    if zeta is not None and zeta not in out:
        out.append(zeta)
    return out


def suggest(model: Model, report: StabilityReport | None = None, *, rounds: int = 3, allow_zeta: bool = True,
            progress: Callable[[str], None] | None = None) -> Suggestion:
    """Advice for an unstable robot and a certified change found by a small search.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The robot (small-motion plant, VDC controller).
    report : StabilityReport, optional
        Its certificate (computed if not given).
    rounds : int
        At most this many changes are combined (each round keeps the candidate of least spectral radius).
    allow_zeta : bool
        Whether raising an undamped plant's ``plant.zeta`` to :data:`PHYSICAL_ZETA` may be suggested (it is
        a fact about the structure, not a controller setting: False keeps to the controller's knobs).
    progress : callable, optional
        ``progress(text)`` before each candidate is certified.

    Returns
    -------
    Suggestion
        ``verdict == "stable"`` when the combined changes are certified stable.

    Examples
    --------
    >>> import vdcgraph
    >>> from vdcgraph.analysis.suggest import suggest
    >>> m = vdcgraph.load_robot("system1_robust").with_overrides(plant={"zeta": 0.0})
    >>> s = suggest(m)
    >>> s.verdict, s.changes
    ('stable', {'plant.zeta': 0.002})
    >>> m = vdcgraph.load_robot("system1_robust").with_overrides(plant={"zeta": 0.0})
    >>> s = suggest(m, allow_zeta=False)   # the controller's knobs alone: none suffices on an undamped plant
    >>> s.verdict, s.spectral_radius < s.before
    ('unstable', True)
    """
    from vdcgraph.analysis.stability import stability
    from vdcgraph.sweeps.spec import apply_overrides

    if report is None:
        report = stability(model)
    out = Suggestion(robot=model.name, diagnosis=advice(model, report), before=report.spectral_radius,
                     spectral_radius=report.spectral_radius, verdict=report.verdict)
    current, current_report = model, report
    for _ in range(max(0, rounds)):
        if current_report.verdict == "stable":
            break
        best: tuple[float, Candidate, Any, Any] | None = None
        for cand in _candidates(current, current_report, allow_zeta=allow_zeta):
            if progress is not None:
                progress(f"--suggest: trying {', '.join(f'{k} {_show(v)}' for k, v in cand.changes.items())}")
            try:
                trial = apply_overrides(current, cand.changes)
                r = stability(trial)
            except ConfigError:
                continue  # a change the file's rules refuse (a cutoff above Nyquist, ...)
            out.evaluated += 1
            if best is None or r.spectral_radius < best[0]:
                best = (r.spectral_radius, cand, trial, r)
            if r.verdict == "stable":
                break
        if best is None or best[0] >= current_report.spectral_radius:
            break  # nothing helps from here
        _, cand, current, current_report = best
        for path, value in cand.changes.items():
            out.old.setdefault(path, _value_at(model, path))
            out.changes[path] = value
        out.steps.append({"changes": dict(cand.changes), "why": cand.why,
                          "spectral_radius": current_report.spectral_radius, "verdict": current_report.verdict})
        out.spectral_radius, out.verdict = current_report.spectral_radius, current_report.verdict
    return out


def _value_at(model: Any, path: str) -> Any:
    """The current value at a dotted path (a section's key or a subsystem's parameter)."""
    head, *rest = path.split(".")
    try:
        obj = model.subsystem(head).params
    except Exception:
        obj = getattr(model, head)
    for key in rest:
        obj = getattr(obj, key, None)
    if hasattr(obj, "type") and not isinstance(obj, (int, float, str)):
        return obj.type
    return obj
