"""The ``controller.damping`` and ``plant_set`` sections of a robot file (issue 17).

``controller.damping`` adds *active damping paths* in parallel to the VDC law's own dampers: per actuated
channel (``f_B``, ``m_B`` of the base, or a joint by its name), one or more linear filters acting on that
channel's VDC velocity error (docs/damping.md). The law is :mod:`vdcgraph.control.damping`.

``plant_set`` declares the family of plants a controller must be certified on: a grid and/or random samples
of the plant's ``EI_scale``, ``rho_scale`` and ``zeta`` (:mod:`vdcgraph.analysis.plant_set`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, Union

import numpy as np

from vdcgraph.description.schema import (
    INVALID,
    MAX_MAGNITUDE,
    Context,
    Kind,
    MappingOf,
    Number,
    Spec,
    Tagged,
    fmt,
    join_path,
    param,
)
from vdcgraph.description.yaml_source import YMap, YNode, YScalar, YSeq

__all__ = ["BandPass", "DAMPING", "DampingPath", "PLANT_SET", "PLANT_SET_PARAMETERS", "PlantSet", "Ppf",
           "TransferFunction", "channel_input", "check_damping", "damping_channel_errors"]

MAX_PATHS = 8
"""Damping paths per channel."""
MAX_TF_ORDER = 12
"""Highest degree of a user transfer function's denominator."""
MAX_PLANT_SET = 2000
"""Members of a plant set (each is one dense eigenproblem of the closed loop)."""


class ListOf(Kind):
    """A YAML sequence of values of one kind (a single value is a one-element list) -> tuple."""

    def __init__(self, value: Kind, *, min_items: int = 0, max_items: int | None = None,
                 what: str = "value", single: bool = True) -> None:
        self.value, self.min_items, self.max_items, self.what, self.single = value, min_items, max_items, what, single

    def describe(self) -> str:
        return f"a list of {self.what}s"

    def convert(self, node: YNode | None, path: str, ctx: Context) -> Any:
        if node is None or (isinstance(node, YScalar) and node.value is None and not node.quoted):
            return ()
        items = node.items if isinstance(node, YSeq) else None
        if items is None:
            if not self.single:
                return ctx.error(node, path, f"must be {self.describe()} (got {node.kind_name})")
            items = [node]
        n_err = len(ctx.errors)
        if self.max_items is not None and len(items) > self.max_items:
            return ctx.error(node, path, f"must have at most {self.max_items} entries (got {len(items)})")
        if len(items) < self.min_items:
            return ctx.error(node, path, f"must have at least {self.min_items} entries (got {len(items)})")
        out = tuple(self.value.convert(sub, join_path(path, i), ctx) for i, sub in enumerate(items))
        if len(ctx.errors) > n_err or any(v is INVALID for v in out):
            return INVALID
        return out


_COEFFS = ListOf(Number(), min_items=1, max_items=MAX_TF_ORDER + 1, what="coefficient", single=False)


# ------------------------------------------------------------------------------------------- paths

_MIX = MappingOf(Number(), what="damped channel (f_B, m_B or a joint name)", max_items=16)


