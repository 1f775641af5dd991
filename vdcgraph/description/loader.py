"""Reading a robot file into a checked :class:`RobotDescription` (no graph analysis, no numerics).

:func:`read_description` checks the top level, every subsystem's parameters against its type's spec, the
shape of every connection and every section, collecting located errors in a
:class:`~vdcgraph.description.schema.Context`. The tree checks and the compilation into an immutable
:class:`~vdcgraph.graph.model.Model` are in :mod:`vdcgraph.graph`.
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vdcgraph.description.limits import MAX_SUBSYSTEMS, check_limits, subsystem_table
from vdcgraph.description.schema import INVALID, Context, Integer, Text, did_you_mean, join_path
from vdcgraph.description.sections import SECTION_SPECS, OpenLoopControllerConfig, TaskConfig, check_sections
from vdcgraph.description.yaml_source import YMap, YNode, YScalar, YSeq, parse_yaml
from vdcgraph.errors import ConfigError, Location

__all__ = [
    "MAX_FILE_BYTES",
    "NAME_PATTERN",
    "SCHEMA_VERSION",
    "TOP_LEVEL_KEYS",
    "ConnectionEntry",
    "RobotDescription",
    "SubsystemEntry",
    "bundled_robot_path",
    "bundled_robots",
    "decode_source",
    "read_bytes_limited",
    "recording_reads",
    "read_description",
    "read_source",
    "source_hash",
    "resolve_robot_path",
    "resolve_task",
]

SCHEMA_VERSION = 1
TOP_LEVEL_KEYS = ("schema_version", "name", "description", "subsystems", "connections",
                  "task", "controller", "plant", "sensors", "simulation", "disturbances", "plant_set")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
"""What a robot's ``name`` may be: it names the default output folder ``runs/<name>``, so it is one safe
path component (letters, digits, ``_ . -``, not starting with ``.`` or ``-``; so never ``..``, ``/``, a
NUL byte or an absolute path) of at most 64 characters (file systems refuse components beyond 255 bytes)."""


@dataclass(frozen=True)
class SubsystemEntry:
    """One checked entry of ``subsystems``."""

    name: str
    type: Any  # SubsystemType
    params: Any  # the type's params dataclass, or INVALID
    location: Location  # of the name key


@dataclass(frozen=True)
class ConnectionEntry:
    """One checked entry of ``connections``: upstream tip port -> downstream base port."""

    index: int
    upstream: str
    upstream_port: str
    downstream: str
    downstream_port: str
    location: Location


@dataclass
class RobotDescription:
    """A robot file after the per-entry checks (input of :func:`vdcgraph.graph.build_graph`)."""

    file: str
    source_path: str
    source_text: str
    source_hash: str
    name: str = ""
    description: str = ""
    subsystems: list[SubsystemEntry] = field(default_factory=list)
    connections: list[ConnectionEntry] = field(default_factory=list)
    sections: dict[str, Any] = field(default_factory=dict)
    section_nodes: dict[str, YNode | None] = field(default_factory=dict)
    subsystems_location: Location | None = None
    connections_ok: bool = True  # False when a connection or subsystem type was wrong (skip tree checks)
    tree: YNode | None = None  # the document, for locating what later checks find

    def subsystem(self, name: str) -> SubsystemEntry | None:
        for s in self.subsystems:
            if s.name == name:
                return s
        return None

    def locate(self, path: str) -> YNode | Location:
        """The deepest node of the document on a dotted path (``subsystems.tip.k_fI``; ``name[k]`` steps
        into item k of a list, ``task.path.waypoints[1]``), or the file."""
        node: YNode | None = self.tree
        best: YNode | Location = Location(self.file, 1, 1)
        for part in path.replace("[", ".[").split("."):
            if isinstance(node, YMap) and part in node.items:
                node = node.items[part]
            elif isinstance(node, YSeq) and part[1:-1].isdigit() and int(part[1:-1]) < len(node.items):
                node = node.items[int(part[1:-1])]
            else:
                break
            best = node
        return best


# ------------------------------------------------------------------------------------------ sources


def _robots_dirs() -> list[Path]:
    pkg = Path(__file__).resolve().parent.parent  # vdcgraph/
    return [pkg / "_robots", pkg.parent / "robots"]


def bundled_robots() -> list[str]:
    """Names of the bundled robots (``paper_system1``, ...)."""
    names: set[str] = set()
    for d in _robots_dirs():
        if d.is_dir():
            names.update(p.stem for p in d.glob("*.yaml"))
    return sorted(names)


def bundled_robot_path(name: str) -> Path:
    """Path of a bundled robot by name (``"paper_system1"`` or ``"paper_system1.yaml"``).

    Looks in the installed package data (``vdcgraph/_robots``) first, then in the repository's
    ``robots/`` next to the package.

    Raises
    ------
    ConfigError
        If there is no such bundled robot (the message lists the bundled ones).
    """
    stem = name.removesuffix(".yaml")
    for d in _robots_dirs():
        p = d / f"{stem}.yaml"
        if p.is_file():
            return p
    known = bundled_robots()
    raise ConfigError(f"{name}: no bundled robot of that name{did_you_mean(stem, known)} "
                      f"(bundled: {', '.join(known) or 'none found'})", path=name)


def resolve_robot_path(path_or_name: str | Path) -> Path:
    """An existing file as given, else a bundled robot if the argument is a bare name."""
    text = str(path_or_name)
    if "\0" in text:
        raise ConfigError(f"{text!r}: a file name cannot hold a NUL byte")
    p = Path(path_or_name)
    if p.exists():
        if p.is_dir():
            raise ConfigError(f"{p}: is a directory, not a robot file")
        return p
    if "/" not in text and "\\" not in text:
        try:
            return bundled_robot_path(text)
        except ConfigError:
            pass
    known = bundled_robots()
    raise ConfigError(f"{text}: no such file (and no bundled robot of that name; bundled: "
                      f"{', '.join(known) or 'none'})", path=text)


MAX_FILE_BYTES = 1024 * 1024
"""Largest robot file read [bytes]: the bundled ones are 2 to 5 KB; 1 MB is far beyond any hand-written
robot and bounds what the YAML parser and the error messages ever hold."""


_READ_LOGS: list[dict[str, str]] = []  # the open recording_reads() logs


@contextmanager
def recording_reads(log: dict[str, str]) -> Iterator[dict[str, str]]:
    """Record into ``log`` (resolved path -> SHA-256 of its bytes) every file :func:`read_bytes_limited` reads
    meanwhile: the robot file and the CSV signals it names, whose contents a compiled model depends on
    (what :mod:`vdcgraph.simulation.cache` checks before it reuses one)."""
    _READ_LOGS.append(log)
    try:
        yield log
    finally:
        _READ_LOGS.remove(log)


def read_bytes_limited(path: Path, display: str, limit: int = MAX_FILE_BYTES, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or a one-line ConfigError.

    The file is opened without blocking and checked with ``fstat`` before anything is read, so that a
    FIFO (which would block), a device such as ``/dev/zero`` (which never ends) or a folder is refused at
    once; at most ``limit + 1`` bytes are read, so a file that grows meanwhile cannot exhaust memory.
    """
    import os
    import stat

    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise ConfigError(f"{display}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                    else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                    else "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            raise ConfigError(f"{display}: is {kind}, not a regular {what}")
        if st.st_size > limit:
            raise ConfigError(f"{display}: is {st.st_size} bytes; a {what} is at most {limit} bytes")
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ConfigError(f"{display}: cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise ConfigError(f"{display}: is more than {limit} bytes; a {what} is at most {limit} bytes")
    if _READ_LOGS:
        digest = hashlib.sha256(data).hexdigest()
        for log in _READ_LOGS:
            log[str(Path(path).resolve())] = digest
    return data


def read_source(path: Path, display: str, what: str = "robot file") -> tuple[str, bytes]:
    """The text and bytes of a robot file, with located errors for unreadable, special, oversized or
    non-UTF-8 files (see :func:`read_bytes_limited`)."""
    data = read_bytes_limited(path, display, what=what)
    return decode_source(data, display), data


def decode_source(data: bytes, display: str) -> str:
    """``data`` decoded as UTF-8 (a leading BOM dropped), or a ConfigError located at the first bad byte."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(f"is not UTF-8 text (byte 0x{data[exc.start]:02x})", Location(display, line, col)) \
            from None


def source_hash(text: str) -> str:
    """SHA-256 of a robot's text as UTF-8, without a byte-order mark.

    It is the hash of the file's bytes for a file without a BOM (``sha256sum`` agrees), and the same for
    the file with a BOM, so that a run's ``robot.yaml`` (written from the text) hashes to the hash of the
    file the run was made from either way.
    """
    return hashlib.sha256(text.removeprefix("\ufeff").encode("utf-8", "surrogatepass")).hexdigest()


# ------------------------------------------------------------------------------------------- reading


def read_description(text: str, file: str, *, types: Mapping[str, Any], source_path: str = "",
                     data: bytes | None = None, base_dir: str | None = None) -> tuple[RobotDescription, Context]:
    """Check a robot document entry by entry.

    Parameters
    ----------
    text : str
        The YAML text.
    types : mapping of str to SubsystemType
        The subsystem types the document may use, by their ``type:`` name (the registry
        :data:`vdcgraph.subsystems.SUBSYSTEM_TYPES`, handed in by :func:`vdcgraph.graph.load.load_robot`:
        the description layer knows no type).
    file : str
        Name used in error locations.
    source_path : str
        Absolute path of the file ('' for text not read from a file).
    data : bytes, optional
        The file's bytes. Not hashed: the hash is over ``text`` (see :func:`source_hash`).
    base_dir : str, optional
        Directory relative paths (CSV signals) are resolved from; the current directory when omitted.

    Returns
    -------
    description : RobotDescription
    context : Context
        Holds the errors found (possibly none).

    Raises
    ------
    ConfigError
        At once for a YAML syntax error or a document that is not a mapping.
    """
    desc = RobotDescription(file=file, source_path=source_path, source_text=text,
                            source_hash=source_hash(text))
    ctx = Context(file, base_dir)
    tree, dup_errors = parse_yaml(text, file)
    ctx.extend(dup_errors)
    if tree is None:
        raise ConfigError("the file is empty: a robot file is a mapping with schema_version, name, "
                          "subsystems and connections", Location(file, 1, 1))
    desc.tree = tree
    if not isinstance(tree, YMap):
        raise ConfigError(f"a robot file must be a mapping of keys (schema_version, name, ...) "
                          f"(got {tree.kind_name})", tree.location)

    for key in tree.items:
        if key not in TOP_LEVEL_KEYS:
            hint = did_you_mean(key, TOP_LEVEL_KEYS)
            ctx.error(tree.key_location(key), key, f"is not a known top-level key{hint}"
                      + ("" if hint else f" (known: {', '.join(TOP_LEVEL_KEYS)})"))
    for key in ("schema_version", "name", "subsystems", "connections"):
        if key not in tree.items:
            ctx.error(Location(file, 1, 1), key, f"the document is missing the required key '{key}'",
                      prefix=False)

    node = tree.items.get("schema_version")
    if node is not None:
        version = Integer().convert(node, "schema_version", ctx)
        if version is not INVALID and version != SCHEMA_VERSION:
            ctx.error(node, "schema_version", f"must be {SCHEMA_VERSION}, the only version this vdcgraph "
                                              f"reads (got {version})")
    node = tree.items.get("name")
    if node is not None:
        name = Text().convert(node, "name", ctx)
        desc.name = name if name is not INVALID else ""
        if name is not INVALID and not name.strip():
            ctx.error(node, "name", "must not be empty")
        elif name is not INVALID and not NAME_PATTERN.match(name):
            shown = name if len(name) <= 40 else name[:40] + f"... ({len(name)} characters)"
            ctx.error(node, "name", "must be a plain name of at most 64 letters, digits, '_', '.' or '-', "
                                    "not starting with '.' or '-': it names the output folder runs/<name> "
                                    f"(got {shown!r})")
    node = tree.items.get("description")
    if node is not None:
        d = Text().convert(node, "description", ctx)
        desc.description = d if d is not INVALID else ""

    types = _read_subsystems(tree, desc, registry=types, ctx=ctx)
    _read_connections(tree.items.get("connections"), desc, types, ctx)

    for key, spec in SECTION_SPECS.items():
        node = tree.items.get(key)
        desc.section_nodes[key] = node
        desc.sections[key] = spec.convert(node, key, ctx)
    check_sections(desc.sections, desc.section_nodes, ctx)
    _check_disturbance_ports(desc, types, ctx)
    check_limits(desc.sections, desc.section_nodes, subsystem_table(desc.subsystems), ctx)
    task = desc.sections.get("task")
    if task is not INVALID and all(s.type is not None for s in desc.subsystems):
        desc.sections["task"] = resolve_task(task, {s.name: s.type for s in desc.subsystems},
                                             desc.section_nodes.get("task"), ctx,
                                             params={s.name: s.params for s in desc.subsystems})
    ctrl = desc.sections.get("controller")
    if isinstance(ctrl, OpenLoopControllerConfig) and all(s.type is not None for s in desc.subsystems):
        check_open_loop_names(ctrl, {s.name: s.type for s in desc.subsystems},
                              {s.name: s.params for s in desc.subsystems}, desc.section_nodes.get("controller"),
                              ctx)
    return desc, ctx


def _check_disturbance_ports(desc: RobotDescription, types: Mapping[str, Any], ctx: Context) -> None:
    """Every disturbance names an existing port (``subsystem.PORT``) of the graph."""
    node = desc.section_nodes.get("disturbances")
    if not isinstance(node, YMap):
        return
    names = [s.name for s in desc.subsystems]
    # Read from the document itself, so that a port is checked even when another field of its entry is wrong.
    for key, entry in node.items.items():
        where = entry.items.get("port") if isinstance(entry, YMap) else None
        if not isinstance(where, YScalar) or not isinstance(where.value, str):
            continue  # missing or not a string: the schema reported it
        path = join_path(join_path("disturbances", key), "port")
        name, _, port = where.value.rpartition(".")
        if not name:
            ctx.error(where, path, f"must name a port as subsystem.PORT, e.g. tip.B (got {where.value})")
            continue
        if name not in names:
            ctx.error(where, path, f"names no subsystem '{name}'{did_you_mean(name, names)} "
                                   f"(subsystems: {', '.join(names)})")
            continue
        stype = types.get(name)
        sub = desc.subsystem(name)
        if stype is None or sub is None or sub.params is INVALID:
            continue  # already reported
        if stype.base_port is None:
            ctx.error(where, path, f"'{name}' is the base: load the port of what it carries instead "
                                   f"(e.g. the first link's B)")
        elif stype.port_role(port, sub.params) is None:
            ctx.error(where, path, f"'{name}' ({stype.name}) has no port '{port}'"
                                   f"{did_you_mean(port, list(stype.ports_of(sub.params)))} "
                                   f"(its ports: {stype.ports_text(sub.params)})")


def check_open_loop_names(ctrl: OpenLoopControllerConfig, types: Mapping[str, Any], params: Mapping[str, Any],
                          node: YNode | None, ctx: Context) -> None:
    """Every name under ``controller.torques`` takes a torque ``tau`` (an unlocked joint), under
    ``controller.bodies`` a force ``f`` and moment ``m`` (an actuated rigid body): what its type's
    ``behaviour.inputs`` says (the open-loop driver maps them by these quantities)."""
    def takes(t: Any, p: Any, quantity: str) -> bool:
        return p is not None and p is not INVALID and quantity in t.behaviour.inputs(p)

    for key, quantity, what in (("torques", "tau", "unlocked revolute joint"), ("bodies", "f", "actuated rigid body")):
        sub = node.items.get(key) if isinstance(node, YMap) else None
        fits = [n for n, t in types.items() if takes(t, params.get(n), quantity)]
        for name in getattr(ctrl, key):
            where = sub.key_location(name) if isinstance(sub, YMap) and name in sub.items else sub
            path = f"controller.{key}.{name}"
            if name not in types:
                ctx.error(where, path, f"names no subsystem '{name}'{did_you_mean(name, list(types))} "
                                       f"(got {name}; {what}s: {', '.join(fits) or 'none'})")
            elif name not in fits:
                ctx.error(where, path, f"'{name}' is not an {what} (got {_a(types[name].name)}; "
                                       f"{what}s: {', '.join(fits) or 'none'})")


def _read_subsystems(tree: YMap, desc: RobotDescription, *, registry: Mapping[str, Any], ctx: Context
                     ) -> dict[str, Any]:
    node = tree.items.get("subsystems")
    types: dict[str, Any] = {}
    if node is None:
        return types
    desc.subsystems_location = node.location
    if not isinstance(node, YMap):
        ctx.error(node, "subsystems", f"must be a mapping of names to subsystems (got {node.kind_name})")
        desc.connections_ok = False
        return types
    if not node.items:
        ctx.error(node, "subsystems", "must name at least one subsystem")
        desc.connections_ok = False
    if len(node.items) > MAX_SUBSYSTEMS:
        ctx.error(node, "subsystems", f"must name at most {MAX_SUBSYSTEMS} subsystems: the controller visits "
                                      f"each at every step (got {len(node.items)})")
        desc.connections_ok = False
        return types
    known = sorted(registry)
    for name, sub in node.items.items():
        path = join_path("subsystems", name)
        loc = node.key_location(name)
        if not _NAME_RE.match(name):
            ctx.error(loc, path, "is not a valid subsystem name: use letters, digits and _ "
                                 "(not starting with a digit), since connections write name.PORT")
        if not isinstance(sub, YMap):
            ctx.error(sub, path, f"must be a mapping with a 'type' and its parameters (got {sub.kind_name})")
            desc.subsystems.append(SubsystemEntry(name, None, INVALID, loc))
            desc.connections_ok = False
            continue
        tnode = sub.items.get("type")
        stype = None
        if tnode is None:
            ctx.error(sub, join_path(path, "type"), f"{path} is missing the required key 'type' "
                                                     f"(known types: {', '.join(known)})", prefix=False)
        else:
            tname = Text().convert(tnode, join_path(path, "type"), ctx)
            if tname is not INVALID:
                stype = registry.get(tname)
                if stype is None:
                    ctx.error(tnode, join_path(path, "type"),
                              f"names an unknown subsystem type '{tname}'{did_you_mean(tname, known)} "
                              f"(known types: {', '.join(known)})")
        if stype is None:
            desc.connections_ok = False
            desc.subsystems.append(SubsystemEntry(name, None, INVALID, loc))
            continue
        params = stype.spec.convert(sub, path, ctx, ignore=("type",))
        desc.subsystems.append(SubsystemEntry(name, stype, params, loc))
        types[name] = stype
    return types


def _read_connections(node: YNode | None, desc: RobotDescription, types: Mapping[str, Any],
                      ctx: Context) -> None:
    if node is None:
        desc.connections_ok = False
        return
    if isinstance(node, YScalar) and node.value is None:
        return  # `connections:` with nothing: a robot of one subsystem (the tree checks will judge it)
    if not isinstance(node, YSeq):
        ctx.error(node, "connections", f"must be a list of [upstream.PORT, downstream.PORT] pairs "
                                       f"(got {node.kind_name})")
        desc.connections_ok = False
        return
    names = [s.name for s in desc.subsystems]
    used: dict[tuple[str, str], tuple[int, YNode]] = {}
    for i, item in enumerate(node.items):
        path = f"connections[{i}]"
        if not isinstance(item, YSeq) or len(item.items) != 2:
            got = f"a list of {len(item.items)}" if isinstance(item, YSeq) else item.kind_name
            ctx.error(item, path, f"must be a pair [upstream.PORT, downstream.PORT], e.g. [base.T, link.B] "
                                  f"(got {got})")
            desc.connections_ok = False
            continue
        ends: list[tuple[str, str] | None] = []
        for j, end in enumerate(item.items):
            ends.append(_read_end(end, f"{path}[{j}]", j, names, types, desc, ctx))
        if ends[0] is None or ends[1] is None:
            desc.connections_ok = False
            continue
        (up, up_port), (down, down_port) = ends  # type: ignore[misc]
        ok = True
        ends_used = (((up, up_port), item.items[0], 0), ((down, down_port), item.items[1], 1))
        for (sub, port), end_node, j in ends_used:
            if (sub, port) in used:
                first_i, first_node = used[(sub, port)]
                ctx.error(end_node, f"{path}[{j}]",
                          f"connects port {sub}.{port} a second time (already connected by connections"
                          f"[{first_i}] at line {first_node.line}); a port takes one connection")
                ok = False
        if not ok:
            desc.connections_ok = False
            continue
        used[(up, up_port)] = (i, item.items[0])
        used[(down, down_port)] = (i, item.items[1])
        desc.connections.append(ConnectionEntry(i, up, up_port, down, down_port, item.location))


def _read_end(end: YNode, path: str, j: int, names: list[str], types: Mapping[str, Any],
              desc: RobotDescription, ctx: Context) -> tuple[str, str] | None:
    if not isinstance(end, YScalar) or not isinstance(end.value, str) or "." not in end.value:
        got = end.raw if isinstance(end, YScalar) else end.kind_name
        ctx.error(end, path, f"must name a port as subsystem.PORT, e.g. link.B (got {got})")
        return None
    name, port = end.value.rsplit(".", 1)
    if name not in names:
        ctx.error(end, path, f"names no subsystem '{name}'{did_you_mean(name, names)} "
                             f"(subsystems: {', '.join(names) or 'none'})")
        return None
    stype = types.get(name)
    if stype is None:  # its type was wrong: already reported
        return None
    entry = desc.subsystem(name)
    params = entry.params if entry is not None else None
    if stype.instance_tip_ports is not None and params is INVALID and port != getattr(stype.base_port, "name",
                                                                                      None):
        return None  # its parameters (which declare its ports) were wrong: already reported
    role = stype.port_role(port, params)
    want = "tip" if j == 0 else "base"
    if role is None:
        ports_text = stype.ports_text(params)
        if want == "tip" and not stype.tips(params) and stype.leaf == "must":
            ctx.error(end, path, f"'{name}' is {_a(stype.name)}, which must be a leaf: nothing can be "
                                 f"connected downstream of it (its ports: {ports_text})")
        elif want == "base" and stype.base_port is None and stype.root == "must":
            ctx.error(end, path, f"'{name}' is {_a(stype.name)}, which must be the root: nothing can be "
                                 f"connected upstream of it (its ports: {ports_text})")
        else:
            ctx.error(end, path, f"'{name}' ({stype.name}) has no port '{port}'"
                                 f"{did_you_mean(port, list(stype.ports_of(params)))} (its ports: {ports_text})")
        return None
    if role != want:
        first = "first" if j == 0 else "second"
        ctx.error(end, path, f"{name}.{port} is a {role} port, but the {first} entry of a connection must be "
                             f"the {'upstream tip' if j == 0 else 'downstream base'} port "
                             f"([upstream.T, downstream.B]; is the pair reversed?)")
        return None
    return name, port


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def resolve_task(task: TaskConfig, types: Mapping[str, Any], node: YNode | None, ctx: Context,
                 params: Mapping[str, Any] | None = None) -> Any:
    """Fill in and check ``task.end_effector`` and ``task.joints`` against the subsystems.

    ``types`` maps subsystem names to their SubsystemType, ``params`` (optional) to their parameters
    (used to refuse a trajectory for a locked joint).
    """
    if not _check_joints(task, types, node, ctx, params or {}):
        return INVALID
    return _resolve_end_effector(task, types, node, ctx)


def _check_joints(task: TaskConfig, types: Mapping[str, Any], node: YNode | None, ctx: Context,
                  params: Mapping[str, Any]) -> bool:
    jnode = node.items.get("joints") if isinstance(node, YMap) else None
    joints = [n for n, t in types.items() if t.joint]
    ok = True
    for name in task.joints:
        where = jnode.key_location(name) if isinstance(jnode, YMap) and name in jnode.items else jnode
        path = f"task.joints.{name}"
        if name not in types:
            ctx.error(where, path, f"names no subsystem '{name}'{did_you_mean(name, list(types))} "
                                   f"(joints: {', '.join(joints) or 'none'})")
            ok = False
        elif not types[name].joint:
            ctx.error(where, path, f"'{name}' is {_a(types[name].name)}, not a joint "
                                   f"(joints: {', '.join(joints) or 'none'})")
            ok = False
        elif getattr(params.get(name), "locked", False):
            ctx.error(where, path, f"'{name}' is locked: it has no angle to follow (unlock it or remove "
                                   "its trajectory)")
            ok = False
    return ok


def _resolve_end_effector(task: TaskConfig, types: Mapping[str, Any], node: YNode | None,
                          ctx: Context) -> Any:
    carriers = [n for n, t in types.items() if t.carries_task]
    kinds = sorted({t.name for t in types.values() if t.carries_task}) or ["end_effector"]
    kind = kinds[0]
    ee_node = node.items.get("end_effector") if isinstance(node, YMap) else None
    name = task.end_effector
    if name is None:
        if len(carriers) == 1:
            return replace(task, end_effector=carriers[0])
        if not carriers:
            if node is not None:  # a task was written: it needs somebody to carry it
                ctx.error(node, "task", f"needs {_a(kind)} subsystem, but the robot has none")
                return INVALID
            return task
        ctx.error(node, "task.end_effector", f"must be given: the robot has several end effectors "
                                             f"({', '.join(carriers)})")
        return INVALID
    if name not in types:
        hint = did_you_mean(name, list(types))
        ctx.error(ee_node, "task.end_effector", f"names no subsystem '{name}'{hint} "
                                                f"(end effectors: {', '.join(carriers) or 'none'})")
        return INVALID
    if name not in carriers:
        ctx.error(ee_node, "task.end_effector", f"'{name}' is {_a(types[name].name)}, not {_a(kind)} "
                                                f"(end effectors: {', '.join(carriers) or 'none'})")
        return INVALID
    return task
