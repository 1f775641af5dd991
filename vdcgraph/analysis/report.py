"""Writing an audit: ``audit.json`` (every check, number, verdict and cause), on request
``audit_series.npz`` (the time series behind them: port flows, their integrals, nu, budgets, compressed
columns), ``report.md`` and a self-contained ``report.html`` (what each value means, what the verdicts
mean, the causes and their remedies, the checks and figures worst first, as base64 PNG). Matplotlib is
imported here only, with the Agg backend."""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from vdcgraph.files import atomic_open, prepare_out_dir, write_atomic

__all__ = ["MEANING", "STYLE", "VERDICTS", "png_bytes", "write_report"]

_BADGE = {"pass": "#2e7d32", "warn": "#ef6c00", "fail": "#c62828"}

STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:1em auto}table{border-collapse:collapse}"
         "td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px;vertical-align:top}")
"""The CSS of the self-contained HTML reports (the audit's, the sweeps')."""


def png_bytes(fig: Any, dpi: int = 90) -> bytes:
    """A matplotlib figure as PNG bytes (laid out tightly); the figure is closed."""
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def _figures(report: Any) -> list[tuple[str, str, str]]:
    """(item, title, base64 PNG) per report item."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    s = report.series
    t = s.get("t")
    if t is None or t.size == 0:
        return []
    out = []

    def png(fig: Any) -> str:
        return base64.b64encode(png_bytes(fig)).decode()

    layout = report.meta.get("layout")
    return _graph_figures(s, t, layout, png, plt) if layout else out


def _cut_figure(s: dict[str, Any], t: Any, cut: str, up: str, down: str, png: Any, plt: Any) -> tuple[str, str, str]:
    """The virtual power at a cut seen from both sides, and its integral."""
    fig, ax = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    ax[0].plot(t, s[f"p.{up}"], lw=0.8, label=f"p at {up} (upstream view)")
    ax[0].plot(t, s[f"p.{down}"], lw=0.8, ls="--", label=f"p at {down} (downstream view)")
    ax[0].set_ylabel("p [W]")
    ax[0].legend(fontsize=7)
    ax[1].plot(t, s[f"W.{up}"], lw=0.8, label=f"int p, {up}")
    ax[1].plot(t, s[f"W.{down}"], lw=0.8, ls="--", label=f"int p, {down}")
    ax[1].set_ylabel("energy [J]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=7)
    return (f"cut.{cut}", f"cut {cut}: virtual power on both sides", png(fig))


def _graph_figures(s: dict[str, Any], t: Any, layout: dict[str, Any], png: Any, plt: Any) -> list[tuple[str, str, str]]:
    """Figures of a graph audit: per cut, per joint, per budget, and the outer ports."""
    out = []
    for cut, up, down in layout["cuts"]:
        out.append(_cut_figure(s, t, cut, up, down, png, plt))
    for j in layout["joints"]:
        fig, ax = plt.subplots(1, 1, figsize=(8, 2.8))
        ax.plot(t, s[f"p.joint.{j}"], lw=0.8, label="p_B2 - p_T1")
        ax.plot(t, s[f"p.joint.{j}.law"], lw=0.8, ls="--", label="-k_q e_q (qd_r - qd)")
        ax.set_ylabel("[W]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
        out.append((f"joint.{j}", f"joint {j}: the law's term across the joint", png(fig)))
    for b in layout["budgets"]:
        fig, ax = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
        ax[0].plot(t, s[f"nu.{b}"], lw=0.8, label="nu")
        ax[0].set_ylabel("nu [J]")
        ax[0].legend(fontsize=7)
        ax[1].plot(t, s[f"nu.{b}"] - s[f"nu.{b}"][0], lw=0.8, label="nu(t) - nu(0)")
        ax[1].plot(t, s[f"budget.{b}.rhs"], lw=0.8, ls="--", label="int (-s + p_B - sum p_T)")
        ax[1].plot(t, s[f"W.{b}.damping"], lw=0.8, ls=":", label="int -s")
        ax[1].set_ylabel("[J]")
        ax[1].legend(fontsize=7)
        ax[2].plot(t, s[f"budget.{b}.residual"], lw=0.8, label="budget residual")
        for k in ("interior", "truncation"):
            if f"budget.{b}.{k}" in s:
                ax[2].plot(t, s[f"budget.{b}.{k}"], lw=0.8, ls="--", label=f"explained: {k}")
        ax[2].set_ylabel("[J]")
        ax[2].set_xlabel("t [s]")
        ax[2].legend(fontsize=7)
        out.append((f"budget.{b}", f"{b}: nu and its budget", png(fig)))
    fig, ax = plt.subplots(1, 1, figsize=(8, 2.8))
    for o in layout["outer"]:
        ax.plot(t, s[f"W.{o}"], lw=0.8, label=f"int p, {o}")
    ax.plot(t, s["nu.total"] - s["nu.total"][0], lw=0.8, ls="--", label="sum nu - its start")
    ax.set_ylabel("[J]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7)
    out.append(("outer", "outer-port flows and sum of nu", png(fig)))
    return out


_SEVERITY = {"fail": 0, "warn": 1, "pass": 2}

#: What the value of each kind of check is (the number the tolerances apply to).
MEANING: dict[str, str] = {
    "cut": "both sides of a cut: the larger of the required-wrench mismatch (relative to the larger required or "
           "actual wrench, per component) and the largest gap between the two sides' integrated virtual power "
           "(relative to the power scale of the subsystems on either side). Across a joint: the law's identity "
           "p_B2 - p_T1 = -k_q e_q (qd_r - qd), its largest error relative to the joint's flows.",
    "budget": "per subsystem: the largest |nu(t) - nu(0) - int(-s + p_B - sum p_T)| relative to the subsystem's "
              "power scale (the gross flows through its ports plus the swing of nu).",
    "outer": "an outer port (actuated base, end effector, free tip): the net energy it puts into the nu's over the "
             "run divided by its gross flow (<= 0: dissipative).",
    "joint": "a joint's damper: the net energy the law's term puts into the nu's divided by its gross flow.",
    "path": "a damping path (controller.damping): the energy its output d puts into the nu's at its port, "
            "-int (V_r - V) . d dt, divided by its gross flow; reported with its sign, not judged (an active term "
            "outside the passivity argument: stability with the paths rests on the certificate).",
    "global": "sum of nu: its largest rise above nu(0) beyond what the budget and cut residuals allow, relative to "
              "the run's power scale.",
}

VERDICTS = {"pass": "within the pass tolerance (or flows below the run's noise floor: round-off)",
            "warn": "beyond the pass tolerance, with a named cause that the audit can show (see the causes): the "
                    "argument holds up to that known effect",
            "fail": "beyond the warn tolerance, or a law that is not applied as written (wrong sign or gain), or a "
                    "residual the audit cannot attribute (cause: unexplained, to be investigated)"}


def _ordered(report: Any) -> list[Any]:
    """The checks, worst first (fail, warn, pass; within a verdict the largest value first)."""
    return sorted(report.checks, key=lambda c: (_SEVERITY[c.verdict], -abs(c.value) if c.value == c.value else 0.0))


def _rows(report: Any) -> list[tuple[str, str, str, str, str, str, str]]:
    out = []
    for c in _ordered(report):
        scale = c.details.get("scale_J")
        out.append((c.id, c.kind, c.verdict, f"{c.value:.3g}", "" if scale is None else f"{scale:.3g} J",
                    c.cause or "", c.reason))
    return out


def _figure_of(check: Any) -> str:
    """The report item (figure) that shows a check."""
    if check.id.startswith("joint."):
        return "joint." + check.item
    if check.kind == "cut" and "->" in check.item and check.item.count("->") == 2:
        return "joint." + check.item.split("->")[1]
    if check.kind in ("outer", "global"):
        return "outer"
    return check.id


def _write_series(series: dict[str, Any], path: Path) -> None:
    """The audit's time series (port flows p.*, their integrals W.*, nu.*, budgets), one compressed column
    each (``numpy.load(path)["p.base.T"]``); ``t`` [s] is the time of every sample."""
    cols = {k: np.asarray(v) for k, v in series.items() if np.ndim(v) == 1}
    n = len(cols.get("t", ()))
    cols = {k: v for k, v in cols.items() if v.size == n}
    if not n:
        return
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **cols)


def write_report(report: Any, out: Path, series: bool = False) -> Path:
    """Write audit.json, report.md and report.html (and with ``series`` audit_series.npz) into ``out``,
    each atomically."""
    out = prepare_out_dir(out, "output folder")
    data = report.to_dict()
    write_atomic(out / "audit.json", json.dumps(data, indent=2) + "\n")
    if series:
        _write_series(report.series, out / "audit_series.npz")
    meta = report.meta
    head = (f"robot {report.robot}; propagation {meta.get('propagation')}"
            + (f", K = {meta['series_order']}" if "series_order" in meta else f", N = {meta.get('sections')}")
            + f"; plant zeta {meta.get('plant_zeta')}, modes {meta.get('plant_modes')}; "
              f"{meta.get('duration', 0):.4g} s at dT = {meta.get('dt')} s")
    if meta.get("scope"):  # a partial audit (large motion) says what it is and what it leaves out
        head += f". Scope: {meta['scope']}. Not audited: {meta.get('not_audited', '')}"
    causes = data.get("causes", {})
    md = [f"# Power-flow audit: {report.robot}: **{report.verdict}**", "", head, "",
          "Checks, worst first. value: the number the tolerances apply to (see below); scale: the gross flow "
          "or energy it is relative to.", "",
          "| check | kind | verdict | value | scale | cause | reason |", "|---|---|---|---|---|---|---|"]
    md += [f"| {a} | {b} | {c} | {d} | {e} | {f_} | {g} |" for a, b, c, d, e, f_, g in _rows(report)]
    md += ["", "## What the values mean", ""] + [f"- **{k}**: {v}" for k, v in MEANING.items()]
    md += ["", "## Verdicts", ""] + [f"- **{k}**: {v}" for k, v in VERDICTS.items()]
    md += ["", "## Causes (a warn or fail names one, with its remedy)", ""] + [f"- **{k}**: {v}" for k, v in causes.items()]
    md += ["", "Tolerances (pass / warn, relative): " + ", ".join(
        f"{k} {v['pass']:g} / {v['warn']:g}" for k, v in data["tolerances"].items())
        + f"; noise floor {data.get('noise_floor', 0):g} of the run's power scale.", ""]
    md += ["Figures: see report.html.", ""]
    write_atomic(out / "report.md", "\n".join(md))
    figs = _figures(report)
    rank: dict[str, tuple[int, float]] = {}
    for c in report.checks:  # a figure ranks as the worst check it shows
        key = (_SEVERITY[c.verdict], -abs(c.value) if c.value == c.value else 0.0)
        item = _figure_of(c)
        rank[item] = min(rank.get(item, (3, 0.0)), key)
    figs.sort(key=lambda f_: rank.get(f_[0], (3, 0.0)))
    esc = html.escape
    rows = "".join(
        f"<tr><td>{esc(a)}</td><td>{esc(b)}</td><td style='color:#fff;background:{_BADGE[c]}'>{c}</td>"
        f"<td>{esc(d)}</td><td>{esc(e)}</td><td>{esc(f_)}</td><td>{esc(g)}</td></tr>"
        for a, b, c, d, e, f_, g in _rows(report))
    body = "".join(f"<h2>{esc(title)}</h2><img alt='{esc(item)}' src='data:image/png;base64,{b64}'>"
                   for item, title, b64 in figs)
    dl = lambda d: "<dl>" + "".join(f"<dt><b>{esc(k)}</b></dt><dd>{esc(v)}</dd>" for k, v in d.items()) + "</dl>"  # noqa: E731
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>audit {esc(report.robot)}</title>"
            f"<style>{STYLE}</style></head><body>"
            f"<h1>Power-flow audit: {esc(report.robot)}: <span style='color:{_BADGE[report.verdict]}'>"
            f"{report.verdict}</span></h1><p>{esc(head)}</p>"
            "<p>Each check tests one piece of the VDC stability argument (every subsystem's d nu/dt = -s + p_B - "
            "sum p_T, p = (V_r - V).(F_r - F); interior cuts cancel; outer ports dissipate; sum nu does not "
            "increase). Worst first; value is the number the tolerances apply to, scale the gross flow or "
            "energy it is relative to.</p>"
            "<table><tr><th>check</th><th>kind</th><th>verdict</th><th>value</th><th>scale</th><th>cause</th>"
            f"<th>reason</th></tr>{rows}</table>"
            f"<h2>What the values mean</h2>{dl(MEANING)}<h2>Verdicts</h2>{dl(VERDICTS)}"
            f"<h2>Causes</h2><p>A warn or fail names one, with its remedy; a warn is acceptable when its cause "
            f"is one the audit can show (the remedy makes it shrink).</p>{dl(causes)}"
            f"<h2>Figures (worst first)</h2>{body}</body></html>")
    write_atomic(out / "report.html", page)
    return out
