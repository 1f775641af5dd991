"""Speed of vdcgraph as issue 19 measures it (run on demand: ``python benchmarks/bench_speed.py [--quick]``).

Prints four tables:

1. whole process: ``python -m vdcgraph simulate robots/system1_robust.yaml`` (60 s simulated, CSV written; the
   reference engine, the command line's default) and the same through ``simulate(engine="auto")`` (the lifted
   engine), and the 0.5 s open-loop run of the Exudyn reference beam (tests/data/exudyn_system1_force_zoh.md);
   best of 5 wall times, with the loop's microseconds per step from ``summary.json``;
2. microseconds per step of every bundled small-motion robot, reference against lifted engine (10 s runs);
3. time per step against the number of links (chains of 0.75 m System I links, built here, chain10's gains with
   the jet cutoff of :func:`jet_cutoff`),
   reference and structured engines, with the exponent fitted over 1, 2, 5, 10, 20, 40 links;
4. ``stability`` time and peak memory per robot and per chain (dense eigenproblem; refused above
   MAX_CLOSED_LOOP_STATES).

Set ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1`` for numbers comparable with the issue's, and say under what
load they were measured (the script prints the load average).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's vdcgraph, not an installed one
ROBOTS = ROOT / "robots"
PY = sys.executable
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}

EXUDYN_CASE = """
schema_version: 1
name: exudyn_system1_force_zoh
subsystems:
  base: {type: base, actuation: free, k_fB: 0, k_mB: 0}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, sections: 100}
  tip: {type: end_effector, lambda_f: 0, lambda_m: 0}
connections:
  - [base.T, link.B]
  - [link.T, tip.B]
task:
  trajectory: {type: hold}
controller:
  type: open_loop
  force: {type: sine, amplitude: 1.0, frequency: 20.0}
plant: {elements: 20, flexible_modes: all, zeta: 0}
simulation: {dt: 1e-3, duration: 0.5}
"""

# The whole process through the library with a chosen engine (the command line has no engine option).
DRIVER = """
import sys, vdcgraph
r = vdcgraph.simulate(vdcgraph.load_robot(sys.argv[1]), engine=sys.argv[3])
r.save(sys.argv[2])
"""


def jet_cutoff(n: int) -> float:
    """The jet filter's cutoff for a chain of n links [Hz]: chain10's 5 Hz up to ten links, 1000 / n^2 beyond
    (2.5 Hz at 20 links, 0.625 Hz at 40). With chain10's 5 Hz the loop is unstable beyond ten links (20 links:
    spectral radius 1.0111, plant modes near 142 Hz); `stability` certifies this rule at 10, 20 and 40 links
    (at 40 links 1.25 Hz still leaves a slow pair at 1 + 4.6e-8, growing the faster the higher the feedback
    gains; docs/speed.md)."""
    return min(5.0, 1000.0 / (n * n))


def chain_yaml(n: int) -> str:
    """n flexible 0.75 m System I links and n - 1 actuated joints on a free base, chain10's gains with the jet
    cutoff of :func:`jet_cutoff`."""
    subs = ["  base: {type: base, actuation: free, k_fB: 1.0, k_mB: 0.5}"]
    conns, prev = [], "base.T"
    for i in range(1, n + 1):
        subs.append(f"  link{i}: {{type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 25, k_v: 0}}")
        conns.append(f"  - [{prev}, link{i}.B]")
        if i < n:
            subs.append(f"  joint{i}: {{type: revolute_joint, k_q: 0.1, lambda_q: 0.1, "
                        "damper: {type: filtered, order: 4, cutoff: 10.0}}")
            conns.append(f"  - [link{i}.T, joint{i}.B]")
            prev = f"joint{i}.T"
        else:
            prev = f"link{i}.T"
    subs.append("  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}")
    conns.append(f"  - [{prev}, tip.B]")
    return "\n".join([
        "schema_version: 1", f"name: chain{n}", "subsystems:", *subs, "connections:", *conns,
        "task:", "  end_effector: tip",
        "  trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0, start: 0.0}",
        "controller:", "  type: vdc", "  propagation: series", "  series_order: 2", f"  jet_cutoff: {jet_cutoff(n):g}",
        "  base_force_law: velocity", "  base_damper: {type: filtered, order: 4, cutoff: 10.0}",
        "plant: {elements: 20, flexible_modes: all, zeta: 0.002}", "simulation: {dt: 1e-3, duration: 1.0}", ""])


def whole_process(args: list[str], out: Path, repeat: int = 5) -> tuple[float, float]:
    """Best wall time of ``repeat`` runs of a process [s], and its loop's time per step [us]."""
    best, per_step = np.inf, np.nan
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, env=ENV, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        if wall < best:
            best = wall
            s = json.loads((out / "summary.json").read_text())
            per_step = s["wall_time"] / s["steps"] * 1e6
    return best, per_step


