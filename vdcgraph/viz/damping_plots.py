"""Pictures of ``vdcgraph tune``: the impulse responses and the closed-loop eigenvalues before / after
(matplotlib, Agg backend; imported only by the tune report)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["eigenvalue_figure", "impulse_figure"]


def impulse_figure(imp: dict[str, Any], title: str) -> Any:
    """The tip's flexible deflection after a base impulse, untuned and tuned, with their 10x times: the whole
    run, and its first stretch (four times the tuned law's 10x time) where the tuned response lives."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": [3, 2]})
    t = imp["t"]
    tb = imp["tuned_t10"]
    zoom = min(float(t[-1]), 4.0 * tb) if math.isfinite(tb) and tb > 0 else float(t[-1])
    for ax, end in zip(axes, (float(t[-1]), zoom)):
        k = np.searchsorted(t, end) + 1
        for key, colour in (("untuned", "tab:gray"), ("tuned", "tab:blue")):
            t10 = imp[f"{key}_t10"]
            ax.plot(t[:k], imp[key][:k] * 1e6, color=colour, lw=0.7,
                    label=f"{key}: falls 10x in {t10:.3g} s" if math.isfinite(t10) else f"{key}: not within {t[-1]:.3g} s")
            if math.isfinite(t10) and t10 <= end:
                ax.axvline(t10, color=colour, ls="--", lw=0.8)
        peak = float(np.abs(imp["tuned"]).max()) * 1e6
        for y in (peak / 10, -peak / 10):
            ax.axhline(y, color="k", lw=0.5, ls=":")
        ax.set_xlabel("t [s]")
    axes[0].set_ylabel("flexible tip deflection [um]")
    axes[0].set_title(f"{title}: 1 N impulse of {imp['input']} (speed-up {imp['speedup']:.3g}x)", fontsize=10)
    axes[1].set_title(f"the first {zoom:.3g} s (dotted: a tenth of the tuned peak)", fontsize=10)
    axes[0].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return fig


def eigenvalue_figure(before: Any, after: Any, title: str) -> Any:
    """Worst-case mode damping per member of the plant set, untuned against tuned."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(after.worst_damping)
    fig, axes = plt.subplots(1, n, figsize=(4 * n, 3.4), squeeze=False)
    for i, ax in enumerate(axes[0]):
        for rep, label, colour in ((before, "untuned", "tab:gray"), (after, "tuned", "tab:blue")):
            ax.scatter([m.mode_hz[i] for m in rep.members], [m.mode_zeta[i] for m in rep.members], s=12,
                       color=colour, label=label)
        ax.set_yscale("log")
        ax.set_xlabel(f"mode {i + 1}: the member's open-loop frequency [Hz]")
        ax.set_ylabel("min zeta in the band")
        ax.axhline(0.05, color="k", lw=0.6, ls=":")
        ax.legend()
    axes[0][0].set_title(f"{title}: damping metric per member", fontsize=10)
    return fig
