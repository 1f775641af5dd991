"""Cost and accuracy of the large-motion plant (run on demand, not in the tests).

    python benchmarks/bench_large_motion.py            # cost per control step, 60 s of a two-link arm
    python benchmarks/bench_large_motion.py --accuracy # errors against the Exudyn reference: modes and
                                                       # substeps, hold, centrifugal stiffening on/off
    python benchmarks/bench_large_motion.py --energy   # undamped two-link energy drift, both integrators

Cost: one link (robots/pivot_large_openloop.yaml) and two links (two 0.75 m System I links, shoulder pin and
elbow, both driven by cosine torques: with no restoring force the arm swings and turns over, a large motion),
20 elements and 8 modes per link; the time of one ``plant.step`` plus one ``plant.measure`` is the min /
median wall time and the min CPU time over repeats of 300 moving steps (on a shared machine the CPU time is
what an unloaded core takes), for the compiled kernels (numba) and the numpy reference, ``modal_hold`` at
4 substeps (the default) and 1, ``midpoint`` at 4. Goal: 60 s of the two-link arm in under 20 s on one
core. BLAS is held to one thread (the matrices are small; threads only add overhead).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # before numpy loads its BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time
from pathlib import Path

import numpy as np

import vdcgraph
from vdcgraph.plant import build_plant

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "exudyn_large_pivot_rotation.csv"

TWO_LINK = """
schema_version: 1
name: two_link_large_bench
subsystems:
  shoulder: {type: base, actuation: pivot, k_mB: 0}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75}
  elbow: {type: revolute_joint, k_q: 0, lambda_q: 0}
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75}
  tip: {type: end_effector, lambda_f: 0, lambda_m: 0}
connections:
  - [shoulder.T, link1.B]
  - [link1.T, elbow.B]
  - [elbow.T, link2.B]
  - [link2.T, tip.B]
controller:
  type: open_loop
  moment: {type: sine, amplitude: 0.5, frequency: 0.25, phase: 1.5707963}  # no restoring force: it turns over
  torques:
    elbow: {type: sine, amplitude: 0.05, frequency: 0.4, phase: 1.5707963}
