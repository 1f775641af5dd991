"""What a run produces, and how it is saved (``timeseries.csv`` + ``summary.json``)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["SimulationResult"]


@dataclass
class SimulationResult:
    """A finished (or diverged) run.

    Attributes
    ----------
    t : ndarray
        Sample times t_k [s].
    series : dict of str to ndarray
        One array per time-series column (the CSV columns except ``t``), same length as ``t``.
    summary : dict
        The numbers of ``summary.json``.
    snapshots : dict of str to ndarray
        Optional decimated copies of the plant state ``x`` and the controller state ``s`` with their
        step indices ``k`` (for viewers and the audit).
    """

    t: NDArray[np.float64]
    series: dict[str, NDArray[np.float64]]
    summary: dict[str, Any]
    snapshots: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    plant: Any = field(default=None, repr=False)
    controller: Any = field(default=None, repr=False)
    model: Any = field(default=None, repr=False)

    @property
    def diverged(self) -> bool:
        return bool(self.summary.get("diverged", False))

    def raise_if_diverged(self) -> SimulationResult:
        """Raise :class:`~vdcgraph.errors.DivergenceError` if the run blew up; else return the result.

        ``simulate`` itself keeps what a diverged run computed and sets ``summary["diverged"]``; this is for
        scripts that want an exception instead: ``r = vdcgraph.simulate(model).raise_if_diverged()``.
        """
        if self.diverged:
            from vdcgraph.errors import DivergenceError

            raise DivergenceError(float(self.summary["diverged_at"]), str(self.summary.get("diverged_reason") or ""))
        return self

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.t if name == "t" else self.series[name]

    def save(self, out_dir: str | os.PathLike[str]) -> Path:
        """Write ``timeseries.csv``, ``summary.json`` and ``robot.yaml`` into ``out_dir`` (created if needed).

        Files are written to a temporary name and renamed, so a reader never sees half a file.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        names = ["t", *self.series]
        data = np.column_stack([self.t, *self.series.values()]) if self.t.size else np.zeros((0, len(names)))
        tmp = out / "timeseries.csv.tmp"
        np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")
        tmp.replace(out / "timeseries.csv")
        if self.model is not None and getattr(self.model, "source_text", None):
            # The exact description that produced the run, so the run can be re-derived and audited.
            (out / "robot.yaml").write_text(self.model.source_text)
        tmp = out / "summary.json.tmp"
        tmp.write_text(json.dumps(self.summary, indent=2, sort_keys=False) + "\n")
        tmp.replace(out / "summary.json")
        return out
