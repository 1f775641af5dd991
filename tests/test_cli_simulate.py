"""`vdcgraph simulate` and `vdcgraph modes` through main([...])."""

from __future__ import annotations

import json

import numpy as np

from tests.conftest import ROBOTS
from vdcgraph.cli import main


def test_simulate_writes_csv_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", str(ROBOTS / "paper_system2.yaml"), "--duration", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    data = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert summary["steps"] == data.size == 2001
    assert summary["diverged"] is False
    assert summary["robot"] == "paper_system2.yaml" and len(summary["robot_sha256"]) == 64
    for col in ("t", "y0", "yp0", "yl", "ypl", "y_d", "tip_error", "f_B", "m_B", "f_Br", "m_Br", "yd_r0"):
        assert col in data.dtype.names
    np.testing.assert_allclose(data["tip_error"], data["y_d"] - data["yl"], atol=1e-11)
    assert abs(summary["max_tip_error"] - np.abs(data["tip_error"]).max()) <= 1e-10 * summary["max_tip_error"]
    assert "max_tip_error" in capsys.readouterr().out


def test_converged_plant_diverges_cleanly(tmp_path, capsys):
    out = tmp_path / "run"
    status = main(["simulate", "paper_system1", "--plant-modes", "all", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 3
    assert "diverged at t = " in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["diverged"] is True and summary["steps"] > 0
    data = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert data.size == summary["steps"] and np.isfinite(data["f_B"]).all()


def test_bad_override_is_a_located_error(capsys):
    assert main(["simulate", "paper_system1", "--plant-modes", "many"]) == 2
    assert "--plant-modes" in capsys.readouterr().err
    assert main(["simulate", "paper_system1", "--duration", "-1"]) == 2
    assert "--duration must be a finite number of seconds > 0 (got -1)" in capsys.readouterr().err
    assert main(["simulate", "paper_system1", "--duration", "1e9"]) == 2  # the step bound, with the flag
    assert capsys.readouterr().err.startswith("--duration 1e+09: simulation.duration makes")


def test_modes_lists_textbook_frequencies(capsys):
    assert main(["modes", "paper_system1", "--count", "5", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["rigid_modes"] == 2
    w = [m["omega_rad_s"] for m in doc["modes"]]
    expected = 4.730041**2 * np.sqrt(500.0 / (0.95 * 1.5**4))
    assert abs(w[2] / expected - 1) < 1e-4
    assert [m["retained"] for m in doc["modes"]] == [True, True, True, True, True]
    assert main(["modes", "paper_system1", "--count", "6"]) == 0
    assert "no" in capsys.readouterr().out.splitlines()[-1]


def test_building_the_parser_imports_nothing_heavy():
    import subprocess
    import sys

    code = ("import sys, vdcgraph.cli as c; c.build_parser(); "
            "print(sorted(m for m in ('numpy', 'scipy', 'networkx', 'rerun', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_progress_bar_draws_each_state_once_and_ends_its_line():
    import io

    from vdcgraph.cli import _ProgressBar

    out = io.StringIO()
    bar = _ProgressBar(out)
    for k in (0, 0, 50, 99, 100):  # the runner reports the last step twice when it ends
        bar(k, 100)
    bar.close()
    text = out.getvalue()
    assert text.count("100.0 %") == 1 and text.count("50.5 %") == 1 and text.endswith("\n")


def test_format_npz_writes_the_columns_of_the_csv_as_exact_doubles(tmp_path):
    args = ["simulate", "system1_robust", "--duration", "0.2", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "csv")]) == 0
    assert main([*args, "--out", str(tmp_path / "npz"), "--format", "npz"]) == 0
    assert not (tmp_path / "npz" / "timeseries.csv").exists()
    header = (tmp_path / "csv" / "timeseries.csv").read_text().splitlines()[0].split(",")
    text = np.loadtxt(tmp_path / "csv" / "timeseries.csv", delimiter=",", skiprows=1)
    with np.load(tmp_path / "npz" / "timeseries.npz", allow_pickle=False) as z:
        assert z.files == header
        for j, name in enumerate(header):
            exact = z[name]
            assert exact.dtype == np.float64 and exact.shape == (text.shape[0],)
            # the CSV is the archive's doubles to 12 significant digits
            np.testing.assert_allclose(text[:, j], exact, rtol=6e-12, atol=1e-300)
    # an earlier run's archive is not overwritten without --force
    assert main([*args, "--out", str(tmp_path / "npz"), "--format", "npz"]) == 2
