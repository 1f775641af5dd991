"""The ``vdcgraph`` command line.

Each subcommand is one function registered with :func:`command`; it receives the parsed arguments and
returns the exit status. Adding one (``simulate``, ``modes``, ``stability``) means writing::

    def _simulate_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("file", metavar="FILE", help=ROBOT_HELP)

    @command("simulate", help="run a closed-loop simulation", configure=_simulate_args)
    def _simulate(args: argparse.Namespace) -> int:
        from vdcgraph.simulation import simulate   # heavy imports inside the command
        ...
        return 0

Only argparse and the light modules are imported at start; a command imports what it needs. Any
:class:`~vdcgraph.errors.ConfigError` raised by a command is printed (one line per problem) on stderr and
gives exit status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vdcgraph import __version__
from vdcgraph.errors import ConfigError

__all__ = ["COMMANDS", "EXIT_DIVERGED", "EXIT_ERROR", "EXIT_FAILED", "EXIT_HELP", "EXIT_OK", "ROBOT_HELP", "Command",
           "build_parser", "command", "main"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_ERROR = 2
EXIT_DIVERGED = 3
ROBOT_HELP = "a robot YAML file, or the name of a bundled robot (list them with 'vdcgraph robots')"
EXIT_HELP = """\
exit status (every command):
  0    success
  1    a negative verdict: stability unstable or marginal, an audit check fails, a sweep point failed
  2    bad input: a robot file, a saved run, a flag, an --out folder (one located line on stderr, no
       traceback, found before a run starts)
  3    simulate diverged (the files keep what was computed)
  130  interrupted by Ctrl-C (SIGINT): simulate and audit keep what was computed, sweep the finished points
  143  stopped by SIGTERM (kept as for 130)
"""


# --------------------------------------------------------------------------------- shared flags and checks


def _robot_arg(p: argparse.ArgumentParser) -> None:
    """The positional robot of every robot command: ``FILE`` (a path or a bundled robot's name)."""
    p.add_argument("file", metavar="FILE", help=ROBOT_HELP)


def _output_args(p: argparse.ArgumentParser, json_help: str) -> None:
    """``--json`` and ``-q/--quiet``, the same on every command.

    ``--json`` prints the command's result as one JSON document on stdout (also with ``--quiet``);
    ``--quiet`` prints nothing else: no text, no progress; errors still go to stderr.
    """
    p.add_argument("--json", action="store_true", help=json_help)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but errors (and the JSON with --json); no progress")


def _force_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="overwrite the results of an earlier run in the output folder (refused without it)")


class _Bounded:
    """An argparse type: a number in [lo, hi] (``lo_open``: lo excluded), its bounds named in the error.

    argparse puts the flag's name in front (``argument --count: ...``) and exits 2; the bounds are kept
    on the instance so that the tests can try a value beyond each.
    """

    def __init__(self, kind: type, lo: float, hi: float, *, lo_open: bool = False, what: str = "") -> None:
        self.kind, self.lo, self.hi, self.lo_open, self.what = kind, lo, hi, lo_open, what
        self.__name__ = "integer" if kind is int else "number"  # argparse's "invalid <name> value"

    def describe(self) -> str:
        left = "(" if self.lo_open else "["
        return f"{'a whole number' if self.kind is int else 'a number'} in {left}{_num(self.lo)}, {_num(self.hi)}]"

    def __call__(self, text: str) -> float:
        import math

        try:
            v = self.kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"expected {self.describe()}{self.what} (got {text!r})") from None
        ok = math.isfinite(v) and (v > self.lo if self.lo_open else v >= self.lo) and v <= self.hi
        if not ok:
            raise argparse.ArgumentTypeError(f"expected {self.describe()}{self.what} (got {text})")
        return v


def _progress_stream(args: argparse.Namespace) -> Any:
    """Where progress goes: stderr when it is a terminal and ``--quiet`` is not given, else None."""
    stream = sys.stderr
    return stream if not getattr(args, "quiet", False) and stream.isatty() else None


class _Phases:
    """Progress of a command made of a few long phases: ``phase("building the plant")`` on one line."""

    def __init__(self, stream: Any, name: str) -> None:
        import time

        self.stream, self.name, self.t0, self.open = stream, name, time.monotonic(), False

    def __call__(self, text: str) -> None:
        import time

        if self.stream is None:
            return
        self.stream.write(f"\r\x1b[K  {self.name}: {text} ({time.monotonic() - self.t0:.1f} s)")
        self.stream.flush()
        self.open = True

    def close(self) -> None:
        if self.stream is not None and self.open:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.open = False


def _refuse_overwrite(out: Any, flag: str, force: bool, names: tuple[str, ...]) -> None:
    """Refuse (exit 2) an output folder that already holds results of these names, unless ``--force``."""
    from pathlib import Path

    held = [n for n in names if (Path(out) / n).exists()]
    if held and not force:
        raise ConfigError(f"{out}: {flag} already holds the results of a run ({', '.join(held)}); pass --force "
                          "to overwrite them, or choose another --out")


@dataclass(frozen=True)
class Command:
    """A registered subcommand."""

    name: str
    help: str
    description: str
    configure: Callable[[argparse.ArgumentParser], None] | None
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {}
"""Subcommands by name, in registration order (the order of ``--help``)."""


