"""The sweep file: which robots, which parameters to vary, what to compute per point.

A sweep file is YAML, read with source marks and checked with the robot description's schema engine,
so that every problem is a located one-line ``FILE:LINE:COL: what is wrong (got X)``::

    schema_version: 1
    name: system1_stiffness
    robot: {robust: system1_robust, paper: paper_system1}   # label: file (relative to this one) or bundled name
    grid:                                  # a product of axes, the first one varying slowest
      link.EI: {logspace: [10, 1.0e5, 41]}  # 41 values from 10 to 1e5, evenly spaced in log
      base.k_fB: {linspace: [0.5, 2.0, 7]}
      plant.flexible_modes: {values: [3, all]}
    samples:                               # Monte Carlo: count random points per grid point
      count: 200
      seed: 1
      parameters:
        plant.EI_scale: {log_uniform: [0.8, 1.25]}
        plant.rho_scale: {uniform: [0.9, 1.1]}
        link.rho: {normal: [0.95, 0.01]}    # mean, standard deviation
    compute: {stability: {modes: 3}, simulate: {duration: 10}, audit: {duration: 5}}

A parameter is named by a dotted path: a section key (``plant.zeta``, ``controller.base_damper.cutoff``,
``sensors.noise.yl``) or a subsystem parameter (``link.EI``, ``base.k_fB``). Every value is checked once
here, against every robot, by applying it with :meth:`~vdcgraph.graph.Model.with_overrides` /
:meth:`~vdcgraph.graph.Model.with_params`, so a wrong path or value is reported at its line in the sweep
file. Random draws can still fall outside a parameter's range (a normal EI below 0): such a point becomes
a row with its error.

Points are numbered robot-major, then the grid in file order (last axis fastest), then the sample.
Random values are drawn on the driver from ``SeedSequence(seed, spawn_key=(sample,))``: they depend on
the sweep seed and the sample number only, never on the number of workers, and every robot and grid point
sees the same random plants (common random numbers: a difference between two laws is not sampling noise).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vdcgraph.description.loader import NAME_PATTERN
from vdcgraph.description.schema import INVALID, Context, Integer, Number, Spec, Text, did_you_mean, fmt
from vdcgraph.description.yaml_source import YMap, YNode, YScalar, YSeq, from_python, parse_yaml
from vdcgraph.errors import ConfigError, Location

__all__ = ["SCHEMA_VERSION", "COMPUTE", "Axis", "Distribution", "Point", "RobotRef", "SweepSpec",
           "apply_overrides", "bundled_sweep_path", "bundled_sweeps", "load_sweep", "load_sweep_text"]

SCHEMA_VERSION = 1
TOP_LEVEL_KEYS = ("schema_version", "name", "description", "robot", "grid", "samples", "compute")
GRIDS = ("values", "linspace", "logspace")
_LABEL_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")
DISTRIBUTIONS = ("uniform", "log_uniform", "normal")

def _compute_specs() -> dict[str, Spec]:
    from vdcgraph.description.schema import Field

    return {
        "stability": Spec([Field("modes", "int", default=3, ge=0,
                                 doc="first flexible modes whose closed-loop frequency and damping are kept")]),
        "simulate": Spec([Field("duration", "float", default=None, nullable=True, gt=0, unit="s",
                                doc="simulated time (default: the robot's simulation.duration)")]),
        "audit": Spec([Field("duration", "float", default=None, nullable=True, gt=0, unit="s",
                             doc="simulated time of the audited run (default: the robot's)"),
                       Field("mesh_study", "bool", default=False, doc="re-run at 2N to show residual scaling")]),
    }


COMPUTE: dict[str, Spec] = _compute_specs()
"""What a sweep can compute per point, and the options of each."""


# ------------------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class RobotRef:
    """One robot of the sweep: its label (a column of the table) and its file's text."""

    label: str
    path: str
    text: str
    location: Location


@dataclass(frozen=True)
class Axis:
    """A grid axis: a parameter and its values (``values`` keeps ints and strings as written)."""

    path: str
    values: tuple[Any, ...]
    location: Location
    value_locations: tuple[Location, ...]
    kind: str = "values"


