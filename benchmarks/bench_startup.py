"""Whole-process start-up of ``vdcgraph simulate`` (issue 19): ``python benchmarks/bench_startup.py [--runs N]
[--exudyn-python PATH]``.

Prints min and median of ``--runs`` (>= 5) whole processes, each timed from the parent (wall) and by the child's
CPU (user + sys, from ``resource``), for:

1. ``vdcgraph simulate robots/system1_robust.yaml`` (60 s simulated, 60001 samples), the time series written as
   CSV (the default) and as ``--format npz``, with the compiled-model cache cold (``VDCGRAPH_CACHE=0``) and warm
   (an entry written by a first run; vdcgraph/simulation/cache.py), with the loop's microseconds per step from
   ``summary.json``;
2. the 0.5 s open-loop run of the Exudyn reference beam (tests/data/exudyn_system1_force_zoh.md), likewise;
3. the floor: ``python -c pass`` and ``python -c "import numpy"``;
4. with ``--exudyn-python`` (a Python that has ``pip install exudyn``; vdcgraph does not need it): Exudyn's
   whole process on the same beam (benchmarks/exudyn_beam.py, its fair settings, CSV written) and the
   in-process comparison: vdcgraph's load + build + run against Exudyn's build + solve, with both errors against
   the stored reference.

The children run this checkout's vdcgraph with ``sys.executable`` (say which: a pyenv shim costs ~60 ms more
than the interpreter it starts) and with bytecode caching on (``PYTHONDONTWRITEBYTECODE`` removed for them, one
warm-up run first): an installed package has its ``.pyc`` files; compiling vdcgraph's sources costs ~60 ms
more per process. Set ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` and say under what load you measured (the
script prints the load average).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's vdcgraph, not an installed one
PY = sys.executable
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["PYTHONPATH"] = str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")

EXUDYN_CASE = (ROOT / "benchmarks" / "bench_speed.py").read_text().split('EXUDYN_CASE = """')[1].split('"""')[0]

# vdcgraph in process on the Exudyn beam: load + build + run (what a script does after its imports) [s]
IN_PROCESS = """
import json, sys, time
import numpy as np
import vdcgraph
from vdcgraph.graph.load import load_robot_text
from vdcgraph.simulation.runner import build_loop
text = open(sys.argv[1]).read()
ref = np.loadtxt(sys.argv[2], delimiter=",", skiprows=1)
best = {"load_build": 1e9, "run": 1e9, "total": 1e9}
for _ in range(int(sys.argv[3])):
    t0 = time.perf_counter()
    model = load_robot_text(text)
    plant, controller = build_loop(model)
    t1 = time.perf_counter()
    r = vdcgraph.simulate(model, plant=plant, controller=controller)
    t2 = time.perf_counter()
    for k, v in (("load_build", t1 - t0), ("run", t2 - t1), ("total", t2 - t0)):
        best[k] = min(best[k], v)
err = {n: float(np.abs(r[n] - ref[:, 1 + i]).max() / np.abs(ref[:, 1 + i]).max())
       for i, n in enumerate(("y0", "yp0", "yl", "ypl"))}
