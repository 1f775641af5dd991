"""The sections of a robot file besides the graph: task, controller, plant, sensors, simulation.

Each section is a frozen dataclass whose fields declare their own spec (:func:`~.schema.param`); the
specs below are derived from them. Trajectories, base dampers and open-loop signals are small frozen
dataclasses with a ``type`` field, chosen in YAML by ``type:``. Every field has a default, so each section
may be omitted; ``docs/format.md`` lists them.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Union

from vdcgraph.description.damping import DAMPING, PLANT_SET, check_damping
from vdcgraph.description.limits import (
    MAX_DISTURBANCES,
    MAX_ELEMENTS,
    MAX_FILTER_ORDER,
    MAX_SERIES_ORDER,
    MAX_SUBSTEPS,
)
from vdcgraph.description.schema import (
    INVALID,
    MAX_MAGNITUDE,
    Context,
    Integer,
    Kind,
    MappingOf,
    Number,
    OneOf,
    Spec,
    Tagged,
    Text,
    did_you_mean,
    fmt,
    join_path,
    param,
)
from vdcgraph.description.yaml_source import YMap, YNode, YSeq

__all__ = [
    "SECTION_SPECS",
    "STEP_REFUSAL",
    "BackwardDifferenceDamper",
    "BaseDamper",
    "BodyInputs",
    "ConstantSignal",
    "Disturbance",
    "RampSignal",
    "ControllerConfig",
    "CsvSignal",
    "FilteredDamper",
    "Hold",
    "Lowpass",
    "NoiseConfig",
    "LARGE_MOTION_INTEGRATORS",
    "PLANT_MODELS",
    "OpenLoopControllerConfig",
    "PlantConfig",
    "RestToRest",
    "SensorConfig",
    "Signal",
    "SimulationConfig",
    "SineSignal",
    "SineTrajectory",
    "TaskConfig",
    "TipPath",
    "Trajectory",
    "VdcControllerConfig",
    "check_sections",
]

# --------------------------------------------------------------------------------------------- task

STEP_REFUSAL = (
    "a step in the desired tip position makes a one-sample impulse in the required acceleration that the "
    "marching amplifies into kN-level spikes; use rest_to_rest with a short duration instead"
)


@dataclass(frozen=True, kw_only=True)
class RestToRest:
    """Move the tip by ``distance`` in ``duration`` starting at ``start``, at rest at both ends.

    Parameters
    ----------
    distance : float
        Lateral tip displacement [m].
    duration : float
        Duration of the move [s] > 0.
    start : float
        Start time [s] >= 0. Default 0.
    """

    type: Literal["rest_to_rest"] = "rest_to_rest"
    distance: float = param("float", unit="m", doc="lateral tip displacement")
    duration: float = param("float", gt=0, unit="s", doc="duration of the move")
    start: float = param("float", default=0.0, ge=0, unit="s", doc="start time")


@dataclass(frozen=True, kw_only=True)
class SineTrajectory:
    """y_d(l, t) = amplitude sin(2 pi frequency (t - start) + phase), faded in over ``ramp`` seconds.

    Parameters
    ----------
    amplitude : float
        [m].
    frequency : float
        [Hz] > 0.
    phase : float
        [rad]. Default 0.
    ramp : float
        Fade-in time [s] >= 0. Default 1.
    start : float
        Start time [s] >= 0. Default 0.
    """

    type: Literal["sine"] = "sine"
    amplitude: float = param("float", unit="m", doc="amplitude")
    frequency: float = param("float", gt=0, unit="Hz", doc="frequency")
    phase: float = param("float", default=0.0, unit="rad", doc="phase")
    ramp: float = param("float", default=1.0, ge=0, unit="s", doc="fade-in time")
    start: float = param("float", default=0.0, ge=0, unit="s", doc="start time")


@dataclass(frozen=True, kw_only=True)
class Hold:
    """Hold the tip at a constant lateral ``position`` [m] (default 0)."""

    type: Literal["hold"] = "hold"
    position: float = param("float", default=0.0, unit="m", doc="held tip position")


Trajectory = Union[RestToRest, SineTrajectory, Hold]
_HOLD_ZERO = Hold()

TRAJECTORY = Tagged(
    {"rest_to_rest": Spec.from_dataclass(RestToRest), "sine": Spec.from_dataclass(SineTrajectory),
     "hold": Spec.from_dataclass(Hold)},
    what="trajectory type", refused={"step": STEP_REFUSAL},
)


class NumberList(Kind):
    """A list of numbers (``[3.0, 1.5]``), or of lists of ``size`` numbers (``[[1.0, 0.2], [0.9, 0.5]]``)."""

    def __init__(self, *, size: tuple[int, ...] | None = None, min_items: int = 1, max_items: int = 1000,
                 **bounds: Any) -> None:
        self.size, self.min_items, self.max_items = size, min_items, max_items
        self.number = Number(**bounds)

    def describe(self) -> str:
        if self.size is None:
            return f"a list of {self.number.describe().replace('a number', 'numbers')}"
        return f"a list of points, each a list of {' or '.join(map(str, self.size))} numbers"

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        if not isinstance(node, YSeq):
            return ctx.error(node, path, f"must be {self.describe()} (got {node.kind_name})")
        n = len(node.items)
        if not self.min_items <= n <= self.max_items:
            return ctx.error(node, path, f"must have {self.min_items} to {self.max_items} entries (got {n})")
        n_errors = len(ctx.errors)
        out: list[Any] = []
        for k, item in enumerate(node.items):
            p = join_path(path, k)
            if self.size is None:
                out.append(self.number.convert(item, p, ctx))
                continue
            if not isinstance(item, YSeq) or len(item.items) not in self.size:
                got = f"a list of {len(item.items)}" if isinstance(item, YSeq) else item.kind_name
                ctx.error(item, p, f"must be a list of {' or '.join(map(str, self.size))} numbers (got {got})")
                continue
            out.append(tuple(self.number.convert(x, join_path(p, j), ctx) for j, x in enumerate(item.items)))
        if len(ctx.errors) > n_errors:
            return INVALID
        return tuple(out)


def _check_tip_path(values: dict, node: YMap, path: str, ctx: Context) -> None:
    pts, durs = values["waypoints"], values["durations"]
    if len({len(p) for p in pts}) > 1:
        ctx.error(node.items["waypoints"], join_path(path, "waypoints"),
                  "must all have the same size: (x, y) or (x, y, angle) (got "
                  f"{', '.join(str(len(p)) for p in pts)})")
    if len(durs) != len(pts) - 1:
        ctx.error(node.items["durations"], join_path(path, "durations"),
                  f"must give one duration per segment: {len(pts) - 1} for {len(pts)} waypoints (got {len(durs)})")


@dataclass(frozen=True, kw_only=True)
class TipPath:
    """A tip path in the plane for a chain on a pivot (``plant: {model: large_motion}``).

    The arm starts straight along +x, at rest. From ``start`` it moves in joint space (a septic blend of
    every joint, ``approach`` seconds) to the configuration that puts the tip on the first waypoint; then
    the tip runs along straight segments from waypoint to waypoint, each a septic rest-to-rest move (C^3,
    as ``rest_to_rest``) of its own duration. The joint angles follow from the rigid chain's inverse
    kinematics with their exact time derivatives (``vdcgraph.control.tip_path``).

    Parameters
    ----------
    waypoints : list of (x, y) or (x, y, angle)
        Tip positions [m] (and the tip's angle to +x [rad], for a chain of three joints), at least two.
    durations : list of float
        Duration of each segment [s] > 0, one fewer than the waypoints.
    approach : float
        Duration of the joint-space move from the straight arm to the first waypoint [s] > 0. Default 1.
    elbow : {"up", "down"}
        Branch of the inverse kinematics: the sign of the angle between the first two links (up: > 0,
        counter-clockwise). Default ``up``.
    start : float
        Start of the approach [s] >= 0. Default 0.
    """

    waypoints: tuple = param(NumberList(size=(2, 3), min_items=2), unit="m",
                             doc="tip waypoints (x, y) or (x, y, angle)")
    durations: tuple = param(NumberList(gt=0), unit="s", doc="duration of each segment")
    approach: float = param("float", default=1.0, gt=0, unit="s", doc="joint-space move to the first waypoint")
    elbow: str = param("str", default="up", choices=("up", "down"), doc="inverse-kinematics branch")
    start: float = param("float", default=0.0, ge=0, unit="s", doc="start of the approach")

    @property
    def end(self) -> float:
        """When the tip reaches the last waypoint [s]."""
        return self.start + self.approach + float(sum(self.durations))


def _check_task(values: dict, node: YMap, path: str, ctx: Context) -> None:
    if values["path"] is None:
        return
    for key in ("trajectory", "joints"):
        if key in node.items:
            ctx.error(node.key_location(key), join_path(path, key),
                      "cannot be given with task.path: the path sets every joint's desired angle (got both)")


@dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """What the end effector must do: desired lateral tip position y_d(l, t); desired tip angle 0.

    Parameters
    ----------
    end_effector : str or None
        Name of the end_effector subsystem carrying the task. In a compiled model it is filled in (the
        only end effector when not given); ``None`` only for a robot without an end effector.
    trajectory : RestToRest, SineTrajectory or Hold
        Default: hold at 0.
    joints : dict of str to trajectory
        Desired joint angle q_d(t) of revolute joints by name, with the same trajectory types (distance,
        amplitude and position in [rad] here). Every name must be an unlocked revolute joint; a joint not
        named holds q_d = 0. Default: none.
    path : TipPath or None
        A tip path in the plane instead of ``trajectory`` and ``joints`` (large-motion chains). Default none.
    """

    end_effector: str | None = param("str", default=None, nullable=True, doc="end effector subsystem")
    trajectory: Trajectory = param(TRAJECTORY, default=Hold(), doc="desired tip trajectory")
    joints: dict = param(MappingOf(TRAJECTORY, what="joint name"), default={}, unit="rad",
                         doc="desired joint angles q_d(t) by joint name")
    path: TipPath | None = param(Spec.from_dataclass(TipPath, check=_check_tip_path), default=None, nullable=True,
                                 doc="tip path in the plane (instead of trajectory and joints)")

    def joint_trajectory(self, name: str) -> Trajectory:
        """The desired-angle trajectory of joint ``name`` [rad] (hold at 0 when not given)."""
        return self.joints.get(name, _HOLD_ZERO)


# ------------------------------------------------------------------------------------------ controller


@dataclass(frozen=True, kw_only=True)
class BackwardDifferenceDamper:
    """Base dampers act on raw backward-difference velocities (the paper's (38))."""

    type: Literal["backward_difference"] = "backward_difference"


@dataclass(frozen=True, kw_only=True)
class FilteredDamper:
    """Base dampers act on the velocity error through ``order`` cascaded first-order low-passes.

    Parameters
    ----------
    order : int
        Number of cascaded first-order low-passes, >= 1. Default 4.
    cutoff : float
        Cutoff of each [Hz] > 0. Default 10.
    """

    type: Literal["filtered"] = "filtered"
    order: int = param("int", default=4, ge=1, le=MAX_FILTER_ORDER, doc="cascaded first-order low-passes")
    cutoff: float = param("float", default=10.0, gt=0, unit="Hz", doc="cutoff of each low-pass")


BaseDamper = Union[BackwardDifferenceDamper, FilteredDamper]


@dataclass(frozen=True, kw_only=True)
class Lowpass:
    """A low-pass on the tip signals.

    Parameters
    ----------
    order : int
        Filter order >= 1. Default 4.
    cutoff : float
        [Hz] > 0. Default 5.
    """

    order: int = param("int", default=4, ge=1, le=MAX_FILTER_ORDER, doc="filter order")
    cutoff: float = param("float", default=5.0, gt=0, unit="Hz", doc="cutoff")


@dataclass(frozen=True, kw_only=True)
class ConstantSignal:
    """A constant ``value`` (default 0) [N or N m]."""

    type: Literal["constant"] = "constant"
    value: float = param("float", default=0.0, doc="value")


@dataclass(frozen=True, kw_only=True)
class SineSignal:
    """offset + amplitude sin(2 pi frequency t + phase), zero after ``stop``.

    Parameters
    ----------
    amplitude : float
        [N or N m].
    frequency : float
        [Hz] > 0.
    phase : float
        [rad]. Default 0.
    offset : float
        [N or N m]. Default 0.
    stop : float or None
        Time after which the signal is 0 [s] > 0 (a pulse, e.g. one period). Default none: forever.
    """

    type: Literal["sine"] = "sine"
    amplitude: float = param("float", doc="amplitude")
    frequency: float = param("float", gt=0, unit="Hz", doc="frequency")
    phase: float = param("float", default=0.0, unit="rad", doc="phase")
    offset: float = param("float", default=0.0, doc="offset")
    stop: float | None = param("float", default=None, nullable=True, gt=0, unit="s",
                               doc="the signal is 0 after this time")


@dataclass(frozen=True, kw_only=True)
class CsvSignal:
    """A signal read from a CSV file with a header row.

    Parameters
    ----------
    file : str
        Path, relative to the robot file in YAML; stored resolved and absolute.
    column : str
        Column of the values.
    time_column : str
        Column of the times [s]. Default ``"t"``.
    allow_outside : bool
        Read a file outside the robot file's folder (and its subfolders). Default false: a robot file
        names data that travels with it, and one from elsewhere must not make vdcgraph read (and quote in
        its errors) any file the user can read.
    """

    type: Literal["csv"] = "csv"
    file: str = param("str", doc="CSV file, relative to the robot file")
    column: str = param("str", doc="column of the values")
    time_column: str = param("str", default="t", doc="column of the times [s]")
    allow_outside: bool = param("bool", default=False, doc="allow a file outside the robot's folder")


@dataclass(frozen=True, kw_only=True)
class RampSignal:
    """A step-free ramp: 0 until ``start``, then a septic (C^3) blend to ``value`` over ``duration``, held after.

    Parameters
    ----------
    value : float
        Final value [N or N m].
    start : float
        When the blend begins [s] >= 0. Default 0.
    duration : float
        Length of the blend [s] > 0.
    """

    type: Literal["ramp"] = "ramp"
    value: float = param("float", doc="final value")
    start: float = param("float", default=0.0, ge=0, unit="s", doc="start of the blend")
    duration: float = param("float", gt=0, unit="s", doc="length of the blend")


Signal = Union[ConstantSignal, SineSignal, RampSignal, CsvSignal]

MAX_CSV_BYTES = 64 * 1024**2
"""Largest CSV signal file [bytes]: 64 MiB, a million samples of a dozen columns."""


def read_csv_signal(path: Path, display: str, time_column: str, column: str, *,
                    quote: bool = True) -> tuple[Any, Any]:
    """The ``(times, values)`` columns of a CSV signal file, sorted by time, as float arrays.

    Raises
    ------
    ValueError
        One line for a file that is not a regular UTF-8 CSV file under :data:`MAX_CSV_BYTES`, lacks a
        column, has no rows or a cell that is not a finite number (named by line and column; its text is
        quoted only when ``quote``, i.e. for files in the robot's folder).
    """
    import numpy as np

    from vdcgraph.description.loader import read_bytes_limited
    from vdcgraph.errors import ConfigError

    try:
        text = read_bytes_limited(path, display, MAX_CSV_BYTES, what="CSV file").decode("utf-8-sig")
    except ConfigError as exc:
        raise ValueError(exc.message) from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"is not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start})") from None
    try:
        rows = list(csv.reader(text.splitlines()))
    except csv.Error as exc:
        raise ValueError(f"is not CSV ({exc})") from None
    header = [h.strip() for h in rows[0]] if rows else []
    missing = [c for c in (time_column, column) if c not in header]
    if missing:
        listing = f" (columns: {', '.join(header) or 'none'})" if quote else ""
        raise ValueError(f"has no column '{missing[0]}'{did_you_mean(missing[0], header) if quote else ''}"
                         f"{listing}")
    body = [(i + 2, r) for i, r in enumerate(rows[1:]) if any(c.strip() for c in r)]
    if not body:
        raise ValueError("has a header but no data rows")
    out = []
    for col in (time_column, column):
        j = header.index(col)
        vals = []
        for line, r in body:
            cell = r[j].strip() if j < len(r) else ""
            try:
                v = float(cell)
            except ValueError:
                v = math.nan
            if not (math.isfinite(v) and abs(v) <= MAX_MAGNITUDE):
                got = f" (got {cell[:20]!r})" if quote else ""
                raise ValueError(f"line {line}, column '{col}': must be a finite number of magnitude at most "
                                 f"{fmt(MAX_MAGNITUDE)}{got}")
            vals.append(v)
        out.append(np.array(vals))
    order = np.argsort(out[0], kind="stable")
    return out[0][order], out[1][order]


def _check_csv_columns(p: Path, values: dict, node: YMap, path: str, ctx: Context) -> bool:
    """Both columns named in the header of a CSV file of the robot's folder (each missing one reported)."""
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            header = [h.strip() for h in next(csv.reader([fh.readline(4096)]), [])]
    except (OSError, UnicodeDecodeError, csv.Error):
        return True  # read_csv_signal says what is wrong with it
    ok = True
    for key in ("column", "time_column"):
        col = values[key]
        if col not in header:
            ctx.error(node.items.get(key, node), join_path(path, key),
                      f"'{col}' is not a column of {p.name}{did_you_mean(col, header)} "
                      f"(columns: {', '.join(header) or 'none'})")
            ok = False
    return ok


def _check_csv(values: dict, node: YMap, path: str, ctx: Context) -> None:
    base = Path(ctx.base_dir) if getattr(ctx, "base_dir", None) else Path.cwd()
    where = node.items.get("file", node)
    fpath = join_path(path, "file")
    if "\0" in values["file"]:
        ctx.error(where, fpath, "cannot hold a NUL byte")
        return
    p = Path(values["file"]).expanduser()
    p = ((base / p) if not p.is_absolute() else p).resolve()
    inside = p.is_relative_to(base.resolve())
    if not inside and not values["allow_outside"]:
        ctx.error(where, fpath, f"names a file outside the robot file's folder {base} (got {values['file']}); "
                                f"write allow_outside: true beside it to read it anyway")
        return
    if not p.is_file():
        ctx.error(where, fpath, f"names no file (looked for {p})")
        return
    if inside and not _check_csv_columns(p, values, node, path, ctx):
        return
    try:
        read_csv_signal(p, str(p), values["time_column"], values["column"], quote=inside)
    except ValueError as exc:
        key = "file"
        text = str(exc)
        if text.startswith("has no column '"):
            key = "time_column" if text.split("'")[1] == values["time_column"] else "column"
        ctx.error(node.items.get(key, node), join_path(path, key), f"{p.name} {text}")
        return
    values["file"] = str(p)


SIGNAL = Tagged(
    {"constant": Spec.from_dataclass(ConstantSignal), "sine": Spec.from_dataclass(SineSignal),
     "ramp": Spec.from_dataclass(RampSignal), "csv": Spec.from_dataclass(CsvSignal, check=_check_csv)},
    what="signal type",
)

BASE_DAMPER = Tagged(
    {"backward_difference": Spec.from_dataclass(BackwardDifferenceDamper),
     "filtered": Spec.from_dataclass(FilteredDamper)},
    what="base damper type", shorthand=True,
)


@dataclass(frozen=True, kw_only=True)
class VdcControllerConfig:
    """The VDC law of the paper (with the options of docs/theory.md section 3b).

    Parameters
    ----------
    propagation : {"marching", "series"}
        Tip-to-base propagation of the required field: the paper's marching, or the band-limited
        power series. Default ``"series"`` (the robust choice for new robots; the paper files ask for
        ``marching`` explicitly).
    series_order : int
        Truncation K of the series, >= 1. Default 2.
    jet_cutoff : float
        Cutoff f_c of the jet filter giving the series its time derivatives [Hz] > 0. Default 5.
    base_force_law : {"velocity", "position"}
        Form of the base force law (51): velocity (as (27) and the gain's units say) or the printed
        position form. Default ``"velocity"``.
    base_damper : BackwardDifferenceDamper or FilteredDamper
        What the base dampers act on. Default filtered (4 x first order at 10 Hz), the robust choice;
        ``backward_difference`` is the paper's (38).
    tip_lowpass : Lowpass or None
        Optional low-pass on the tip signals. Default none.
    damping : dict of str to tuple of damping paths
        Active damping paths in parallel to the law's dampers, by channel (``f_B``, ``m_B`` or a joint
        name): :mod:`vdcgraph.description.damping`, docs/damping.md. Default none.
    """

    type: Literal["vdc"] = "vdc"
    propagation: str = param("str", default="series", choices=("marching", "series"),
                             doc="tip-to-base propagation")
    series_order: int = param("int", default=2, ge=1, le=MAX_SERIES_ORDER, doc="series truncation K")
    jet_cutoff: float = param("float", default=5.0, gt=0, unit="Hz", doc="jet filter cutoff f_c")
    base_force_law: str = param("str", default="velocity", choices=("velocity", "position"),
                                doc="form of the base force law")
    base_damper: BaseDamper = param(BASE_DAMPER, default=FilteredDamper(), doc="base damper")
    tip_lowpass: Lowpass | None = param(Spec.from_dataclass(Lowpass), default=None, nullable=True,
                                        doc="low-pass on the tip signals")
    damping: dict = param(DAMPING, default={}, doc="active damping paths by channel (docs/damping.md)")


@dataclass(frozen=True, kw_only=True)
class BodyInputs:
    """Prescribed force and moment of an actuated rigid body.

    Parameters
    ----------
    force : ConstantSignal, SineSignal or CsvSignal
        f(t) at its port B [N]. Default zero.
    moment : ConstantSignal, SineSignal or CsvSignal
        m(t) at its port B [N m]. Default zero.
    """

    force: Signal = param(SIGNAL, default=ConstantSignal(), unit="N", doc="force f(t) at B")
    moment: Signal = param(SIGNAL, default=ConstantSignal(), unit="N m", doc="moment m(t) at B")


@dataclass(frozen=True, kw_only=True)
class OpenLoopControllerConfig:
    """Prescribed actuator signals (for plant tests and identification).

    Parameters
    ----------
    force : ConstantSignal, SineSignal or CsvSignal
        Base force f_B(t) [N]. Default zero.
    moment : ConstantSignal, SineSignal or CsvSignal
        Base moment m_B(t) [N m] (the pivot torque on a pivot). Default zero.
    torques : dict of str to signal
        Motor torque tau(t) [N m] of unlocked revolute joints, by joint name. Default: none (zero).
    bodies : dict of str to BodyInputs
        Force and moment of actuated rigid bodies, by body name. Default: none (zero).
    """

    type: Literal["open_loop"] = "open_loop"
    force: Signal = param(SIGNAL, default=ConstantSignal(), unit="N", doc="base force f_B(t)")
    moment: Signal = param(SIGNAL, default=ConstantSignal(), unit="N m", doc="base moment m_B(t)")
    torques: dict = param(MappingOf(SIGNAL, what="joint name"), default={}, unit="N m",
                          doc="joint motor torques tau(t) by joint name")
    bodies: dict = param(MappingOf(Spec.from_dataclass(BodyInputs), what="rigid body name"), default={},
                         doc="actuated rigid bodies' force f(t) and moment m(t) by body name")


ControllerConfig = Union[VdcControllerConfig, OpenLoopControllerConfig]

CONTROLLER = Tagged(
    {"vdc": Spec.from_dataclass(VdcControllerConfig),
     "open_loop": Spec.from_dataclass(OpenLoopControllerConfig)},
    default="vdc", what="controller type",
)

# --------------------------------------------------------------------------------- plant, sensors, sim


PLANT_MODELS = ("small_motion", "large_motion")
LARGE_MOTION_INTEGRATORS = ("modal_hold", "midpoint")


@dataclass(frozen=True, kw_only=True)
class PlantConfig:
    """The simulated plant (docs/theory.md section 5).

    Parameters
    ----------
    elements : int
        Hermite beam elements per flexible link, >= 1. Default 20.
    flexible_modes : int or "all"
        Flexible modes kept besides the rigid-body ones (modal truncation, docs/theory.md section 3), or
        ``"all"``. Default ``"all"``.
    zeta : float
        Modal damping ratio of the flexible modes, >= 0. Default 0.002, a lightly damped structure (real
        ones have 0.001 to 0.1; a bolted steel frame about 0.01); no sampled controller is stable on a
        perfectly undamped converged plant (docs/theory.md section 3b). Set it to your structure's.
    EI_scale : float
        Plant EI = EI_scale * the controller's EI, > 0. Default 1.
    rho_scale : float
        Plant rho = rho_scale * the controller's rho, > 0. Default 1.
    payload : float
        A payload [kg] >= 0 held at the task's end effector, in the plant only: a point mass at the last
        link's tip that the controller does not know of (the end effector is massless in its model). Small
        motion only. Default 0.
    payload_inertia : float
        The payload's rotary inertia about the tip [kg m^2] >= 0 (plant only). Default 0.
    model : {"small_motion", "large_motion"}
        ``small_motion``: linear in the deflection and in the rigid motion about the straight robot (modal,
        exact zero-order hold). ``large_motion``: floating frame of reference, joints and frames turning
        through any angle (:mod:`vdcgraph.plant.large_motion`). Default ``"small_motion"``.
    link_modes : int or "all"
        Large motion only: clamped-free modes of each link's mesh kept as its elastic coordinates, >= 1,
        or ``"all"`` (2 * elements). Default 8.
    substeps : int
        Large motion only: integrator steps per control period, >= 1. Default 4.
    integrator : {"modal_hold", "midpoint"}
        Large motion only (docs/large_motion.md, Integration). ``modal_hold``: the linear part of each
        step (the robot linearized at its current configuration) is the exact modal zero-order hold, the
        nonlinear rest held at its midpoint value; exact in the small-motion limit whatever the stiffness,
        the better choice for damped robots, but it does not conserve the energy of an undamped multi-link
        arm. ``midpoint``: the implicit midpoint rule on the whole dynamics, symmetric and without
        numerical dissipation (energy and momenta kept to the iteration's tolerance), for undamped energy
        studies; it needs more substeps for the fast modes. Default ``"modal_hold"``.
    centrifugal_stiffening : bool
        Large motion only: the spin's axial force N(x) = rho omega^2 (l^2 - x^2)/2 stiffens each link.
        Default true.
    """

    elements: int = param("int", default=20, ge=1, le=MAX_ELEMENTS, doc="beam elements per flexible link")
    flexible_modes: int | str = param(OneOf(Text(("all",)), Integer(ge=0)), default="all",
                                      doc="flexible modes kept")
    # Real structures have zeta of 0.001 to 0.1; beyond 10 a mode is overdamped past any meaning. The
    # scales stay within 1e6 either way so that a plant differs from its model, not from physics.
    zeta: float = param("float", default=0.002, ge=0, le=10, doc="modal damping ratio")
    EI_scale: float = param("float", default=1.0, gt=0, ge=1e-6, le=1e6, doc="plant EI / model EI")
    rho_scale: float = param("float", default=1.0, gt=0, ge=1e-6, le=1e6, doc="plant rho / model rho")
    payload: float = param("float", default=0.0, ge=0, le=1e6, unit="kg", doc="plant-only mass at the end effector")
    payload_inertia: float = param("float", default=0.0, ge=0, le=1e6, unit="kg m^2",
                                   doc="plant-only rotary inertia at the end effector")
    model: str = param("str", default="small_motion", choices=PLANT_MODELS, doc="plant formulation")
    # A link's mesh has 2 x elements modes; each substep is a nonlinear solve per period.
    link_modes: int | str = param(OneOf(Text(("all",)), Integer(ge=1, le=2 * MAX_ELEMENTS)), default=8,
                                  doc="large motion: clamped-free modes per link")
    substeps: int = param("int", default=4, ge=1, le=MAX_SUBSTEPS,
                          doc="large motion: integrator steps per period")
    integrator: str = param("str", default="modal_hold", choices=LARGE_MOTION_INTEGRATORS,
                            doc="large motion: modal_hold (exact linear hold) or midpoint (energy-conserving)")
    centrifugal_stiffening: bool = param("bool", default=True, doc="large motion: spin stiffens the links")


def payload_errors(model: Any) -> list[tuple[str, str]]:
    """``(dotted path, message)`` for a payload the plant cannot carry: the large-motion plant has no tip body
    (``plant.payload`` and ``payload_inertia`` are for the small-motion plant, and its plant sets)."""
    p = model.plant
    if getattr(p, "model", "small_motion") == "small_motion":
        return []
    return [(f"plant.{k}", f"is for the small-motion plant (got plant.model {p.model!r} and {k} {fmt(getattr(p, k))})")
            for k in ("payload", "payload_inertia") if getattr(p, k, 0.0)]


@dataclass(frozen=True, kw_only=True)
class NoiseConfig:
    """Standard deviations of white measurement noise.

    Parameters
    ----------
    y0, yl : float
        On the base and tip deflection y(0), y(l) [m] >= 0. Default 0.
    yp0, ypl : float
        On the base and tip slope y'(0), y'(l) [rad] >= 0. Default 0.
    q : float
        On every joint angle [rad] >= 0. Default 0.
    w, theta : float
        On every rigid body's measured motion at B [m, rad] >= 0. Default 0.
    """

    y0: float = param("float", default=0.0, ge=0, unit="m", doc="noise on y(0)")
    yp0: float = param("float", default=0.0, ge=0, unit="rad", doc="noise on y'(0)")
    yl: float = param("float", default=0.0, ge=0, unit="m", doc="noise on y(l)")
    ypl: float = param("float", default=0.0, ge=0, unit="rad", doc="noise on y'(l)")
    q: float = param("float", default=0.0, ge=0, unit="rad", doc="noise on every joint angle q")
    w: float = param("float", default=0.0, ge=0, unit="m", doc="noise on every rigid body's w at B")
    theta: float = param("float", default=0.0, ge=0, unit="rad", doc="noise on every rigid body's theta at B")


@dataclass(frozen=True, kw_only=True)
class SensorConfig:
    """Measurement imperfections.

    Parameters
    ----------
    noise : NoiseConfig
        Default: no noise.
    quantization : float
        Quantization step of every measurement (same unit as it), >= 0; 0 = none. Default 0.
    seed : int
        Seed of the noise generator, >= 0. Default 0.
    """

    noise: NoiseConfig = param(Spec.from_dataclass(NoiseConfig), default=NoiseConfig(), doc="noise std devs")
    quantization: float = param("float", default=0.0, ge=0, doc="quantization step")
    seed: int = param("int", default=0, ge=0, le=2**63 - 1, doc="noise seed")


def _check_simulation(values: dict, node: YMap, path: str, ctx: Context) -> None:
    if values["duration"] < values["dt"]:
        ctx.error(node.items.get("duration", node), join_path(path, "duration"),
                  f"must be at least one period dt = {fmt(values['dt'])} s (got {fmt(values['duration'])})")


@dataclass(frozen=True, kw_only=True)
class SimulationConfig:
    """Timing.

    Parameters
    ----------
    dt : float
        Controller period (and plant sampling) [s] > 0. Default 1e-3.
    duration : float
        Simulated time [s] > 0. Default 10.
    """

    # 1 ns is a 1 GHz controller; below it the sampled plant's exponentials of omega dt lose their digits
    dt: float = param("float", default=1e-3, gt=0, ge=1e-9, unit="s", doc="controller period")
    duration: float = param("float", default=10.0, gt=0, unit="s", doc="simulated time")


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """An external load on the plant at one port (the controller does not know it).

    Parameters
    ----------
    port : str
        Where it acts, as ``subsystem.PORT`` (e.g. ``tip.B``, the end effector's point).
    force : signal
        Lateral force f(t) along the port's +w direction [N]: ``constant``, ``ramp``, ``sine`` or ``csv``.
        Default 0.
    moment : signal
        Moment m(t) about +z (counter-clockwise), doing work on the port's slope [N m]. Default 0.

    Notes
    -----
    Like every plant input it is sampled at the control instants and held over the period.
    """

    port: str = param("str", doc="subsystem.PORT where the load acts")
    force: Signal = param(SIGNAL, default=ConstantSignal(), unit="N", doc="lateral force f(t)")
    moment: Signal = param(SIGNAL, default=ConstantSignal(), unit="N m", doc="moment m(t)")


DISTURBANCES = MappingOf(Spec.from_dataclass(Disturbance), what="disturbance name", max_items=MAX_DISTURBANCES)

SECTION_SPECS: dict[str, Any] = {
    "task": Spec.from_dataclass(TaskConfig, check=_check_task),
    "controller": CONTROLLER,
    "plant": Spec.from_dataclass(PlantConfig),
    "sensors": Spec.from_dataclass(SensorConfig),
    "simulation": Spec.from_dataclass(SimulationConfig, check=_check_simulation),
    "disturbances": DISTURBANCES,
    "plant_set": PLANT_SET,
}
"""The spec of each section, by its top-level key."""

SECTION_CLASSES: dict[str, Any] = {
    "task": TaskConfig, "controller": VdcControllerConfig, "plant": PlantConfig,
    "sensors": SensorConfig, "simulation": SimulationConfig,
}


def _node_at(node: YNode | None, key: str) -> YNode | None:
    """The deepest node on a dotted path; ``name[k]`` steps into item k of a list."""
    where = node
    for part in key.replace("[", ".[").split("."):
        if isinstance(where, YMap):
            where = where.items.get(part, where)
        elif isinstance(where, YSeq) and part[1:-1].isdigit() and int(part[1:-1]) < len(where.items):
            where = where.items[int(part[1:-1])]
    return where


def _check_trajectories(task: Any, sim: SimulationConfig, node: YNode | None, ctx: Context) -> None:
    """A desired motion the sampled loop can follow: a sine below Nyquist, a move of at least one period.

    Beyond these the required accelerations (amplitude x (2 pi f)^2, distance / duration^2) are not a
    motion but an impulse of the sampling, which overflows the field the controller propagates.
    """
    nyquist = 0.5 / sim.dt
    trajectories = [("trajectory", task.trajectory)] + [(f"joints.{k}", v) for k, v in task.joints.items()]
    if task.path is not None:
        for k, d in enumerate(task.path.durations):
            if d < sim.dt:
                ctx.error(_node_at(node, f"path.durations[{k}]"), f"task.path.durations[{k}]",
                          f"must be at least one period dt = {fmt(sim.dt)} s: a shorter move is a step "
                          f"(got {fmt(d)})")
    for key, traj in trajectories:
        if isinstance(traj, SineTrajectory) and not traj.frequency < nyquist:
            ctx.error(_node_at(node, f"{key}.frequency"), f"task.{key}.frequency",
                      f"must be below the Nyquist frequency 1/(2 dt) = {fmt(nyquist)} Hz (got {fmt(traj.frequency)})")
        if isinstance(traj, RestToRest) and traj.duration < sim.dt:
            ctx.error(_node_at(node, f"{key}.duration"), f"task.{key}.duration",
                      f"must be at least one period dt = {fmt(sim.dt)} s: a shorter move is a step, and "
                      f"{STEP_REFUSAL.split(';')[0]} (got {fmt(traj.duration)})")


def check_sections(sections: dict[str, Any], nodes: dict[str, YNode | None], ctx: Context) -> None:
    """Rules across sections: every filter cutoff and sine trajectory below the Nyquist frequency
    1 / (2 dt), every rest-to-rest move at least one period long. (What the VDC controller supports on the
    large-motion plant is a rule of ``vdcgraph.graph.limits``.)"""
    sim, ctrl = sections.get("simulation"), sections.get("controller")
    task = sections.get("task")
    if sim is not INVALID and sim is not None and isinstance(task, TaskConfig):
        _check_trajectories(task, sim, nodes.get("task"), ctx)
    if sim is INVALID or ctrl is INVALID or sim is None or not isinstance(ctrl, VdcControllerConfig):
        return
    nyquist = 0.5 / sim.dt
    node = nodes.get("controller")
    cutoffs = [("jet_cutoff", ctrl.jet_cutoff)]
    if isinstance(ctrl.base_damper, FilteredDamper):
        cutoffs.append(("base_damper.cutoff", ctrl.base_damper.cutoff))
    if ctrl.tip_lowpass is not None:
        cutoffs.append(("tip_lowpass.cutoff", ctrl.tip_lowpass.cutoff))
    for key, value in cutoffs:
        if value < nyquist or not math.isfinite(value):
            continue
        ctx.error(_node_at(node, key), f"controller.{key}",
                  f"must be below the Nyquist frequency 1/(2 dt) = {fmt(nyquist)} Hz (got {fmt(value)})")
    check_damping(ctrl, sim.dt, node, ctx)

