"""One command-line style (issue 18): every rule checked on every command, by introspecting the parser.

The rules: the positional is ``FILE`` everywhere; ``--json`` and ``-q/--quiet`` on every command (``--json``
prints one JSON document on stdout, ``--quiet`` nothing); the exit codes in the top-level help; ``vdcgraph
robots`` lists every bundled robot; progress on the long commands goes to stderr only on a terminal and
never with ``--quiet``; every flag taking a value refuses an out-of-range one with exit 2 and the flag's name
(and its bound) in the message; an earlier run is not overwritten without ``--force``.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import pytest

from vdcgraph.cli import COMMANDS, EXIT_HELP, _Bounded, build_parser, main
from vdcgraph.description import bundled_robots

REPO = Path(__file__).resolve().parents[1]

SWEEP = """\
schema_version: 1
name: style_small
robot: {robust: system1_robust}
grid:
  link.EI: {values: [300, 500]}
"""


def _small_plant_set_robot(tmp_path) -> str:
    """system1_damped with a plant set of 2 members (59 in the bundled file): tune's CLI style (--json, --quiet,
    progress) is what is checked here, not the tuning (tests/analysis/test_plant_set.py), and each ``tune`` run
    certifies its plant set three times (5.5 s a run with the bundled set, under 1 s with this one)."""
    text = (REPO / "robots" / "system1_damped.yaml").read_text()
    head, sep, _ = text.partition("\nplant_set:")
    assert sep, "system1_damped has no plant_set"
    path = tmp_path / "system1_damped_small_set.yaml"
    path.write_text(head + sep + "\n  grid:\n    zeta: [2.0e-3]\n    EI_scale: [0.8, 1.25]\n  modes: 2\n  band: 0.3\n")
    return str(path)


def _parsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _quick_argv(name: str, tmp_path) -> list[str]:
    """A cheap, valid invocation of each command (all of them: a new command must be added here)."""
    (tmp_path / "s.yaml").write_text(SWEEP)
    if name == "tune":
        return ["tune", _small_plant_set_robot(tmp_path), "--evals", "2", "--out", str(tmp_path / "tune")]
    return {
        "validate": ["validate", "paper_system1"],
        "robots": ["robots"],
        "describe": ["describe", "paper_system1"],
        "simulate": ["simulate", "paper_system1", "--duration", "0.02", "--out", str(tmp_path / "run")],
        "modes": ["modes", "paper_system1"],
        "stability": ["stability", "system1_robust"],
        "audit": ["audit", "system1_robust", "--duration", "0.05", "--no-mesh-study", "--out", str(tmp_path / "a")],
        "sweep": ["sweep", str(tmp_path / "s.yaml"), "--workers", "0", "--no-report", "--out", str(tmp_path / "sw")],
    }[name]


@pytest.mark.parametrize("name", list(COMMANDS))
def test_positional_is_FILE(name):
    p = _parsers()[name]
    positionals = [a for a in p._actions if not a.option_strings and not isinstance(a, argparse._HelpAction)]
    if name == "robots":
        assert positionals == []
        return
    assert len(positionals) == 1 and str(positionals[0].metavar).startswith("FILE"), positionals
    assert p.format_usage().rstrip().endswith(("FILE", "FILE [FILE ...]", "FILE|RUN_DIR"))


HEAVY = {"audit", "sweep", "tune", "stability"}  # a run each: in the full suite only
ALL = [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n for n in COMMANDS]


@pytest.mark.parametrize("name", ALL)
def test_json_and_quiet_everywhere(name, tmp_path, capsys):
    flags = {s for a in _parsers()[name]._actions for s in a.option_strings}
    assert {"--json", "--quiet", "-q"} <= flags, sorted(flags)
    argv = _quick_argv(name, tmp_path)
    status = main([*argv, "--json", "--force"] if name in ("simulate", "sweep") else [*argv, "--json"])
    out = capsys.readouterr()
    assert status in (0, 1), out.err
    json.loads(out.out)  # one JSON document, nothing else on stdout
    status = main([*argv, "--quiet", "--force"] if name in ("simulate", "sweep") else [*argv, "--quiet"])
    out = capsys.readouterr()
    assert status in (0, 1) and out.out == "", out.out
    assert "Traceback" not in out.err


def test_exit_codes_in_top_level_help_and_every_command_states_its_own(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert EXIT_HELP.splitlines()[0] in text
    for code in ("0", "1", "2", "3", "130", "143"):
        assert any(line.split()[:1] == [code] for line in EXIT_HELP.splitlines()), code
        assert f"  {code} " in text
    for name, cmd in COMMANDS.items():
        assert "Exit status" in cmd.description, name


def test_robots_lists_every_bundled_robot_with_a_line(capsys):
    assert main(["robots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = bundled_robots()
    assert len(names) >= 9 and [line.split()[0] for line in lines] == names
    assert all(len(line.split()) > 3 for line in lines)  # a description, not just the name
    assert main(["robots", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in rows] == names and all(r["description"] for r in rows)


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


LONG = ("simulate", "stability", "sweep", "audit", "tune")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in HEAVY else n for n in LONG])
def test_progress_only_on_a_terminal_and_never_with_quiet(name, tmp_path, monkeypatch, capsys):
    argv = _quick_argv(name, tmp_path)
    force = ["--force"] if name in ("simulate", "sweep") else []
    for extra, terminal, shown in (([], True, True), (["--quiet"], True, False), ([], False, False)):
        capsys.readouterr()
        err = _Terminal() if terminal else io.StringIO()
        monkeypatch.setattr(sys, "stderr", err)
        assert main([*argv, *force, *extra]) in (0, 1)
        text = err.getvalue()
        assert ("\r" in text) == shown, (extra, terminal, text)
        if extra == ["--quiet"]:
            assert capsys.readouterr().out == ""


def _bad_values(action: argparse.Action) -> list[str]:
    """Values beyond each bound of a flag (from its type's bounds, or the known checks of the others)."""
    t = action.type
    if isinstance(t, _Bounded):
        lo = t.lo if t.lo_open else t.lo - 1
        return [str(int(lo)) if t.kind is int else repr(lo), str(int(t.hi * 10) if t.kind is int else t.hi * 10),
                "nan"]
    known = {"--duration": ["-1", "inf", "1e9"], "--plant-modes": ["1000", "-1", "lots"], "--zeta": ["-1", "50", "nan"],
             "--out": ["{file}"], "--rerun": ["{tmp}", "{tmp}/no/such/folder/x.rrd"],
             "--rerun-connect": ["http://127.0.0.1:9876"], "--scheduler": ["not an address"], "--format": ["parquet"]}
    return known[action.option_strings[-1]]


def _value_flags():
    for name, p in _parsers().items():
        for a in p._actions:
            if a.option_strings and a.nargs != 0 and not isinstance(a, argparse._HelpAction) and a.option_strings != ["--version"]:
                yield name, a.option_strings[-1]


@pytest.mark.parametrize(("name", "flag"), list(_value_flags()))
def test_every_flag_refuses_out_of_range_values_by_name(name, flag, tmp_path, capsys):
    action = next(a for a in _parsers()[name]._actions if flag in a.option_strings)
    (tmp_path / "afile").write_text("x")
    argv = _quick_argv(name, tmp_path)
    for bad in _bad_values(action):
        bad = bad.format(file=tmp_path / "afile", tmp=tmp_path)
        status = main([*argv, flag, bad])
        err = capsys.readouterr().err
        assert status == 2, (flag, bad, err)
        assert flag in err and "Traceback" not in err, (flag, bad, err)
        if isinstance(action.type, _Bounded):
            assert action.type.describe() in err  # the bound is stated


def test_plant_modes_1000_names_the_flag_and_the_bound(capsys):
    assert main(["simulate", "paper_system1", "--plant-modes", "1000"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("--plant-modes 1000: plant.flexible_modes") and "give 40 (got 1000" in err
    assert "<override>" not in err


def test_an_earlier_run_is_not_overwritten_without_force(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["simulate", "paper_system1", "--duration", "0.01", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    before = (out / "summary.json").read_text()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{out}: --out already holds the results of a run (summary.json") and "--force" in err
    assert (out / "summary.json").read_text() == before
    assert main([*argv, "--force"]) == 0
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")  # a folder with other files is not a run: used
    assert main(["simulate", "paper_system1", "--duration", "0.01", "--out", str(tmp_path / "other"), "-q"]) == 0
