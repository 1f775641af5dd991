"""Speed-up of a sweep on Dask: 200 stability points of robots/system1_robust.yaml, serially and on workers.

    python benchmarks/bench_sweep.py [--points 200] [--workers 2] [--repeat 3]

* **serial**: a plain loop in this process, ``stability(apply_overrides(model, point))`` for every point
  (the computation alone, nothing of the sweep machinery);
* **sweep**: ``vdcgraph.sweep(spec, client=...)`` on a ``LocalCluster`` of ``--workers`` single-threaded
  processes, started and warmed up beforehand (its start-up time is printed apart).

Both use one BLAS thread (set below before numpy loads; Dask's nanny does the same in its workers): on a
shared machine a multi-threaded BLAS only fights the other processes for the cores.

Printed: the best of ``--repeat`` times of each, the speed-up (goal >= 1.7 on 2 cores) and the per-point
overhead beyond the computation, ``(workers * T_sweep - T_serial) / points`` (goal <= 10 ms), with the
worker-side share of it, and the same in CPU time (driver, scheduler and workers against the serial loop),
which the other processes of a shared machine do not inflate. Exit status 0 when both goals are met.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    import vdcgraph
    from vdcgraph.sweeps import apply_overrides, load_sweep_text

    spec = load_sweep_text({
        "schema_version": 1, "name": "bench", "robot": str(ROOT / "robots" / "system1_robust.yaml"),
        "grid": {"link.EI": {"logspace": [100.0, 1.0e4, args.points]}},
    }, "bench")
    points = spec.points()
    model = vdcgraph.load_robot(ROOT / "robots" / "system1_robust.yaml")
    vdcgraph.stability(model)  # warm: imports, first-call costs

    serial, serial_cpu = [], []
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        radii = [vdcgraph.stability(apply_overrides(model, p.params)).spectral_radius for p in points]
        serial.append(time.perf_counter() - t0)
        serial_cpu.append(time.process_time() - c0)
    t_serial, c_serial = min(serial), min(serial_cpu)

    from vdcgraph.sweeps.engine import local_client

    t0 = time.perf_counter()
    client, cluster = local_client(args.workers)  # the cluster `vdcgraph sweep` starts
    t_start = time.perf_counter() - t0
    try:
        warm = load_sweep_text({**{k: v for k, v in [("schema_version", 1), ("name", "warm")]},
                                "robot": spec.robots[0].path,
                                "grid": {"link.EI": {"values": [300.0 + i for i in range(4 * args.workers)]}}},
                               "warm")
        vdcgraph.sweep(warm, client=client)  # every worker imports and compiles the robot once
        runs = []
        for _ in range(args.repeat):
            w0 = client.run(time.process_time)
            t0, c0 = time.perf_counter(), time.process_time()
            table = vdcgraph.sweep(spec, client=client)
            t, c = time.perf_counter() - t0, time.process_time() - c0
            w1 = client.run(time.process_time)
            runs.append((t, table, c + sum(w1[k] - w0[k] for k in w0)))
    finally:
        client.close()
        cluster.close()
    t_sweep, table, _ = min(runs, key=lambda r: r[0])
    c_sweep = min(r[2] for r in runs)  # CPU of the driver (client and scheduler) and of every worker
    assert table.column("spectral_radius").to_pylist() == radii or all(
        abs(a - b) <= 1e-12 * abs(b) for a, b in zip(table.column("spectral_radius").to_pylist(), radii))
    n = len(points)
    in_worker = sum(table.column("wall_time").to_pylist())
    speedup = t_serial / t_sweep
    overhead = (args.workers * t_sweep - t_serial) / n
    worker_side = (in_worker - t_serial) / n
    print(f"{n} stability points of system1_robust ({table.column('verdict').to_pylist().count('stable')} stable), "
          f"best of {args.repeat}; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(f"  serial loop          {t_serial:7.2f} s   {1e3 * t_serial / n:6.1f} ms a point")
    print(f"  sweep, {args.workers} workers     {t_sweep:7.2f} s   (cluster start-up {t_start:.1f} s, not counted)")
    print(f"  speed-up             {speedup:7.2f} x   (goal >= 1.7 on 2 cores)")
    print(f"  overhead a point     {1e3 * overhead:7.2f} ms  (goal <= 10 ms; of which {1e3 * worker_side:.2f} ms "
          "inside the worker's point: the robot's overrides and row)")
    print(f"  CPU time             serial {c_serial:.2f} s, sweep {c_sweep:.2f} s (driver + workers): "
          f"{1e3 * (c_sweep - c_serial) / n:.2f} ms of CPU a point beyond the computation (what the load "
          "of other processes does not change)")
    print(f"  CPU-bound speed-up   {args.workers * c_serial / c_sweep:7.2f} x   (workers * serial CPU / sweep CPU: "
          "the speed-up with the cores to ourselves)")
    share = c_sweep / (args.workers * t_sweep)
    print(f"  core share           {share:7.0%}     of each of the {args.workers} cores our processes got during the "
          f"sweep (the serial loop got {c_serial / t_serial:.0%} of one): below 100 %, other processes had the rest")
    print("  all repeats: serial " + ", ".join(f"{t:.2f}" for t in serial) + " s; sweep "
          + ", ".join(f"{r[0]:.2f}" for r in runs) + " s")
    return 0 if speedup >= 1.7 and overhead <= 0.010 else 1


if __name__ == "__main__":
    sys.exit(main())