@dataclass(frozen=True, kw_only=True)
class BandPass:
    """A resonant damper: ``F(s) = gain 2 zeta w s / (s^2 + 2 zeta w s + w^2)``, w = 2 pi frequency,
    optionally times ``(1 / (1 + s / w_r))^rolloff`` (w_r = 2 pi ``rolloff_cutoff``).

    At ``frequency`` it is a damper of coefficient ``gain`` on the velocity error; away from it, nothing.

    Parameters
    ----------
    gain : float
        Damping coefficient at the centre [N s/m on f_B; N m s on m_B and a joint] >= 0.
    frequency : float
        Centre frequency [Hz] > 0, below Nyquist.
    zeta : float
        Half the relative bandwidth [-] > 0. Default 0.5.
    rolloff : int
        First-order low-passes after it, >= 0. Default 0.
    rolloff_cutoff : float
        Their corner [Hz] > 0, below Nyquist. Default 100.
    mix : dict of str to float
        The path's input: ``{channel: weight}``, the weighted sum of those channels' velocity errors
        (weights: the channel's unit over the other's, [-], [m] or [1/m]). Default: its own channel's error.
    """

    type: Literal["band_pass"] = "band_pass"
    gain: float = param("float", ge=0, unit="N s/m or N m s", doc="damping coefficient at the centre")
    frequency: float = param("float", gt=0, unit="Hz", doc="centre frequency")
    zeta: float = param("float", default=0.5, gt=0, le=100, doc="half the relative bandwidth")
    rolloff: int = param("int", default=0, ge=0, le=4, doc="first-order low-passes after the band-pass")
    rolloff_cutoff: float = param("float", default=100.0, gt=0, unit="Hz", doc="corner of the roll-off")
    mix: dict = param(_MIX, default={}, doc="input: weights of the channels' velocity errors")

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator in s (descending powers)."""
        w = 2 * math.pi * self.frequency
        num = np.array([self.gain * 2 * self.zeta * w, 0.0])
        den = np.array([1.0, 2 * self.zeta * w, w * w])
        wr = 2 * math.pi * self.rolloff_cutoff
        for _ in range(self.rolloff):
            num = np.polymul(num, [wr])
            den = np.polymul(den, [1.0, wr])
        return num, den

    def cutoffs(self) -> dict[str, float]:
        out = {"frequency": self.frequency}
        if self.rolloff:
            out["rolloff_cutoff"] = self.rolloff_cutoff
        return out


@dataclass(frozen=True, kw_only=True)
class Ppf:
    """The positive-position-feedback-type path of issue 17 on the velocity error:
    ``F(s) = -gain w_f^3 s / ((s + w_h)^2 (s^2 + 2 zeta w_f s + w_f^2))``, w_f = 2 pi frequency,
    w_h = 2 pi corner.

    Parameters
    ----------
    gain : float
        [N s/m on f_B; N m s on m_B and a joint] >= 0.
    frequency : float
        Filter frequency f_f [Hz] > 0, below Nyquist.
    zeta : float
        Filter damping z_f [-] > 0. Default 0.3.
    corner : float
        Corner f_h of the double real pole [Hz] > 0, below Nyquist.
    mix : dict of str to float
        The path's input: ``{channel: weight}``, the weighted sum of those channels' velocity errors
        (weights: the channel's unit over the other's, [-], [m] or [1/m]). Default: its own channel's error.
    """

    type: Literal["ppf"] = "ppf"
    gain: float = param("float", ge=0, unit="N s/m or N m s", doc="gain")
    frequency: float = param("float", gt=0, unit="Hz", doc="filter frequency")
    zeta: float = param("float", default=0.3, gt=0, le=100, doc="filter damping")
    corner: float = param("float", gt=0, unit="Hz", doc="corner of the double real pole")
    mix: dict = param(_MIX, default={}, doc="input: weights of the channels' velocity errors")

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        wf, wh = 2 * math.pi * self.frequency, 2 * math.pi * self.corner
        num = np.array([-self.gain * wf**3, 0.0])
        den = np.polymul(np.polymul([1.0, wh], [1.0, wh]), [1.0, 2 * self.zeta * wf, wf * wf])
        return num, den

    def cutoffs(self) -> dict[str, float]:
        return {"frequency": self.frequency, "corner": self.corner}


@dataclass(frozen=True, kw_only=True)
class TransferFunction:
    """A user filter ``F(s) = num(s) / den(s)`` on the velocity error (coefficients in descending powers of
    s; proper: deg num <= deg den; poles in the open left half-plane).

    Parameters
    ----------
    num : list of float
        Numerator coefficients [command unit / velocity-error unit, times s^k].
    den : list of float
        Denominator coefficients, the first one not 0, degree <= 12.
    mix : dict of str to float
        The path's input: ``{channel: weight}``, the weighted sum of those channels' velocity errors
        (weights: the channel's unit over the other's, [-], [m] or [1/m]). Default: its own channel's error.
    """

    type: Literal["transfer_function"] = "transfer_function"
    num: tuple = param(_COEFFS, doc="numerator coefficients, descending powers of s")
    den: tuple = param(_COEFFS, doc="denominator coefficients, descending powers of s")
    mix: dict = param(_MIX, default={}, doc="input: weights of the channels' velocity errors")

    def transfer(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.num, dtype=float), np.array(self.den, dtype=float)

    def cutoffs(self) -> dict[str, float]:
        return {}


DampingPath = Union[BandPass, Ppf, TransferFunction]


def _check_tf(values: dict, node: YMap, path: str, ctx: Context) -> None:
    num, den = np.array(values["num"], float), np.array(values["den"], float)
    if den[0] == 0.0:
        ctx.error(node.items.get("den", node), join_path(path, "den"),
                  f"must start with a nonzero coefficient (the highest power of s) (got {fmt(den[0])})")
        return
    nz = np.flatnonzero(num)
    deg_num = num.size - 1 - int(nz[0]) if nz.size else 0
    if deg_num > den.size - 1:
        ctx.error(node.items.get("num", node), join_path(path, "num"),
                  f"must not have a higher degree than den (the filter must be proper) "
                  f"(got degree {deg_num} over {den.size - 1})")
        return
    poles = np.roots(den)
    bad = poles[poles.real >= 0.0]
    if bad.size:
        ctx.error(node.items.get("den", node), join_path(path, "den"),
                  "must have every root in the open left half-plane (the damping path itself must be a stable "
                  f"filter) (got a pole at {complex(bad[0]):.4g} rad/s)")


PATH = Tagged(
    {"band_pass": Spec.from_dataclass(BandPass), "ppf": Spec.from_dataclass(Ppf),
     "transfer_function": Spec.from_dataclass(TransferFunction, check=_check_tf)},
    what="damping path type",
)

DAMPING = MappingOf(ListOf(PATH, max_items=MAX_PATHS, what="damping path"),
                    what="damped channel (f_B, m_B or a joint name)")
"""``controller.damping``: a mapping of channel to a path or a list of paths."""


def channel_input(channel: str) -> str:
    """The actuator input a damping channel adds to: ``f_B``, ``m_B`` or ``<joint>.tau``."""
    return channel if channel in ("f_B", "m_B") else f"{channel}.tau"


def check_damping(ctrl: Any, dt: float, node: YNode | None, ctx: Context) -> None:
    """Every frequency of every damping path below the Nyquist frequency 1 / (2 dt)."""
    damping = getattr(ctrl, "damping", None) or {}
    nyquist = 0.5 / dt
    for ch, paths in damping.items():
        for i, p in enumerate(paths):
            for key, value in p.cutoffs().items():
                if value < nyquist:
                    continue
                where = f"damping.{ch}.{i}.{key}"
                ctx.error(_locate(node, where), f"controller.{where}",
                          f"must be below the Nyquist frequency 1/(2 dt) = {fmt(nyquist)} Hz (got {fmt(value)})")
            num, den = p.transfer()
            if not (np.isfinite(num).all() and np.isfinite(den).all() and np.abs(num).max() <= MAX_MAGNITUDE ** 2):
                ctx.error(_locate(node, f"damping.{ch}.{i}"), f"controller.damping.{ch}.{i}",
                          "has coefficients too large to discretize (got a filter overflowing doubles)")


def _locate(node: YNode | None, dotted: str) -> YNode | None:
    where = node
    for part in dotted.split("."):
        if isinstance(where, YMap) and part in where.items:
            where = where.items[part]
        elif isinstance(where, YSeq) and part.isdigit() and int(part) < len(where.items):
            where = where.items[int(part)]
        else:
            break
    return where


# --------------------------------------------------------------------------------------- plant set

PLANT_SET_PARAMETERS = ("EI_scale", "rho_scale", "zeta", "payload", "payload_inertia")
"""What a plant set varies: keys of the ``plant`` section (the payload: a mass [kg] and rotary inertia
[kg m^2] at the end effector that only the plant has)."""
_ZERO_ALLOWED = ("zeta", "payload", "payload_inertia")


class _Range(Kind):
    """``{uniform: [a, b]}`` or ``{log_uniform: [a, b]}``: a > 0 (a >= 0 for a uniform range of a parameter
    that may be 0, ``zero``), a <= b."""

    def __init__(self, zero: bool = False) -> None:
        self.zero = zero

    def describe(self) -> str:
        return "a mapping {uniform: [a, b]} or {log_uniform: [a, b]}"

    def convert(self, node: YNode | None, path: str, ctx: Context) -> Any:
        if not isinstance(node, YMap) or len(node.items) != 1:
            return ctx.error(node, path, f"must be {self.describe()} (got {getattr(node, 'kind_name', 'nothing')})")
        (kind, sub), = node.items.items()
        if kind not in ("uniform", "log_uniform"):
            return ctx.error(node.key_location(kind), join_path(path, kind),
                             "is not a distribution (known: uniform, log_uniform)")
        ab = ListOf(Number(), min_items=2, max_items=2, single=False).convert(sub, join_path(path, kind), ctx)
        if ab is INVALID:
            return INVALID
        a, b = ab
        zero = self.zero and kind == "uniform"
        if not (b >= a and (a >= 0 if zero else a > 0) and b <= 1e6):
            return ctx.error(sub, join_path(path, kind), f"must be [a, b] with {'0 <=' if zero else '0 <'} a <= b <= 1e6"
                                                        f" (got [{fmt(a)}, {fmt(b)}])")
        return (kind, float(a), float(b))


def _plant_values(what: str) -> Spec:
    from vdcgraph.description.schema import Field

    def kind(k: str) -> Kind:
        if what != "grid":
            return _Range(zero=k in _ZERO_ALLOWED)
        number = Number(ge=0, le=1e6) if k in _ZERO_ALLOWED else Number(gt=0, le=1e6)
        return ListOf(number, min_items=1, max_items=100, single=False)

    return Spec([Field(k, kind(k), default=None, nullable=True,
                       doc=f"{what} of the plant's {k}") for k in PLANT_SET_PARAMETERS])


@dataclass(frozen=True, kw_only=True)
class PlantSamples:
    """Random members: ``count`` draws of each given parameter (seeded)."""

    count: int = param("int", default=0, ge=0, le=MAX_PLANT_SET, doc="number of random members")
    seed: int = param("int", default=0, ge=0, le=2**63 - 1, doc="seed of the draws")
    parameters: dict = param(_plant_values("samples"), default={}, doc="distribution of each parameter")


def _check_plant_set(values: dict, node: YMap, path: str, ctx: Context) -> None:
    grid = {k: v for k, v in (values["grid"] or {}).items() if v is not None}
    n = int(np.prod([len(v) for v in grid.values()])) if grid else 0
    n += values["samples"].count
    if n > MAX_PLANT_SET:
        ctx.error(node, path, f"must have at most {MAX_PLANT_SET} members (got {n})")
    for k, v in grid.items():
        if k == "zeta" and max(v) > 10:
            ctx.error(_locate(node, f"grid.{k}"), join_path(path, f"grid.{k}"), f"must be <= 10 (got {fmt(max(v))})")
    if not 0.0 < values["band"] < 1.0:
        ctx.error(node.items.get("band", node), join_path(path, "band"), f"must be in (0, 1) (got {fmt(values['band'])})")


@dataclass(frozen=True, kw_only=True)
class PlantSet:
    """A declared family of plants (issue 17): the union of a grid (product of the listed values; a
    parameter not listed keeps the file's ``plant`` value) and random samples.

    Parameters
    ----------
    grid : dict
        ``{EI_scale: [...], rho_scale: [...], zeta: [...]}``, any subset.
    samples : PlantSamples
        ``count``, ``seed`` and ``parameters: {zeta: {log_uniform: [a, b]}, ...}``.
    modes : int
        Flexible modes the damping metric follows (>= 1). Default 2.
    band : float
        Relative half-width of the band around each plant mode's frequency in which the metric takes
        the smallest closed-loop damping ratio, in (0, 1). Default 0.3.
    """

    grid: dict = param(_plant_values("grid"), default={}, doc="grid of plant parameters")
    samples: PlantSamples = param(Spec.from_dataclass(PlantSamples), default=PlantSamples(),
                                  doc="random members")
    modes: int = param("int", default=2, ge=1, le=10, doc="flexible modes the damping metric follows")
    band: float = param("float", default=0.3, gt=0, lt=1, doc="relative half-width of each mode's band")

    def members(self, base: Any) -> list[dict[str, float]]:
        """Every member as ``{EI_scale, rho_scale, zeta}`` (grid first, in file order, then samples).

        Parameters
        ----------
        base : PlantConfig
            The file's plant section (values a member does not set).
        """
        import itertools

        fixed = {k: float(getattr(base, k)) for k in PLANT_SET_PARAMETERS}
        grid = [(k, v) for k, v in (self.grid or {}).items() if v is not None]
        out = []
        if grid:
            for combo in itertools.product(*(v for _, v in grid)):
                out.append({**fixed, **{k: float(x) for (k, _), x in zip(grid, combo)}})
        dists = [(k, v) for k, v in (self.samples.parameters or {}).items() if v is not None]
        for i in range(self.samples.count):
            rng = np.random.default_rng(np.random.SeedSequence(self.samples.seed, spawn_key=(i,)))
            m = dict(fixed)
            for k, (kind, a, b) in dists:
                m[k] = float(rng.uniform(a, b)) if kind == "uniform" else float(
                    math.exp(rng.uniform(math.log(a), math.log(b))))
            out.append(m)
        return out


PLANT_SET = Spec.from_dataclass(PlantSet, check=_check_plant_set)


def damping_channel_errors(model: Any, inputs: tuple[str, ...]) -> list[tuple[str, str]]:
    """``(dotted path, message)`` for every damped channel the robot has no actuator for, and for damping
    on a controller that cannot take it (the large-motion law).

    Parameters
    ----------
    model : vdcgraph.graph.Model
    inputs : tuple of str
        The robot's actuator inputs (:func:`vdcgraph.graph.signals.input_names`).
    """
    damping = getattr(model.controller, "damping", None) or {}
    if not damping:
        return []
    if getattr(model.plant, "model", "small_motion") != "small_motion":
        return [("controller.damping", "is for the small-motion VDC law (got plant.model "
                                       f"{model.plant.model!r})")]
    channels = [k for k in ("f_B", "m_B") if k in inputs] + [n[: -len(".tau")] for n in inputs if n.endswith(".tau")]
    out = []
    known = f"(channels: {', '.join(channels) or 'none'})"
    for ch, paths in damping.items():
        if channel_input(ch) not in inputs:
            out.append((f"controller.damping.{ch}", f"is not an actuated channel of this robot {known}"))
        for i, p in enumerate(paths):
            for src in p.mix:
                if channel_input(src) not in inputs:
                    out.append((f"controller.damping.{ch}.{i}.mix.{src}",
                                f"is not an actuated channel of this robot {known}"))
    return out
