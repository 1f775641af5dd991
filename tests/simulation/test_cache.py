"""The compiled-model cache (vdcgraph/simulation/cache.py): a hit runs without networkx or scipy and gives the
cold run's results to the bit; a bad entry is ignored and rebuilt; a changed input is a miss."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROBOTS

# One `vdcgraph simulate` in a fresh interpreter, then what it imported of the heavy libraries.
_RUN = """
import json, sys
from vdcgraph.cli import main
code = main(sys.argv[1:])
heavy = sorted(m for m in ('networkx', 'scipy', 'yaml', 'matplotlib', 'rerun', 'dask', 'numba', 'pyarrow')
             if m in sys.modules)
print(json.dumps({"code": code, "heavy": heavy}))
"""


def _simulate(cache: Path, out: Path, robot: Path, *extra: str) -> dict:
    env = {**os.environ, "VDCGRAPH_CACHE_DIR": str(cache), "VDCGRAPH_CACHE": "1"}
    args = ["simulate", str(robot), "--out", str(out), "--force", "--quiet", "--duration", "0.3", *extra]
    p = subprocess.run([sys.executable, "-c", _RUN, *args], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def _series(out: Path) -> dict[str, np.ndarray]:
    with np.load(out / "timeseries.npz") as z:
        return {k: z[k] for k in z.files}


def _same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for k in a:
        assert a[k].tobytes() == b[k].tobytes(), k


@pytest.mark.parametrize("robot", ["system1_robust.yaml", pytest.param("two_link_arm.yaml", marks=pytest.mark.slow)])
def test_a_hit_imports_no_networkx_nor_scipy_and_gives_the_cold_run_to_the_bit(tmp_path, robot):
    cache = tmp_path / "cache"
    cold = _simulate(cache, tmp_path / "cold", ROBOTS / robot, "--format", "npz")
    assert cold["code"] == 0 and {"networkx", "scipy", "yaml"} <= set(cold["heavy"])  # it compiled
    assert len(list(cache.glob("*.pkl"))) == 1
    hot = _simulate(cache, tmp_path / "hot", ROBOTS / robot, "--format", "npz")
    assert hot == {"code": 0, "heavy": []}
    _same_bits(_series(tmp_path / "cold"), _series(tmp_path / "hot"))
    # and the CSV of a hit is the cold run's, byte for byte
    _simulate(cache, tmp_path / "hot_csv", ROBOTS / robot)
    subprocess.run([sys.executable, "-m", "vdcgraph", "simulate", str(ROBOTS / robot), "--out", str(tmp_path / "cold_csv"),
                    "--quiet", "--duration", "0.3"], check=True, env={**os.environ, "VDCGRAPH_CACHE": "0"})
    assert (tmp_path / "hot_csv" / "timeseries.csv").read_bytes() == (tmp_path / "cold_csv" / "timeseries.csv").read_bytes()


def _damaged(blob: bytes, damage: str) -> bytes:
    if damage == "garbage":
        return b"not a pickle at all"
    if damage == "truncated":
        return blob[: len(blob) // 2]
    d = pickle.loads(blob)  # a well-formed entry of another key (a copied or renamed file)
    d["key"] = "0" * 64
    return pickle.dumps(d)


def test_a_bad_entry_is_ignored_and_rebuilt_by_the_command(tmp_path):
    cache, robot = tmp_path / "cache", ROBOTS / "system1_robust.yaml"
    _simulate(cache, tmp_path / "cold", robot, "--format", "npz")
    (entry,) = cache.glob("*.pkl")
    entry.write_bytes(_damaged(entry.read_bytes(), "truncated"))
    again = _simulate(cache, tmp_path / "again", robot, "--format", "npz")
    assert again["code"] == 0 and "scipy" in again["heavy"]  # compiled again, not loaded
    _same_bits(_series(tmp_path / "cold"), _series(tmp_path / "again"))
    assert pickle.loads(entry.read_bytes())["key"] == entry.stem  # rebuilt in place
    assert _simulate(cache, tmp_path / "hit", robot, "--format", "npz")["heavy"] == []


def test_changed_inputs_are_misses_and_the_switch_turns_it_off(tmp_path, monkeypatch):
    from vdcgraph.description.loader import recording_reads
    from vdcgraph.graph.load import load_robot
    from vdcgraph.simulation import cache
    from vdcgraph.simulation.runner import build_loop

    monkeypatch.setenv("VDCGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    robot = tmp_path / "r.yaml"
    robot.write_text((ROBOTS / "system1_robust.yaml").read_text())
    reads: dict[str, str] = {}
    with recording_reads(reads):
        model = load_robot(robot)
        plant, controller = build_loop(model)
    assert reads == {str(robot.resolve()): __import__("hashlib").sha256(robot.read_bytes()).hexdigest()}
    assert cache.save(robot, {}, model, plant, controller, reads) is not None
    hit = cache.load(robot, {})
    assert hit is not None and hit[0].name == model.name
    assert cache.load(robot, {"simulation": {"duration": 1.0}}) is None  # other overrides: another key
    (entry,) = (tmp_path / "cache").glob("*.pkl")
    good = entry.read_bytes()
    for damage in ("garbage", "truncated", "other_key"):
        entry.write_bytes(_damaged(good, damage))
        assert cache.load(robot, {}) is None, damage
    assert cache.save(robot, {}, model, plant, controller, reads) == entry and cache.load(robot, {}) is not None
    # a file the compilation read has changed (a CSV signal, here the robot itself behind the key's back)
    cache.save(robot, {}, model, plant, controller, {**reads, str(tmp_path / "signal.csv"): "0" * 64})
    assert cache.load(robot, {}) is None
    robot.write_text(robot.read_text() + "\n# edited\n")
    assert cache.load(robot, {}) is None  # other bytes: another key
    monkeypatch.setenv("VDCGRAPH_CACHE", "0")
    assert cache.cache_dir() is None and cache.save(robot, {}, model, plant, controller, reads) is None


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_by_the_loader_not_read_by_the_cache(tmp_path):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    p = subprocess.run([sys.executable, "-m", "vdcgraph", "simulate", str(fifo), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60,
                       env={**os.environ, "VDCGRAPH_CACHE_DIR": str(tmp_path / "cache"), "VDCGRAPH_CACHE": "1"})
    assert p.returncode == 2 and "FIFO" in p.stderr and "Traceback" not in p.stderr, p.stderr