def table_whole_process(tmp: Path, repeat: int) -> None:
    exu = tmp / "exudyn_case.yaml"
    exu.write_text(EXUDYN_CASE)
    out = tmp / "out"
    print(f"\n1. whole process (best of {repeat})")
    print(f"   {'case':44s} {'wall [s]':>9s} {'loop [us/step]':>15s}")
    rows = [
        ("system1_robust 60 s, vdcgraph simulate", [PY, "-m", "vdcgraph", "simulate", str(ROBOTS / "system1_robust.yaml"),
                                                     "--out", str(out), "--quiet"]),
        ("system1_robust 60 s, engine=auto", [PY, "-c", DRIVER, str(ROBOTS / "system1_robust.yaml"), str(out), "auto"]),
        ("Exudyn beam 0.5 s open loop, vdcgraph simulate", [PY, "-m", "vdcgraph", "simulate", str(exu), "--out",
                                                            str(out), "--quiet"]),
        ("Exudyn beam 0.5 s open loop, engine=auto", [PY, "-c", DRIVER, str(exu), str(out), "auto"]),
        ("python -c 'import numpy, scipy.linalg, networkx'", [PY, "-c", "import numpy, scipy.linalg, networkx"]),
    ]
    for name, args in rows:
        wall, us = whole_process(args, out, repeat)
        print(f"   {name:44s} {wall:9.3f} {us:15.2f}" if np.isfinite(us) and "import" not in name
              else f"   {name:44s} {wall:9.3f} {'':>15s}")


def per_step(model, engine: str, duration: float, repeat: int = 3, plant=None, controller=None) -> float:
    import vdcgraph

    best = np.inf
    for _ in range(repeat):
        r = vdcgraph.simulate(model, duration=duration, engine=engine, plant=plant, controller=controller)
        best = min(best, r.summary["wall_time"] / r.t.size)
    return best * 1e6


def table_robots(duration: float) -> None:
    import vdcgraph
    from vdcgraph import control
    from vdcgraph import plant as plant_mod

    print(f"\n2. loop per step, {duration:g} s runs (best of 3) [us/step]")
    print(f"   {'robot':16s} {'states':>6s} {'reference':>10s} {'auto':>9s} {'ratio':>6s}")
    for path in sorted(ROBOTS.glob("*.yaml")):
        model = vdcgraph.load_robot(path)
        if getattr(model.plant, "model", "small_motion") != "small_motion":
            continue
        P, C = plant_mod.build_plant(model), control.build(model)
        ref = per_step(model, "reference", duration, plant=P, controller=C)
        auto = per_step(model, "auto", duration, plant=P, controller=C)
        print(f"   {path.stem:16s} {P.n_state + C.n_state:6d} {ref:10.2f} {auto:9.2f} {ref / auto:6.1f}")


def marginal_per_step(model, engine: str, plant, controller, t1: float = 0.2, t2: float = 1.2,
                      repeat: int = 3) -> tuple[float, float]:
    """What one more step of ``simulate`` costs, set-up excluded [us]: the difference of the CPU times
    (``time.process_time``: the machine is shared) of a ``t2`` and a ``t1`` run over their difference in
    steps, each the best of ``repeat``; and the set-up (what the shorter run costs beyond its steps) [s]."""
    import vdcgraph

    def cpu(T: float) -> tuple[float, int]:
        best, steps = np.inf, 0
        for _ in range(repeat):
            t0 = time.process_time()
            r = vdcgraph.simulate(model, duration=T, engine=engine, plant=plant, controller=controller)
            best, steps = min(best, time.process_time() - t0), r.t.size
        return best, steps

    (a, na), (b, nb) = cpu(t1), cpu(t2)
    per = (b - a) / (nb - na)
    return per * 1e6, a - per * na


