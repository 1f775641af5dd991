"""Pictures of a sweep and a self-contained ``report.html`` (PNGs embedded as base64, as the audit's).

- two numeric grid axes: a stability map per robot, the growth rate ln(rho)/dT [1/s] as a heat map
  (blue decays, red grows) with the stable/unstable boundary (growth 0) drawn;
- one grid axis: the growth rate along it, one curve per robot, stable spans shaded;
- random samples: histograms per robot, the growth rate against each sampled parameter, and a
  worst-case table.

Matplotlib is imported here only, with the Agg backend.
"""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

import numpy as np

from vdcgraph.analysis.report import STYLE, png_bytes
from vdcgraph.description.schema import fmt
from vdcgraph.files import write_atomic
from vdcgraph.sweeps.spec import Axis, SweepSpec
from vdcgraph.sweeps.summary import stable_ranges, summary_lines, worst_points

__all__ = ["figures", "write_report"]

_VERDICT_COLOR = {"stable": "#2e7d32", "marginal": "#ef6c00", "unstable": "#c62828"}


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _numeric(axis: Axis) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.values)


def _logscale(axis: Axis) -> bool:
    v = [float(x) for x in axis.values]
    return axis.kind == "logspace" or (min(v) > 0 and max(v) / min(v) > 50)


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges halfway between grid values (in log for a log axis), for pcolormesh."""
    x = np.log10(values) if log else values.astype(float)
    if x.size == 1:
        e = np.array([x[0] - 0.5, x[0] + 0.5])
    else:
        mid = 0.5 * (x[1:] + x[:-1])
        e = np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])
    return 10**e if log else e


def _norm(g: np.ndarray) -> Any:
    from matplotlib.colors import TwoSlopeNorm

    finite = g[np.isfinite(g)]
    lo = float(finite.min()) if finite.size else -1.0
    hi = float(finite.max()) if finite.size else 1.0
    span = max(abs(lo), abs(hi), 1e-12)
    # Centre the colours on 0 (the boundary), each side over its own range: stable points decay at rates
    # much smaller than the unstable ones grow, and must still look blue.
    return TwoSlopeNorm(vmin=lo if lo < 0 else -1e-3 * span, vcenter=0.0, vmax=hi if hi > 0 else 1e-3 * span)


def stability_map(table: Any, spec: SweepSpec, robot: str, ax_x: Axis, ax_y: Axis) -> Any:
    """The heat map of the growth rate over two grid axes for one robot (others at their first value)."""
    plt = _plt()
    rows = [r for r in table.to_pylist() if r["robot"] == robot]
    others = [a for a in spec.grid if a.path not in (ax_x.path, ax_y.path)]
    rows = [r for r in rows if all(r[a.path] == a.values[0] for a in others)]
    xs, ys = np.array(ax_x.values, float), np.array(ax_y.values, float)
    G = np.full((ys.size, xs.size), np.nan)
    failed = []
    for r in rows:
        i, j = ax_y.values.index(r[ax_y.path]), ax_x.values.index(r[ax_x.path])
        g = r.get("growth_rate")
        if g is None:
            failed.append((xs[j], ys[i]))
        else:
            G[i, j] = g
    logx, logy = _logscale(ax_x), _logscale(ax_y)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    mesh = ax.pcolormesh(_edges(xs, logx), _edges(ys, logy), np.ma.masked_invalid(G), cmap="RdBu_r",
                         norm=_norm(G), shading="flat")
    norm = mesh.norm
    cbar = fig.colorbar(mesh, ax=ax, label="growth rate ln(rho)/dT [1/s]")
    # The two sides of 0 have their own scales: tick both ends and 0 so neither is misread.
    cbar.set_ticks([norm.vmin, 0.0, 0.5 * norm.vmax, norm.vmax])
    cbar.set_ticklabels([f"{norm.vmin:.2g}", "0", f"{0.5 * norm.vmax:.2g}", f"{norm.vmax:.2g}"])
    if np.nanmin(G) < 0 < np.nanmax(G) and min(G.shape) > 1:
        ax.contour(xs, ys, G, levels=[0.0], colors="k", linewidths=1.6)
        ax.plot([], [], "k-", lw=1.6, label="growth rate 0: stable | unstable")
    if failed:
        fx, fy = zip(*failed)
        ax.plot(fx, fy, "kx", ms=5, label="failed point")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(ax_x.path)
    ax.set_ylabel(ax_y.path)
    fixed = ", ".join(f"{a.path} = {fmt(a.values[0])}" for a in others)
    ax.set_title(f"{robot}: stability map" + (f" ({fixed})" if fixed else ""), fontsize=10)
    return fig


def growth_curve(table: Any, spec: SweepSpec) -> Any:
    """Growth rate along the only grid axis, one curve per robot, stable spans shaded."""
    plt = _plt()
    axis = spec.grid[0]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    rows = table.to_pylist()
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, r in enumerate(spec.robots):
        mine = sorted((x for x in rows if x["robot"] == r.label and x.get("growth_rate") is not None),
                      key=lambda x: x[axis.path])
        if not mine:
            continue
        xv = [x[axis.path] for x in mine]
        gv = [x["growth_rate"] for x in mine]
        c = colors[k % len(colors)]
        ax.plot(xv, gv, "-", color=c, lw=1.2, label=r.label)
        ax.scatter(xv, gv, s=14, zorder=3, c=[_VERDICT_COLOR.get(x["verdict"], "k") for x in mine],
                   edgecolors=c, linewidths=0.6)
    for s in stable_ranges(table, spec):
        i = [r.label for r in spec.robots].index(s.robot)
        if s.low == s.high:  # one stable grid point: a line, a span would have no width
            ax.axvline(s.low, color=colors[i % len(colors)], alpha=0.35, lw=3)
        else:
            ax.axvspan(s.low, s.high, color=colors[i % len(colors)], alpha=0.10, lw=0)
    ax.axhline(0.0, color="k", lw=0.8)
    g = np.abs([x["growth_rate"] for x in rows if x.get("growth_rate") is not None])
    g = g[np.isfinite(g) & (g > 0)]
    # Linear near 0 only below the smallest rate shown, so that slow decays do not sit on the 0 line.
    lin = 10.0 ** np.floor(np.log10(g.min())) if g.size else 1e-2
    ax.set_yscale("symlog", linthresh=float(np.clip(lin, 1e-6, 1.0)))
    signed = [x["growth_rate"] for x in rows if x.get("growth_rate") is not None and np.isfinite(x["growth_rate"])]
    if signed:
        ax.set_ylim(bottom=3 * min(min(signed), -lin))
    if _logscale(axis):
        ax.set_xscale("log")
    ax.set_xlabel(axis.path)
    ax.set_ylabel("growth rate ln(rho)/dT [1/s]")
    ax.set_title("least-stable closed-loop growth rate (dots: green stable, red unstable; shaded: stable)",
                 fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return fig


def _hist_outputs(table: Any) -> list[str]:
    cols = [c for c in ("growth_rate", "spectral_radius", "mode1_zeta", "max_tip_error", "final_tip_error")
            if c in table.column_names]
    cols += [c for c in table.column_names if c.startswith("peak_")]
    return cols


def histograms(table: Any, spec: SweepSpec) -> Any:
    """One histogram per output, the robots overlaid."""
    plt = _plt()
    cols = _hist_outputs(table)
    n = max(1, len(cols))
    ncol = min(3, n)
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.8 * nrow), squeeze=False)
    rows = table.to_pylist()
    for ax, c in zip(axes.flat, cols):
        for r in spec.robots:
            v = np.array([x[c] for x in rows if x["robot"] == r.label and x.get(c) is not None], float)
            v = v[np.isfinite(v)]
            if v.size:
                ax.hist(v, bins=min(30, max(5, v.size // 5)), alpha=0.6, label=r.label)
        if c == "growth_rate":
            ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel(c + (" [1/s]" if c == "growth_rate" else ""), fontsize=8)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useOffset=False)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(cols):]:
        ax.axis("off")
    if len(spec.robots) > 1:
        axes.flat[0].legend(fontsize=7)
    return fig


def _varying(table: Any, names: list[str]) -> list[str]:
    """The columns among ``names`` that exist and vary (a constant one says nothing against a parameter)."""
    out = []
    for c in names:
        if c not in table.column_names:
            continue
        v = np.array([x for x in table.column(c).to_pylist() if x is not None], float)
        v = v[np.isfinite(v)]
        # Beyond round-off; a radius within 1e-12 of 1 gives growth rates that differ by ~1e-7 1/s for nothing.
        tol = 1e-6 if c == "growth_rate" else 1e-6 * max(abs(v).max(), 1e-300)
        if v.size > 1 and v.max() - v.min() > tol:
            out.append(c)
    return out


_SENSITIVE = ("growth_rate", "mode1_zeta", "max_tip_error")


def sensitivity(table: Any, spec: SweepSpec) -> Any:
    """Outputs (growth rate, first mode's damping, largest tip error) against each random parameter."""
    plt = _plt()
    params = [d.path for d in spec.distributions]
    outputs = _varying(table, list(_SENSITIVE)) or ["growth_rate"]
    fig, axes = plt.subplots(len(outputs), len(params), figsize=(3.6 * len(params), 2.6 * len(outputs)),
                             squeeze=False)
    rows = table.to_pylist()
    for i, out in enumerate(outputs):
        for j, p in enumerate(params):
            ax = axes[i, j]
            for r in spec.robots:
                mine = [x for x in rows if x["robot"] == r.label and x.get(out) is not None]
                ax.scatter([x[p] for x in mine], [x[out] for x in mine], s=6, alpha=0.7, label=r.label)
            if out == "growth_rate":
                ax.axhline(0.0, color="k", lw=0.8)
            if any(d.path == p and d.kind == "log_uniform" for d in spec.distributions):
                ax.set_xscale("log")
            ax.tick_params(which="both", labelsize=7)
            if i == len(outputs) - 1:
                ax.set_xlabel(p, fontsize=8)
            if j == 0:
                ax.set_ylabel(out + (" [1/s]" if out == "growth_rate" else " [m]" if out == "max_tip_error" else ""),
                              fontsize=8)
    if len(spec.robots) > 1:
        axes[0, 0].legend(fontsize=7)
    return fig


def figures(table: Any, spec: SweepSpec) -> list[tuple[str, str, bytes]]:
    """(file name, title, PNG bytes) of every picture this sweep calls for."""
    out: list[tuple[str, str, bytes]] = []
    if "growth_rate" not in table.column_names:
        return out
    numeric = [a for a in spec.grid if _numeric(a) and len(a.values) > 1]
    if len(numeric) >= 2:
        for r in spec.robots:
            fig = stability_map(table, spec, r.label, numeric[0], numeric[1])
            out.append((f"stability_map_{r.label}.png", f"{r.label}: stability map", png_bytes(fig, dpi=100)))
    elif len(spec.grid) == 1 and numeric and not spec.count:
        out.append(("growth_rate.png", f"growth rate along {numeric[0].path}",
                    png_bytes(growth_curve(table, spec), dpi=100)))
    if spec.count:
        out.append(("histograms.png", f"distributions over {spec.count} random samples",
                    png_bytes(histograms(table, spec))))
        if spec.distributions:
            out.append(("sensitivity.png", "outputs against each random parameter",
                        png_bytes(sensitivity(table, spec))))
    return out


def _table_html(rows: list[dict[str, Any]], cols: list[str]) -> str:
    esc = html.escape

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.5g}"
        return esc("" if v is None else str(v))

    head = "".join(f"<th>{esc(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(f"<td>{cell(r.get(c))}</td>" for c in cols) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def write_report(table: Any, spec: SweepSpec, out: str | Path) -> Path:
    """Write ``report.html`` and the pictures (PNG) into ``out``; returns the path of the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    esc = html.escape
    figs = figures(table, spec)
    for name, _, data in figs:
        write_atomic(out / name, data)
    n = table.num_rows
    errors = [r for r in table.to_pylist() if r.get("error")]
    wall = [w for w in table.column("wall_time").to_pylist() if w is not None]
    parts = [f"<h1>Sweep {esc(spec.name)}</h1>",
             f"<p>{esc(spec.description)}</p>" if spec.description else "",
             f"<p>{esc(spec.file)}: {n} points, {len(errors)} failed; computed in {sum(wall):.1f} s of worker "
             f"time. Varied: {esc(', '.join(spec.parameters) or 'nothing')}; computed: "
             f"{esc(', '.join(spec.compute))}.</p>",
             "<pre>" + esc("\n".join(summary_lines(table, spec))) + "</pre>"]
    for _, title, data in figs:
        parts.append(f"<h2>{esc(title)}</h2><img alt='{esc(title)}' "
                     f"src='data:image/png;base64,{base64.b64encode(data).decode()}'>")
    if spec.count or len(spec.grid) != 1:
        cols = ["point", "robot", *spec.parameters, "verdict", "growth_rate", "spectral_radius",
                "least_stable_where", "least_stable_hz", "mode1_zeta"]
        cols += [c for c in ("max_tip_error", "audit_verdict") if c in table.column_names]
        for by, what in (("growth_rate", "largest growth rate"), ("max_tip_error", "largest tip error")):
            worst = worst_points(table, spec, by=by) if by in _varying(table, [by]) else []
            if worst:
                parts.append(f"<h2>worst cases: {what}</h2>" + _table_html(worst, [c for c in cols
                                                                                  if c in table.column_names]))
    if errors:
        parts.append(f"<h2>failed points ({len(errors)}; the first 50)</h2>"
                     + _table_html(errors[:50], ["point", "robot", *spec.parameters, "error"]))
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>sweep {esc(spec.name)}</title>"
            f"<style>{STYLE}</style></head><body>{''.join(parts)}</body></html>")
    path = out / "report.html"
    write_atomic(path, page)
    return path