def command(name: str, *, help: str, description: str = "",
            configure: Callable[[argparse.ArgumentParser], None] | None = None) -> Callable:
    """Register the decorated function ``run(args) -> int`` as subcommand ``name``."""

    def register(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        COMMANDS[name] = Command(name, help, description or help, configure, run)
        return run

    return register


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vdcgraph",
        description="Virtual decomposition control (VDC) of flexible-link robots declared in YAML as a graph "
                    "of subsystems (base, flexible links, end effector) joined at ports.",
        epilog=EXIT_HELP + "\nThe YAML format is described in docs/format.md; 'vdcgraph robots' lists the "
               "bundled robots.\nRun 'vdcgraph COMMAND --help' for a command's options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"vdcgraph {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for cmd in COMMANDS.values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if cmd.configure is not None:
            cmd.configure(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (:data:`EXIT_HELP`)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors: return instead of exiting
        return exc.code if isinstance(exc.code, int) else (EXIT_OK if exc.code is None else EXIT_ERROR)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_ERROR
    from vdcgraph import interrupts

    try:
        with interrupts.handle_signals():
            return COMMANDS[args.command].run(args)
    except ConfigError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_ERROR
    except interrupts.Interrupted as exc:
        print(f"interrupted ({exc})", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except RuntimeError as exc:  # a viewer that cannot be reached, a server that cannot start
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except MemoryError:  # the limits keep runs far below this; a one-line refusal rather than a traceback
        print(f"error: out of memory running '{args.command}' (see the Limits of docs/format.md)",
              file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:  # output piped into `head` and the like: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


# ------------------------------------------------------------------------------------------- validate


def _validate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help=ROBOT_HELP + "; several may be given")
    _output_args(p, "print one JSON list on stdout: per file, ok and the problems (file, line, column, message)")


@command(
    "validate", help="check robot files and report every problem with its file:line:col",
    description="Check robot files: YAML syntax, keys, types and ranges of every value, the port "
                "connections and the tree (one root base, no cycles, end effectors at leaves).\n\n"
                "Prints one line per valid file on stdout and one line per problem on stderr, as\n"
                "  FILE:LINE:COL: PATH what is wrong (got X)\n"
                "Exit status 0 when every file is valid, 2 otherwise.",
    configure=_validate_args,
)
def _validate(args: argparse.Namespace) -> int:
    from vdcgraph.graph.load import load_robot

    status = EXIT_OK
    rows: list[dict[str, Any]] = []
    for f in args.files:
        try:
            model = load_robot(f)
        except ConfigError as exc:
            print(str(exc), file=sys.stderr)
            status = EXIT_ERROR
            rows.append({"file": f, "ok": False, "problems": str(exc).splitlines()})
            continue
        rows.append({"file": f, "ok": True, "name": model.name, "subsystems": len(model.subsystems),
                     "cuts": len(model.cuts), "problems": []})
        if not args.quiet and not args.json:
            print(f"ok: {f} ({model.name}: {len(model.subsystems)} subsystems, {len(model.cuts)} cuts)")
    if args.json:
        import json

        print(json.dumps(rows, indent=2))
    return status


# --------------------------------------------------------------------------------------------- robots


def _robots_args(p: argparse.ArgumentParser) -> None:
    _output_args(p, "print the list as JSON (name, file, description)")


@command(
    "robots", help="list the bundled robots (a name works wherever a robot FILE is asked for)",
    description="List the robots bundled with vdcgraph, one line each: the name (give it instead of a FILE:\n"
                "'vdcgraph simulate system1_robust') and the first sentence of its description.\n"
                "Exit status: 0 done.",
    configure=_robots_args,
)
def _robots(args: argparse.Namespace) -> int:
    import yaml

    from vdcgraph.description import bundled_robot_path, bundled_robots

    rows = []
    for name in bundled_robots():
        path = bundled_robot_path(name)
        data = yaml.safe_load(path.read_text(encoding="utf-8"))  # the package's own files
        text = str(data.get("description", "") if isinstance(data, dict) else "")
        rows.append({"name": name, "file": str(path), "description": text})
    if args.json:
        import json

        print(json.dumps(rows, indent=2))
    elif not args.quiet:
        width = max(len(r["name"]) for r in rows)
        for r in rows:
            print(f"{r['name']:{width}s}  {r['description'].split('. ')[0]}")
    return EXIT_OK


# ------------------------------------------------------------------------------------------- describe


def _describe_args(p: argparse.ArgumentParser) -> None:
    _robot_arg(p)
    _output_args(p, "print the compiled model as JSON (subsystems with parameters, cuts, orders, sections)")


@command(
    "describe", help="show a robot's subsystems, cuts, orders and settings",
    description="Load a robot and print a table of its subsystems with their parameters and units, the cuts\n"
                "between ports, the base-to-tip and tip-to-base orders and every section with its defaults\n"
                "filled in. With --json, the same as machine-readable JSON.\n"
                "Exit status: 0 done, 2 bad input.",
    configure=_describe_args,
)
def _describe(args: argparse.Namespace) -> int:
    from vdcgraph.graph.load import load_robot

    model = load_robot(args.file)
    if args.json:
        import json

        print(json.dumps(model.to_dict(), indent=2))
    elif not args.quiet:
        print(describe_text(model))
    return EXIT_OK


def _num(x: Any) -> str:
    from vdcgraph.description.schema import fmt

    return fmt(x)


def _fields_text(obj: Any) -> str:
    """``key=value unit`` for each field of a section/params dataclass (nested ones in parentheses)."""
    import dataclasses

    parts = []
    for f in dataclasses.fields(obj):
        if f.name == "type":
            continue
        v = getattr(obj, f.name)
        unit = f.metadata.get("vdcgraph.field", {}).get("unit", "")
        if dataclasses.is_dataclass(v):
            text = _tagged_text(v)
        elif isinstance(v, dict):  # a name -> value mapping (task.joints, a rigid body's tips)
            inner = ", ".join(f"{k}: {_tagged_text(x) if dataclasses.is_dataclass(x) else _num(x)}"
                              for k, x in v.items())
            text = "{" + inner + "}" + (f" {unit}" if unit else "")
        elif v is None:
            text = "none"
        else:
            text = _num(v) + (f" {unit}" if unit and not isinstance(v, str) else "")
        parts.append(f"{f.name}={text}")
    return ", ".join(parts)


def _tagged_text(v: Any) -> str:
    inner = _fields_text(v)
    tag = getattr(v, "type", "")
    return f"{tag}({inner})" if tag else f"({inner})"


def describe_text(model: Any) -> str:
    """The human-readable description printed by ``vdcgraph describe``."""
    names = [s.name for s in model.subsystems]
    out = [f"{model.name}" + (f": {model.description}" if model.description else "")]
    out.append(f"source: {model.source_path or '<text>'} (sha256 {model.source_hash[:12]})")
    out.append("")
    rows = [("#", "name", "type", "parent", "ports", "parameters")]
    for s in model.subsystems:
        ports = ([f"{s.base_port}"] if s.base_port else []) + [
            p + ("" if c >= 0 else "(free)") for p, c in zip(s.tip_ports, s.tip_cuts)]
        rows.append((str(s.index), s.name, s.type, names[s.parent] if s.parent >= 0 else "-",
                     " ".join(ports), _fields_text(s.params)))
    out += ["subsystems:"] + _table(rows)
    out.append("")
    rows = [("#", "upstream", "", "downstream")]
    rows += [(str(c.index), f"{names[c.upstream]}.{c.upstream_port}", "->",
              f"{names[c.downstream]}.{c.downstream_port}") for c in model.cuts]
    out += ["cuts:"] + (_table(rows) if model.cuts else ["  (none)"])
    out.append("")
    out.append("order base -> tip: " + ", ".join(names[i] for i in model.base_to_tip))
    out.append("order tip -> base: " + ", ".join(names[i] for i in model.tip_to_base))
    out.append("")
    for key in ("task", "controller", "plant", "sensors", "simulation"):
        section = getattr(model, key)
        tag = getattr(section, "type", "")
        out.append(f"{key + ':':12s}" + (f"{tag}: " if tag else "") + _fields_text(section))
    if getattr(model.plant, "model", "small_motion") == "large_motion":
        out += ["", *_large_motion_geometry(model)]
    return "\n".join(out)


def _large_motion_geometry(model: Any) -> list[str]:
    """The large-motion plant's frames and coordinates at its initial state (straight, at rest)."""
    import numpy as np

    from vdcgraph.plant import build_plant

    plant = build_plant(model)
    x = plant.initial_state()
    rows = [("link", "base [m]", "direction [rad]", "tip [m]", "length [m]")]
    for i, (name, length) in enumerate(zip(plant.link_names, plant.link_lengths)):
        ends = plant.link_shape(x, i, np.array([0.0, length]))
        d = ends[1] - ends[0]
        rows.append((name, f"({ends[0][0]:.4g}, {ends[0][1]:.4g})", f"{np.arctan2(d[1], d[0]):.4g}",
                     f"({ends[1][0]:.4g}, {ends[1][1]:.4g})", f"{length:.4g}"))
    k = sum(1 for c in plant.coordinate_names if ".eta" in c)
    lines = ["large-motion plant: each link's body frame sits at its base port, tangent to the beam there",
             f"(true geometry at the initial state; {plant.n_coordinates} coordinates, {k} of them modal):"]
    lines += _table(rows)
    lines.append("coordinates: " + ", ".join(c for c in plant.coordinate_names if ".eta" not in c)
                 + (f", and {k} modal amplitudes" if k else ""))
    return lines


def _table(rows: list[tuple[str, ...]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]




# --------------------------------------------------------------------------------------------- simulate


def _simulate_args(p: argparse.ArgumentParser) -> None:
    _robot_arg(p)
    p.add_argument("--duration", type=float, metavar="T", help="simulated time [s] (default: the file's simulation.duration)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: runs/<robot name>)")
    p.add_argument("--format", choices=("csv", "npz"), default="csv",
                   help="timeseries.csv (default: text, 12 significant digits) or timeseries.npz (numpy's "
                        "archive, one exact array per column: 10x faster to write for long runs)")
    _force_arg(p)
    p.add_argument("--plant-modes", metavar="all|K",
                   help="override plant.flexible_modes: 'all' for the converged plant, or keep K flexible modes")
    _output_args(p, "print summary.json on stdout")
    p.add_argument("--realtime", metavar="FACTOR", nargs="?", const=1.0, default=None,
                   type=_Bounded(float, 1e-3, 1e3, what=" times wall time"),
                   help="advance simulated time at FACTOR x wall time (default FACTOR 1: true speed, for "
                        "watching a live viewer; 1e-3 .. 1e3); without it the run goes as fast as it can")
    _rerun_args(p)


def _rerun_args(p: argparse.ArgumentParser) -> None:
    """The ``--rerun*`` flags (declared here: :mod:`vdcgraph.viz` knows no argparse, and nothing of rerun is
    imported to build the parser)."""
    g = p.add_argument_group(
        "Rerun viewer", "watch the beams move: save a recording, or stream it to a viewer (modes combine)")
    g.add_argument("--rerun", metavar="PATH.rrd", default=None, type=_rrd_path,
                   help="save a Rerun recording (open it with 'rerun PATH.rrd'; its folder must exist)")
    g.add_argument("--rerun-spawn", action="store_true",
                   help="start the native Rerun viewer (needs a display) and stream to it")
    g.add_argument("--rerun-serve", action="store_true",
                   help="serve the web viewer and a gRPC stream on 127.0.0.1 only, print the URL and keep "
                        "serving after the run until Ctrl-C")
    g.add_argument("--rerun-connect", metavar="URL", nargs="?", const="rerun+http://127.0.0.1:9876/proxy",
                   default=None, type=_rerun_url, help="stream to a running viewer (default URL %(const)s)")
    g.add_argument("--rerun-rate", metavar="HZ", type=_Bounded(float, 0, 1e4, lo_open=True, what=" Hz"),
                   default=60.0, help="beam shapes per second of simulated time (default %(default)g, at most "
                                      "1e4); scalars are logged at every step")
    g.add_argument("--rerun-flows", action="store_true",
                   help="also stream the audit's cut power flows p and nu of a multi-link robot (slow: the "
                        "graph audit costs seconds per block); a single link on a free base always has them")
    g.add_argument("--rerun-deflection-scale", metavar="S", type=_Bounded(float, 0, 1e12, lo_open=True),
                   default=None,
                   help="magnify lateral deflections S times (default: the largest about 10%% of the length)")


def _rrd_path(text: str) -> str:
    """``--rerun PATH.rrd``: a file to write in an existing folder (checked before the run)."""
    import os

    if "\0" in text or not text:
        raise argparse.ArgumentTypeError(f"expected a file name (got {text!r})")
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text} is a folder; expected a file such as {os.path.join(text, 'run.rrd')}")
    parent = os.path.dirname(text) or "."
    if not os.path.isdir(parent):
        raise argparse.ArgumentTypeError(f"the folder {parent} of {text} does not exist")
    return text


def _scheduler_address(text: str) -> str:
    """``--scheduler ADDRESS``: a Dask scheduler address, ``tcp://HOST:PORT`` (or ``HOST:PORT``)."""
    import re

    if not re.fullmatch(r"[a-z][a-z0-9+]*://\S+|[\w.\-\[\]:]+:\d+", text):
        raise argparse.ArgumentTypeError(f"expected a Dask scheduler address such as tcp://127.0.0.1:8786 "
                                         f"(got {text!r})")
    return text


def _rerun_url(text: str) -> str:
    """``--rerun-connect URL``: a Rerun gRPC address (``rerun+http://HOST:PORT/proxy``)."""
    if not text.startswith(("rerun://", "rerun+http://", "rerun+https://")) or "\0" in text:
        raise argparse.ArgumentTypeError(f"expected a Rerun gRPC URL such as rerun+http://127.0.0.1:9876/proxy "
                                         f"(got {text!r})")
    return text


def _rerun_enabled(args: argparse.Namespace) -> bool:
    """Whether any ``--rerun*`` output was asked for."""
    return bool(getattr(args, "rerun", None) or getattr(args, "rerun_spawn", False)
                or getattr(args, "rerun_serve", False) or getattr(args, "rerun_connect", None))


VIEWER_PORT = 9876
"""Where ``--rerun-spawn`` finds (or starts) the native viewer (Rerun's default gRPC port)."""


def _check_spawn(args: argparse.Namespace) -> None:
    """``--rerun-spawn`` needs a display (or a viewer already listening on 9876): refused at once, not after
    the viewer's own 45 s of logs and a flush time-out."""
    import os
    import socket

    if not getattr(args, "rerun_spawn", False) or sys.platform in ("darwin", "win32"):
        return
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    try:
        with socket.create_connection(("127.0.0.1", VIEWER_PORT), timeout=0.2):
            return  # a viewer is listening: spawn reuses it
    except OSError:
        pass
    raise ConfigError("--rerun-spawn: no display to open the native viewer on (DISPLAY and WAYLAND_DISPLAY are "
                      "unset); use --rerun-serve (a web viewer on 127.0.0.1) or --rerun out.rrd (a recording)")


class _ProgressBar:
    """``progress(k, n)`` callback drawing a bar on a terminal; ``close()`` ends its line."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.open = False
        self._last: str | None = None

    def __call__(self, k: int, n: int) -> None:
        frac = min(1.0, k / max(n - 1, 1))
        text = f"\r  [{'#' * int(30 * frac):<30s}] {100 * frac:5.1f} %"
        if text != self._last:
            self.stream.write(text)
            self.stream.flush()
            self._last = text
        self.open = True

    def close(self) -> None:
        if self.open:
            self.stream.write("\n")
            self.stream.flush()
            self.open = False


def _overrides(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    if args.plant_modes is not None:
        value: Any = args.plant_modes
        if value != "all":
            try:
                value = int(value)
            except ValueError:
                raise ConfigError(f"--plant-modes must be 'all' or a whole number (got {value!r})") from None
            if value < 0:
                raise ConfigError(f"--plant-modes must be 'all' or a whole number >= 0 (got {value})")
        out["plant"] = {"flexible_modes": value}
    if args.duration is not None:
        out["simulation"] = {"duration": check_duration_flag(args.duration)}
    return out


def check_duration_flag(value: float, flag: str = "--duration") -> float:
    """A ``--duration`` value: finite and > 0 (the step and memory bounds are checked with the robot)."""
    import math

    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{flag} must be a finite number of seconds > 0 (got {value:g})")
    return value


def apply_overrides(model: Any, changes: dict[str, dict[str, Any]], flags: list[str]) -> Any:
    """``model.with_overrides(**changes)``, its errors located at the command-line flags that made them."""
    return model.with_overrides(origin=", ".join(flags), **changes) if changes else model


def _flags(args: argparse.Namespace, **names: str) -> list[str]:
    """``["--duration 1e+09", ...]``: the flags given, as they are named in messages."""
    return [f"{flag} {_num(getattr(args, attr))}" for attr, flag in names.items()
            if getattr(args, attr, None) is not None]


RUN_FILES = ("summary.json", "timeseries.csv", "timeseries.npz", "columns.csv", "robot.yaml")
"""What ``simulate`` writes into its folder (``--force`` to overwrite an earlier run's)."""


def summary_text(s: dict[str, Any], name: str, out: Any) -> str:
    """The lines ``simulate`` prints: every number with its unit (:func:`~vdcgraph.simulation.result.summary_unit`)."""
    from vdcgraph.simulation.result import summary_unit

    lines = [f"{name}: {s['steps']} steps of {s['dt'] * 1e3:g} ms ({(s['steps'] - 1) * s['dt']:.4g} s simulated) "
             f"in {s['wall_time']:.2f} s wall -> {out}/"]
    keys = ["max_tip_error", "final_tip_error", "max_tip_angle"]
    keys += [k for k in s if k.startswith("peak_") or k.startswith("command_noise_rms_")]
    for key in keys:
        if s.get(key) is not None:
            lines.append(f"  {key:24s} {s[key]: .4g} {summary_unit(key)}".rstrip())
    for key in (k for k in s if k.startswith("final_") and k.endswith("_pose")):
        lines.append(f"  {key:24s} " + " ".join(f"{v: .4g}" for v in s[key]) + "   (x [m], y [m], angle [rad])")
    return "\n".join(lines)


@command(
    "simulate",
    help="run the closed loop (or open loop) and write timeseries.csv and summary.json",
    description="Run the robot's controller against the finite-element plant at the control period.\n"
                "Writes DIR/timeseries.csv (one column per signal; timeseries.npz with --format npz),\n"
                "DIR/columns.csv (each column's meaning and unit; docs/outputs.md), DIR/robot.yaml and\n"
                "DIR/summary.json. An earlier run's files in DIR are not overwritten without --force.\n"
                "A robot compiled before is loaded from the cache (VDCGRAPH_CACHE_DIR, else\n"
                "$XDG_CACHE_HOME/vdcgraph; VDCGRAPH_CACHE=0 turns it off; docs/speed.md).\n"
                "Exit status: 0 done, 2 bad input, 3 diverged (the files keep what was computed), 130/143\n"
                "interrupted (the files keep what was computed).",
    configure=_simulate_args,
)
def _simulate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from vdcgraph import interrupts
    from vdcgraph.description.loader import recording_reads
    from vdcgraph.files import prepare_out_dir
    from vdcgraph.simulation import cache, simulate
    from vdcgraph.simulation.runner import build_loop

    # A robot compiled before (same bytes, overrides, versions) comes from the cache (simulation/cache.py):
    # no networkx, no scipy, no eigenproblem. Else it is compiled here, and kept once its plant is built.
    changes = _overrides(args)
    reads: dict[str, str] = {}
    cached = cache.load(args.file, changes)
    plant = controller = None
    if cached is not None:
        model, plant, controller = cached
    else:
        from vdcgraph.graph.load import load_robot

        with recording_reads(reads):
            model = load_robot(args.file)
            model = apply_overrides(model, changes, _flags(args, duration="--duration", plant_modes="--plant-modes"))
    _check_spawn(args)
    # Checked (and created) before the run, so that an unusable folder costs nothing computed.
    flag = "--out" if args.out else "the default output folder"
    out = prepare_out_dir(args.out if args.out else Path("runs") / model.name, flag)
    _refuse_overwrite(out, flag, args.force, RUN_FILES)
    stream = _progress_stream(args)
    progress = _ProgressBar(stream) if stream is not None else None

    # With a --rerun* flag the run is streamed as it is computed (a block at least every 0.25 s of wall time):
    # the viewer shows the beams while they move, and an interrupted run leaves its recording so far.
    live = session = None
    # From here until the files are saved, a first SIGINT/SIGTERM only asks the run to stop at its next
    # step (before the first one if the plant is still being built); what was computed is saved whole,
    # and streamed whole.
    try:
        with interrupts.polling():
            if plant is None:
                # Built here, before a viewer or a gRPC server starts in this process (with a --rerun* flag):
                # Rerun's server reserves much address space, and under a memory limit a later import of a
                # compiled module would fail half-way through the run.
                with recording_reads(reads):
                    plant, controller = build_loop(model)
                if interrupts.requested() is None:
                    cache.save(args.file, changes, model, plant, controller, reads)
            if _rerun_enabled(args):
                import vdcgraph.analysis.audit_live  # noqa: F401  (the live flows' imports, likewise)
                if cached is not None:  # what a run of a cached model may still import (the structured engine)
                    import scipy.linalg
                    import scipy.sparse  # noqa: F401
                from vdcgraph.viz import rerun_log

                live, session = rerun_log.open_live(
                    model.name, save=args.rerun, spawn=args.rerun_spawn, serve=args.rerun_serve,
                    connect=args.rerun_connect, rate_hz=args.rerun_rate,
                    deflection_scale=args.rerun_deflection_scale, flows=True if args.rerun_flows else None)
            try:
                result = simulate(model, progress=progress, rerun=live, realtime=args.realtime, plant=plant,
                                  controller=controller)
            finally:
                if progress is not None:
                    progress.close()
            result.save(out, format=args.format)
    except BaseException:
        if session is not None:
            session.close()  # the file keeps every block logged before the failure
        raise
    s = result.summary
    signum = interrupts.requested()
    if signum is not None:  # (a signal while saving a complete run: it is saved whole, not marked)
        import signal

        if session is not None:
            session(wait=False)  # the recording of what was computed is delivered; no serving after a stop
        print(f"interrupted by {signal.Signals(signum).name} at t = {s['steps'] * s['dt']:.4g} s; "
              f"kept {s['steps']} steps in {out}/", file=sys.stderr)
        return 128 + signum
    if args.json:
        import json

        print(json.dumps(s, indent=2))
    elif not args.quiet:
        print(summary_text(s, model.name, out))
    if session is not None:
        import signal

        session()  # delivered (and with --rerun-serve: served until Ctrl-C)
        if interrupts.requested() == signal.SIGTERM:  # Ctrl-C ends serving normally; SIGTERM is a kill
            return 128 + signal.SIGTERM
    if result.diverged:
        print(f"diverged at t = {s['diverged_at']:.4g} s ({s['diverged_reason']}); "
              f"kept {s['steps']} steps in {out}/", file=sys.stderr)
        return EXIT_DIVERGED
    return EXIT_OK


# ------------------------------------------------------------------------------------------------ modes

def _modes_args(p: argparse.ArgumentParser) -> None:
    _robot_arg(p)
    p.add_argument("--count", type=_Bounded(int, 1, 10**9), default=10, metavar="K",
                   help="how many modes to list (default 10; more than the plant has lists them all)")
    _output_args(p, "print the modes as JSON")


@command("modes", help="the plant's natural frequencies", configure=_modes_args,
         description="Natural frequencies of the robot's finite-element plant (rigid-body modes at 0),\n"
                     "in rad/s and Hz, and whether each is retained by plant.flexible_modes.\n"
                     "Exit status: 0 done, 2 bad input.")
def _modes(args: argparse.Namespace) -> int:
    import json

    from vdcgraph.graph.load import load_robot
    from vdcgraph.plant import natural_frequencies

    model = load_robot(args.file)
    omega, n_rigid = natural_frequencies(model)
    keep = omega.size if model.plant.flexible_modes == "all" else n_rigid + int(model.plant.flexible_modes)
    rows = [{"index": i, "kind": "rigid" if i < n_rigid else "flexible", "omega_rad_s": float(w),
             "frequency_hz": float(w / (2 * 3.141592653589793)), "retained": i < keep}
            for i, w in enumerate(omega[: args.count])]
    if args.json:
        print(json.dumps({"robot": model.name, "elements_per_link": model.plant.elements,
                          "total_modes": int(omega.size), "rigid_modes": n_rigid, "modes": rows}, indent=2))
        return EXIT_OK
    if args.quiet:
        return EXIT_OK
    print(f"{model.name}: {omega.size} modes ({n_rigid} rigid), {model.plant.elements} elements per link")
    print(f"  {'#':>3s}  {'kind':8s}  {'omega [rad/s]':>14s}  {'f [Hz]':>12s}  retained")
    for r in rows:
        print(f"  {r['index']:3d}  {r['kind']:8s}  {r['omega_rad_s']:14.6g}  {r['frequency_hz']:12.6g}  "
              f"{'yes' if r['retained'] else 'no'}")
    return EXIT_OK


# -------------------------------------------------------------------------------------------- stability

def _stability_args(p: argparse.ArgumentParser) -> None:
    _robot_arg(p)
    _output_args(p, "print the report as JSON")
    p.add_argument("--plant-modes", metavar="all|K", help="override plant.flexible_modes")
    p.add_argument("--zeta", type=float, metavar="Z", help="override the plant's modal damping ratio (0 .. 10)")
    p.add_argument("--top", type=_Bounded(int, 1, 10**6), default=8, metavar="K",
                   help="how many least-stable eigenvalues (default 8; more than there are lists them all)")
    p.add_argument("--plant-set", action="store_true",
                   help="certify every member of the file's plant_set and report the worst (docs/damping.md)")
    p.add_argument("--suggest", action="store_true",
                   help="when not stable: say which gain or cutoff to change in which direction (from where "
                        "the bad eigenvalues live) and try a few such changes, certifying each")


@command(
    "stability",
    help="certify the closed loop: exact spectral radius of the sampled plant + controller",
    description="Forms the exact one-sample map of the closed loop (plant under zero-order hold, controller,\n"
                "filters) and reports its spectral radius, a verdict, the least-stable eigenvalues with\n"
                "where they live, and the closed-loop damping of the first flexible modes. With --suggest,\n"
                "an unstable verdict ends with advice and a certified change found by a small search.\n"
                "Exit status: 0 stable, 1 unstable or marginal, 2 bad input.",
    configure=_stability_args,
)
def _stability(args: argparse.Namespace) -> int:
    import json

    from vdcgraph.analysis.stability import stability
    from vdcgraph.graph.load import load_robot

    model = load_robot(args.file)
    changes: dict[str, dict[str, Any]] = {}
    if args.plant_modes is not None:
        changes = _overrides(argparse.Namespace(plant_modes=args.plant_modes, duration=None))
    if args.zeta is not None:
        import math

        if not math.isfinite(args.zeta):
            raise ConfigError(f"--zeta must be a finite damping ratio (got {args.zeta:g})")
        changes.setdefault("plant", {})["zeta"] = args.zeta
    model = apply_overrides(model, changes, _flags(args, plant_modes="--plant-modes", zeta="--zeta"))
    if model.controller.type == "open_loop":
        raise ConfigError(f"{model.source_path}: stability needs a feedback controller (controller.type is open_loop)")
    if args.plant_set:
        import contextlib
        import io

        from vdcgraph.analysis.plant_set import plant_set_command

        quiet = args.quiet and not args.json
        with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
            return plant_set_command(model, as_json=args.json)
    phase = _Phases(_progress_stream(args), "stability")
    try:
        from vdcgraph import control
        from vdcgraph import plant as plant_mod

        phase("building the plant")
        P = plant_mod.build_plant(model)
        phase("building the controller")
        C = control.build(model)
        phase(f"forming the {P.n_state + C.n_state}-state closed loop and its eigenvalues")
        report = stability(model, top=args.top, plant=P, controller=C)
        suggestion = None
        if args.suggest and report.verdict != "stable":
            from vdcgraph.analysis.suggest import suggest

            suggestion = suggest(model, report, progress=phase)
    finally:
        phase.close()
    if args.json:
        doc = report.to_dict()
        if args.suggest:
            doc["suggestion"] = suggestion.to_dict() if suggestion is not None else None
        print(json.dumps(doc, indent=2))
    elif not args.quiet:
        print(report.text())
        if suggestion is not None:
            print(suggestion.text())
        elif args.suggest:
            print("  --suggest: nothing to change, the closed loop is certified stable")
    return EXIT_OK if report.verdict == "stable" else EXIT_FAILED


def _tune_args(p: argparse.ArgumentParser) -> None:
    _robot_arg(p)
    p.add_argument("--out", metavar="DIR", help="where to write the tuned file and the report (default runs/<robot>/tune)")
    p.add_argument("--evals", type=_Bounded(int, 1, 100_000), default=300, metavar="N",
                   help="optimizer evaluations (default 300)")
    p.add_argument("--mode2-weight", type=_Bounded(float, 0, 1e6), default=1.0, metavar="W",
                   help="weight of mode 2's worst damping in the objective (default 1; 0: mode 1 only)")
    _output_args(p, "print tune.json (the tuned paths, the certificates before and after) on stdout")


@command("tune", help="tune the damping paths for the worst member of the plant set (docs/damping.md)",
         description="Maximises the worst-case closed-loop damping of flexible mode 1 (and mode 2) over the\n"
                     "file's plant_set, every member's vibration growth <= -0.05 /s, certifies every member and\n"
                     "checks the standard move's tip error (<= +10 %). Writes the tuned robot file and a report.\n"
                     "Exit status: 0 requirements met, 1 not met, 2 bad input.",
         configure=_tune_args)
def _tune(args: argparse.Namespace) -> int:
    import contextlib
    import io
    from pathlib import Path

    from vdcgraph.analysis.tune import tune_command

    args.robot = args.file  # (tune_command's name for the positional)
    phase = _Phases(_progress_stream(args), "tune")
    args.progress = lambda k, n: phase(f"{k} of about {n} evaluations")
    try:
        phase(f"tuning the damping paths ({args.evals} evaluations)")
        if not (args.json or args.quiet):
            return tune_command(args)
        with contextlib.redirect_stdout(io.StringIO()):
            status = tune_command(args)
    finally:
        phase.close()
    if args.json:
        from vdcgraph.graph.load import load_robot

        out = Path(args.out) if args.out else Path("runs") / load_robot(args.file).name / "tune"
        print((out / "tune.json").read_text(encoding="utf-8").rstrip())
    return status


# ------------------------------------------------------------------------------------------------ audit

def _audit_args(p: argparse.ArgumentParser) -> None:
    # Declared here, not in vdcgraph.analysis.audit, so that building the parser imports nothing heavy.
    p.add_argument("target", metavar="FILE|RUN_DIR",
                   help="a robot YAML file or bundled robot name, or a saved run directory")
    p.add_argument("--duration", type=float, metavar="T", help="simulated time [s] (FILE only; default: the file's)")
    p.add_argument("--out", metavar="DIR", help="where to write the report (default: runs/<robot>/audit, "
                                                "or RUN_DIR/audit)")
    p.add_argument("--no-mesh-study", action="store_true",
                   help="do not re-run a robot whose cut or budget residual does not pass one step finer "
                        "(a march at 2N, a series at K + 1) to show how its residuals scale")
    p.add_argument("--series", action="store_true",
                   help="also write the time series behind the checks (DIR/audit_series.npz, compressed)")
    p.add_argument("--json", action="store_true", help="print audit.json to stdout")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors (and no progress bar)")


@command(
    "audit",
    help="simulate (or re-derive a saved run) and check every piece of the VDC power-flow argument",
    description="Check each piece of the VDC stability argument on a run: per cut (both sides see the same\n"
                "required wrench and virtual power), per subsystem (d nu/dt = -s + p_B - sum p_T, integrated),\n"
                "outer ports dissipative, sum of nu non-increasing. FILE: simulate then audit. RUN_DIR: a run\n"
                "saved by 'simulate --out', re-derived from its robot.yaml and checked against its timeseries.\n"
                "Writes DIR/audit.json, DIR/report.md, DIR/report.html.\n"
                "Exit status: 0 all checks pass (or warn), 1 a check fails, 2 bad input.",
    configure=_audit_args,
)
def _audit(args: argparse.Namespace) -> int:
    """``vdcgraph audit``: 0 (pass/warn), 1 (a check fails); ConfigError for bad input."""
    import json
    from pathlib import Path

    from vdcgraph import interrupts
    from vdcgraph.analysis.audit import audit, audit_run_dir
    from vdcgraph.files import prepare_out_dir
    from vdcgraph.graph.load import load_robot

    if "\0" in args.target:
        raise ConfigError(f"{args.target!r}: a file name cannot hold a NUL byte")
    target = Path(args.target)
    mesh = not args.no_mesh_study
    bar = None if args.quiet or args.json else _audit_progress()
    # The output folder is checked (and created) before the run, so that an unusable one costs nothing.
    flag = "--out" if args.out else "the default output folder"
    if target.is_dir():
        if args.duration is not None:
            raise ConfigError("--duration applies to a robot FILE, not to a saved run (it has its own)")
        out = prepare_out_dir(Path(args.out) if args.out else target / "audit", flag)
        run = lambda: audit_run_dir(target, mesh_study=mesh)  # noqa: E731
    else:
        if args.duration is not None:
            check_duration_flag(args.duration)
        model = load_robot(args.target)
        if args.duration is not None:  # the step and memory bounds, with the flag's name
            apply_overrides(model, {"simulation": {"duration": args.duration}}, [f"--duration {args.duration:g}"])
        out = prepare_out_dir(Path(args.out) if args.out else Path("runs") / model.name / "audit", flag)
        run = lambda: audit(model, args.duration, mesh_study=mesh, progress=bar)  # noqa: E731
    # As in simulate: a first SIGINT/SIGTERM stops the run at its next step and the audit covers what was
    # computed; stopped before 5 samples, there is nothing to audit and the signal's exit status is given.
    with interrupts.polling():
        try:
            report = run()
        except ConfigError:
            if interrupts.requested() is not None:
                raise interrupts.Interrupted(interrupts.requested()) from None  # type: ignore[arg-type]
            raise
        finally:
            if bar is not None:
                bar.close()
        if interrupts.requested() is not None:  # the run stopped early: keep the audit of what was computed
            report.meta["interrupted"] = True
        report.write(out, series=args.series)  # a signal while writing lets it finish
    signum = interrupts.requested()
    if signum is not None:
        print(f"interrupted: the audit covers the samples before the signal -> {out}/", file=sys.stderr)
        return 128 + signum
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    elif not args.quiet:
        print(report.text())
        print(f"-> {out}/report.html", file=sys.stderr)
    return report.exit_code


class _audit_progress:
    """A one-line progress bar on stderr (a terminal only), ``progress(k, n)``."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last = -1

    def __call__(self, k: int, n: int) -> None:
        pct = int(100 * k / max(n, 1))
        if self.tty and pct != self.last:
            self.last = pct
            print(f"\raudit {pct:3d} % [{'#' * (pct // 5):20s}]", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.tty and self.last >= 0:
            print("\r" + " " * 40 + "\r", end="", file=sys.stderr, flush=True)


# ------------------------------------------------------------------------------------------------ sweep

MAX_WORKERS = 256
"""``sweep --workers`` at most: local worker processes (each holds a robot's plant and controller)."""


def _sweep_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE", help="a sweep YAML file, or the name of a bundled sweep "
                                                "(system1_stiffness, system2_montecarlo, system1_map)")
    p.add_argument("--workers", type=_Bounded(int, 0, MAX_WORKERS), metavar="N",
                   help="worker processes of the local Dask cluster, 0 .. 256 (default: one per core; 0: no Dask, "
                        "compute in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", type=_scheduler_address,
                   help="run on an existing Dask cluster (tcp://host:8786) instead of a local one")
    p.add_argument("--out", metavar="DIR", help="output folder (default: runs/<sweep name>)")
    p.add_argument("--resume", action="store_true", help="keep the points already in DIR, compute the others")
    _force_arg(p)
    p.add_argument("--no-report", action="store_true", help="do not write report.html and the pictures")
    _output_args(p, "print the outcome as JSON (points, failed, wall time [s], folder, the summary lines)")


class _SweepProgress(_ProgressBar):
    """``progress(done, failed, total)``: a bar with points done, failed and the time left."""

    def __init__(self, stream: Any) -> None:
        import time

        super().__init__(stream)
        self.t0 = time.monotonic()
        self.first: int | None = None

    def __call__(self, done: int, failed: int, total: int) -> None:
        import time

        if self.first is None:
            self.first = done - 1  # points already on disk (resume) do not count for the rate
        elapsed = time.monotonic() - self.t0
        rate = (done - self.first) / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("inf")
        frac = done / max(total, 1)
        left = f"ETA {eta:.0f} s" if eta < float("inf") else "ETA ?"
        text = f"\r  [{'#' * int(30 * frac):<30s}] {done}/{total} done, {failed} failed, {left}   "
        self.stream.write(text)
        self.stream.flush()
        self.open = True


@command(
    "sweep",
    help="stability maps and Monte Carlo robustness over parameters, on a local or remote Dask cluster",
    description="Run every point of a sweep file (robots, parameters by dotted path on grids and/or random\n"
                "samples; stability, simulate, audit per point) on Dask workers. Rows are written to\n"
                "DIR/points/ (a Parquet dataset) as they arrive; DIR/results.parquet holds the whole table\n"
                "sorted by point, DIR/report.html the pictures. A failing point is a row with its error.\n"
                "Ctrl-C keeps the finished points: run again with --resume to compute only the others.\n"
                "The format is described in docs/sweeps.md.\n"
                "Exit status: 0 done, 1 some points failed, 2 bad input, 130 interrupted.",
    configure=_sweep_args,
)
def _sweep(args: argparse.Namespace) -> int:
    import os
    import time
    from pathlib import Path

    if args.workers == 0 and "numpy" not in sys.modules:
        # Computing here, one point at a time: one BLAS thread, as in a Dask worker. Set before numpy loads
        # (it reads them once); a multi-threaded BLAS on these small matrices only fights other processes.
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")

    from vdcgraph.sweeps import load_sweep, sweep
    from vdcgraph.sweeps.summary import summary_lines

    if args.workers is not None and args.scheduler:
        raise ConfigError("--workers and --scheduler exclude each other (the cluster at ADDRESS has its workers)")
    from vdcgraph.files import prepare_out_dir

    spec = load_sweep(args.file)
    # Checked (and created) before the first point, so that an unusable folder costs nothing computed.
    flag = "--out" if args.out else "the default output folder"
    out = prepare_out_dir(args.out if args.out else Path("runs") / spec.name, flag)
    if not args.resume:
        _refuse_overwrite(out, flag, args.force, ("results.parquet", "points"))
    stream = _progress_stream(args)
    progress = _SweepProgress(stream) if stream is not None else None
    t0 = time.perf_counter()
    try:
        table = sweep(spec, workers=args.workers, scheduler=args.scheduler, out=out, resume=args.resume,
                      progress=progress)
    except KeyboardInterrupt as exc:
        if progress is not None:
            progress.close()
        from vdcgraph.sweeps import read_results

        done = read_results(out).num_rows if (out / "sweep.json").is_file() else 0
        print(f"interrupted: {done} of {spec.n_points} points are in {out}/; run again with --resume "
              "to compute the others", file=sys.stderr)
        return getattr(exc, "exit_code", 130)  # 143 for SIGTERM (vdcgraph.interrupts)
    except (OSError, TimeoutError) as exc:  # a scheduler that cannot be reached
        raise RuntimeError(f"cannot run on the Dask cluster {args.scheduler or '(local)'}: {exc}") from None
    finally:
        if progress is not None:
            progress.close()
    wall = time.perf_counter() - t0
    failed = sum(1 for e in table.column("error").to_pylist() if e)
    if not args.no_report:
        from vdcgraph.sweeps import write_report

        write_report(table, spec, out)
    if args.json:
        import json

        print(json.dumps({"sweep": spec.name, "points": table.num_rows, "failed": failed, "wall_time": wall,
                          "out": str(out), "summary": [line.strip() for line in summary_lines(table, spec)]},
                         indent=2))
    elif not args.quiet:
        print(f"{spec.name}: {table.num_rows} points, {failed} failed, in {wall:.1f} s -> {out}/")
        for line in summary_lines(table, spec):
            print(line)
    return EXIT_FAILED if failed else EXIT_OK


# Last, after every command has registered itself above: ``python -m vdcgraph.cli`` sees them all.
if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
