"""YAML loading that keeps a source mark on every node.

PyYAML's ``safe_load`` forgets where values came from and silently keeps the last of two duplicate keys.
Here the text is *composed* (parsed to a node graph with marks) and turned into a small tree of
:class:`YMap`, :class:`YSeq` and :class:`YScalar`, each knowing its 1-based line and column. Scalars keep
their raw text and whether they were quoted, so that the schema layer can

- read ``1e-3``, ``1E5`` (strings in YAML 1.1) as numbers where a number is expected,
- notice ``yes``/``no``/``on``/``off`` read as booleans where a number or a string is wanted,
- quote the value exactly as the user wrote it in an error message.

Duplicate keys and explicit tags other than YAML's own plain ones (``!weird``, ``!!python/...``) are
collected as :class:`~vdcgraph.errors.ConfigError` (the first occurrence is kept; a tagged value is read as
its text); syntax errors raise one located ``ConfigError`` at once.

The node graph PyYAML composes shares an aliased node between all its ``*uses``; the tree made here
repeats it at each use, so a small file of nested aliases (a "billion laughs") would expand without end.
The expansion is counted, and a document beyond :data:`MAX_NODES` nodes is refused at once.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Union

from vdcgraph.errors import ConfigError, Location

if TYPE_CHECKING:  # PyYAML is imported when a document is parsed: a cached model (simulation/cache.py) needs none
    import yaml

__all__ = ["MAX_DEPTH", "MAX_NODES", "YMap", "YNode", "YScalar", "YSeq", "from_python", "parse_yaml", "to_python"]

@functools.cache
def _yaml() -> tuple[Any, Any]:
    """PyYAML's loader class (the C composer where built: several times faster, the same marks) and a safe
    scalar constructor."""
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    return loader, yaml.constructor.SafeConstructor()


_TAG = "tag:yaml.org,2002:"
# Tags the resolver gives plain values by itself; any other tag was written by hand (`!x`, `!!binary`).
_PLAIN_TAGS = frozenset(_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "merge",
                                           "timestamp", "value"))

MAX_DEPTH = 64
"""Deepest nesting of lists and mappings: a robot file nests 4 or 5 levels; the tree is built recursively."""

MAX_NODES = 100_000
"""Most nodes a document may expand to, aliases repeated at each use. The bundled robots have a few
hundred; 100 000 is about what a robot file at the size limit (1 MB) could hold written out, and takes
half a second and a few tens of MB to build, where a 1 KB alias bomb would otherwise take gigabytes."""


def shown(raw: str, limit: int = 60) -> str:
    """``raw`` as quoted in an error message: whole if short, else its start and its length."""
    return raw if len(raw) <= limit else f"{raw[:40]}... ({len(raw)} characters)"


@dataclass(eq=False)
class YNode:
    """A node of the parsed document: where it starts (1-based line and column, 0 if synthetic)."""

    file: str
    line: int
    column: int

    @property
    def location(self) -> Location:
        return Location(self.file, self.line, self.column)

    @property
    def kind_name(self) -> str:
        """Human name of what this node is, for error messages ("a mapping", "a list", ...)."""
        raise NotImplementedError


@dataclass(eq=False)
class YScalar(YNode):
    """A scalar: ``value`` as YAML 1.1 resolves it (str, int, float, bool or None), plus the raw text."""

    value: Any = None
    raw: str = ""
    quoted: bool = False

    @property
    def kind_name(self) -> str:
        v = self.value
        if v is None:
            return "null"
        if isinstance(v, bool):
            return f"boolean {self.raw}"
        if isinstance(v, (int, float)):
            return f"number {shown(self.raw)}"
        return f"string {shown(self.raw)!r}"


@dataclass(eq=False)
class YSeq(YNode):
    """A sequence of nodes."""

    items: list[YNode] = field(default_factory=list)

    @property
    def kind_name(self) -> str:
        return "a list"


@dataclass(eq=False)
class YMap(YNode):
    """A mapping with string keys, in source order. ``keys[k]`` is the node of the key itself."""

    items: dict[str, YNode] = field(default_factory=dict)
    keys: dict[str, YScalar] = field(default_factory=dict)

    @property
    def kind_name(self) -> str:
        return "a mapping"

    def get(self, key: str) -> YNode | None:
        return self.items.get(key)

    def key_location(self, key: str) -> Location:
        k = self.keys.get(key)
        return k.location if k is not None else self.location


YValue = Union[YScalar, YSeq, YMap]


def _scalar(node: yaml.ScalarNode, file: str) -> YScalar:
    constructor = _yaml()[1]
    line, col = node.start_mark.line + 1, node.start_mark.column + 1
    quoted = node.style in ("'", '"', "|", ">")
    tag = node.tag
    if tag == _TAG + "str" or quoted:
        value: Any = node.value
    elif tag == _TAG + "int":
        try:
            value = constructor.construct_yaml_int(node)
        except ValueError:  # beyond Python's 4300-digit limit of int(str): kept as text, the schema refuses it
            value = node.value
    elif tag == _TAG + "float":
        value = constructor.construct_yaml_float(node)
    elif tag == _TAG + "bool":
        value = constructor.construct_yaml_bool(node)
    elif tag == _TAG + "null":
        value = None
    else:  # timestamps, binary, custom tags: keep the text; the schema will say what it wanted
        value = node.value
    return YScalar(file, line, col, value=value, raw=node.value, quoted=quoted)


class _Converter:
    def __init__(self, file: str, max_nodes: int = MAX_NODES) -> None:
        self.file = file
        self.errors: list[ConfigError] = []
        self._active: set[int] = set()
        self._budget = max_nodes
        self._max_nodes = max_nodes

    def _location(self, node: yaml.Node) -> Location:
        return Location(self.file, node.start_mark.line + 1, node.start_mark.column + 1)

    def _count(self, node: yaml.Node) -> None:
        import yaml

        self._budget -= 1
        if self._budget < 0:
            raise ConfigError(
                f"the document expands to more than {self._max_nodes} values (YAML aliases repeat the "
                "node they point at at every use; nested aliases multiply): refused as an alias bomb "
                "or a file far larger than any robot", self._location(node))
        if node.tag not in _PLAIN_TAGS:
            self.errors.append(ConfigError(
                f"unknown YAML tag '{node.tag.replace(_TAG, '!!')}': robot files take plain values "
                "(remove the tag)", self._location(node)))
            # read it as plain text/list/mapping from now on: an aliased node is reported once, not per use
            node.tag = _TAG + ("str" if isinstance(node, yaml.ScalarNode) else
                               "seq" if isinstance(node, yaml.SequenceNode) else "map")

    def convert(self, node: yaml.Node) -> YValue:
        import yaml

        self._count(node)
        if isinstance(node, yaml.ScalarNode):
            return _scalar(node, self.file)
        if id(node) in self._active:  # an alias pointing at one of its own ancestors
            mark = node.start_mark
            raise ConfigError(
                "recursive YAML alias (a node that contains itself)",
                Location(self.file, mark.line + 1, mark.column + 1),
            )
        if len(self._active) >= MAX_DEPTH:
            raise ConfigError(f"lists and mappings nested more than {MAX_DEPTH} deep (a robot file nests "
                              "4 or 5 levels)", self._location(node))
        self._active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return YSeq(self.file, node.start_mark.line + 1, node.start_mark.column + 1,
                            items=[self.convert(n) for n in node.value])
            return self._mapping(node)
        finally:
            self._active.discard(id(node))

    def _mapping(self, node: yaml.MappingNode) -> YMap:
        import yaml

        out = YMap(self.file, node.start_mark.line + 1, node.start_mark.column + 1)
        merged: list[YMap] = []
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag == _TAG + "merge":
                value = self.convert(value_node)
                sources = value.items if isinstance(value, YSeq) else [value]
                for src in sources:
                    if isinstance(src, YMap):
                        merged.append(src)
                    else:
                        self.errors.append(ConfigError(
                            f"'<<' merges mappings only (got {src.kind_name})", src.location))
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                mark = key_node.start_mark
                self.errors.append(ConfigError(
                    "mapping keys must be plain names (got a mapping or list as a key)",
                    Location(self.file, mark.line + 1, mark.column + 1)))
                continue
            key = _scalar(key_node, self.file)
            name = key.raw  # keys are names: 'on', 'yes' or '1' stay text
            if name in out.items:
                first = out.keys[name]
                self.errors.append(ConfigError(
                    f"duplicate key '{name}' (first given at line {first.line}; "
                    "YAML would silently keep only the last one)",
                    key.location, path=name))
                continue
            out.keys[name] = key
            out.items[name] = self.convert(value_node)
        for src in reversed(merged):  # explicit keys win, then the earlier merge sources
            for name, value in src.items.items():
                if name not in out.items:
                    out.items[name] = value
                    out.keys[name] = src.keys[name]
        return out


def _check_depth(text: str, file: str) -> None:
    """Refuse nesting beyond :data:`MAX_DEPTH` from the event stream, before composing.

    The C composer recurses once per level on the C stack: 50 000 nested ``[`` crash the interpreter
    outright, so the depth must be known before it runs. Parsing to events is flat (and takes a fraction
    of the time composing does).
    """
    import yaml

    depth = 0
    for event in yaml.parse(text, Loader=_yaml()[0]):
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_DEPTH:
                mark = event.start_mark
                raise ConfigError(f"lists and mappings nested more than {MAX_DEPTH} deep (a robot file nests "
                                  "4 or 5 levels)", Location(file, mark.line + 1, mark.column + 1))
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def parse_yaml(text: str, file: str) -> tuple[YValue | None, list[ConfigError]]:
    """Parse one YAML document keeping marks.

    Parameters
    ----------
    text : str
        The document.
    file : str
        Name used in every error location.

    Returns
    -------
    tree : YScalar, YSeq, YMap or None
        The document (``None`` if it is empty).
    errors : list of ConfigError
        Problems that do not stop reading (duplicate keys, bad merge keys).

    Raises
    ------
    ConfigError
        On a YAML syntax error, located at the problem.
    """
    import yaml

    try:
        _check_depth(text, file)
        node = yaml.compose(text, Loader=_yaml()[0])
    except RecursionError:  # the composer recurses once per level of nesting
        raise ConfigError(f"lists and mappings nested far more than {MAX_DEPTH} deep (a robot file nests "
                          "4 or 5 levels)", Location(file)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or "invalid YAML"
        context = f" ({exc.context})" if exc.context and exc.problem else ""
        loc = Location(file, mark.line + 1, mark.column + 1) if mark is not None else Location(file)
        raise ConfigError(f"YAML syntax error: {what}{context}", loc) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"YAML syntax error: {exc}", Location(file)) from None
    if node is None:
        return None, []
    conv = _Converter(file)
    return conv.convert(node), conv.errors


def from_python(value: Any, file: str = "<override>") -> YValue:
    """Wrap plain Python data (dict/list/scalars) as an unlocated tree, e.g. to re-validate overrides."""
    if isinstance(value, dict):
        out = YMap(file, 0, 0)
        for k, v in value.items():
            out.keys[str(k)] = YScalar(file, 0, 0, value=str(k), raw=str(k))
            out.items[str(k)] = from_python(v, file)
        return out
    if isinstance(value, (list, tuple)):
        return YSeq(file, 0, 0, items=[from_python(v, file) for v in value])
    if value is None:
        raw = "null"
    elif isinstance(value, bool):
        raw = "true" if value else "false"
    else:
        raw = str(value)
    return YScalar(file, 0, 0, value=value, raw=raw, quoted=isinstance(value, str))


def to_python(node: YNode | None) -> Any:
    """The plain Python value of a tree (as ``yaml.safe_load`` would give, first duplicate kept)."""
    if node is None:
        return None
    if isinstance(node, YMap):
        return {k: to_python(v) for k, v in node.items.items()}
    if isinstance(node, YSeq):
        return [to_python(v) for v in node.items]
    assert isinstance(node, YScalar)
    return node.value
