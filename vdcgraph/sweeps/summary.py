"""What a finished sweep says, in words and small tables (no plotting here: see :mod:`.report`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vdcgraph.description.schema import fmt
from vdcgraph.sweeps.spec import SweepSpec

__all__ = ["StableRange", "stable_ranges", "summary_lines", "worst_points"]


@dataclass(frozen=True)
class StableRange:
    """A run of consecutive grid values certified stable along a one-parameter grid.

    ``below`` / ``above`` are the nearest grid values outside it (None at the grid's ends): the true
    boundary lies between ``low`` and ``below`` (and between ``high`` and ``above``).
    """

    robot: str
    parameter: str
    low: float
    high: float
    below: float | None
    above: float | None
    count: int

    def text(self) -> str:
        lo = f"{fmt(_round(self.low))}" + (f" (unstable at {fmt(_round(self.below))})" if self.below is not None
                                           else " (grid start)")
        hi = f"{fmt(_round(self.high))}" + (f" (unstable at {fmt(_round(self.above))})" if self.above is not None
                                            else " (grid end)")
        return f"{self.robot}: stable for {self.parameter} from {lo} to {hi}, {self.count} grid points"


def _round(x: float | None) -> float:
    if x is None or x == 0 or not math.isfinite(x):
        return x  # type: ignore[return-value]
    return float(f"{x:.4g}")


def stable_ranges(table: Any, spec: SweepSpec) -> list[StableRange]:
    """Per robot, the runs of stable verdicts along the grid's only axis (empty unless one axis, no samples)."""
    if len(spec.grid) != 1 or spec.count or "verdict" not in table.column_names:
        return []
    axis = spec.grid[0].path
    rows = table.select(["robot", axis, "verdict"]).to_pylist()
    out = []
    for r in spec.robots:
        mine = [(x[axis], x["verdict"]) for x in rows if x["robot"] == r.label]
        mine.sort(key=lambda t: t[0])
        i = 0
        while i < len(mine):
            if mine[i][1] != "stable":
                i += 1
                continue
            j = i
            while j + 1 < len(mine) and mine[j + 1][1] == "stable":
                j += 1
            out.append(StableRange(r.label, axis, mine[i][0], mine[j][0], mine[i - 1][0] if i > 0 else None,
                                   mine[j + 1][0] if j + 1 < len(mine) else None, j - i + 1))
            i = j + 1
    return out


def worst_points(table: Any, spec: SweepSpec, count: int = 10, by: str = "growth_rate") -> list[dict[str, Any]]:
    """The ``count`` points with the largest ``by`` (the least stable, for the growth rate), worst first."""
    if by not in table.column_names:
        return []
    rows = [r for r in table.to_pylist() if r.get(by) is not None]
    rows.sort(key=lambda r: (-abs(r[by]) if by.endswith("tip_error") else -r[by], r["point"]))
    return rows[:count]


def summary_lines(table: Any, spec: SweepSpec) -> list[str]:
    """A few lines: per robot, how many points are stable / failed; the stable ranges of a 1-D grid."""
    rows = table.select([c for c in ("robot", "verdict", "growth_rate", "error") if c in table.column_names]).to_pylist()
    lines = []
    for r in spec.robots:
        mine = [x for x in rows if x["robot"] == r.label]
        failed = sum(1 for x in mine if x.get("error"))
        text = f"  {r.label}: {len(mine)} points"
        if "verdict" in table.column_names:
            stable = sum(1 for x in mine if x.get("verdict") == "stable")
            text += f", {stable} certified stable"
            g = [x["growth_rate"] for x in mine if x.get("growth_rate") is not None]
            if g:
                text += f", worst growth rate {max(g):.4g} 1/s"
        if failed:
            text += f", {failed} failed"
        lines.append(text)
    lines += ["  " + s.text() for s in stable_ranges(table, spec)]
    return lines
