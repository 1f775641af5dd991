"""The command line through ``main([...])``: exit codes, output, no tracebacks; bundled robots round-trip."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest
import yaml

from vdcgraph import __version__
from vdcgraph.cli import COMMANDS, main
from vdcgraph.description import bundled_robot_path, bundled_robots

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
_NUM = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def _numbers(x):
    """yaml.safe_load data with '1e-3'-style strings read as numbers (as vdcgraph reads them)."""
    if isinstance(x, dict):
        return {k: _numbers(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_numbers(v) for v in x]
    if isinstance(x, str) and _NUM.match(x):
        return float(x)
    return x


def test_bundled_robots_are_found():
    assert {"paper_system1", "paper_system2"} <= set(bundled_robots())
    assert bundled_robot_path("paper_system1").read_text() == (ROBOTS / "paper_system1.yaml").read_text()
    assert bundled_robot_path("paper_system2.yaml").name == "paper_system2.yaml"


@pytest.mark.parametrize("name", ["paper_system1", "paper_system2"])
def test_bundled_robot_round_trip_through_describe_json(name, capsys):
    path = ROBOTS / f"{name}.yaml"
    assert main(["describe", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    src = _numbers(yaml.safe_load(path.read_text()))
    assert out["name"] == src["name"] == name and out["description"] == src["description"]
    by_name = {s["name"]: s for s in out["subsystems"]}
    assert list(by_name) == list(src["subsystems"])
    for sname, entry in src["subsystems"].items():
        assert by_name[sname]["type"] == entry["type"]
        params = by_name[sname]["params"]
        for key, value in entry.items():
            if key != "type":
                assert params[key] == value, (sname, key)
    assert [[f"{c['upstream']}.{c['upstream_port']}", f"{c['downstream']}.{c['downstream_port']}"]
            for c in out["cuts"]] == src["connections"]
    for section in ("task", "controller", "plant", "simulation"):
        for key, value in src[section].items():
            if isinstance(value, dict):
                for k, v in value.items():
                    assert out[section][key][k] == v, (section, key, k)
            elif isinstance(value, str) and isinstance(out[section][key], dict):
                assert out[section][key]["type"] == value
            else:
                assert out[section][key] == value, (section, key)
    assert out["base_to_tip"] == ["base", "link", "tip"] and out["tip_to_base"] == ["tip", "link", "base"]


def test_paper_values():
    from vdcgraph.graph.load import load_robot

    one, two = load_robot("paper_system1"), load_robot("paper_system2")
    l1, l2 = one.subsystem("link").params, two.subsystem("link").params
    assert (l1.rho, l1.EI, l1.length, l1.sections, l1.k_v) == (0.95, 500.0, 1.5, 100, 0.0)
    assert (l2.rho, l2.EI, l2.length, l2.sections, l2.k_v) == (11.8, 1.08e7, 6.8, 100, 0.0)
    assert (one.plant.flexible_modes, two.plant.flexible_modes) == (3, 1)
    assert (one.simulation.duration, two.simulation.duration) == (60.0, 30.0)
    for m in (one, two):
        assert m.simulation.dt == 1e-3 and m.plant.elements == 20 and m.plant.zeta == 0.0
        assert m.subsystem("base").params.actuation == "free"
        assert m.task.trajectory.type == "rest_to_rest" and m.task.trajectory.distance == 0.1
        assert m.task.trajectory.duration == 5.0 and m.task.trajectory.start == 0.0
        assert m.controller.propagation == "marching" and m.controller.base_force_law == "velocity"
        assert m.controller.base_damper.type == "backward_difference"


def test_validate_ok(capsys):
    files = [str(ROBOTS / "paper_system1.yaml"), str(ROBOTS / "paper_system2.yaml")]
    assert main(["validate", *files]) == 0
    out = capsys.readouterr()
    assert out.out.splitlines() == [f"ok: {files[0]} (paper_system1: 3 subsystems, 2 cuts)",
                                    f"ok: {files[1]} (paper_system2: 3 subsystems, 2 cuts)"]
    assert out.err == ""


def test_validate_accepts_a_bundled_name(capsys):
    assert main(["validate", "paper_system2"]) == 0
    assert "paper_system2" in capsys.readouterr().out


def test_validate_bad_file_exit_2_located_lines_no_traceback(tmp_path, capsys):
    bad = (ROBOTS / "paper_system1.yaml").read_text().replace("EI: 500", "EI: -3")
    bad = re.sub(r"lambda_f: \S+", "lambda_f: yes", bad)
    ei_line = bad[: bad.index("EI: -3")].count("\n") + 1
    (tmp_path / "bad.yaml").write_text(bad)
    good = str(ROBOTS / "paper_system1.yaml")
    assert main(["validate", str(tmp_path / "bad.yaml"), good]) == 2
    out = capsys.readouterr()
    err = out.err.splitlines()
    assert len(err) == 2 and "Traceback" not in out.err
    assert err[0] == f"{tmp_path / 'bad.yaml'}:{ei_line}:9: subsystems.link.EI must be > 0 (got -3)"
    assert "subsystems.tip.lambda_f must be a number (got boolean 'yes'" in err[1]
    assert out.out.splitlines() == [f"ok: {good} (paper_system1: 3 subsystems, 2 cuts)"]


def test_validate_syntax_error_and_missing_file(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text("name: [x\n")
    assert main(["validate", str(tmp_path / "s.yaml"), str(tmp_path / "none.yaml")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert lines[0].startswith(f"{tmp_path / 's.yaml'}:2:1: YAML syntax error")
    assert lines[1].startswith(f"{tmp_path / 'none.yaml'}: no such file")


def test_describe_text(capsys):
    assert main(["describe", "paper_system1"]) == 0
    out = capsys.readouterr().out
    assert "order base -> tip: base, link, tip" in out and "order tip -> base: tip, link, base" in out
    assert "EI=500 N m^2" in out and "base.T    ->  link.B" in out
    assert "simulation: dt=0.001 s, duration=60 s" in out


def test_describe_bad_file_exit_2(tmp_path, capsys):
    (tmp_path / "b.yaml").write_text("schema_version: 1\nname: b\nsubsystems: {}\nconnections: []\n")
    assert main(["describe", str(tmp_path / "b.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"{tmp_path / 'b.yaml'}:3:13: subsystems must name at least one subsystem"


def test_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"vdcgraph {__version__}"
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in COMMANDS) and "docs/format.md" in out
    for name in COMMANDS:
        assert main([name, "--help"]) == 0
        assert capsys.readouterr().out.startswith(f"usage: vdcgraph {name}")


def test_usage_errors_exit_2(capsys):
    assert main([]) == 2
    assert main(["frobnicate"]) == 2
    assert main(["validate"]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_cli_start_imports_only_light_modules():
    import subprocess
    import sys

    code = ("import sys, vdcgraph.cli; heavy = [m for m in ('numpy', 'networkx', 'scipy', 'yaml', 'rerun', "
            "'matplotlib') if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_format_reference_mentions_every_key():
    from vdcgraph.description.schema import Spec, Tagged
    from vdcgraph.description.sections import SECTION_SPECS
    from vdcgraph.subsystems import SUBSYSTEM_TYPES

    doc = (ROBOTS.parent / "docs" / "format.md").read_text()
    keys: set[str] = set()

    def walk(kind):
        if isinstance(kind, Tagged):
            keys.update(kind.variants)
            for spec in kind.variants.values():
                walk(spec)
        elif isinstance(kind, Spec):
            for f in kind.fields.values():
                keys.add(f.name)
                walk(f.kind)

    for spec in SECTION_SPECS.values():
        walk(spec)
    for t in SUBSYSTEM_TYPES.values():
        keys.add(t.name)
        walk(t.spec)
    missing = sorted(k for k in keys if f"`{k}`" not in doc and f"{k}:" not in doc and f"{{{k}" not in doc
                     and f", {k}" not in doc and f"type: {k}" not in doc)
    assert missing == []


@pytest.mark.slow
def test_python_dash_m_runs_every_command(tmp_path):
    """``python -m vdcgraph.cli simulate`` used to fail: the __main__ block ran before simulate registered."""
    import subprocess

    for argv in (["-m", "vdcgraph.cli"], ["-m", "vdcgraph"]):
        out = subprocess.run([sys.executable, *argv, "simulate", "paper_system1", "--duration", "0.05", "--out",
                              str(tmp_path / argv[-1]), "--quiet"], capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        assert (tmp_path / argv[-1] / "summary.json").is_file()


def test_divergence_error_is_raised_on_request():
    import vdcgraph
    from vdcgraph.errors import DivergenceError

    model = vdcgraph.load_robot("paper_system1").with_overrides(plant={"flexible_modes": "all"})
    r = vdcgraph.simulate(model, duration=0.5)
    with pytest.raises(DivergenceError, match="diverged at t = 0.0"):
        r.raise_if_diverged()
    ok = vdcgraph.simulate(vdcgraph.load_robot("paper_system1"), duration=0.05)
    assert ok.raise_if_diverged() is ok
