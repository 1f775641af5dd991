"""What a run produces, and how it is saved (``timeseries.csv`` + ``summary.json``)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["COLUMNS", "SUMMARY_UNITS", "TIMESERIES_FORMATS", "SimulationResult", "column_dictionary", "column_info",
           "summary_unit"]

TIMESERIES_FORMATS = ("csv", "npz")
"""How :meth:`SimulationResult.save` writes the time series: ``timeseries.csv`` or ``timeseries.npz``."""

# The meaning and unit of every time-series column, by its last part (``link2.yl`` is ``yl`` of ``link2``).
# docs/outputs.md lists the same table; ``save`` writes the rows of a run next to its timeseries.csv.
COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("time of the control step", "s"),
    # the large-motion chain law (vdcgraph/control/large_chain.py), in the desired (reference) frames
    "tip_Z": ("tip's measured lateral position Z(l) in the last link's reference frame (large-motion chain law)", "m"),
    "tip_Zp": ("tip's measured angle Z'(l) to the last link's reference frame (large-motion chain law)", "rad"),
    "theta_r": ("hub's required angle: desired plus the required field's base slope (large-motion chain law)", "rad"),
    "omega_r": ("hub's required angular velocity (large-motion chain law)", "rad/s"),
    # per inner cut of the chain law (cut<i>.A: link i's tip side, cut<i>.B: link i+1's base side), in that
    # side's reference frame; V relative to the reference motion (docs/theory.md section 6b)
    "V_r_x": ("cut side's required axial velocity", "m/s"),
    "V_r_y": ("cut side's required lateral velocity", "m/s"),
    "V_r_w": ("cut side's required angular velocity relative to its frame", "rad/s"),
    "V_x": ("cut side's measured axial velocity", "m/s"),
    "V_y": ("cut side's measured lateral velocity", "m/s"),
    "V_w": ("cut side's measured angular velocity relative to its frame", "rad/s"),
    "F_r_x": ("cut side's required axial force N", "N"),
    "F_r_y": ("cut side's required shear force f", "N"),
    "F_r_w": ("cut side's required bending moment m", "N m"),
    "U": ("angle between the cut's two reference frames (the joint's desired angle)", "rad"),
    # measured by the plant (a link's in its local frame; with large_motion its body frame)
    "y0": ("lateral displacement y(0) at the link's base end", "m"),
    "yp0": ("slope y'(0) at the link's base end", "rad"),
    "yl": ("lateral displacement y(l) at the link's tip end", "m"),
    "ypl": ("slope y'(l) at the link's tip end", "rad"),
    "q": ("joint angle: global slope of its T side minus its B side", "rad"),
    "qd": ("joint angular velocity (large_motion)", "rad/s"),
    "w": ("rigid body's lateral displacement at its port B", "m"),
    "theta": ("rigid body's rotation", "rad"),
    "x": ("position along the global x (large_motion)", "m"),
    "y": ("position along the global y (large_motion)", "m"),
    "phi": ("base frame's angle (large_motion)", "rad"),
    "angle": ("end effector's tip angle in the plane (large_motion)", "rad"),
    "vx": ("velocity along the global x (large_motion)", "m/s"),
    "vy": ("velocity along the global y (large_motion)", "m/s"),
    "omega": ("angular velocity (large_motion)", "rad/s"),
    # the task
    "y_d": ("desired tip position y_d(l, t) (large_motion: arc length l theta_d)", "m"),
    "tip_x_d": ("desired tip position along the global x (large_motion)", "m"),
    "tip_y_d": ("desired tip position along the global y (large_motion)", "m"),
    "tip_error": ("tip error y_d - y(l) (large_motion: distance from the desired tip in the plane)", "m"),
    # the VDC controller: required variables at the base (B) and the tip (l), eqs. (40)-(52)
    "y_r0": ("required base displacement y_r(0)", "m"),
    "yp_r0": ("required base slope y_r'(0)", "rad"),
    "yd_r0": ("required base velocity v_r(0)", "m/s"),
    "ydp_r0": ("required base angular velocity w_r(0)", "rad/s"),
    "yd_rl": ("required tip velocity v_r(l), eq. (47)", "m/s"),
    "ydp_rl": ("required tip angular velocity w_r(l), eq. (48)", "rad/s"),
    "f_Br": ("required base force f_Br", "N"),
    "m_Br": ("required base moment m_Br", "N m"),
    "f_B": ("applied base force f_B (the command)", "N"),
    "m_B": ("applied base moment m_B (the command; a pivot's motor torque)", "N m"),
    "f_Tr": ("required tip force f_Tr, eq. (49)", "N"),
    "m_Tr": ("required tip moment m_Tr, eq. (50)", "N m"),
    "int_ef": ("integral of the tip velocity error e_f, eq. (49)", "m"),
    "int_em": ("integral of the tip angular velocity error e_m, eq. (50)", "rad"),
    "q_r": ("required joint angle q_r", "rad"),
    "qd_r": ("required joint angular velocity", "rad/s"),
    "tau_r": ("required joint torque tau_r", "N m"),
    "tau": ("applied joint torque tau = tau_r + k_q (qd_r - qd) (the command)", "N m"),
    "f": ("applied force of an actuated rigid body at B", "N"),
    "m": ("applied moment of an actuated rigid body at B", "N m"),
}

SUMMARY_UNITS: dict[str, str] = {
    "max_tip_error": "m", "final_tip_error": "m", "max_tip_angle": "rad",
    "dt": "s", "duration": "s", "diverged_at": "s", "wall_time": "s",
}


def column_info(name: str) -> tuple[str, str]:
    """``(meaning, unit)`` of a time-series column (``("", "")`` for a name nobody defined).

    Examples
    --------
    >>> column_info("link2.yl")
    ("link2: lateral displacement y(l) at the link's tip end", 'm')
    >>> column_info("f_B")[1]
    'N'
    """
    owner, _, last = name.rpartition(".")
    if last not in COLUMNS:
        return "", ""
    meaning, unit = COLUMNS[last]
    return (f"{owner}: {meaning}" if owner else meaning), unit


def column_dictionary(names: list[str]) -> list[tuple[str, str, str]]:
    """``(name, meaning, unit)`` for each column, ``t`` first (the rows of ``columns.csv``)."""
    return [(n, *column_info(n)) for n in ["t", *(n for n in names if n != "t")]]


def summary_unit(key: str) -> str:
    """Unit of a ``summary.json`` number (``peak_f_B`` is in the unit of ``f_B``); ``""`` if it has none."""
    if key in SUMMARY_UNITS:
        return SUMMARY_UNITS[key]
    if key.startswith("max_") and key.endswith("_travel"):  # an end effector's excursion (large motion)
        return "m"
    for prefix in ("peak_", "command_noise_rms_"):
        if key.startswith(prefix):
            return column_info(key[len(prefix):])[1]
    return ""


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

    def columns(self) -> list[tuple[str, str, str]]:
        """``(name, meaning, unit)`` of every column of ``timeseries.csv`` (``columns.csv``; docs/outputs.md)."""
        return column_dictionary(list(self.series))

    def to_pandas(self) -> Any:
        """The time series as a ``pandas.DataFrame`` indexed by ``t`` [s] (pandas is optional).

        The units are in ``df.attrs["units"]`` and the meanings in ``df.attrs["meanings"]``.

        Raises
        ------
        ImportError
            When pandas is not installed (``pip install pandas``).

        Examples
        --------
        >>> import vdcgraph
        >>> r = vdcgraph.simulate(vdcgraph.load_robot("paper_system1"), duration=0.01)
        >>> df = r.to_pandas()                       # doctest: +SKIP
        >>> df.attrs["units"]["tip_error"]           # doctest: +SKIP
        'm'
        """
        try:
            import pandas as pd
        except ImportError as exc:
            raise ImportError("SimulationResult.to_pandas() needs pandas, which vdcgraph does not install: "
                              "pip install pandas (or use result.t and result.series, plain numpy arrays)"
                              ) from exc
        df = pd.DataFrame(dict(self.series), index=pd.Index(self.t, name="t"))
        rows = self.columns()
        df.attrs["units"] = {n: u for n, _, u in rows}
        df.attrs["meanings"] = {n: m for n, m, _ in rows}
        return df

    def save(self, out_dir: str | os.PathLike[str], format: str = "csv") -> Path:
        """Write ``timeseries.csv``, ``columns.csv`` (name, meaning, unit of each column), ``robot.yaml`` and
        ``summary.json`` into ``out_dir`` (created if needed).

        ``format="npz"`` writes ``timeseries.npz`` instead of ``timeseries.csv``: the same columns, one array
        each under its name (``np.load(path)["tip_error"]``), as the exact doubles (the CSV keeps 12
        significant digits). For long runs: 60 s of system1_robust is 21 MB of CSV formatted in ~0.3 s, or
        10 MB of npz written in ~0.02 s.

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

        if format not in TIMESERIES_FORMATS:
            raise ValueError(f"format must be one of {', '.join(TIMESERIES_FORMATS)} (got {format!r})")
        out = prepare_out_dir(out_dir, "output folder")
        names = ["t", *self.series]
        if format == "npz":
            with atomic_open(out / "timeseries.npz", "wb") as fh:
                np.savez(fh, t=self.t, **self.series)  # type: ignore[arg-type]
        else:
            data = np.column_stack([self.t, *self.series.values()]) if self.t.size else np.zeros((0, len(names)))
            # the text of np.savetxt(fmt="%.12g", delimiter=","), formatted vectorized (csv_format)
            with atomic_open(out / "timeseries.csv", "wb") as fh:
                fh.writelines(iter_csv(data, ",".join(names)))
        with atomic_open(out / "columns.csv", "w", encoding="utf-8", newline="") as fh:
            import csv

            writer = csv.writer(fh)
            writer.writerow(["name", "meaning", "unit"])
            writer.writerows(self.columns())
        if self.model is not None and getattr(self.model, "source_text", None):
            # The exact description that produced the run, so the run can be re-derived and audited.
            write_atomic(out / "robot.yaml", self.model.source_text)
        write_atomic(out / "summary.json", json.dumps(self.summary, indent=2, sort_keys=False) + "\n")
        return out
