"""A newcomer's first hour (issue 18): the docs' robots as written, the outputs documented, the advice of
``stability --suggest``, the Rerun spawn refusal, ``to_pandas``."""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.stability import stability
from vdcgraph.cli import main
from vdcgraph.description import bundled_robots
from vdcgraph.errors import ConfigError
from vdcgraph.simulation.result import COLUMNS, column_info

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _yaml_blocks(doc: str) -> list[str]:
    return re.findall(r"```yaml\n(.*?)```", (DOCS / doc).read_text(), flags=re.S)


def _number_after(doc: str, text: str) -> float:
    """The number the doc prints right after ``text`` (so that the test checks what the page claims)."""
    m = re.search(re.escape(text) + r"\s*(-?[0-9.]+(?:e-?\d+)?)", (DOCS / doc).read_text())
    assert m, text
    return float(m.group(1))


# ------------------------------------------------------------------------------ the docs' robots


def test_format_example_is_stable_as_written_and_tracks():
    model = vdcgraph.load_robot_text(_yaml_blocks("format.md")[0], "format.md example")
    report = stability(model)
    assert report.verdict == "stable"
    assert report.spectral_radius == pytest.approx(_number_after("format.md", "spectral radius"), abs=1e-6)
    r = vdcgraph.simulate(model)
    assert not r.diverged
    claimed = _number_after("format.md", "tracks the move to")
    assert r.summary["max_tip_error"] == pytest.approx(claimed, rel=0.05)


def test_default_damping_is_physical_and_documented():
    from vdcgraph.description.sections import PlantConfig

    zeta = PlantConfig().zeta
    assert 1e-3 <= zeta <= 0.1  # a lightly damped real structure, not the undamped 0
    assert f"| `zeta` | modal damping ratio of the flexible modes, >= 0 (real structures: 0.001 .. 0.1) | {zeta:g} |" \
        in (DOCS / "format.md").read_text()
    for name in bundled_robots():  # the bundled robots' results never depend on this default
        assert "zeta:" in vdcgraph.load_robot(name).source_text, name


def test_first_robot_payload_on_the_end_effector_is_refused_with_its_location():
    first = _yaml_blocks("first_robot.md")[0]
    with pytest.raises(ConfigError) as exc:
        vdcgraph.load_robot_text(first, "arm3.yaml")
    line = first[: first.index("  tip:")].count("\n") + 1
    message = f"arm3.yaml:{line}:12: subsystems.tip the end effector must sit at the tip of a flexible link " \
              "(it sits on a rigid_body)"
    assert str(exc.value) == message
    assert message in (DOCS / "first_robot.md").read_text()


@pytest.mark.slow
def test_first_robot_stable_version_certifies_and_tracks_as_the_page_says():
    final = vdcgraph.load_robot_text(_yaml_blocks("first_robot.md")[2], "arm3.yaml")
    report = stability(final)
    assert report.verdict == "stable"
    assert report.spectral_radius == pytest.approx(_number_after("first_robot.md", "# spectral radius"), abs=1e-6)
    r = vdcgraph.simulate(final)
    assert not r.diverged
    assert r.summary["max_tip_error"] == pytest.approx(_number_after("first_robot.md", "max_tip_error"), rel=0.02)


@pytest.mark.slow
def test_first_robot_suggestion_is_the_documented_one_and_certified():
    from vdcgraph.analysis.suggest import suggest

    guess = vdcgraph.load_robot_text(_yaml_blocks("first_robot.md")[1], "arm3.yaml")
    report = stability(guess)
    assert report.verdict == "unstable" and "(rigid)" in report.least_stable[0].where  # a rigid mode
    s = suggest(guess, report)
    assert s.verdict == "stable" and s.spectral_radius < 1
    page = (DOCS / "first_robot.md").read_text()
    for path, value in s.changes.items():
        assert f"    {path}: {s.old[path]:g} -> {value:g}\n" in page, path
    assert "LOWER those gains" in s.text() and "base.k_fB" in s.diagnosis[0]
    # the page's final file is the guess with exactly these changes
    final = vdcgraph.load_robot_text(_yaml_blocks("first_robot.md")[2], "arm3.yaml")
    for path, value in s.changes.items():
        head, key = path.split(".")
        assert getattr(final.subsystem(head).params, key) == pytest.approx(value)


# ------------------------------------------------------------------------------------- --suggest