print(json.dumps({**best, "engine": r.summary["engine"], "errors": err}))
"""


def timed(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall [s] seen by the parent and CPU [s] (user + sys) of one child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(args, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def row(name: str, args: list[str], runs: int, env: dict[str, str] = ENV, out: Path | None = None) -> dict:
    walls, cpus, loops = [], [], []
    for _ in range(runs):
        wall, cpu = timed(args, env)
        walls.append(wall)
        cpus.append(cpu)
        if out is not None:
            s = json.loads((out / "summary.json").read_text())
            loops.append(s["wall_time"] / s["steps"] * 1e6)
    loop = f"{min(loops):6.2f} / {statistics.median(loops):6.2f}" if loops else ""
    print(f"   {name:52s} {min(walls):6.3f} / {statistics.median(walls):6.3f}   "
          f"{min(cpus):6.3f} / {statistics.median(cpus):6.3f}   {loop}", flush=True)
    return {"wall_min": min(walls), "wall_median": statistics.median(walls), "cpu_min": min(cpus)}


# Exudyn's settings: the coarsest of the sweep in docs/speed.md as accurate as vdcgraph (against the stored
# reference: about equal), and a cheap one (30x less accurate).
DEFAULT_EXUDYN = ["--elements 32 --step 1.5625e-5", "--elements 16 --step 2.5e-4"]


def exudyn_rows(python: str, settings: list[str], runs: int, tmp: Path, case: Path, results: dict) -> None:
    """Exudyn's whole process and in-process time on the beam, against vdcgraph's."""
    ref = ROOT / "tests" / "data" / "exudyn_system1_force_zoh.csv"
    script = ROOT / "benchmarks" / "exudyn_beam.py"
    ex_env = {**os.environ, "OMP_NUM_THREADS": "1"}
    row("python -c 'import exudyn'", [python, "-c", "import exudyn"], runs, ex_env)
    vd = json.loads(subprocess.run([PY, "-c", IN_PROCESS, str(case), str(ref), "5"], check=True, env=ENV,
                                   capture_output=True, text=True).stdout)
    print(f"   vdcgraph in process (load + build + run, best of 5): {vd['total'] * 1e3:.2f} ms, errors "
          + ", ".join(f"{v:.1e}" for v in vd["errors"].values()) + " (y0, yp0, yl, ypl)")
    for setting in settings:
        args = [python, str(script), *setting.split(), "--out", str(tmp / "exudyn.csv")]
        ex = row(f"Exudyn beam 0.5 s, Exudyn {setting}, CSV", args, runs, ex_env)
        for fmt in ("csv", "npz"):
            for cache in ("cold", "warm"):
                v = results[("Exudyn beam 0.5 s open loop", fmt, cache)]
                print(f"      whole process, Exudyn / vdcgraph ({fmt}, cache {cache}): "
                      f"{ex['wall_min'] / v['wall_min']:.2f} (wall min), {ex['cpu_min'] / v['cpu_min']:.2f} (CPU min)")
        ed = json.loads(subprocess.run([python, str(script), *setting.split(), "--repeat", "3"], check=True,
                                       env=ex_env, capture_output=True, text=True).stdout)
        print(f"      in process (best of 3): Exudyn build + solve {ed['in_process_s'] * 1e3:.1f} ms, errors "
              + ", ".join(f"{v:.1e}" for v in ed["errors"].values())
              + f"; Exudyn / vdcgraph {ed['in_process_s'] / vd['total']:.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="whole processes per row (>= 5; default 7)")
    ap.add_argument("--exudyn-python", help="a Python with exudyn installed, for the Exudyn rows")
    ap.add_argument("--exudyn-args", action="append",
                    help="Exudyn's settings (benchmarks/exudyn_beam.py), repeatable; default: "
                         + " and ".join(repr(x) for x in DEFAULT_EXUDYN))
    a = ap.parse_args()
    runs = max(5, a.runs)
    print(f"python: {PY}; load average {os.getloadavg()[0]:.2f} (2 cores); OMP_NUM_THREADS="
          f"{os.environ.get('OMP_NUM_THREADS', 'unset')}; {runs} runs per row")
    print(f"   {'whole process':52s} {'wall min / median [s]':>21s}   {'CPU min / median [s]':>20s}   "
          "loop min / median [us/step]")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        exu = tmp / "exudyn_case.yaml"
        exu.write_text(EXUDYN_CASE)
        out = tmp / "out"
        warm = {**ENV, "VDCGRAPH_CACHE_DIR": str(tmp / "cache"), "VDCGRAPH_CACHE": "1"}
        cold = {**ENV, "VDCGRAPH_CACHE": "0"}
        sim = [PY, "-m", "vdcgraph", "simulate"]
        results = {}
        for robot, label in ((ROOT / "robots" / "system1_robust.yaml", "system1_robust 60 s"),
                             (exu, "Exudyn beam 0.5 s open loop")):
            for fmt in ("csv", "npz"):
                args = [*sim, str(robot), "--out", str(out), "--force", "--quiet", "--format", fmt]
                subprocess.run(args, check=True, env=warm, stdout=subprocess.DEVNULL)  # .pyc files, cache entry
                for cache, env in (("cold", cold), ("warm", warm)):
                    results[(label, fmt, cache)] = row(f"{label}, {fmt}, cache {cache}", args, runs, env, out)
        row("python -c pass", [PY, "-c", "pass"], runs)
        on_path = shutil.which("python3")
        if on_path and Path(on_path).resolve() != Path(PY).resolve():  # a pyenv shim, say
            row(f"{on_path} -c pass", [on_path, "-c", "pass"], runs)
        row("python -c 'import numpy'", [PY, "-c", "import numpy"], runs)
        if a.exudyn_python:
            exudyn_rows(a.exudyn_python, a.exudyn_args or DEFAULT_EXUDYN, runs, tmp, exu, results)

if __name__ == "__main__":
    main()
