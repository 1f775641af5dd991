"""``vdcgraph tune FILE``: tune a robot's damping paths for the worst member of its plant set (issue 17).

Maximises the worst-case damping metric of flexible mode 1 (:mod:`vdcgraph.analysis.plant_set`; with
``mode2_weight`` > 0 plus that weight times mode 2's) over the tuning members, subject to every member's
vibration growth rate (eigenvalues >= 1 Hz) <= ``growth`` (-0.05 /s) and every member certified stable,
by Nelder-Mead on the logarithms of the paths' parameters (penalties for the constraints). Parameters of
the same key that start equal stay equal (one variable); mix weights of 1 are the reference and stay.

Afterwards the whole plant set is certified, and the standard move is simulated with and without the paths
on the nominal plant: the tuned law's max tip error must stay within ``tracking`` (10 %) of the untuned's.

Each evaluation composes the damping block with the controller compiled once
(:func:`vdcgraph.control.damping.compose`) and solves one dense eigenproblem per tuning member (the plants
are built once): a few hundred evaluations of 9 members take about a minute of one core.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TuneResult", "check", "optimize", "tune", "tuned_text", "with_paths"]

_TUNABLE = ("gain", "frequency", "zeta", "corner", "rolloff_cutoff")


@dataclass
class TuneResult:
    """What :func:`tune` found: the tuned damping, its certificate over the plant set and the checks."""

    robot: str
    damping: dict[str, Any]
    before: Any  # PlantSetReport of the file's damping
    after: Any  # PlantSetReport of the tuned damping
    untuned: Any  # PlantSetReport without any damping path
    objective: float
    evaluations: int
    elapsed: float
    tracking: dict[str, float] = field(default_factory=dict)
    impulse: dict[str, Any] = field(default_factory=dict)
    ok: bool = False
    reasons: list[str] = field(default_factory=list)


def _written(model: Any) -> set[tuple[str, int, str]] | None:
    """``(channel, path, key or mix.SOURCE)`` of the numbers the robot file writes in controller.damping (the
    ones the tuned file can carry), or None for a robot not read from a file (every key is tunable)."""
    from vdcgraph.description.yaml_source import YMap, YSeq, parse_yaml

    if not model.source_text:
        return None
    tree, _ = parse_yaml(model.source_text, "<tune>")
    node = tree.items["controller"].items["damping"]  # type: ignore[union-attr]
    out = set()
    for ch, chn in node.items.items():
        for i, pn in enumerate(chn.items if isinstance(chn, YSeq) else [chn]):
            if isinstance(pn, YMap):
                out |= {(ch, i, k) for k in pn.items}
                mix = pn.items.get("mix")
                if isinstance(mix, YMap):
                    out |= {(ch, i, f"mix.{src}") for src in mix.items}
    return out


def _variables(damping: dict[str, Any], written: set[tuple[str, int, str]] | None = None
               ) -> tuple[list[tuple[str, int, str, str | None]], list[int], np.ndarray]:
    """The tunable entries ``(channel, path, key, mix source)``, their variable index, and the start
    (only numbers the file writes, when ``written`` is given)."""
    entries, group, start = [], [], []
    seen: dict[tuple[str, float], int] = {}
    for ch, paths in damping.items():
        for i, p in enumerate(paths):
            keys = [(k, None) for k in _TUNABLE if hasattr(p, k) and not (k == "rolloff_cutoff" and not p.rolloff)]
            keys += [("mix", src) for src, w in p.mix.items() if w != 1.0 and w != 0.0]
            if written is not None:
                keys = [(k, src) for k, src in keys if (ch, i, k if src is None else f"mix.{src}") in written]
            for k, src in keys:
                v = float(getattr(p, k) if src is None else p.mix[src])
                tag = (k if src is None else f"mix.{src}", v)
                if tag not in seen:
                    seen[tag] = len(start)
                    start.append(v)
                entries.append((ch, i, k, src))
                group.append(seen[tag])
    return entries, group, np.array(start)


def _apply(damping: dict[str, Any], entries: list, group: list[int], values: np.ndarray) -> dict[str, Any]:
    out = {ch: list(paths) for ch, paths in damping.items()}
    for (ch, i, k, src), g in zip(entries, group):
        p = out[ch][i]
        v = float(values[g])
        out[ch][i] = dataclasses.replace(p, mix={**p.mix, src: v}) if src is not None else dataclasses.replace(p, **{k: v})
    return {ch: tuple(paths) for ch, paths in out.items()}


def optimize(model: Any, *, max_evals: int = 300, growth: float = -0.05, mode2_weight: float = 0.0,
             members: list[dict[str, float]] | None = None, progress: Any = None
             ) -> tuple[dict[str, Any], float, int]:
    """The Nelder-Mead search of :func:`tune` alone: ``(tuned damping, objective, evaluations)``.

    The objective is the worst tuning member's mode-1 damping metric (plus ``mode2_weight`` times its
    mode-2 one), less 100 x each member's excess vibration growth over ``growth`` [1/s] and 1e4 x any
    spectral radius above 1.
    """
    import scipy.optimize

    from vdcgraph import control
    from vdcgraph import plant as plant_mod
    from vdcgraph.analysis.plant_set import (
        closed_loop,
        eigen,
        flexible_hz,
        member_model,
        mode_damping,
        nominal_member,
        vibration_growth,
    )
    from vdcgraph.control.damping import compose, damping_block
    from vdcgraph.errors import ConfigError

    damping = dict(model.controller.damping)
    if not damping:
        raise ConfigError(f"{model.source_path or model.name}: controller.damping is empty: give the paths to "
                          "tune (their types, channels and a starting point; docs/damping.md)")
    C0 = control.build(_bare(model))
    ps = model.plant_set
    if members is None:
        grid = dataclasses.replace(ps, samples=dataclasses.replace(ps.samples, count=0))
        members = grid.members(model.plant) or ps.members(model.plant)
    if not members:
        members = [nominal_member(model)]
    plants = [plant_mod.build_plant(member_model(model, m)) for m in members]
    dT = float(model.simulation.dt)
    entries, group, x0 = _variables(damping, _written(model))
    if not entries:
        raise ConfigError(f"{model.source_path or model.name}: controller.damping has no tunable parameter "
                          "(band_pass and ppf paths are tuned; a transfer_function is kept as it is)")
    signs = np.sign(x0)
    signs[signs == 0] = 1.0
    log0 = np.log(np.abs(x0) + (x0 == 0))
    nyquist = 0.5 / dT
    count = [0]

    def objective(x: np.ndarray) -> float:
        count[0] += 1
        values = signs * np.exp(x)
        d = _apply(damping, entries, group, values)
        if any(values[g] >= 0.95 * nyquist for (_, _, k, _), g in zip(entries, group)
               if k in ("frequency", "corner", "rolloff_cutoff")):
            return 1e3
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            C = compose(C0, damping_block(d, dT))
        z1, z2, pen = math.inf, math.inf, 0.0
        for P in plants:
            lam, part = eigen(closed_loop(P, C))
            z = mode_damping(lam, dT, flexible_hz(P, 2), ps.band, part, P.omega / (2 * math.pi))
            z1, z2 = min(z1, z[0]), min(z2, z[-1])
            pen += 100.0 * max(vibration_growth(lam, dT) - growth, 0.0)
            pen += 1e4 * max(float(np.abs(lam).max()) - 1.0 - 1e-9, 0.0)
        if progress is not None and count[0] % 25 == 0:
            progress(count[0], max_evals)
        return -(z1 + mode2_weight * z2) + pen

    f0 = objective(log0)
    res = scipy.optimize.minimize(objective, log0, method="Nelder-Mead",
                                  options={"maxfev": max_evals, "xatol": 1e-3, "fatol": 1e-6, "adaptive": True})
    best_x, best_f = (res.x, res.fun) if res.fun <= f0 else (log0, f0)
    return _apply(damping, entries, group, signs * np.exp(best_x)), float(-best_f), count[0]


def _bare(model: Any) -> Any:
    """The robot without its damping paths (the untuned law)."""
    return dataclasses.replace(model, controller=dataclasses.replace(model.controller, damping={}))


def with_paths(model: Any, damping: dict[str, Any]) -> Any:
    """The robot with these damping paths."""
    return dataclasses.replace(model, controller=dataclasses.replace(model.controller, damping=damping))


def tune(model: Any, *, max_evals: int = 300, growth: float = -0.05, tracking: float = 0.10,
         mode2_weight: float = 0.0, members: list[dict[str, float]] | None = None,
         progress: Any = None) -> TuneResult:
    """Tune ``model.controller.damping`` (its paths' types and channels are kept; see the module doc) and
    check the result over the whole plant set.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        A robot with ``controller.damping`` (the starting point) and a ``plant_set``.
    max_evals : int
        Nelder-Mead evaluations.
    growth : float
        Largest allowed vibration growth rate of any member [1/s].
    tracking : float
        Allowed relative increase of the standard move's max tip error over the untuned law's.
    mode2_weight : float
        Weight of the worst mode-2 damping in the objective (0: mode 1 only).
    members : list of dict, optional
        Tuning members; default the plant set's grid (all members when it has no grid).
    """
    from vdcgraph.analysis.plant_set import certify_plant_set

    t0 = time.perf_counter()
    tuned, objective, evals = optimize(model, max_evals=max_evals, growth=growth, mode2_weight=mode2_weight,
                                       members=members, progress=progress)
    result = check(model, tuned, growth=growth, tracking=tracking)
    result.objective, result.evaluations = objective, evals
    result.before = certify_plant_set(model)
    result.elapsed = time.perf_counter() - t0
    return result


def check(model: Any, damping: dict[str, Any], *, growth: float = -0.05, tracking: float = 0.10) -> TuneResult:
    """Certify ``damping`` over the whole plant set, the tracking and the impulse checks (no search)."""
    from vdcgraph.analysis.plant_set import certify_plant_set

    bare, tuned_model = _bare(model), with_paths(model, damping)
    result = TuneResult(robot=model.name, damping=damping, before=None, after=certify_plant_set(tuned_model),
                        untuned=certify_plant_set(bare), objective=math.nan, evaluations=0, elapsed=0.0)
    result.tracking = tracking_check(bare, tuned_model)
    result.impulse = impulse_check(bare, tuned_model)
    result.reasons = acceptance(result.after, result.tracking, growth=growth, tracking=tracking)
    result.ok = not result.reasons
    return result


def acceptance(after: Any, track: dict[str, float], *, growth: float = -0.05, tracking: float = 0.10) -> list[str]:
    """Why a tuned law does not meet the requirements (empty: it does)."""
    out = []
    if after.verdict != "stable":
        out.append(f"not every member certified stable ({after.verdict})")
    g = max(m.vibration_growth for m in after.members)
    if g > growth:
        out.append(f"a member's vibration growth rate is {g:.4g} /s (> {growth:g})")
    if track["ratio"] > 1.0 + tracking:
        out.append(f"max tip error {track['tuned']:.4g} m is {100 * (track['ratio'] - 1):.1f} % above the untuned "
                   f"{track['untuned']:.4g} m (allowed {100 * tracking:g} %)")
    return out


def _move_duration(model: Any) -> float:
    traj = model.task.trajectory
    end = float(getattr(traj, "start", 0.0)) + float(getattr(traj, "duration", 0.0))
    return min(float(model.simulation.duration), end + 3.0) if end > 0 else float(model.simulation.duration)


def tracking_check(untuned: Any, tuned: Any) -> dict[str, float]:
    """Max tip error of the standard move (to 3 s after it ends) with and without the paths [m]."""
    from vdcgraph.simulation import simulate

    T = _move_duration(untuned)
    a = simulate(untuned, duration=T, ideal_sensors=True).summary["max_tip_error"]
    b = simulate(tuned, duration=T, ideal_sensors=True).summary["max_tip_error"]
    return {"duration": T, "untuned": float(a), "tuned": float(b), "ratio": float(b / a) if a > 0 else math.inf}


def impulse_check(untuned: Any, tuned: Any, duration: float | None = None) -> dict[str, Any]:
    """10x decay time of the tip's flexible deflection after a base force impulse, nominal plant [s]."""
    from vdcgraph import control
    from vdcgraph import plant as plant_mod
    from vdcgraph.analysis.plant_set import impulse_decay

    P = plant_mod.build_plant(untuned)
    name = "f_B" if "f_B" in P.input_names else P.input_names[0]
    if duration is None:
        zeta = max(float(untuned.plant.zeta), 1e-4)
        duration = min(60.0, 3.0 * math.log(10) / (zeta * P.omega[P.n_rigid]))  # 3 x the plant's own 10x time
    t, ya, ta = impulse_decay(P, control.build(untuned), duration=duration, input_name=name)
    _, yb, tb = impulse_decay(P, control.build(tuned), duration=duration, input_name=name)
    return {"input": name, "duration": duration, "untuned_t10": ta, "tuned_t10": tb,
            "speedup": ta / tb if tb > 0 else math.inf, "t": t, "untuned": ya, "tuned": yb}


def tuned_text(model: Any, damping: dict[str, Any]) -> str:
    """The robot file's text with the tuned values written over the damping paths' numbers (comments and
    layout kept), and ``name`` left as it is."""
    from vdcgraph.description.yaml_source import YMap, YScalar, YSeq, parse_yaml

    text = model.source_text
    tree, _ = parse_yaml(text, "<tuned>")
    node = tree.items["controller"].items["damping"]  # type: ignore[union-attr]
    edits = []
    for ch, paths in damping.items():
        chn = node.items[ch]
        seq = chn.items if isinstance(chn, YSeq) else [chn]
        for i, p in enumerate(paths):
            pn = seq[i]
            assert isinstance(pn, YMap)
            for k in _TUNABLE + ("mix",):
                sub = pn.items.get(k)
                if k == "mix" and isinstance(sub, YMap):
                    for src, w in p.mix.items():
                        if isinstance(sub.items.get(src), YScalar):
                            edits.append((sub.items[src], w))
                elif isinstance(sub, YScalar):
                    edits.append((sub, getattr(p, k)))
    lines = text.split("\n")
    for sc, v in sorted(edits, key=lambda e: (e[0].line, e[0].column), reverse=True):
        ln = lines[sc.line - 1]
        c = sc.column - 1
        assert ln[c : c + len(sc.raw)] == sc.raw, (ln, sc.raw)
        if isinstance(sc.value, (int, float)) and float(sc.value) == float(f"{float(v):.6g}"):
            continue  # unchanged: keep the file's spelling
        lines[sc.line - 1] = ln[:c] + f"{float(v):.6g}" + ln[c + len(sc.raw):]
    return "\n".join(lines)


def _table(res: TuneResult) -> list[str]:
    """Before/after table per member of the plant set (markdown)."""
    n = len(res.after.worst_damping)
    extra = [k for k in ("payload", "payload_inertia") if any(m.params.get(k, 0.0) for m in res.after.members)]
    head = "| # | EI_scale | rho_scale | zeta | " + "".join(f"{k} | " for k in extra) + " | ".join(
        f"mode {i + 1} untuned | mode {i + 1} tuned" for i in range(n)) + " | radius tuned | vib. growth tuned [1/s] |"
    lines = [head, "|" + " --- |" * (head.count("|") - 1)]
    for u, a in zip(res.untuned.members, res.after.members):
        p = a.params
        lines.append(f"| {a.index} | {p['EI_scale']:.4g} | {p['rho_scale']:.4g} | {p['zeta']:.3g} | "
                     + "".join(f"{p.get(k, 0.0):.4g} | " for k in extra) + " | ".join(f"{u.mode_zeta[i]:.4f} | {a.mode_zeta[i]:.4f}" for i in range(n))
                     + f" | {a.spectral_radius:.7f} | {a.vibration_growth:.4g} |")
    return lines


def write_report(res: TuneResult, model: Any, out: Any) -> None:
    """Write the tuned robot file, ``tune.json``, ``report.md`` and the pictures into ``out``."""
    import json
    from pathlib import Path

    from vdcgraph.analysis.report import png_bytes
    from vdcgraph.files import write_atomic
    from vdcgraph.viz.damping_plots import eigenvalue_figure, impulse_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(model.source_path).stem if model.source_path else model.name
    write_atomic(out / f"{stem}.yaml", tuned_text(model, res.damping))
    write_atomic(out / "impulse.png", png_bytes(impulse_figure(res.impulse, model.name)))
    write_atomic(out / "damping.png", png_bytes(eigenvalue_figure(res.untuned, res.after, model.name)))
    imp = {k: v for k, v in res.impulse.items() if k not in ("t", "untuned", "tuned")}
    data = {"robot": res.robot, "ok": res.ok, "reasons": res.reasons, "objective": res.objective,
            "evaluations": res.evaluations, "elapsed": res.elapsed, "tracking": res.tracking, "impulse": imp,
            "damping": {ch: [dataclasses.asdict(p) for p in ps] for ch, ps in res.damping.items()},
            "untuned": res.untuned.to_dict(), "before": res.before.to_dict(), "after": res.after.to_dict()}
    write_atomic(out / "tune.json", json.dumps(data, indent=1, default=float))
    md = [f"# vdcgraph tune: {model.name}", "",
          f"Verdict: **{'requirements met' if res.ok else 'NOT met: ' + '; '.join(res.reasons)}** "
          f"({res.evaluations} evaluations, {res.elapsed:.1f} s).", "",
          f"- worst-case mode-1 damping over the {len(res.after.members)} members: untuned "
          f"{res.untuned.mode_minimum(0):.4g}, file {res.before.mode_minimum(0):.4g}, tuned {res.after.mode_minimum(0):.4g}",
          f"- certificate: {sum(m.verdict == 'stable' for m in res.after.members)} of {len(res.after.members)} "
          f"members certified stable; largest vibration growth "
          f"{max(m.vibration_growth for m in res.after.members):.4g} /s",
          f"- standard move, max tip error: untuned {res.tracking['untuned']:.4g} m, tuned {res.tracking['tuned']:.4g} m "
          f"(ratio {res.tracking['ratio']:.3f})",
          f"- base impulse, tip vibration falls 10x in: untuned {imp['untuned_t10']:.4g} s, tuned "
          f"{imp['tuned_t10']:.4g} s ({imp['speedup']:.3g}x faster)", "",
          f"Tuned file: `{stem}.yaml`.", "", "![impulse](impulse.png)", "", "![damping](damping.png)", "",
          "## Per member", "", *_table(res), "", "## Worst member, tuned", "", "```", res.after.text(), "```", ""]
    write_atomic(out / "report.md", "\n".join(md))


def tune_command(args: Any) -> int:
    """``vdcgraph tune FILE [--out DIR] [--evals N] [--mode2-weight W]``."""
    from pathlib import Path

    from vdcgraph.errors import ConfigError
    from vdcgraph.files import prepare_out_dir
    from vdcgraph.graph.load import load_robot

    if args.evals < 1 or args.evals > 100_000:
        raise ConfigError(f"--evals must be between 1 and 100000 (got {args.evals})")
    if not (math.isfinite(args.mode2_weight) and args.mode2_weight >= 0):
        raise ConfigError(f"--mode2-weight must be finite and >= 0 (got {args.mode2_weight:g})")
    model = load_robot(args.robot)
    if model.controller.type != "vdc":
        raise ConfigError(f"{model.source_path}: tune needs the VDC controller (controller.type is {model.controller.type})")
    if not model.controller.damping:
        raise ConfigError(f"{model.source_path or model.name}: controller.damping is empty: give the paths to "
                          "tune (their types, channels and a starting point; docs/damping.md)")
    out = Path(args.out) if args.out else Path("runs") / model.name / "tune"
    prepare_out_dir(out, "--out")
    res = tune(model, max_evals=args.evals, mode2_weight=args.mode2_weight, progress=getattr(args, "progress", None))
    write_report(res, model, out)
    print(f"{model.name}: worst-case mode-1 damping {res.untuned.mode_minimum(0):.4g} (untuned) -> "
          f"{res.after.mode_minimum(0):.4g} over {len(res.after.members)} plants, {res.after.verdict}; "
          f"tip error x{res.tracking['ratio']:.3f}; impulse 10x time {res.impulse['untuned_t10']:.3g} s -> "
          f"{res.impulse['tuned_t10']:.3g} s")
    print(f"wrote {out}/")
    if res.reasons:
        print("requirements not met: " + "; ".join(res.reasons))
    return 0 if res.ok else 1
