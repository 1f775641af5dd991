"""``vdcgraph sweep`` through ``main([...])``: files written, exit codes, resume, located errors."""

from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from vdcgraph.cli import main

SWEEP = """\
schema_version: 1
name: cli_small
robot: {robust: system1_robust, damped: system1_robust}
grid:
  link.EI: {logspace: [100, 400, 3]}
"""


@pytest.mark.slow
def test_sweep_writes_the_table_and_a_self_contained_report(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SWEEP)
    out = tmp_path / "out"
    assert main(["sweep", str(tmp_path / "s.yaml"), "--workers", "0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "cli_small: 6 points, 0 failed" in text
    assert "robust: stable for link.EI from 200 (unstable at 100) to 400 (grid end), 2 grid points" in text
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 6 and table.column("robot").to_pylist() == ["robust"] * 3 + ["damped"] * 3
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["points"] == 6 and meta["parameters"] == ["link.EI"]
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "src='http" not in html
    assert (out / "growth_rate.png").stat().st_size > 1000


def test_resume_of_a_complete_sweep_computes_nothing(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SWEEP)
    out = tmp_path / "out"
    args = ["sweep", str(tmp_path / "s.yaml"), "--workers", "0", "--out", str(out), "--no-report"]
    assert main(args) == 0
    first = pq.read_table(out / "results.parquet")
    parts = sorted((out / "points").glob("part-*.parquet"))
    assert main([*args, "--resume"]) == 0
    assert sorted((out / "points").glob("part-*.parquet")) == parts  # nothing new was computed
    again = pq.read_table(out / "results.parquet")
    assert again.drop(["wall_time"]).equals(first.drop(["wall_time"]))
    assert again.column("wall_time").equals(first.column("wall_time"))  # the stored rows, not recomputed


def test_bad_input_is_one_located_line_and_exit_2(tmp_path, capsys):
    bad = SWEEP.replace("logspace: [100", "logspace: [-100")
    assert bad != SWEEP
    (tmp_path / "s.yaml").write_text(bad)
    assert main(["sweep", str(tmp_path / "s.yaml"), "--workers", "0", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{tmp_path / 's.yaml'}:5:23: grid.link.EI.logspace needs from and to > 0")
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
    assert main(["sweep", str(tmp_path / "s.yaml"), "--workers", "-1"]) == 2
    assert "argument --workers: expected a whole number in [0, 256] (got -1)" in capsys.readouterr().err
    assert main(["sweep", "no_such_sweep"]) == 2
    assert "no bundled sweep of that name" in capsys.readouterr().err


def test_progress_bar_counts_done_failed_and_time_left():
    import io

    from vdcgraph.cli import _SweepProgress

    buf = io.StringIO()
    bar = _SweepProgress(buf)
    bar(41, 0, 50)  # resumed: 40 points were on disk, this is the first computed here
    bar(45, 2, 50)
    bar.close()
    lines = buf.getvalue().split("\r")
    assert "41/50 done, 0 failed, ETA" in lines[1]
    assert "45/50 done, 2 failed, ETA" in lines[2] and "[" + "#" * 27 in lines[2]
    assert buf.getvalue().endswith("\n")