@dataclass(frozen=True)
class Distribution:
    """A random parameter: ``uniform [a, b]``, ``log_uniform [a, b]`` (a > 0) or ``normal [mean, std]``."""

    path: str
    kind: str
    a: float
    b: float
    location: Location

    def draw(self, rng: Any) -> float:
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "log_uniform":
            return float(math.exp(rng.uniform(math.log(self.a), math.log(self.b))))
        return float(rng.normal(self.a, self.b))


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its number, robot, grid and random parameter values."""

    index: int
    robot: str
    params: dict[str, Any]
    sample: int | None = None
    seed: int | None = None


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep file. :meth:`points` expands it; :attr:`fingerprint` identifies it for ``--resume``."""

    name: str
    description: str
    file: str
    robots: tuple[RobotRef, ...]
    grid: tuple[Axis, ...] = ()
    count: int = 0
    seed: int = 0
    distributions: tuple[Distribution, ...] = ()
    compute: dict[str, dict[str, Any]] = field(default_factory=lambda: {"stability": {"modes": 3}})

    @property
    def parameters(self) -> tuple[str, ...]:
        """The varied dotted paths, grid first, in file order."""
        return tuple(a.path for a in self.grid) + tuple(d.path for d in self.distributions)

    @property
    def n_points(self) -> int:
        n = len(self.robots) * max(self.count, 1)
        for a in self.grid:
            n *= len(a.values)
        return n

    def points(self) -> list[Point]:
        """Every point, numbered 0 .. n_points - 1 (robot-major, grid, then sample)."""
        import itertools

        import numpy as np

        draws: list[tuple[dict[str, float], int]] = []
        for k in range(self.count):
            ss = np.random.SeedSequence(self.seed, spawn_key=(k,))
            seed = int(ss.generate_state(1)[0])  # also the point's sensors.seed (noise) when it simulates
            rng = np.random.default_rng(ss)
            draws.append(({d.path: d.draw(rng) for d in self.distributions}, seed))
        out: list[Point] = []
        combos = list(itertools.product(*(a.values for a in self.grid)))
        for robot in self.robots:
            for combo in combos:
                params = {a.path: v for a, v in zip(self.grid, combo)}
                if not self.count:
                    out.append(Point(len(out), robot.label, params))
                    continue
                for k, (drawn, seed) in enumerate(draws):
                    out.append(Point(len(out), robot.label, {**params, **drawn}, sample=k, seed=seed))
        return out

    def overrides(self, point: Point) -> dict[str, Any]:
        """What is changed in the robot at ``point`` (its parameters, and the noise seed of a sample)."""
        out = dict(point.params)
        if point.seed is not None and "sensors.seed" not in out and ({"simulate", "audit"} & set(self.compute)):
            out["sensors.seed"] = point.seed
        return out

    @property
    def fingerprint(self) -> str:
        """SHA-256 of everything that decides the table (robots' texts, points, what is computed)."""
        h = hashlib.sha256()
        h.update(json.dumps({"robots": [(r.label, hashlib.sha256(r.text.encode()).hexdigest()) for r in self.robots],
                             "grid": [(a.path, [repr(v) for v in a.values]) for a in self.grid],
                             "samples": [self.count, self.seed, [(d.path, d.kind, d.a, d.b) for d in self.distributions]],
                             "compute": self.compute}, sort_keys=True).encode())
        return h.hexdigest()


# ----------------------------------------------------------------------------------- overrides


def apply_overrides(model: Any, overrides: Mapping[str, Any]) -> Any:
    """``model`` with dotted-path changes, re-validated.

    Parameters
    ----------
    model : vdcgraph.graph.Model
    overrides : mapping of str to value
        ``{"link.EI": 250.0, "plant.zeta": 0.01, "controller.base_damper.cutoff": 8.0}``: a path starts
        with a section name (task, controller, plant, sensors, simulation) or a subsystem name.

    Raises
    ------
    ConfigError
        For a path naming nothing, or an invalid value (located at ``<override>``).
    """
    from vdcgraph.graph.model import SECTION_NAMES

    sections: dict[str, dict[str, Any]] = {}
    subsystems: dict[str, dict[str, Any]] = {}
    for path, value in overrides.items():
        head, *rest = path.split(".")
        if not rest:
            raise ConfigError(f"{path} must be a dotted path SECTION.KEY or SUBSYSTEM.PARAM (e.g. link.EI)")
        nested = (sections if head in SECTION_NAMES else subsystems).setdefault(head, {})
        for key in rest[:-1]:
            nested = nested.setdefault(key, {})
        nested[rest[-1]] = value
    if subsystems:
        model = model.with_params(**subsystems)
    if sections:
        model = model.with_overrides(**sections)
    return model


