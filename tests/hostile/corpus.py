"""A corpus of hostile and careless inputs to the ``vdcgraph`` command line (issue 20), and its runner.

Every case runs the CLI in a fresh subprocess, in a scratch tree ``ROOT/w1/w2/work`` (so that a name such
as ``../../x`` lands inside ``ROOT`` where it can be seen), under an address-space limit
(:data:`MEMORY_LIMIT`) and a timeout. A case is *clean* when

- stderr holds no ``Traceback`` (every problem is one located line or a one-line refusal),
- the exit status is one the case expects (2 for bad input, 130/143 for a signal, ...),
- it ends within its timeout (no hang) and under the memory limit (a blow-up is a MemoryError traceback),
- nothing was written or changed in ``ROOT`` outside the case's output folder,
- nothing is left running in its process group (no orphaned viewer),
- and the case's own check (e.g. "summary.json says interrupted") holds.

``python tests/hostile/corpus.py`` runs every case and prints the counts (tried / clean / bad) and one line
per bad case (CI runs it: ``.ci/run``). ``tests/hostile/test_corpus.py`` runs the cases of :data:`QUICK`
under pytest, at least one of every kind (about 30 s), and every case with ``VDCGRAPH_SLOW=1``.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ROBOTS = REPO / "robots"
MEMORY_LIMIT = 2 * 1024**3
"""Address-space limit of every case [bytes] (the issue's "no process over 2 GB")."""

# Each case's interpreter starts as one started from a terminal would: Ctrl-C raises KeyboardInterrupt even
# when the harness inherited SIGINT ignored (a background job of a non-interactive shell, as in .ci/run).
_LAUNCH = (
    "import resource, signal, sys\n"
    "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
    f"resource.setrlimit(resource.RLIMIT_AS, ({MEMORY_LIMIT}, {MEMORY_LIMIT}))\n"
    "from vdcgraph.cli import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


@dataclass
class Outcome:
    """What one run of a case did."""

    rc: int | None
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool
    outside: list[str]
    orphans: bool
    work: Path


@dataclass
class Case:
    """One hostile input.

    ``argv`` and file contents may use ``{in}`` (the folder of the input files), ``{work}`` (the working
    directory) and ``{root}`` (the scratch root, outside the working directory). ``out`` is the folder,
    relative to the working directory, where the run may write (``None``: nowhere).
    """

    id: str
    kind: str
    argv: list[str]
    files: dict[str, str | bytes] = field(default_factory=dict)
    setup: Callable[[Path, Path], None] | None = None  # setup(in_dir, work)
    expect: tuple[int, ...] = (2,)
    out: str | None = None
    timeout: float = 60.0
    signal_after: tuple[str, int] | None = None  # (path under the work dir awaited, signal to send then)
    delay: float = 1.5  # seconds between the awaited path appearing and the signal (the run is stepping)
    check: Callable[[Outcome], str | None] | None = None
    slow: bool = False
    parallel: int = 1  # run this many copies at once (races on one --out)


def _fill(text: str, where: dict[str, str]) -> str:
    for k, v in where.items():
        text = text.replace("{" + k + "}", v)
    return text


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """``path: (mtime, size)`` of every file, ``(0, -1)`` for every folder (whose mtime moves with its
    entries, which is not a write of its own)."""
    out: dict[str, tuple[int, int]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in filenames + dirnames:
            p = Path(dirpath) / name
            try:
                st = p.lstat()
            except OSError:
                continue
            out[str(p)] = (0, -1) if stat.S_ISDIR(st.st_mode) else (st.st_mtime_ns, st.st_size)
    return out


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover
        return True
    return True


def _wait_for(proc: subprocess.Popen, work: Path, stdout: Path, awaited: str, deadline: float,
              delay: float) -> bool:
    """Wait until ``awaited`` exists under ``work`` (the run has started) and a little more (it is
    stepping), or, for ``"stdout:TEXT"``, until TEXT is printed."""
    while time.monotonic() < deadline and proc.poll() is None:
        if awaited.startswith("stdout:"):
            if awaited[7:] in stdout.read_text(errors="replace"):
                return True
        elif (work / awaited).exists():
            time.sleep(delay)
            return True
        time.sleep(0.05)
    return False


def run_case(case: Case, scratch: Path | None = None) -> Outcome:
    """Run one case in a fresh scratch tree; returns what it did."""
    own = scratch is None
    base = Path(tempfile.mkdtemp(prefix="vdcgraph-hostile-")) if own else scratch
    assert base is not None
    root = base / "root"
    work = root / "w1" / "w2" / "work"
    in_dir = work / "in"
    in_dir.mkdir(parents=True)
    where = {"in": str(in_dir), "work": str(work), "root": str(root)}
    for name, content in case.files.items():
        p = in_dir / name
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(_fill(content, where))
    if case.setup is not None:
        case.setup(in_dir, work)
    before = _snapshot(root)
    argv = [_fill(a, where) for a in case.argv]
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1", COLUMNS="200")
    env.pop("VDCGRAPH_SLOW", None)
    t0 = time.monotonic()
    procs = []
    logs = []
    for i in range(case.parallel):
        so, se = base / f"stdout{i}", base / f"stderr{i}"
        logs.append((so, se))
        procs.append(subprocess.Popen([sys.executable, "-c", _LAUNCH, *argv], cwd=work, env=env,
                                      stdin=subprocess.DEVNULL, stdout=so.open("w"), stderr=se.open("w"),
                                      start_new_session=True))
    deadline = t0 + case.timeout
    if case.signal_after is not None:
        awaited, signum = case.signal_after
        if _wait_for(procs[0], work, logs[0][0], awaited, deadline, case.delay):
            procs[0].send_signal(signum)
    timed_out = False
    rcs = []
    for proc in procs:
        try:
            rcs.append(proc.wait(timeout=max(0.1, deadline - time.monotonic())))
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, signal.SIGKILL)
            rcs.append(proc.wait())
    seconds = time.monotonic() - t0
    time.sleep(0.05)
    orphans = any(_group_alive(p.pid) for p in procs)
    for p in procs:
        if _group_alive(p.pid):
            os.killpg(p.pid, signal.SIGKILL)
    after = _snapshot(root)
    allowed = str(work / case.out) if case.out is not None else None
    outside = sorted(p for p, st in after.items() if before.get(p) != st
                     and not (allowed is not None and (p == allowed or p.startswith(allowed + os.sep))))
    stdout = "\n".join(so.read_text(errors="replace") for so, _ in logs)
    stderr = "\n".join(se.read_text(errors="replace") for _, se in logs)
    rc = rcs[0] if len(set(rcs)) == 1 else max(rcs, key=lambda r: r not in case.expect)
    return Outcome(rc, stdout, stderr, seconds, timed_out, outside, orphans, work)


def run_cases(chosen: list[Case], jobs: int = 1,
              scratch: Callable[[Case], Path] | None = None) -> Iterator[tuple[Case, Outcome]]:
    """Run the cases, ``jobs`` at a time (each in its own scratch tree and process group, so they are
    independent); yields ``(case, outcome)`` in the order of ``chosen``. ``scratch(case)``: the existing
    folder to run a case in (default: a fresh temporary one each).

    A case's time is mostly the start-up of its fresh interpreter (importing numpy, scipy and networkx is
    about 0.45 s of the 0.5 s most cases take), which is the process boundary the corpus checks (exit status,
    stderr, signals, the memory limit): running cases side by side keeps it and uses the other core.
    """
    dirs = [None if scratch is None else scratch(case) for case in chosen]  # (made here, not in the threads)
    if jobs <= 1:
        for case, d in zip(chosen, dirs):
            yield case, run_case(case, d)
        return
    from concurrent.futures import ThreadPoolExecutor  # the cases are subprocesses: threads only wait

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        yield from zip(chosen, pool.map(run_case, chosen, dirs))


def problems(case: Case, o: Outcome) -> list[str]:
    """Why an outcome is bad (empty: clean)."""
    bad = []
    if o.timed_out:
        bad.append(f"did not end within {case.timeout:g} s")
    if "Traceback" in o.stderr:
        last = [ln for ln in o.stderr.splitlines() if ln.strip()][-1:]
        bad.append(f"traceback ({last[0][:160] if last else ''})")
    if o.rc not in case.expect and not o.timed_out:
        bad.append(f"exit {o.rc}, expected {'/'.join(map(str, case.expect))}")
    if o.outside:
        bad.append(f"wrote outside the output folder: {', '.join(o.outside[:3])}")
    if o.orphans:
        bad.append("left processes running")
    if case.check is not None and not o.timed_out:
        why = case.check(o)
        if why:
            bad.append(why)
    return bad


# ------------------------------------------------------------------------------------------ robots

def robot(name: str = "paper_system1", repl: dict[str, str] | None = None, extra: str = "",
          duration: float | None = 0.05) -> str:
    """A bundled robot's text with replacements (each must match), and a short simulation by default."""
    text = (ROBOTS / f"{name}.yaml").read_text()
    if duration is not None:
        text = _set_sim_duration(text, duration)
    for old, new in (repl or {}).items():
        if old not in text:
            raise AssertionError(f"{old!r} not in {name}")
        text = text.replace(old, new, 1)
    return text + extra


def _set_sim_duration(text: str, duration: float) -> str:
    head, sep, tail = text.rpartition("\nsimulation:")
    if not sep:
        return text + f"\nsimulation:\n  duration: {duration}\n"
    lines = tail.split("\n")
    for i, ln in enumerate(lines):
        if ln.strip().startswith("duration:"):
            lines[i] = f"  duration: {duration}"
            break
    else:
        lines.insert(1, f"  duration: {duration}")
    return head + sep + "\n".join(lines)


MINIMAL = """\
schema_version: 1
name: {name}
subsystems:
  base: {{type: base, k_fB: 1.0, k_mB: 2.45}}
  link: {{type: flexible_link, rho: {rho}, EI: {EI}, length: {length}, sections: {sections}}}
  tip: {{type: end_effector, lambda_f: 0.1, lambda_m: 0.1}}
connections:
  - [base.T, link.B]
  - [link.T, tip.B]
{rest}
"""


def minimal(name: str = "m", rho: str = "0.95", EI: str = "500", length: str = "1.5", sections: str = "20",
            rest: str = "simulation: {dt: 1e-3, duration: 0.05}") -> str:
    return MINIMAL.format(name=name, rho=rho, EI=EI, length=length, sections=sections, rest=rest)


BILLION_LAUGHS = "\n".join(
    ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    + [f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]" for i in range(8)]
    + ["schema_version: 1", "name: bomb", "subsystems: *i", "connections: []"]
) + "\n"


def _cli(*args: str) -> list[str]:
    return list(args)


# ------------------------------------------------------------------------------------------ checks

def no_text(*needles: str) -> Callable[[Outcome], str | None]:
    def check(o: Outcome) -> str | None:
        for n in needles:
            if n in o.stderr or n in o.stdout:
                return f"printed {n!r}"
        return None
    return check


def stderr_has(*needles: str) -> Callable[[Outcome], str | None]:
    def check(o: Outcome) -> str | None:
        for n in needles:
            if n not in o.stderr:
                return f"stderr lacks {n!r}: {o.stderr.strip()[:200]!r}"
        return None
    return check


def both(*checks: Callable[[Outcome], str | None]) -> Callable[[Outcome], str | None]:
    def check(o: Outcome) -> str | None:
        for c in checks:
            why = c(o)
            if why:
                return why
        return None
    return check


def interrupted_run(out: str) -> Callable[[Outcome], str | None]:
    """The run in ``out`` was saved, marked interrupted, with the samples computed before the signal."""
    def check(o: Outcome) -> str | None:
        d = o.work / out
        try:
            summary = json.loads((d / "summary.json").read_text())
            rows = (d / "timeseries.csv").read_text().count("\n") - 1
        except (OSError, ValueError) as exc:
            return f"no saved run ({exc})"
        if summary.get("interrupted") is not True:
            return "summary.json lacks interrupted: true"
        if rows < 0 or summary.get("steps") != rows:
            return f"timeseries.csv has {rows} rows, summary says {summary.get('steps')}"
        return None
    return check


def saved_run(out: str) -> Callable[[Outcome], str | None]:
    def check(o: Outcome) -> str | None:
        d = o.work / out
        for n in ("summary.json", "timeseries.csv", "robot.yaml"):
            if not (d / n).is_file():
                return f"{n} missing from {out}"
        leftovers = [p.name for p in d.iterdir() if p.name not in ("summary.json", "timeseries.csv",
                                                                      "columns.csv", "robot.yaml")]
        if leftovers:
            return f"left temporary files: {leftovers}"
        return None
    return check


# ------------------------------------------------------------------------------------------ run dirs

def _run_dir_setup(robot_text: bytes, summary: object | None = None, csv: bytes | None = None,
                   summary_raw: bytes | None = None) -> Callable[[Path, Path], None]:
    """Make ``in/run`` a saved run: robot.yaml, a summary.json with its hash, and a timeseries.csv.

    ``summary`` (a dict updated into the default, or any JSON value replacing it) and ``csv`` corrupt it.
    """
    def setup(in_dir: Path, work: Path) -> None:
        d = in_dir / "run"
        d.mkdir()
        (d / "robot.yaml").write_bytes(robot_text)
        good = {"robot_sha256": hashlib.sha256(robot_text).hexdigest(), "duration": 0.05, "dt": 1e-3}
        if summary_raw is not None:
            (d / "summary.json").write_bytes(summary_raw)
        else:
            value = {**good, **summary} if isinstance(summary, dict) else (good if summary is None else summary)
            (d / "summary.json").write_text(json.dumps(value))
        (d / "timeseries.csv").write_bytes(csv if csv is not None else b"t,x\n0,0\n")
    return setup


def _real_run_setup(mutate: Callable[[Path], None] | None = None,
                    robot_bytes: bytes | None = None) -> Callable[[Path, Path], None]:
    """Make ``in/run`` by running ``simulate`` (in-process; quick for a 0.05 s run), then ``mutate`` it."""
    def setup(in_dir: Path, work: Path) -> None:
        src = in_dir / "r.yaml"
        src.write_bytes(robot_bytes if robot_bytes is not None else robot("system1_robust").encode())
        env = dict(os.environ, PYTHONPATH=str(REPO))
        subprocess.run([sys.executable, "-c", _LAUNCH, "simulate", str(src), "--quiet", "--out",
                        str(in_dir / "run")], cwd=work, env=env, check=True, timeout=120,
                       stdout=subprocess.DEVNULL)
        if mutate is not None:
            mutate(in_dir / "run")
    return setup


def _nan_in_csv(run: Path) -> None:
    lines = (run / "timeseries.csv").read_text().splitlines()
    cells = lines[3].split(",")
    cells[1] = "nan"
    lines[3] = ",".join(cells)
    (run / "timeseries.csv").write_text("\n".join(lines) + "\n")


def _mkfifo(in_dir: Path, work: Path) -> None:
    os.mkfifo(in_dir / "fifo.yaml")


def _readonly_dir(in_dir: Path, work: Path) -> None:
    d = work / "ro"
    d.mkdir()
    d.chmod(0o500)


def _a_file(in_dir: Path, work: Path) -> None:
    (work / "afile").write_text("not a folder\n")


def _open_loop_csv(values: str, file: str = "sig.csv", extra: str = "") -> str:
    return robot("paper_system1", {
        "controller:\n  type: vdc\n  propagation: marching ":
            f"controller:\n  type: open_loop\n  force: {{type: csv, file: {file}, column: f{extra}}}\n"
            "  moment: {type: constant, value: 0}\n  # ",
        "  base_force_law: velocity": "  # base_force_law: velocity",
        "  base_damper: backward_difference": "  # base_damper: backward_difference",
    })


# ------------------------------------------------------------------------------------------ the cases

def cases() -> list[Case]:
    """Every case of the corpus."""
    c: list[Case] = []
    add = c.append
    sim = ["simulate", "{in}/r.yaml", "--quiet"]

    # -- names are names ---------------------------------------------------------------------------
    for cid, name in (("dotdot", '"../../x"'), ("dot", '".."'), ("abs", '"{root}/abs"'), ("nul", '"a\\0b"'),
                      ("long", "n" * 5000), ("slash", '"a/b"'), ("space", '"my robot"'), ("unicode", '"rob\u00f6t"'),
                      ("dash", '"-rf"'), ("number", "123.0"), ("empty", '""')):
        add(Case(f"name.{cid}.simulate", "names", sim, {"r.yaml": minimal(name=name)}, expect=(2,),
                 out="runs"))
    sweep = ("schema_version: 1\nname: NAME\nrobot: system1_robust\n"
             "grid:\n  plant.zeta: {values: [0.01, 0.02]}\ncompute: [stability]\n")
    add(Case("name.dotdot.sweep", "names", ["sweep", "{in}/s.yaml", "--quiet", "--workers", "0"],
             {"s.yaml": sweep.replace("NAME", '"../../x"')}, out="runs", check=stderr_has("plain name")))
    add(Case("limits.fifo.sweep", "limits", ["sweep", "{in}/fifo.yaml", "--quiet", "--workers", "0"],
             setup=_mkfifo, timeout=10))
    add(Case("out.sweep_is_file", "out", ["sweep", "{in}/s.yaml", "--quiet", "--workers", "0", "--out", "afile"],
             {"s.yaml": sweep.replace("NAME", "s")}, setup=_a_file, check=stderr_has("--out")))
    add(Case("name.dotdot.audit", "names", ["audit", "{in}/r.yaml", "--quiet"],
             {"r.yaml": minimal(name='"../../x"')}, expect=(2,), out="runs"))
    add(Case("name.ok.default_out", "names", sim, {"r.yaml": minimal(name="safe-name_1.v2")},
             expect=(0,), out="runs", check=saved_run("runs/safe-name_1.v2")))

    # -- memory, hangs, sizes ----------------------------------------------------------------------
    add(Case("limits.alias_bomb.validate", "limits", ["validate", "{in}/bomb.yaml"],
             {"bomb.yaml": BILLION_LAUGHS}, timeout=20, check=stderr_has("alias")))
    add(Case("limits.alias_bomb.audit_run_dir", "limits", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(BILLION_LAUGHS.encode()), timeout=20, out="in/run"))
    add(Case("limits.deep_nesting", "limits", ["validate", "{in}/deep.yaml"],
             {"deep.yaml": "schema_version: 1\nname: d\nsubsystems: " + "[" * 50000 + "]" * 50000
              + "\nconnections: []\n"}, timeout=20))
    add(Case("limits.int_5000_digits", "limits", ["validate", "{in}/r.yaml"],
             {"r.yaml": minimal(sections="9" * 5000)}, check=stderr_has("5000 digits")))
    add(Case("limits.int_400_digits_as_float", "limits", ["validate", "{in}/r.yaml"],
             {"r.yaml": minimal(rho="1" + "0" * 400)}))
    add(Case("limits.describe_alias_bomb", "limits", ["describe", "{in}/bomb.yaml", "--json"],
             {"bomb.yaml": BILLION_LAUGHS}, timeout=20))
    add(Case("limits.symlink_dev_zero", "limits", ["validate", "{in}/z.yaml"],
             setup=lambda i, w: os.symlink("/dev/zero", i / "z.yaml"), timeout=10))
    add(Case("limits.dt_1e-300", "limits", ["validate", "{in}/r.yaml"],
             {"r.yaml": minimal(rest="simulation: {dt: 1e-300, duration: 1e-300}")}))
    chain = "".join(f"  b{i}: {{type: rigid_body, mass: 1, inertia: 1, tips: {{T: 0.1}}}}\n" for i in range(600))
    links = "".join(f"  - [b{i}.T, b{i + 1}.B]\n" for i in range(599))
    add(Case("limits.subsystems_600", "limits", ["validate", "{in}/r.yaml"], {"r.yaml": (
        "schema_version: 1\nname: c\nsubsystems:\n  base: {type: base, k_fB: 1, k_mB: 1}\n" + chain
        + "connections:\n  - [base.T, b0.B]\n" + links)}, check=stderr_has("at most 500")))
    add(Case("limits.fifo", "limits", ["validate", "{in}/fifo.yaml"], setup=_mkfifo, timeout=10))
    add(Case("limits.dev_zero", "limits", ["validate", "/dev/zero"], timeout=10))
    add(Case("limits.huge_file", "limits", ["validate", "{in}/big.yaml"],
             {"big.yaml": minimal() + "#" + "x" * (3 * 1024 * 1024) + "\n"}, timeout=20))
    for cid, kw in (("sections_1e9", {"sections": "1000000000"}), ("sections_1e6", {"sections": "1000000"})):
        add(Case(f"limits.{cid}", "limits", ["validate", "{in}/r.yaml"], {"r.yaml": minimal(**kw)},
                 check=stderr_has("<=")))
    for cid, rest in (
            ("elements_10000", "plant: {elements: 10000}\nsimulation: {duration: 0.05}"),
            ("elements_1e6", "plant: {elements: 1000000}"),
            ("dt_1e-9", "simulation: {dt: 1e-9, duration: 10}"),
            ("duration_1e9", "simulation: {duration: 1e9}"),
            ("duration_1e308", "simulation: {duration: 1e308}"),
            ("series_order_1e6", "controller: {type: vdc, series_order: 1000000}"),
            ("damper_order_1e6", "controller: {type: vdc, base_damper: {type: filtered, order: 1000000}}"),
            ("lowpass_order_1e6", "controller: {type: vdc, tip_lowpass: {order: 1000000}}"),
            ("flexible_modes_1e9", "plant: {flexible_modes: 1000000000}"),
            ("flexible_modes_over_mesh", "plant: {elements: 2, flexible_modes: 50}"),
    ):
        add(Case(f"limits.{cid}", "limits", sim, {"r.yaml": minimal(rest=rest)}, out="runs", timeout=30))
    for cid, args in (("duration_1e6", ["--duration", "1e6"]), ("duration_1e9", ["--duration", "1e9"]),
                      ("duration_neg", ["--duration", "-1"]), ("duration_nan", ["--duration", "nan"]),
                      ("duration_inf", ["--duration", "inf"]), ("plant_modes_neg", ["--plant-modes", "-1"]),
                      ("plant_modes_1e9", ["--plant-modes", "1000000000"]),
                      ("plant_modes_text", ["--plant-modes", "lots"])):
        flag = args[0]
        add(Case(f"flags.simulate.{cid}", "flags", [*sim, *args], {"r.yaml": minimal()}, out="runs",
                 check=stderr_has(flag), timeout=30))
    for cid, args in (("zeta_1e308", ["--zeta", "1e308"]), ("zeta_neg", ["--zeta", "-1"]),
                      ("zeta_nan", ["--zeta", "nan"])):
        add(Case(f"flags.stability.{cid}", "flags", ["stability", "{in}/r.yaml", *args],
                 {"r.yaml": robot("system1_robust")}, check=stderr_has("--zeta"), timeout=30))
    for cid, args in (("duration_inf", ["--duration", "inf"]), ("duration_1e9", ["--duration", "1e9"]),
                      ("duration_nan", ["--duration", "nan"])):
        add(Case(f"flags.audit.{cid}", "flags", ["audit", "{in}/r.yaml", "--quiet", *args],
                 {"r.yaml": robot("system1_robust")}, check=stderr_has("--duration"), out="runs", timeout=30))
    add(Case("limits.stability_states", "limits", ["stability", "{in}/r.yaml"],
             {"r.yaml": robot("welded_pair", {"elements: 10 ": "elements: 499 "})}, timeout=90,
             check=stderr_has("at most 3000")))
    add(Case("flags.modes.count_1e9", "flags", ["modes", "{in}/r.yaml", "--count", "1000000000"],
             {"r.yaml": minimal()}, expect=(0,)))

    # -- huge finite numbers ------------------------------------------------------------------------
    for cid, kw in (("rho", {"rho": "1e308"}), ("EI", {"EI": "1e308"}), ("length", {"length": "1e308"}),
                    ("length_tiny", {"length": "1e-300"}), ("EI_tiny", {"EI": "1e-300"})):
        add(Case(f"numbers.{cid}", "numbers", sim, {"r.yaml": minimal(**kw)}, out="runs", timeout=30))
    for cid, rest in (("EI_scale", "plant: {EI_scale: 1e308}"), ("rho_scale", "plant: {rho_scale: 1e308}"),
                      ("traj_duration", "task: {trajectory: {type: rest_to_rest, distance: 0.1, duration: 1e308}}"),
                      ("traj_distance", "task: {trajectory: {type: rest_to_rest, distance: 1e308, duration: 1}}"),
                      ("zeta", "plant: {zeta: 1e308}"),
                      ("sine_frequency", "task: {trajectory: {type: sine, amplitude: 0.1, frequency: 1e308}}")):
        add(Case(f"numbers.{cid}", "numbers", sim,
                 {"r.yaml": minimal(rest=rest + "\nsimulation: {duration: 0.05}")}, out="runs", timeout=30,
                 expect=(2, 3)))
    for cid, kw in (("low", {"rho": "1e-6", "EI": "1e-6", "length": "1e-3"}),
                    ("high", {"rho": "1e12", "EI": "1e12", "length": "1e4"})):
        add(Case(f"numbers.bounds_{cid}", "numbers", sim, {"r.yaml": minimal(**kw)}, out="runs", timeout=30,
                 expect=(0, 3)))
    overflowing = minimal(rho="1e-6", length="1e4", sections="1000", rest=(
        "controller: {type: vdc, propagation: marching}\nsimulation: {dt: 1e-3, duration: 0.05}")).replace(
        "k_fB: 1.0, k_mB: 2.45", "k_fB: 1e12, k_mB: 0")
    add(Case("numbers.march_overflow.simulate", "numbers", sim, {"r.yaml": overflowing}, out="runs",
             check=no_text("Warning"), timeout=90))
    add(Case("numbers.march_overflow.stability", "numbers", ["stability", "{in}/r.yaml"], {"r.yaml": overflowing},
             check=no_text("Warning"), timeout=90))
    for cid, traj in (("sine_above_nyquist", "{type: sine, amplitude: 0.1, frequency: 600}"),
                      ("move_shorter_than_dt", "{type: rest_to_rest, distance: 0.1, duration: 1e-6}")):
        add(Case(f"numbers.{cid}", "numbers", ["validate", "{in}/r.yaml"],
                 {"r.yaml": minimal(rest=f"task: {{trajectory: {traj}}}")}))
    add(Case("numbers.tip_offset", "numbers", sim,
             {"r.yaml": robot("spacecraft", {"tips: {L: -0.5": "tips: {L: -1e308"})}, out="runs",
             timeout=30, expect=(2,)))

    # -- nothing lost ------------------------------------------------------------------------------
    add(Case("out.is_file", "out", [*sim, "--out", "afile"], {"r.yaml": minimal()}, setup=_a_file,
             check=stderr_has("--out")))
    add(Case("out.under_file", "out", [*sim, "--out", "afile/sub"], {"r.yaml": minimal()}, setup=_a_file,
             check=stderr_has("--out")))
    if os.geteuid() != 0:  # root writes into read-only folders
        add(Case("out.read_only", "out", [*sim, "--out", "ro/run"], {"r.yaml": minimal()},
                 setup=_readonly_dir, check=stderr_has("--out")))
    add(Case("out.dev_null", "out", [*sim, "--out", "/dev/null"], {"r.yaml": minimal()},
             check=stderr_has("--out")))
    add(Case("out.too_long", "out", [*sim, "--out", "o" * 300], {"r.yaml": minimal()},
             check=stderr_has("--out")))
    add(Case("out.audit_is_file", "out", ["audit", "{in}/r.yaml", "--quiet", "--out", "afile"],
             {"r.yaml": robot("system1_robust")}, setup=_a_file, check=stderr_has("--out")))
    # Quantized sensors keep the run on the step-by-step loop (a few seconds: the signal lands in the loop);
    # the fast engine, 200 s in a fraction of a second, is interrupted in tests/simulation/test_lifted.py.
    long_run = minimal(rest="simulation: {dt: 1e-3, duration: 200}\nsensors: {quantization: 1.0e-12}")
    add(Case("out.sigint", "out", [*sim[:2], "--out", "o"], {"r.yaml": long_run}, expect=(130,), out="o",
             signal_after=("o", signal.SIGINT), check=interrupted_run("o"), slow=True, timeout=60))
    add(Case("out.sigterm", "out", [*sim[:2], "--out", "o"], {"r.yaml": long_run}, expect=(143,), out="o",
             signal_after=("o", signal.SIGTERM), check=interrupted_run("o"), slow=True, timeout=60))
    add(Case("out.sigterm_rerun_serve", "out", [*sim[:2], "--out", "o", "--rerun-serve"], {"r.yaml": minimal()},
             expect=(143,), out="o", signal_after=("stdout:Serving the recording", signal.SIGTERM),
             check=saved_run("o"), slow=True, timeout=90))
    # --force: without it the later of two runs into one folder may (rightly) refuse to overwrite the first.
    add(Case("out.two_runs_one_out", "out", [*sim, "--out", "o", "--force"], {"r.yaml": minimal()}, expect=(0,),
             out="o", parallel=2, check=saved_run("o")))
    add(Case("out.four_runs_one_out", "out", [*sim, "--out", "o", "--force"],
             {"r.yaml": minimal(rest="simulation: {dt: 1e-3, duration: 20}")}, expect=(0,), out="o", parallel=4,
             check=saved_run("o"), timeout=120))

    # -- audit RUN_DIR -----------------------------------------------------------------------------
    good = robot("system1_robust").encode()
    add(Case("run_dir.nan_in_csv", "run_dir", ["audit", "{in}/run", "--quiet", "--no-mesh-study"],
             setup=_real_run_setup(_nan_in_csv), out="in/run", slow=True, timeout=90))
    for cid, summary in (("list", [1, 2]), ("string", "hello"), ("number", 3), ("null", None),
                         ("dur_neg", {"duration": -1}), ("dur_nan", {"duration": float("nan")}),
                         ("dur_inf", {"duration": float("inf")}), ("dur_1e9", {"duration": 1e9}),
                         ("dur_text", {"duration": "10"}), ("dur_bool", {"duration": True}),
                         ("sha_list", {"robot_sha256": [1]}), ("dur_400_digits", {"duration": 10**400})):
        setup = (_run_dir_setup(good, summary_raw=b"null") if summary is None
                 else _run_dir_setup(good, summary))
        add(Case(f"run_dir.summary_{cid}", "run_dir", ["audit", "{in}/run", "--quiet"], setup=setup,
                 out="in/run", timeout=30))
    add(Case("run_dir.summary_5000_digits", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good, summary_raw=b'{"duration": ' + b"9" * 5000 + b"}"), out="in/run"))
    add(Case("run_dir.summary_deep", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good, summary_raw=b"[" * 100000 + b"]" * 100000), out="in/run"))
    add(Case("run_dir.not_a_run", "run_dir", ["audit", "{in}", "--quiet"], out="in"))
    add(Case("run_dir.summary_not_utf8", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good, summary_raw=b'{"duration": "\xff\xfe"}'), out="in/run"))
    add(Case("run_dir.robot_not_utf8", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good + b"# \xff\xfe\n"), out="in/run"))
    add(Case("run_dir.csv_not_utf8", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good, csv=b"t,\xff\n0,0\n"), out="in/run"))
    add(Case("run_dir.csv_text", "run_dir", ["audit", "{in}/run", "--quiet"],
             setup=_run_dir_setup(good, csv=b"t,x\nzero,one\n"), out="in/run"))
    add(Case("run_dir.bom_robot", "run_dir", ["audit", "{in}/run", "--quiet", "--no-mesh-study"],
             setup=_real_run_setup(robot_bytes=b"\xef\xbb\xbf" + good), expect=(0, 1), out="in/run",
             slow=True, timeout=90))

    # -- files validate accepts -------------------------------------------------------------------
    add(Case("accepts.massless_hinge", "accepts", sim, {"r.yaml": robot("two_link_arm", {
        "  - [joint.T, link2.B]\n  - [link2.T, tip.B]": "  - [joint.T, tip.B]\n  - [link2.T, tip2.B]",
        "  tip:\n": "  tip2: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}\n  tip:\n",
    })}, out="runs"))
    add(Case("accepts.ee_on_base", "accepts", sim, {"r.yaml": minimal().replace(
        "  - [base.T, link.B]\n  - [link.T, tip.B]", "  - [base.T, tip.B]").replace(
        "  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, sections: 20}\n", "")}, out="runs"))
    add(Case("accepts.csv_not_numbers", "accepts", sim,
             {"r.yaml": _open_loop_csv(""), "sig.csv": "t,f\n0,1\n0.01,abc\n"}, out="runs"))
    add(Case("accepts.csv_outside", "accepts", sim,
             {"r.yaml": _open_loop_csv("", file="{root}/secret.csv"), "../../../../secret.csv": "t,f\n0,TOPSECRET\n"},
             out="runs", check=no_text("TOPSECRET")))
    add(Case("accepts.csv_etc_passwd", "accepts", ["validate", "{in}/r.yaml"],
             {"r.yaml": _open_loop_csv("", file="/etc/passwd")}, check=no_text("root:")))
    add(Case("accepts.csv_outside_opt_in", "accepts", sim,
             {"r.yaml": _open_loop_csv("", file="{root}/sig.csv", extra=", allow_outside: true"),
              "../../../../sig.csv": "t,f\n0,1\n0.01,2\n"}, out="runs", expect=(0,)))
    add(Case("accepts.unknown_tag", "accepts", ["validate", "{in}/r.yaml"],
             {"r.yaml": minimal(rho="!weird 0.95")}, check=stderr_has("r.yaml:5:")))
    add(Case("accepts.python_tag", "accepts", ["validate", "{in}/r.yaml"],
             {"r.yaml": minimal(rho="!!python/object/apply:os.system ['echo PWNED']")}, check=no_text("PWNED")))
    add(Case("accepts.diverges_quietly", "accepts", sim, {"r.yaml": minimal(sections="100", rest=(
        "task: {trajectory: {type: rest_to_rest, distance: 0.1, duration: 0.5}}\n"
        "controller: {type: vdc, propagation: marching, base_damper: backward_difference}\n"
        "plant: {flexible_modes: all}\nsimulation: {dt: 1e-3, duration: 2}"))}, expect=(3,), out="runs",
        check=no_text("Warning", "overflow encountered")))
    diverging = minimal(sections="100", rest=(
        "task: {trajectory: {type: rest_to_rest, distance: 0.1, duration: 0.5}}\n"
        "controller: {type: vdc, propagation: marching, base_damper: backward_difference}\n"
        "plant: {flexible_modes: all}\nsimulation: {dt: 1e-3, duration: 2}"))
    add(Case("accepts.audit_diverges_quietly", "accepts", ["audit", "{in}/r.yaml", "--quiet"],
             {"r.yaml": diverging}, expect=(1,), out="runs", check=no_text("Warning", "overflow encountered"),
             timeout=90))
    add(Case("accepts.stability_diverging", "accepts", ["stability", "{in}/r.yaml"], {"r.yaml": diverging},
             expect=(1,), check=no_text("Warning"), timeout=60))
    add(Case("accepts.noisy_diverges_quietly", "accepts", sim,
             {"r.yaml": diverging.replace("plant: {", "sensors: {noise: {yl: 1e-3}}\nplant: {")}, expect=(3,),
             out="runs", check=no_text("Warning", "overflow encountered")))
    for cid, rest in (("quantization_tiny", "sensors: {quantization: 1e-300}"),
                      ("noise_huge", "sensors: {noise: {yl: 1e12}}")):
        add(Case(f"accepts.{cid}", "accepts", sim, {"r.yaml": minimal(rest=rest + "\nsimulation: {duration: 0.05}")},
                 expect=(0, 3), out="runs", check=no_text("Warning", "overflow encountered")))
    add(Case("out.sigint_audit", "out", ["audit", "{in}/r.yaml", "--quiet", "--out", "o"],
             {"r.yaml": robot("system1_robust", duration=200.0)}, expect=(130,), out="o",
             signal_after=("o", signal.SIGINT), delay=1.0, slow=True, timeout=120,
             check=lambda o: None if (o.work / "o" / "audit.json").is_file() else "no audit.json kept"))
    return c


