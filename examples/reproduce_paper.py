"""Reproduce the seed paper's simulation figures (Figs. 2-7) and print their summary numbers.

Figures 2-7 of the paper show, for System I and System II, the tip position tracking (here y(l) against
y_d(l), with the error below), the tip angle, and the base force and moment during a rest-to-rest move,
with Table 1's gains. We run the bundled ``robots/paper_system1.yaml`` and
``robots/paper_system2.yaml`` (the paper's truncated, undamped plant; N = 100; dT = 1 ms) and draw the
same quantities, with the rigid-body inertia force and moment drawn for comparison.

Usage::

    python examples/reproduce_paper.py [OUT_DIR]        # default OUT_DIR: runs/paper_figures
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

import vdcgraph
from vdcgraph.control.trajectory import trajectory_jet

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
SYSTEMS = {"System I": "paper_system1.yaml", "System II": "paper_system2.yaml"}


def run_paper() -> dict[str, Any]:
    """Simulate both paper systems for their files' durations; returns results by system name."""
    return {label: vdcgraph.simulate(vdcgraph.load_robot(ROBOTS / f)) for label, f in SYSTEMS.items()}


def rigid_body_commands(result: Any) -> tuple[np.ndarray, np.ndarray]:
    """Base force and moment that move the link as a rigid body along the desired tip trajectory [N, N m]."""
    link = result.model.of_type("flexible_link")[0].params
    a = trajectory_jet(result.model.task.trajectory, result.t, 2)[2]
    f = link.rho * link.length * a
    return f, f * link.length / 2


def summary_rows(results: dict[str, Any]) -> list[dict[str, float | str]]:
    """The numbers of each run: tip error (max, at the end), tip angle, peak commands."""
    rows = []
    for label, r in results.items():
        f_rigid, m_rigid = rigid_body_commands(r)
        rows.append({
            "system": label,
            "max_tip_error": r.summary["max_tip_error"],
            "end_time": float(r.t[-1]),
            "final_tip_error": abs(r.summary["final_tip_error"]),
            "max_tip_angle": r.summary["max_tip_angle"],
            "final_tip_angle": float(abs(r["ypl"][-1])),
            "peak_f_B": r.summary["peak_f_B"],
            "peak_f_rigid": float(np.abs(f_rigid).max()),
            "peak_m_B": r.summary["peak_m_B"],
            "peak_m_rigid": float(np.abs(m_rigid).max()),
        })
    return rows


def table(rows: list[dict[str, float | str]]) -> str:
    keys = [k for k in rows[0] if k != "system"]
    lines = [f"{'':18s}" + "".join(f"{r['system']:>14s}" for r in rows)]
    for k in keys:
        lines.append(f"{k:18s}" + "".join(f"{float(r[k]):14.4g}" for r in rows))
    return "\n".join(lines)


def plot(results: dict[str, Any], out_dir: Path) -> list[Path]:
    """Draw Figs. 2-7 equivalents as PNG files; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    fig_no = 2
    for label, r in results.items():
        f_rigid, m_rigid = rigid_body_commands(r)
        panels = [
            ("tip position y(l) against y_d(l) [m], and the error y_d(l) - y(l) [m]",
             [(r["y_d"], "desired y_d(l)"), (r["yl"], "actual y(l)"), (r["tip_error"], "error")]),
            ("tip angle y'(l) [rad]", [(r["ypl"], "VDC")]),
            ("base force f_B [N] and moment m_B [N m]",
             [(r["f_B"], "f_B"), (f_rigid, "rigid-body force"), (r["m_B"], "m_B"), (m_rigid, "rigid-body moment")]),
        ]
        for title, curves in panels:
            tracking = curves[-1][1] == "error"
            if tracking:  # Figs. 2 and 5: the tip follows y_d (top), and the error at its own scale (bottom)
                fig, (ax, ax_e) = plt.subplots(2, 1, figsize=(6.4, 4.4), sharex=True)
                ax_e.plot(r.t, curves[-1][0], lw=1.0, color="C3", label="y_d(l) - y(l)")
                ax_e.set_ylabel("error [m]", fontsize=8)
                ax_e.grid(alpha=0.3)
                ax_e.set_xlabel("t [s]")
                curves = curves[:-1]
            else:
                fig, ax = plt.subplots(figsize=(6.4, 3.2))
                ax.set_xlabel("t [s]")
            for y, name in curves:
                ax.plot(r.t, y, lw=1.0, ls="--" if "rigid" in name or "desired" in name else "-", label=name)
            ax.set_title(f"Fig. {fig_no} equivalent - {label}: {title}", fontsize=9)
            ax.grid(alpha=0.3)
            if len(curves) > 1:
                ax.legend(fontsize=7)
            fig.tight_layout()
            path = out_dir / f"fig{fig_no}_{label.replace(' ', '_').lower()}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            paths.append(path)
            fig_no += 1
    return paths


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path("runs/paper_figures")
    results = run_paper()
    for p in plot(results, out):
        print(f"wrote {p}")
    print(table(summary_rows(results)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