plant: {model: large_motion, elements: 20, zeta: 0.002}
simulation: {dt: 1e-3, duration: 60.0}
"""


def two_link_model(tmp: Path):
    path = tmp / "two_link_large_bench.yaml"
    path.write_text(TWO_LINK)
    return vdcgraph.load_robot(path)


def step_cost(model, repeats: int = 7, steps: int = 300, compiled: bool = True) -> tuple[float, float, float]:
    """(min, median) wall time and min CPU time of one step + measure [s], in motion (after 1 s of the
    open-loop input). On a shared machine the CPU time (``time.process_time``) is what an unloaded core
    would take; the wall time includes waiting for the CPU."""
    from vdcgraph.plant.large_motion import build_large_motion_plant

    plant = build_large_motion_plant(model, compiled=compiled)
    x = plant.initial_state()
    u = np.zeros(len(plant.input_names))
    u[0] = 0.3
    for _ in range(1000):
        plant.step(x, u)
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            plant.measure(x)
            plant.step(x, u)
        times.append((time.perf_counter() - t0) / steps)
        cpu.append((time.process_time() - c0) / steps)
    return float(np.min(times)), float(np.median(times)), float(np.min(cpu))


def cost(tmp: Path) -> None:
    one = vdcgraph.load_robot(ROOT / "robots" / "pivot_large_openloop.yaml")
    two = two_link_model(tmp)
    print("cost per control step (step + measure), 20 elements and 8 modes per link:")
    runs = (("modal_hold", 4), ("modal_hold", 1), ("midpoint", 4))
    for integrator, substeps in runs:
        for compiled in (True, False):
            for label, model in (("one link", one), ("two links", two)):
                over = {"substeps": substeps, "integrator": integrator}
                lo, med, cpu = step_cost(model.with_overrides(plant=over), compiled=compiled)
                kind = "numba" if compiled else "numpy"
                print(f"  {integrator:10s} {substeps} substeps {kind} {label:10s} wall min {lo * 1e6:7.1f} us, "
                      f"median {med * 1e6:7.1f} us;  CPU min {cpu * 1e6:7.1f} us")
    for integrator, substeps in runs:
        t0, c0 = time.perf_counter(), time.process_time()
        r = vdcgraph.simulate(two.with_overrides(plant={"substeps": substeps, "integrator": integrator}))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(f"60 s of the two-link arm, {integrator} at {substeps} substeps: {wall:.1f} s wall, {cpu:.1f} s CPU "
              "(goal < 20 s); "
              f"tip travelled up to {r.summary['max_tip_travel']:.3f} m, shoulder range "
              f"{np.ptp(r['shoulder.phi']):.2f} rad, elbow range {np.ptp(r['elbow.q']):.2f} rad, peak elbow rate "
              f"{np.abs(r['elbow.qd']).max():.2f} rad/s")
    print(f"(load average while measuring: {', '.join(f'{v:.1f}' for v in os.getloadavg())})")


def _errors(over: dict, midpoint: bool) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    data = np.loadtxt(REFERENCE, delimiter=",", skiprows=1)
    ref = dict(zip(("t", "tau", "theta0", "xl", "yl", "thetal", "wl"), data.T))
    model = vdcgraph.load_robot(ROOT / "robots" / "pivot_large_openloop.yaml")
    plant = build_plant(model.with_overrides(plant=over) if over else model)
    t = ref["t"] + (0.5 * plant.dt if midpoint else 0.0)
    u = np.where(t <= 2.0, 2.637034926 * np.sin(np.pi * t), 0.0)
    x = plant.initial_state()
    Y = np.zeros((t.size, len(plant.sensor_names)))
    for k in range(t.size):
        Y[k] = plant.measure(x)
        plant.step(x, u[k : k + 1])
    names = {"theta0": "pin.phi", "xl": "tip.x", "yl": "tip.y", "thetal": "tip.angle", "wl": "yl"}
    return {c: float(np.abs(Y[:, plant.sensor_names.index(s)] - ref[c]).max() / np.abs(ref[c]).max())
            for c, s in names.items()}, {s: Y[:, plant.sensor_names.index(s)] for s in names.values()}


def accuracy() -> None:
    cols = ("theta0", "xl", "yl", "thetal", "wl")
    print("error against Exudyn / max|signal| (pivot quarter turn, 3 s):")
    print(f"  {'modes':>5s} {'substeps':>8s} {'torque':>9s} " + " ".join(f"{c:>9s}" for c in cols))
    for modes, sub, mid in ((8, 4, False), (8, 4, True), (8, 1, False), (8, 1, True), (8, 2, True),
                            (8, 16, True), (2, 4, True), (4, 4, True), (12, 4, True), (16, 4, True)):
        err, _ = _errors({"link_modes": modes, "substeps": sub}, mid)
        hold = "midpoint" if mid else "zoh"
        print(f"  {modes:5d} {sub:8d} {hold:>9s} " + " ".join(f"{err[c]:9.2e}" for c in cols))
    _, on = _errors({}, True)
    _, off = _errors({"centrifugal_stiffening": False}, True)
    print("centrifugal stiffening, with minus without, max|difference| / max|signal|:")
    for s in on:
        print(f"  {s:10s} {np.abs(on[s] - off[s]).max() / np.abs(on[s]).max():.2e}")


def release_drift(model, integrator: str, substeps: int, modes: int | str = 8, hold: float = 1.0,
                  after: float = 3.0) -> tuple[float, float, float]:
    """Undamped two-link arm driven by constant torques (0.3 N m at the shoulder, -0.08 N m at the elbow, as
    in the rigid-limit test) for ``hold`` seconds, then released: the largest |E(t) / E(release) - 1| over
    the first second and over ``after`` seconds, and the elbow rate at release [rad/s] (the undamped fast
    modes ring in it)."""
    from vdcgraph.plant.large_motion import build_large_motion_plant

    plant = build_large_motion_plant(model.with_overrides(
        plant={"zeta": 0.0, "integrator": integrator, "substeps": substeps, "link_modes": modes}))
    n, dt = plant.n_coordinates, plant.dt
    x = plant.initial_state()
    u = np.zeros(len(plant.input_names))
    u[0], u[1] = 0.3, -0.08
    for _ in range(round(hold / dt)):
        plant.step(x, u)
    e0, rate = plant.energy(x), float(x[n + plant.index("elbow.q")])
    u[:] = 0.0
    one = worst = 0.0
    for k in range(round(after / dt)):
        plant.step(x, u)
        worst = max(worst, abs(plant.energy(x) / e0 - 1.0))
        if k == round(1.0 / dt) - 1:
            one = worst
    return one, worst, rate


def energy(tmp: Path) -> None:
    two = two_link_model(tmp)
    print("two links on a pin, undamped, released after 1 s of torques: max |E / E_release - 1|")
    for integrator, substeps, modes in (("modal_hold", 4, 8), ("modal_hold", 1, 8), ("modal_hold", 16, 8),
                                        ("modal_hold", 4, 1), ("midpoint", 4, 8), ("midpoint", 1, 8),
                                        ("midpoint", 16, 8)):
        c0 = time.process_time()
        one, worst, rate = release_drift(two, integrator, substeps, modes)
        print(f"  {integrator:10s} {substeps:2d} substeps {modes} modes: {one:.2e} in 1 s, {worst:.2e} in 3 s "
              f"(elbow rate at release {rate:.2f} rad/s; {time.process_time() - c0:.1f} s CPU)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--accuracy", action="store_true", help="reference errors and the centrifugal effect")
    p.add_argument("--energy", action="store_true", help="undamped two-link energy drift of both integrators")
    args = p.parse_args()
    if args.accuracy:
        accuracy()
        return
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        if args.energy:
            energy(Path(tmp))
            return
        cost(Path(tmp))


if __name__ == "__main__":
    main()