QUICK = frozenset({
    "name.dotdot.simulate", "name.dotdot.sweep", "name.abs.simulate", "name.nul.simulate", "name.long.simulate", "name.dotdot.audit",
    "limits.alias_bomb.validate", "limits.alias_bomb.audit_run_dir", "limits.fifo", "limits.dev_zero",
    "limits.sections_1e9", "limits.elements_10000", "limits.dt_1e-9", "limits.series_order_1e6",
    "limits.flexible_modes_over_mesh", "flags.simulate.duration_1e9", "flags.stability.zeta_1e308",
    "flags.audit.duration_inf", "flags.simulate.plant_modes_neg", "numbers.rho", "numbers.EI_scale",
    "numbers.tip_offset", "numbers.bounds_low", "out.is_file", "out.dev_null", "out.four_runs_one_out",
    "out.sigterm", "run_dir.nan_in_csv", "run_dir.summary_list", "run_dir.summary_dur_1e9",
    "run_dir.summary_not_utf8", "accepts.massless_hinge", "accepts.ee_on_base", "accepts.csv_not_numbers",
    "accepts.csv_etc_passwd", "accepts.unknown_tag", "accepts.diverges_quietly",
})
"""The cases pytest runs by default: one or more of every kind, chosen for speed."""


def main() -> int:
    """Run the corpus; print counts and the bad cases. Exit 1 if any case is bad."""
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-k", default="", help="only cases whose id contains this")
    ap.add_argument("--fast", action="store_true", help="skip the slow cases")
    ap.add_argument("--not-quick", action="store_true",
                    help="skip the QUICK cases (pytest runs them: tests/hostile/test_corpus.py)")
    ap.add_argument("--jobs", type=int, default=1, metavar="N", help="run N cases at a time (default 1)")
    a = ap.parse_args()
    chosen = [x for x in cases() if a.k in x.id and not (a.fast and x.slow) and not (a.not_quick and x.id in QUICK)]
    bad = 0
    t0 = time.monotonic()
    for case, o in run_cases(chosen, a.jobs):
        why = problems(case, o)
        bad += bool(why)
        mark = "BAD " if why else "ok  "
        print(f"{mark}{case.id:42s} rc={o.rc!s:4s} {o.seconds:5.1f}s  {'; '.join(why)}", flush=True)
    print(f"tried {len(chosen)}, clean {len(chosen) - bad}, bad {bad} ({time.monotonic() - t0:.0f} s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
