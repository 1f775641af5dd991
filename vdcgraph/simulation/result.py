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
        """Write ``timeseries.csv``, ``robot.yaml`` and ``summary.json`` into ``out_dir`` (created if needed).

        Each file is written to a uniquely named temporary file and renamed
        (:func:`vdcgraph.files.write_atomic`), so a reader never sees half a file and two runs saving to
        one folder never collide. ``summary.json`` comes last: its presence means the run is complete.

        Raises
        ------
        ConfigError
            When ``out_dir`` cannot be created or written (see :func:`vdcgraph.files.prepare_out_dir`).
        """
        from vdcgraph.files import atomic_open, prepare_out_dir, write_atomic
        from vdcgraph.simulation.csv_format import iter_csv

        out = prepare_out_dir(out_dir, "output folder")
        names = ["t", *self.series]
        data = np.column_stack([self.t, *self.series.values()]) if self.t.size else np.zeros((0, len(names)))
        # the text of np.savetxt(fmt="%.12g", delimiter=","), formatted vectorized (csv_format)
        with atomic_open(out / "timeseries.csv", "wb") as fh:
            fh.writelines(iter_csv(data, ",".join(names)))
        if self.model is not None and getattr(self.model, "source_text", None):
            # The exact description that produced the run, so the run can be re-derived and audited.
            write_atomic(out / "robot.yaml", self.model.source_text)
        write_atomic(out / "summary.json", json.dumps(self.summary, indent=2, sort_keys=False) + "\n")
        return out