def table_links(links: list[int]) -> None:
    from vdcgraph import control
    from vdcgraph import plant as plant_mod
    from vdcgraph.analysis.stability import blas_threads
    from vdcgraph.graph.load import load_robot_text

    print("\n3. time per step against links, one more step of simulate (CPU time, 1.2 s minus 0.2 s runs, best of 3) [us/step]")
    print(f"   {'links':>5s} {'states':>6s} {'build [s]':>9s} {'reference':>10s} {'structured':>10s}"
          f" {'set-up [s]':>10s} {'x real time':>11s}")
    rows = []
    for n in links:
        model = load_robot_text(chain_yaml(n), f"chain{n}.yaml")
        t0 = time.perf_counter()
        with blas_threads(0):
            P, C = plant_mod.build_plant(model), control.build(model)
        build = time.perf_counter() - t0
        ref, _ = marginal_per_step(model, "reference", P, C, repeat=1 if n >= 20 else 3)
        st, setup = marginal_per_step(model, "structured", P, C)
        rows.append((n, ref, st))
        print(f"   {n:5d} {P.n_state + C.n_state:6d} {build:9.2f} {ref:10.1f} {st:10.1f} {setup:10.3f}"
              f" {1e3 / st:11.1f}")
    if len(rows) > 1:
        x = np.log([r[0] for r in rows])
        big = [i for i, r in enumerate(rows) if r[0] >= 10]
        for j, name in ((1, "reference"), (2, "structured")):
            y = np.log([r[j] for r in rows])
            k = np.polyfit(x, y, 1)[0]
            k10 = np.polyfit(x[big], y[big], 1)[0] if len(big) > 1 else float("nan")
            print(f"   fitted exponent, time per step ~ links^k: {name:10s} k = {k:.2f} over all, "
                  f"{k10:.2f} from 10 links on")


STAB = """
import json, resource, sys, time
from vdcgraph.graph.load import load_robot, load_robot_text
from vdcgraph.analysis.stability import stability
from vdcgraph.errors import ConfigError
arg = sys.argv[1]
model = load_robot(arg) if arg.endswith(".yaml") else load_robot_text(sys.argv[2], "chain.yaml")
t0 = time.perf_counter()
try:
    r = stability(model)
    out = {"time": time.perf_counter() - t0, "n": r.n_state, "radius": r.spectral_radius, "verdict": r.verdict}
except ConfigError as exc:
    out = {"time": time.perf_counter() - t0, "refused": str(exc)[:80]}
hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM")]  # peak RSS of this process (exec resets it)
out["rss_mb"] = int(hwm[0].split()[1]) / 1024 if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def table_stability(links: list[int]) -> None:
    print("\n4. stability (one process each: time of stability(), peak RSS of the process)")
    print(f"   {'robot':16s} {'states':>6s} {'time [s]':>9s} {'RSS [MB]':>9s}  radius")
    cases = [(p.stem, [str(p)]) for p in sorted(ROBOTS.glob("*.yaml")) if "large" not in p.stem]
    cases += [(f"chain of {n}", ["chain", chain_yaml(n)]) for n in links]
    for name, args in cases:
        res = subprocess.run([PY, "-c", STAB, *args], capture_output=True, text=True, env=ENV)
        if res.returncode:
            print(f"   {name:16s} failed: {res.stderr.strip().splitlines()[-1][:80]}")
            continue
        d = json.loads(res.stdout)
        if "refused" in d:
            print(f"   {name:16s} {'':>6s} {d['time']:9.2f} {d['rss_mb']:9.0f}  refused: {d['refused']}")
        else:
            print(f"   {name:16s} {d['n']:6d} {d['time']:9.2f} {d['rss_mb']:9.0f}  {d['radius']:.9f} {d['verdict']}")


def main(argv: list[str]) -> None:
    quick = "--quick" in argv
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    with tempfile.TemporaryDirectory() as tmp:
        table_whole_process(Path(tmp), 2 if quick else 5)
    table_robots(2.0 if quick else 10.0)
    table_links([1, 2, 5, 10] if quick else [1, 2, 5, 10, 20, 40])
    table_stability([1, 2, 5, 10] if quick else [1, 2, 5, 10, 20, 40])


if __name__ == "__main__":
    main(sys.argv[1:])