# -------------------------------------------------------------------------------------- reading


def _sweeps_dirs() -> list[Path]:
    pkg = Path(__file__).resolve().parent.parent  # vdcgraph/
    return [pkg / "_sweeps", pkg.parent / "sweeps"]


def bundled_sweeps() -> list[str]:
    """Names of the bundled sweep files (``system1_stiffness``, ...)."""
    return sorted({p.stem for d in _sweeps_dirs() if d.is_dir() for p in d.glob("*.yaml")})


def bundled_sweep_path(name: str) -> Path | None:
    stem = name.removesuffix(".yaml")
    for d in _sweeps_dirs():
        if (d / f"{stem}.yaml").is_file():
            return d / f"{stem}.yaml"
    return None


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (or a bundled sweep by name, e.g. ``"system1_stiffness"``).

    Raises
    ------
    ConfigError
        Every problem, located (several at once as :class:`~vdcgraph.errors.ConfigErrors`).
    """
    p = Path(path)
    if not p.exists() and "/" not in str(path):
        bundled = bundled_sweep_path(str(path))
        if bundled is None:
            raise ConfigError(f"{path}: no such file (and no bundled sweep of that name"
                              f"{did_you_mean(str(path), bundled_sweeps())}; bundled: {', '.join(bundled_sweeps())})")
        p = bundled
    if p.is_dir():
        raise ConfigError(f"{path}: is a directory, not a sweep file")
    from vdcgraph.description.loader import read_source

    text, _ = read_source(p, str(path), "sweep file")  # a regular file under the robot files' size limit
    return load_sweep_text(text, str(path) if Path(path).exists() else str(p), base_dir=p.resolve().parent)


def load_sweep_text(text: str | Mapping[str, Any], filename: str = "<sweep>", *,
                    base_dir: str | Path | None = None) -> SweepSpec:
    """Check a sweep given as YAML text (or as plain Python data); robot paths are relative to ``base_dir``."""
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    ctx = Context(filename, str(base))
    if isinstance(text, Mapping):
        tree: Any = from_python(dict(text), filename)
    else:
        tree, dup = parse_yaml(text, filename)
        ctx.extend(dup)
    if not isinstance(tree, YMap):
        raise ConfigError("a sweep file must be a mapping (schema_version, name, robot, grid, samples, compute)",
                          Location(filename, 1, 1))
    for key in tree.items:
        if key not in TOP_LEVEL_KEYS:
            hint = did_you_mean(key, TOP_LEVEL_KEYS)
            ctx.error(tree.key_location(key), key, f"is not a known top-level key{hint}"
                      + ("" if hint else f" (known: {', '.join(TOP_LEVEL_KEYS)})"))
    for key in ("schema_version", "name", "robot"):
        if key not in tree.items:
            ctx.error(tree, key, f"the sweep file is missing the required key '{key}'", prefix=False)
    node = tree.get("schema_version")
    if node is not None:
        v = Integer().convert(node, "schema_version", ctx)
        if v is not INVALID and v != SCHEMA_VERSION:
            ctx.error(node, "schema_version", f"must be {SCHEMA_VERSION} (got {v})")
    name = Text().convert(tree.get("name"), "name", ctx) if tree.get("name") is not None else ""
    if name and name is not INVALID and not NAME_PATTERN.match(name):  # it names runs/<name>, as a robot's
        ctx.error(tree.get("name"), "name", "must be a plain name of at most 64 letters, digits, '_', '.' or "
                                            "'-', not starting with '.' or '-': it names the output folder "
                                            f"runs/<name> (got {name[:40]!r})")
    desc = Text().convert(tree.get("description"), "description", ctx) if tree.get("description") is not None else ""
    robots = _robots(tree.get("robot"), base, ctx) if tree.get("robot") is not None else []
    grid = _grid(tree.get("grid"), ctx)
    count, seed, dists = _samples(tree.get("samples"), ctx)
    compute = _compute(tree.get("compute"), ctx)
    seen: dict[str, YNode | Location] = {}
    for item in [*grid, *dists]:
        if item.path in seen:
            ctx.error(item.location, item.path, "is varied twice (in grid and in samples.parameters)")
        seen[item.path] = item.location
    _check_values(robots, grid, dists, ctx)
    ctx.raise_if_errors()
    return SweepSpec(name=name, description=desc or "", file=filename, robots=tuple(robots), grid=tuple(grid),
                     count=count, seed=seed, distributions=tuple(dists), compute=compute)


def _robots(node: YNode, base: Path, ctx: Context) -> list[RobotRef]:
    from vdcgraph.description.loader import bundled_robot_path, bundled_robots

    if isinstance(node, YScalar):
        items = [(None, node)]
    elif isinstance(node, YMap) and node.items:
        items = list(node.items.items())
    else:
        ctx.error(node, "robot", f"must be a robot file or bundled name, or a mapping of labels to them "
                                 f"(got {node.kind_name})")
        return []
    out = []
    for label, sub in items:
        path = "robot" if label is None else f"robot.{label}"
        if label is not None and not _LABEL_RE.match(label):
            ctx.error(node.key_location(label), path, "is not a valid label: use letters, digits, _ and - "
                                                       "(it names the robot's rows and pictures)")
            continue
        value = Text().convert(sub, path, ctx)
        if value is INVALID:
            continue
        p = base / value
        if not p.is_file() and "/" not in value:
            with contextlib.suppress(ConfigError):
                p = bundled_robot_path(value)
        if not p.is_file():
            ctx.error(sub, path, f"names no robot file (relative to the sweep file) and no bundled robot "
                                 f"(got '{value}'{did_you_mean(Path(value).stem, bundled_robots())})")
            continue
        out.append(RobotRef(label or p.stem, str(p.resolve()), p.read_text(encoding="utf-8-sig"), sub.location))
    return out


def _number_list(node: YNode, path: str, ctx: Context, n: int, what: str) -> list[float] | None:
    if not isinstance(node, YSeq) or len(node.items) != n:
        got = f"a list of {len(node.items)}" if isinstance(node, YSeq) else node.kind_name
        ctx.error(node, path, f"must be a list [{what}] (got {got})")
        return None
    vals = [Number().convert(x, f"{path}[{i}]", ctx) for i, x in enumerate(node.items)]
    return None if INVALID in vals else vals


def _scalar(node: YNode, path: str, ctx: Context) -> Any:
    if not isinstance(node, YScalar) or node.value is None:
        return ctx.error(node, path, f"must be a number or a word (got {node.kind_name})")
    v = node.value
    if isinstance(v, (bool, int, float)):
        return v
    if not node.quoted:
        num = Number().parse(node, path, Context(ctx.file))
        if num is not INVALID:
            return num
    return v


def _single_key(node: YNode, path: str, ctx: Context, choices: tuple[str, ...], what: str) -> tuple[str, YNode] | None:
    if not isinstance(node, YMap) or len(node.items) != 1:
        ctx.error(node, path, f"must be a mapping with one key, {' | '.join(choices)} ({what}) "
                              f"(got {node.kind_name if not isinstance(node, YMap) else f'{len(node.items)} keys'})")
        return None
    (key, sub), = node.items.items()
    if key not in choices:
        ctx.error(node.key_location(key), f"{path}.{key}",
                  f"is not a known {what}{did_you_mean(key, choices)} (known: {', '.join(choices)})")
        return None
    return key, sub


def _paths(node: YNode | None, where: str, ctx: Context) -> list[tuple[str, YNode, Location]]:
    if node is None:
        return []
    if not isinstance(node, YMap):
        ctx.error(node, where, f"must be a mapping of dotted parameter paths (link.EI) to values (got {node.kind_name})")
        return []
    out = []
    for key, sub in node.items.items():
        loc = node.key_location(key)
        if "." not in key or any(not part for part in key.split(".")):
            ctx.error(loc, f"{where}.{key}", "must be a dotted path SECTION.KEY or SUBSYSTEM.PARAM "
                                             "(plant.zeta, link.EI)")
            continue
        out.append((key, sub, loc))
    return out


def _grid(node: YNode | None, ctx: Context) -> list[Axis]:
    axes = []
    for key, sub, loc in _paths(node, "grid", ctx):
        path = f"grid.{key}"
        if isinstance(sub, YSeq):  # a plain list is shorthand for {values: [...]}
            kind, body = "values", sub
        else:
            picked = _single_key(sub, path, ctx, GRIDS, "grid")
            if picked is None:
                continue
            kind, body = picked
        if kind == "values":
            if not isinstance(body, YSeq) or not body.items:
                ctx.error(body, f"{path}.values", f"must be a non-empty list (got {body.kind_name})")
                continue
            vals = [_scalar(x, f"{path}.values[{i}]", ctx) for i, x in enumerate(body.items)]
            if INVALID in vals:
                continue
            axes.append(Axis(key, tuple(vals), loc, tuple(x.location for x in body.items)))
            continue
        nums = _number_list(body, f"{path}.{kind}", ctx, 3, "from, to, count")
        if nums is None:
            continue
        a, b, n = nums
        count_node = body.items[2]  # type: ignore[union-attr]
        if n != int(n) or n < 1:
            ctx.error(count_node, f"{path}.{kind}[2]", f"must be a whole number >= 1 of values (got {fmt(n)})")
            continue
        if kind == "logspace" and (a <= 0 or b <= 0):
            ctx.error(body, f"{path}.logspace", f"needs from and to > 0: they are the values themselves, "
                                                f"not exponents (got {fmt(a)}, {fmt(b)})")
            continue
        import numpy as np

        vals_f = np.geomspace(a, b, int(n)) if kind == "logspace" else np.linspace(a, b, int(n))
        locs = [body.items[0].location] * int(n)  # type: ignore[union-attr]
        if int(n) > 1:
            locs[-1] = body.items[1].location  # type: ignore[union-attr]
        axes.append(Axis(key, tuple(float(v) for v in vals_f), loc, tuple(locs), kind))
    return axes


def _samples(node: YNode | None, ctx: Context) -> tuple[int, int, list[Distribution]]:
    if node is None:
        return 0, 0, []
    if not isinstance(node, YMap):
        ctx.error(node, "samples", f"must be a mapping with count, seed and parameters (got {node.kind_name})")
        return 0, 0, []
    for key in node.items:
        if key not in ("count", "seed", "parameters"):
            ctx.error(node.key_location(key), f"samples.{key}", f"is not a known key"
                      f"{did_you_mean(key, ('count', 'seed', 'parameters'))} (known: count, seed, parameters)")
    count = Integer(ge=1).convert(node.get("count"), "samples.count", ctx) if node.get("count") is not None else \
        ctx.error(node, "samples.count", "samples is missing the required key 'count'", prefix=False)
    seed = Integer(ge=0).convert(node.get("seed"), "samples.seed", ctx) if node.get("seed") is not None else 0
    if node.get("parameters") is None:
        ctx.error(node, "samples.parameters", "samples is missing the required key 'parameters' "
                                              "(dotted paths to distributions)", prefix=False)
    dists = []
    for key, sub, _ in _paths(node.get("parameters"), "samples.parameters", ctx):
        path = f"samples.parameters.{key}"
        picked = _single_key(sub, path, ctx, DISTRIBUTIONS, "distribution")
        if picked is None:
            continue
        kind, body = picked
        ab = _number_list(body, f"{path}.{kind}", ctx, 2, "mean, std" if kind == "normal" else "low, high")
        if ab is None:
            continue
        a, b = ab
        if kind == "normal" and b < 0:
            ctx.error(body, f"{path}.normal", f"needs a standard deviation >= 0 (got {fmt(b)})")
        elif kind != "normal" and not a < b:
            ctx.error(body, f"{path}.{kind}", f"needs low < high (got {fmt(a)}, {fmt(b)})")
        elif kind == "log_uniform" and a <= 0:
            ctx.error(body, f"{path}.log_uniform", f"needs low > 0 (got {fmt(a)})")
        else:
            dists.append(Distribution(key, kind, a, b, body.location))
    if count is INVALID or seed is INVALID:
        return 0, 0, dists
    return count, seed, dists


def _compute(node: YNode | None, ctx: Context) -> dict[str, dict[str, Any]]:
    if node is None:
        return {"stability": COMPUTE["stability"].convert(None, "compute.stability", ctx)}
    out: dict[str, dict[str, Any]] = {}
    if isinstance(node, YSeq):  # [stability, simulate]: each with its default options
        items: list[tuple[str, YNode | None, YNode]] = []
        for i, x in enumerate(node.items):
            what = Text(tuple(COMPUTE)).convert(x, f"compute[{i}]", ctx)
            if what is not INVALID:
                items.append((what, None, x))
    elif isinstance(node, YMap):
        items = []
        for key, sub in node.items.items():
            if key not in COMPUTE:
                ctx.error(node.key_location(key), f"compute.{key}", f"is not something a sweep computes"
                          f"{did_you_mean(key, COMPUTE)} (known: {', '.join(COMPUTE)})")
                continue
            if isinstance(sub, YScalar) and isinstance(sub.value, bool):  # stability: true
                if sub.value:
                    items.append((key, None, sub))
                continue
            items.append((key, sub, sub))
    else:
        ctx.error(node, "compute", f"must be a list ({', '.join(COMPUTE)}) or a mapping of them to options "
                                   f"(got {node.kind_name})")
        return out
    for what, sub, _ in items:
        v = COMPUTE[what].convert(sub, f"compute.{what}", ctx)
        if v is not INVALID:
            out[what] = v
    if not out and not ctx.errors:
        ctx.error(node, "compute", f"names nothing to compute (known: {', '.join(COMPUTE)})")
    return out


def _check_values(robots: list[RobotRef], grid: list[Axis], dists: list[Distribution], ctx: Context) -> None:
    """Apply every written value to every robot once, so a bad path or value is located in the sweep file."""
    from vdcgraph.graph.load import load_robot

    models = []
    for r in robots:
        try:
            models.append((r.label, load_robot(r.path)))
        except ConfigError as exc:
            errs = getattr(exc, "errors", [exc])
            ctx.error(r.location, "robot", f"'{Path(r.path).name}' is not a valid robot file: {errs[0]}"
                      + (f" (and {len(errs) - 1} more problems)" if len(errs) > 1 else ""))
    checks: list[tuple[str, Any, Location, str]] = []
    for a in grid:
        checks += [(a.path, v, loc, "grid") for v, loc in zip(a.values, a.value_locations)]
    for d in dists:
        if d.kind == "normal":
            checks.append((d.path, d.a, d.location, "samples"))
        else:
            checks += [(d.path, d.a, d.location, "samples"), (d.path, d.b, d.location, "samples")]
    reported: set[tuple[str, str]] = set()
    for path, value, loc, _ in checks:
        for label, model in models:
            head = path.split(".")[0]
            from vdcgraph.graph.model import SECTION_NAMES

            if head not in SECTION_NAMES and head not in {s.name for s in model.subsystems}:
                msg = (f"{path} names neither a section ({', '.join(SECTION_NAMES)}) nor a subsystem of robot "
                       f"'{label}'{did_you_mean(head, [s.name for s in model.subsystems] + list(SECTION_NAMES))} "
                       f"(subsystems: {', '.join(s.name for s in model.subsystems)})")
            else:
                try:
                    apply_overrides(model, {path: value})
                    continue
                except ConfigError as exc:
                    errs = getattr(exc, "errors", [exc])
                    msg = "; ".join(e.message for e in errs)
                    msg = msg.replace("subsystems.", "", 1) if msg.startswith("subsystems.") else msg
                    if len(models) > 1:
                        msg += f" (robot '{label}')"
            if (path, msg) not in reported:
                reported.add((path, msg))
                ctx.error(loc, "", msg)