@pytest.mark.slow
def test_suggest_on_the_undamped_converged_paper_plant_names_dampers_march_and_damping(capsys):
    status = main(["stability", "paper_system1", "--plant-modes", "all", "--suggest", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert status == 1 and doc["verdict"] == "unstable"
    s = doc["suggestion"]
    text = " ".join(s["diagnosis"])
    assert "LOW-PASS them (controller.base_damper: filtered)" in text and "propagation: series" in text
    assert "plant.zeta is 0" in text
    assert s["verdict"] == "stable" and s["spectral_radius"] < 1  # certified: the radius of the changed robot
    m = vdcgraph.load_robot("paper_system1").with_overrides(plant={"flexible_modes": "all"})
    from vdcgraph.sweeps.spec import apply_overrides

    assert stability(apply_overrides(m, s["changes"])).spectral_radius == pytest.approx(s["spectral_radius"], rel=1e-12)


@pytest.mark.slow
def test_suggest_says_nothing_to_change_when_stable(capsys):
    assert main(["stability", "system1_robust", "--suggest"]) == 0
    assert "nothing to change" in capsys.readouterr().out


# --------------------------------------------------------------------------------------- outputs


@pytest.mark.slow
def test_every_column_of_every_bundled_robot_has_a_meaning_and_a_unit_and_is_documented(tmp_path):
    doc = (DOCS / "outputs.md").read_text()
    for name, (meaning, unit) in COLUMNS.items():
        assert f"| `{name}` | {meaning} | {unit} |" in doc, name
    for name in bundled_robots():
        r = vdcgraph.simulate(vdcgraph.load_robot(name), duration=0.005)
        for col in ["t", *r.series]:
            meaning, unit = column_info(col)
            assert meaning and unit, (name, col)
    out = r.save(tmp_path / "run")
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    rows = list(csv.reader((out / "columns.csv").open()))
    assert rows[0] == ["name", "meaning", "unit"] and [row[0] for row in rows[1:]] == header


def test_simulate_prints_every_number_with_its_unit(tmp_path, capsys):
    assert main(["simulate", "two_link_arm", "--duration", "0.05", "--out", str(tmp_path / "r")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert " steps of 1 ms (0.05 s simulated) in " in lines[0]
    assert len(lines) > 4
    for line in lines[1:]:
        assert re.fullmatch(r"  \S+\s+-?[0-9.e+-]+ (m|rad|N|N m)", line), line


def test_to_pandas_without_pandas_is_a_clear_import_error(monkeypatch):
    r = vdcgraph.simulate(vdcgraph.load_robot("paper_system1"), duration=0.01)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="needs pandas, which vdcgraph does not install: pip install pandas"):
        r.to_pandas()


def test_to_pandas_gives_the_series_indexed_by_t():
    pd = pytest.importorskip("pandas")  # an optional dependency: checked where it is installed
    r = vdcgraph.simulate(vdcgraph.load_robot("paper_system1"), duration=0.01)
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and df.index.name == "t" and list(df.columns) == list(r.series)
    np.testing.assert_array_equal(df["tip_error"].to_numpy(), r["tip_error"])
    assert df.attrs["units"]["f_B"] == "N"


# ----------------------------------------------------------------------------------------- Rerun


def test_rerun_spawn_without_a_display_fails_at_once_with_one_line(monkeypatch, tmp_path, capsys):
    import socket
    import time

    import vdcgraph.cli as cli

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with socket.socket() as s:  # a port nothing listens on stands for "no viewer running"
        s.bind(("127.0.0.1", 0))
        monkeypatch.setattr(cli, "VIEWER_PORT", s.getsockname()[1])
    t0 = time.monotonic()
    status = main(["simulate", "paper_system1", "--duration", "0.01", "--out", str(tmp_path / "o"), "--rerun-spawn"])
    err = capsys.readouterr().err
    assert status == 2 and time.monotonic() - t0 < 5
    assert err.count("\n") == 1 and err.startswith("--rerun-spawn: no display")
    assert "--rerun-serve" in err and "--rerun out.rrd" in err
    assert not (tmp_path / "o" / "summary.json").exists()  # refused before the run


def _servers(port: str) -> list[int]:
    """Pids of rerun servers whose command line names this gRPC port (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        try:
            cmd = (d / "cmdline").read_bytes().split(b"\0")
        except (OSError, ValueError):
            continue
        if b"--serve-web" in cmd and port.encode() in cmd:
            out.append(int(d.name))
    return out


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_served_viewer_stops_cleanly_on_ctrl_c_sigterm_and_even_sigkill(sig, tmp_path):
    """Ctrl-C at a terminal signals the whole foreground group: the server used to get it too, die first and
    make the stream print ERROR lines; SIGTERM or a kill could leave it running."""
    import os
    import signal
    import subprocess
    import time

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    proc = subprocess.Popen([sys.executable, "-m", "vdcgraph", "simulate", "paper_system1", "--duration", "0.2",
                             "--out", str(tmp_path / "o"), "--rerun-serve"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True, cwd=tmp_path)
    lines = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if line.startswith("Serving the recording") or not line:
            break
    assert lines[-1].startswith("Serving the recording"), lines
    port = lines[0].split("%3A")[-1].split("%2F")[0]  # the gRPC port in the printed URL
    assert _servers(port)
    os.killpg(proc.pid, getattr(signal, sig))  # what a terminal does with Ctrl-C: the whole group
    status = proc.wait(timeout=60)
    err = proc.stderr.read()
    deadline = time.monotonic() + 10
    while _servers(port) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _servers(port) == []  # no orphan server
    if sig != "SIGKILL":
        assert status == {"SIGINT": 0, "SIGTERM": 143}[sig] and "ERROR" not in err and "Traceback" not in err, err
        assert (tmp_path / "o" / "summary.json").is_file()
