"""A small declarative field-spec engine for the robot description.

A :class:`Spec` is a list of :class:`Field` (name, kind, required or default, bounds, choices, unit,
doc). It checks a :class:`~vdcgraph.description.yaml_source.YMap` and builds a frozen dataclass, adding a
located :class:`~vdcgraph.errors.ConfigError` to a :class:`Context` for every problem it finds, so that
several independent problems are reported together.

The usual way to declare a spec is on the dataclass itself, one line per parameter::

    @dataclass(frozen=True, kw_only=True)
    class EndEffectorParams:
        lambda_f: float = param("float", ge=0, unit="1/s", doc="tip force gain")

    SPEC = Spec.from_dataclass(EndEffectorParams)

so renaming or adding a parameter is a one-line edit. Kinds: ``"float"`` (ints accepted, ``1e-3`` read
as a number), ``"int"`` (a float is an error), ``"str"``, ``"bool"``, or a :class:`Kind` instance:
:class:`Spec` (nested mapping), :class:`Tagged` (a mapping whose ``type`` key selects a spec),
:class:`OneOf` (the first alternative that fits).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from vdcgraph.description.yaml_source import YMap, YNode, YScalar, shown
from vdcgraph.errors import ConfigError, ConfigErrors, Location

__all__ = [
    "INVALID",
    "MAX_MAGNITUDE",
    "REQUIRED",
    "Boolean",
    "Context",
    "Field",
    "Integer",
    "Kind",
    "MappingOf",
    "Number",
    "OneOf",
    "Spec",
    "Tagged",
    "Text",
    "did_you_mean",
    "fmt",
    "join_path",
    "param",
    "suggest",
]


class _Sentinel:
    def __init__(self, name: str) -> None:
        self._name = name

    def __repr__(self) -> str:
        return self._name


INVALID: Any = _Sentinel("INVALID")
"""Returned by a conversion that failed (its errors are in the context)."""
REQUIRED: Any = _Sentinel("REQUIRED")
"""Default of a field that must be given."""

MAX_MAGNITUDE = 1e12
"""Largest magnitude of any number in a robot file, unless its field declares tighter bounds. Every
physical value of a robot is far below it (EI of a bridge girder is about 1e11 N m^2), and its products
with the others (EI / h^3 of an element, a gain times a velocity, squared errors) stay far from the
1.8e308 where doubles overflow."""

_NUMBER_RE = re.compile(r"^[-+]?(?:[0-9][0-9_]*\.?[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?$")
_BOOL_HINT = "YAML 1.1 reads yes/no/on/off/true/false as booleans"


def join_path(path: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else key


def fmt(x: Any) -> str:
    """A number as a user would write it (``500`` not ``500.0``, ``0.001`` not ``1.0000e-03``)."""
    if isinstance(x, float):
        return f"{x:g}" if x == x and abs(x) != math.inf else str(x)
    return str(x)


def suggest(word: str, candidates: Iterable[str]) -> str | None:
    """The nearest candidate to a misspelt word (case-insensitive match first), or None."""
    cands = list(candidates)
    for c in cands:
        if c.lower() == word.lower():
            return c
    close = difflib.get_close_matches(word, cands, n=1, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in cands}
        close = [lowered[c] for c in difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)]
    return close[0] if close else None


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    s = suggest(word, candidates)
    return f"; did you mean '{s}'?" if s is not None else ""


class Context:
    """Collects located errors while checking one document."""

    def __init__(self, file: str, base_dir: str | None = None) -> None:
        self.file = file
        self.base_dir = base_dir  # where relative paths in the document are resolved from
        self.errors: list[ConfigError] = []

    def error(self, where: YNode | Location | None, path: str, message: str, *, prefix: bool = True) -> Any:
        """Record ``PATH message`` (``message`` alone if not ``prefix``) at ``where``; returns INVALID."""
        if isinstance(where, YNode):
            loc = where.location
        elif where is None:
            loc = Location(self.file)
        else:
            loc = where
        text = f"{path} {message}" if path and prefix else message
        self.errors.append(ConfigError(text, loc, path))
        return INVALID

    def extend(self, errors: Iterable[ConfigError]) -> None:
        self.errors.extend(errors)

    def raise_if_errors(self) -> None:
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise ConfigErrors(list(self.errors))


# ----------------------------------------------------------------------------------------------- kinds


class Kind:
    """How one value is checked and converted."""

    def describe(self) -> str:
        """What is expected, in words ("a number > 0")."""
        raise NotImplementedError

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        """The checked Python value, or :data:`INVALID` after recording errors in ``ctx``."""
        raise NotImplementedError


def _got(node: YNode) -> str:
    if isinstance(node, YScalar):
        if node.value is None:
            return "null" if node.raw in ("", "~", "null", "Null", "NULL") else shown(node.raw)
        return shown(node.raw)
    return node.kind_name


def _yaml11_surprise(node: YScalar) -> str | None:
    """A plain scalar that YAML 1.1 reads as something the user very likely did not mean."""
    if node.quoted or isinstance(node.value, bool) or not isinstance(node.value, int):
        return None
    raw = node.raw.lstrip("+-")
    if ":" in raw:
        return f"YAML 1.1 reads {node.raw} as the base-60 number {node.value}; quote it or write {node.value}"
    if len(raw) > 1 and raw.startswith("0") and raw[1].isdigit():
        return f"YAML 1.1 reads {node.raw} as the octal number {node.value}; write it without the leading 0"
    return None


class _Bounded(Kind):
    def __init__(self, gt: float | None = None, ge: float | None = None, lt: float | None = None,
                 le: float | None = None) -> None:
        self.gt, self.ge, self.lt, self.le = gt, ge, lt, le

    def bounds_text(self) -> str:
        parts = []
        if self.gt is not None:
            parts.append(f"> {fmt(self.gt)}")
        if self.ge is not None:
            parts.append(f">= {fmt(self.ge)}")
        if self.lt is not None:
            parts.append(f"< {fmt(self.lt)}")
        if self.le is not None:
            parts.append(f"<= {fmt(self.le)}")
        return " and ".join(parts)

    def check_bounds(self, value: float, node: YNode, path: str, ctx: Context) -> Any:
        for bound, ok, op in ((self.gt, lambda b: value > b, ">"), (self.ge, lambda b: value >= b, ">="),
                              (self.lt, lambda b: value < b, "<"), (self.le, lambda b: value <= b, "<=")):
            if bound is not None and not ok(bound):
                return ctx.error(node, path, f"must be {op} {fmt(bound)} (got {_got(node)})")
        return value


class Number(_Bounded):
    """A real number (ints are accepted; ``1e-3``-style plain strings are read as numbers).

    Beyond its own bounds, a finite number is at most ``magnitude`` (default :data:`MAX_MAGNITUDE`) in
    absolute value.
    """

    def __init__(self, *, finite: bool = True, magnitude: float = MAX_MAGNITUDE, **bounds: Any) -> None:
        super().__init__(**bounds)
        self.finite = finite
        self.magnitude = magnitude

    def describe(self) -> str:
        b = self.bounds_text()
        return "a number" + (f" {b}" if b else "")

    def parse(self, node: YNode, path: str, ctx: Context) -> Any:
        if not isinstance(node, YScalar):
            return ctx.error(node, path, f"must be a number (got {node.kind_name})")
        v = node.value
        if isinstance(v, bool):
            return ctx.error(node, path, f"must be a number (got boolean '{node.raw}': {_BOOL_HINT})")
        if isinstance(v, int):
            hint = _yaml11_surprise(node)
            if hint:
                return ctx.error(node, path, f"is ambiguous (got {node.raw}): {hint}")
            try:
                return float(v)
            except OverflowError:  # an integer of more than 308 digits
                return ctx.error(node, path, f"must be a finite number (got {_got(node)})")
        if isinstance(v, float):
            return v
        if v is None:
            return ctx.error(node, path, "must be a number (got null)")
        if isinstance(v, str) and _NUMBER_RE.match(v.strip()):
            if node.quoted:
                return ctx.error(node, path,
                                 f"must be a number (got the quoted string '{v}'; remove the quotes)")
            try:
                return float(v.strip())
            except ValueError:
                pass
        return ctx.error(node, path, f"must be a number (got {node.kind_name})")

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        v = self.parse(node, path, ctx)
        if v is INVALID:
            return v
        if self.finite and not math.isfinite(v):
            return ctx.error(node, path, f"must be a finite number (got {_got(node)})")
        v = self.check_bounds(v, node, path, ctx)
        if v is not INVALID and self.finite and abs(v) > self.magnitude:
            return ctx.error(node, path, f"must be at most {fmt(self.magnitude)} in magnitude, far beyond any "
                                         f"robot's values, whose products would overflow (got {_got(node)})")
        return v


class Integer(_Bounded):
    """An integer; a float (``2.5``, ``1e2``, even ``100.0``) is an error."""

    def describe(self) -> str:
        b = self.bounds_text()
        return "an integer" + (f" {b}" if b else "")

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        if not isinstance(node, YScalar):
            return ctx.error(node, path, f"must be an integer (got {node.kind_name})")
        v = node.value
        if isinstance(v, bool):
            return ctx.error(node, path, f"must be an integer (got boolean '{node.raw}': {_BOOL_HINT})")
        if isinstance(v, int):
            hint = _yaml11_surprise(node)
            if hint:
                return ctx.error(node, path, f"is ambiguous (got {node.raw}): {hint}")
            return self.check_bounds(v, node, path, ctx)
        if isinstance(v, str) and not node.quoted and re.fullmatch(r"[-+]?[0-9_]{100,}", v.strip()):
            return ctx.error(node, path, f"is an integer of {len(v.strip())} digits, far beyond any value of a "
                                         "robot")
        if isinstance(v, float) or (isinstance(v, str) and _NUMBER_RE.match(v.strip())):
            if node.quoted:
                return ctx.error(node, path, f"must be an integer (got the quoted string '{v}')")
            return ctx.error(node, path, f"must be an integer, not a decimal number (got {shown(node.raw)})")
        if v is None:
            return ctx.error(node, path, "must be an integer (got null)")
        return ctx.error(node, path, f"must be an integer (got {node.kind_name})")


class Text(Kind):
    """A string, optionally one of ``choices``. Booleans/numbers read from plain YAML are errors."""

    def __init__(self, choices: Sequence[str] | None = None) -> None:
        self.choices = tuple(choices) if choices is not None else None

    def describe(self) -> str:
        if self.choices:
            return " or ".join(f"'{c}'" for c in self.choices)
        return "a string"

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        if not isinstance(node, YScalar):
            return ctx.error(node, path, f"must be {self.describe()} (got {node.kind_name})")
        v = node.value
        if isinstance(v, bool):
            return ctx.error(node, path, f"must be {self.describe()} (got boolean '{node.raw}': "
                                         f"{_BOOL_HINT}; "
                                         f"quote it: '{node.raw}')")
        if v is None:
            return ctx.error(node, path, f"must be {self.describe()} (got null)")
        if not isinstance(v, str):
            return ctx.error(node, path, f"must be {self.describe()} (got number {shown(node.raw)}"
                                         + ("" if self.choices else "; quote it if you mean text") + ")")
        if self.choices is not None and v not in self.choices:
            return ctx.error(node, path, f"must be one of {', '.join(self.choices)} "
                                         f"(got '{v}'{did_you_mean(v, self.choices)})")
        return v


class Boolean(Kind):
    """``true``/``false`` (YAML 1.1 also reads yes/no/on/off as booleans)."""

    def describe(self) -> str:
        return "true or false"

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        if isinstance(node, YScalar) and isinstance(node.value, bool):
            return node.value
        return ctx.error(node, path, f"must be true or false (got {_got(node)})")


class OneOf(Kind):
    """The first of several kinds that accepts the value, e.g. ``'all'`` or an integer >= 0."""

    def __init__(self, *kinds: Kind) -> None:
        self.kinds = kinds

    def describe(self) -> str:
        return " or ".join(k.describe() for k in self.kinds)

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        for kind in self.kinds:
            scratch = Context(ctx.file, ctx.base_dir)
            v = kind.convert(node, path, scratch)
            if v is not INVALID:
                return v
        return ctx.error(node, path, f"must be {self.describe()} (got {_got(node)})")


_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class MappingOf(Kind):
    """A mapping of user-chosen names to values of one kind, e.g. ``tips: {L: -0.5, R: 0.5}``.

    The result is a plain ``dict`` in document order (so ``dataclasses.asdict`` and overrides keep it).

    Parameters
    ----------
    value : str or Kind
        Kind of every value (``"float"`` or a :class:`Kind`, e.g. a :class:`Tagged` trajectory).
    min_items : int
        Fewest entries allowed. Default 0.
    max_items : int, optional
        Most entries allowed. Default: no bound.
    reserved : sequence of str
        Names a key may not take (e.g. a port name already used by the type).
    what : str
        What a key names, for messages ("tip port name").
    """

    def __init__(self, value: Any = "float", *, min_items: int = 0, max_items: int | None = None,
                 reserved: Sequence[str] = (), what: str = "name", **bounds: Any) -> None:
        if isinstance(value, Kind):
            self.value = value
        else:
            self.value = Field("value", value, **bounds).validator
        self.min_items = min_items
        self.max_items = max_items
        self.reserved = tuple(reserved)
        self.what = what

    def describe(self) -> str:
        return f"a mapping of {self.what}s to {self.value.describe()}"

    def convert(self, node: YNode | None, path: str, ctx: Context) -> Any:
        if node is None or (isinstance(node, YScalar) and node.value is None and not node.quoted):
            node = YMap(ctx.file, 0, 0) if node is None else YMap(node.file, node.line, node.column)
        if not isinstance(node, YMap):
            return ctx.error(node, path, f"must be {self.describe()} (got {node.kind_name})")
        n_errors = len(ctx.errors)
        out: dict[str, Any] = {}
        for key, sub in node.items.items():
            p = join_path(path, key)
            if not _KEY_RE.match(key):
                ctx.error(node.key_location(key), p, f"is not a valid {self.what}: use letters, digits and _ "
                                                     "(not starting with a digit)")
                continue
            if key in self.reserved:
                ctx.error(node.key_location(key), p, f"is reserved and cannot be a {self.what} "
                                                     f"(reserved: {', '.join(self.reserved)})")
                continue
            out[key] = self.value.convert(sub, p, ctx)
        if self.max_items is not None and len(node.items) > self.max_items:
            ctx.error(node, path, f"must have at most {self.max_items} entries (got {len(node.items)})")
        if len(node.items) < self.min_items:
            ctx.error(node, path, f"must have at least {self.min_items} entr{'y' if self.min_items == 1 else 'ies'}"
                                  f" (got {len(node.items)})")
        if len(ctx.errors) > n_errors or any(v is INVALID for v in out.values()):
            return INVALID
        return out


_SCALARS: dict[str, type[Kind]] = {"float": Number, "int": Integer, "str": Text, "bool": Boolean}


# ---------------------------------------------------------------------------------------------- fields


@dataclass(frozen=True)
class Field:
    """One key of a mapping.

    Parameters
    ----------
    name : str
        The key (and the dataclass attribute).
    kind : str or Kind
        ``"float"``, ``"int"``, ``"str"``, ``"bool"`` or a :class:`Kind` (e.g. a nested :class:`Spec`).
    default : object
        Value when the key is absent; :data:`REQUIRED` makes the key mandatory.
    gt, ge, lt, le : float, optional
        Exclusive / inclusive bounds (numeric kinds).
    choices : sequence of str, optional
        Allowed strings (``str`` kind).
    nullable : bool
        Accept ``null`` (value ``None``).
    unit : str
        Unit shown in docs and ``describe`` (``"N m^2"``).
    doc : str
        One-line meaning.
    """

    name: str
    kind: Any = "float"
    default: Any = REQUIRED
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] | None = None
    nullable: bool = False
    unit: str = ""
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def validator(self) -> Kind:
        if isinstance(self.kind, Kind):
            return self.kind
        cls = _SCALARS[self.kind]
        if cls in (Number, Integer):
            return cls(gt=self.gt, ge=self.ge, lt=self.lt, le=self.le)
        if cls is Text:
            return Text(self.choices)
        return cls()

    def describe(self) -> str:
        d = self.validator.describe()
        return d + (" or null" if self.nullable else "")

    def convert(self, node: YNode, path: str, ctx: Context) -> Any:
        if self.nullable and isinstance(node, YScalar) and node.value is None and not node.quoted:
            return None
        return self.validator.convert(node, path, ctx)


def param(kind: Any = "float", *, default: Any = REQUIRED, gt: float | None = None, ge: float | None = None,
          lt: float | None = None, le: float | None = None, choices: Sequence[str] | None = None,
          nullable: bool = False, unit: str = "", doc: str = "") -> Any:
    """A dataclass field carrying its :class:`Field` spec (use with ``kw_only=True`` dataclasses)."""
    meta = {"vdcgraph.field": dict(kind=kind, default=default, gt=gt, ge=ge, lt=lt, le=le,
                                   choices=tuple(choices) if choices is not None else None,
                                   nullable=nullable, unit=unit, doc=doc)}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    if isinstance(default, (list, dict, set)):
        return dataclasses.field(default_factory=lambda: type(default)(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


# ----------------------------------------------------------------------------------------------- specs

Check = Callable[[dict, YMap, str, Context], None]


class Spec(Kind):
    """A mapping with declared fields; unknown keys are rejected with the nearest valid key suggested.

    Parameters
    ----------
    fields : sequence of Field
    cls : callable, optional
        Built from the checked values as ``cls(**values)``; the dict itself when omitted.
    check : callable, optional
        ``check(values, node, path, ctx)`` for cross-field rules, run when every field was valid.
        ``values`` may be modified in place (e.g. to fill a dependent default).
    fixed : mapping, optional
        Extra constructor arguments not read from the document (e.g. ``{"type": "sine"}``).
    doc : str
        What the mapping is.
    """

    def __init__(self, fields: Sequence[Field], cls: Callable[..., Any] | None = None, *,
                 check: Check | None = None, fixed: Mapping[str, Any] | None = None, doc: str = "") -> None:
        self.fields = {f.name: f for f in fields}
        self.cls = cls
        self.check = check
        self.fixed = dict(fixed or {})
        self.doc = doc

    @classmethod
    def from_dataclass(cls, dc: type, *, check: Check | None = None, doc: str = "",
                       exclude: Iterable[str] = ()) -> Spec:
        """The spec of a dataclass whose fields were declared with :func:`param`.

        Fields without :func:`param` metadata (e.g. a fixed ``type`` tag) are not read from the document;
        their dataclass default is used.
        """
        skip = set(exclude)
        fields = [Field(f.name, **f.metadata["vdcgraph.field"]) for f in dataclasses.fields(dc)
                  if "vdcgraph.field" in f.metadata and f.name not in skip]
        return cls(fields, dc, check=check, doc=doc or (dc.__doc__ or "").strip().split("\n")[0])

    def describe(self) -> str:
        return "a mapping"

    def unknown_key(self, key: str, mapping: YMap, path: str, ctx: Context,
                    known: Iterable[str] | None = None) -> None:
        names = list(known if known is not None else self.fields)
        hint = did_you_mean(key, names)
        listing = f" (known keys: {', '.join(names)})" if names else " (this mapping takes no keys)"
        ctx.error(mapping.key_location(key), join_path(path, key),
                  f"is not a known key{hint}{listing if not hint else ''}")

    def convert(self, node: YNode | None, path: str, ctx: Context, *, ignore: Iterable[str] = (),
                unknown: Callable[[str], str | None] | None = None) -> Any:
        """Check a mapping (``None`` = absent: every field takes its default).

        ``ignore`` names keys handled by the caller (a ``type`` tag); ``unknown(key)`` may return a
        specific message for an unknown key (used by :class:`Tagged` to name the type a key belongs to).
        """
        if node is None:
            node = YMap(ctx.file, 0, 0)
        if isinstance(node, YScalar) and node.value is None and not node.quoted:
            node = YMap(node.file, node.line, node.column)  # `plant:` with nothing under it
        if not isinstance(node, YMap):
            return ctx.error(node, path, f"must be a mapping of keys to values (got {node.kind_name})")
        n_errors = len(ctx.errors)
        skip = set(ignore)
        for key in node.items:
            if key in self.fields or key in skip:
                continue
            special = unknown(key) if unknown is not None else None
            if special:
                ctx.error(node.key_location(key), join_path(path, key), special)
            else:
                self.unknown_key(key, node, path, ctx)
        values: dict[str, Any] = {}
        for name, f in self.fields.items():
            sub = node.items.get(name)
            p = join_path(path, name)
            if sub is None:
                if f.required:
                    what = " ".join(x for x in (f.doc, f"[{f.unit}]" if f.unit else "") if x)
                    what = f" ({what})" if what else ""
                    where = path or "the document"
                    ctx.error(node, p, f"{where} is missing the required key '{name}'{what}", prefix=False)
                    values[name] = INVALID
                else:
                    values[name] = f.default
            else:
                values[name] = f.convert(sub, p, ctx)
        if len(ctx.errors) > n_errors or any(v is INVALID for v in values.values()):
            return INVALID
        if self.check is not None:
            self.check(values, node, path, ctx)
            if len(ctx.errors) > n_errors:
                return INVALID
        values.update(self.fixed)
        return self.cls(**values) if self.cls is not None else values


class Tagged(Kind):
    """A mapping whose ``type`` key chooses a :class:`Spec`; a bare string is shorthand for ``{type: X}``.

    Parameters
    ----------
    variants : mapping of str to Spec
        Each variant's spec (without the tag field; add ``fixed={"type": name}`` to store it).
    default : str, optional
        Variant used when the tag is absent; the tag is required when omitted.
    what : str
        Human name for messages ("trajectory type").
    shorthand : bool
        Accept a plain string as ``{type: string}``.
    refused : mapping of str to str, optional
        Tag values that are known but refused, with the reason.
    """

    def __init__(self, variants: Mapping[str, Spec], *, default: str | None = None, tag: str = "type",
                 what: str = "type", shorthand: bool = False,
                 refused: Mapping[str, str] | None = None) -> None:
        self.variants = dict(variants)
        self.default = default
        self.tag = tag
        self.what = what
        self.shorthand = shorthand
        self.refused = dict(refused or {})

    def describe(self) -> str:
        return f"a mapping with {self.tag}: " + " | ".join(self.variants)

    def convert(self, node: YNode | None, path: str, ctx: Context) -> Any:
        if node is None or (isinstance(node, YScalar) and node.value is None and not node.quoted):
            if self.default is None:
                return ctx.error(node, path, f"needs a {self.tag} ({' | '.join(self.variants)})")
            return self.variants[self.default].convert(None, path, ctx)
        tag_node: YNode | None
        body: YMap
        if isinstance(node, YScalar) and self.shorthand:
            tag_node, body = node, YMap(node.file, node.line, node.column)
        elif isinstance(node, YMap):
            tag_node, body = node.items.get(self.tag), node
        else:
            return ctx.error(node, path, f"must be a mapping with a '{self.tag}' key (got {node.kind_name})")
        tag_path = path if tag_node is node else join_path(path, self.tag)
        if tag_node is None:
            if self.default is None:
                return ctx.error(node, tag_path, f"{path} is missing the required key '{self.tag}' "
                                                 f"({' | '.join(self.variants)})", prefix=False)
            name = self.default
        else:
            name = Text().convert(tag_node, tag_path, ctx)
            if name is INVALID:
                return INVALID
            if name in self.refused:
                return ctx.error(tag_node, tag_path, f"'{name}' is refused: {self.refused[name]}")
            if name not in self.variants:
                known = list(self.variants) + list(self.refused)
                return ctx.error(tag_node, tag_path,
                                 f"'{name}' is not a known {self.what}{did_you_mean(name, known)} "
                                 f"(known: {', '.join(self.variants)})")
        spec = self.variants[name]

        def unknown(key: str) -> str | None:
            owners = [v for v, s in self.variants.items() if v != name and key in s.fields]
            if owners:
                return (f"is not an option of {self.what} '{name}' (it belongs to "
                        f"{' and '.join(repr(o) for o in owners)}); options of '{name}': "
                        f"{', '.join(spec.fields) or 'none'}")
            return None

        return spec.convert(body, path, ctx, ignore=(self.tag,), unknown=unknown)
