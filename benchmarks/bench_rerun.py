"""Cost of Rerun logging: a 60 s run of paper_system1 with and without streaming it live; real-time pacing.

    python benchmarks/bench_rerun.py [--robot paper_system1] [--duration 60] [--repeat 5] [--rate 60]
                                     [--realtime-duration 3] [--no-after-run]

Set ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1``. Every comparison runs its two variants alternately
(plain, live, plain, live, ...) so that a change of the machine's load hits both; the best of
``--repeat`` runs counts. Times are wall [s] and CPU [s] (``process_time`` / the children's rusage: every
thread, Rerun's encoder threads included). On a shared machine the CPU ratio is the steadier one.

* **whole process** (issue 12's criterion, target <= 1.3x): a fresh interpreter does what
  ``vdcgraph simulate ROBOT`` does (import vdcgraph, load, simulate) against the same streaming the run
  into an ``.rrd`` file while it is computed (``import rerun``, ``simulate(..., rerun=LiveLogger(stream))``
  as ``--rerun PATH.rrd`` does, the file closed). Each child reports its phases.
* **in process**: the same two runs in one interpreter with rerun already imported and everything warm,
  plus the logger's own breakdown (:attr:`LiveLogger.cost`): the flows' set-up, keeping the samples,
  drawing and logging the blocks, the flows, closing the file; "engine" is what is left of the live run
  over the plain one (the fast engine's chunks of the shape period, rebuilding the wanted samples). For
  scale, what handing the same data to Rerun costs at once after the run: the scalars alone, and the
  whole recording (``log_run``).
* **first imports** in a fresh interpreter with numpy, scipy.linalg and vdcgraph loaded: ``rerun`` and
  ``scipy.interpolate`` (the audit's projector of the marching field, made when the flows are set up).
* **real-time pacing**: ``simulate(..., realtime=1)`` on a ``--realtime-duration`` run; the loop's wall
  time (``summary["wall_time"]``) against the simulated time. Target within 10 %.
* **after the run** (``--rerun`` before issue 12): ``simulate`` with snapshots, then ``log_run``; whole
  processes.

Exit status 0 when the whole-process live ratio (wall) is <= 1.3 and the pacing is within 10 %.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(mode: str, robot: str, duration: float, rate: float, path: str) -> None:
    """One whole run in this (fresh) interpreter, as the command line would do it; prints its phases."""
    t0 = time.perf_counter()
    import vdcgraph
    from vdcgraph.viz import rerun_log

    model = vdcgraph.load_robot(robot)
    ph = {"import+load": time.perf_counter() - t0}
    cost: dict[str, float] = {}
    if mode == "live":
        t1 = time.perf_counter()
        import rerun  # noqa: F401  (what open_stream imports: timed apart)

        from vdcgraph.viz.rerun_live import LiveLogger

        t2 = time.perf_counter()
        stream, finish = rerun_log.open_stream(save=path, name=model.name)
        logger = LiveLogger(stream, rate_hz=rate)
        t3 = time.perf_counter()
        vdcgraph.simulate(model, duration=duration, rerun=logger)
        t4 = time.perf_counter()
        finish()
        ph.update({"import rerun": t2 - t1, "open stream": t3 - t2, "simulate": t4 - t3,
                   "close file": time.perf_counter() - t4})
        cost = logger.cost
    elif mode == "rerun":
        every = rerun_log.snapshot_every(model.simulation.dt, rate)
        t1 = time.perf_counter()
        result = vdcgraph.simulate(model, duration=duration, snapshot_every=every)
        t2 = time.perf_counter()
        stream, finish = rerun_log.open_stream(save=path, name=model.name)
        rerun_log.log_run(result, stream, rate_hz=rate)
        finish()
        ph.update({"simulate": t2 - t1, "import rerun + log_run": time.perf_counter() - t2})
    else:
        t1 = time.perf_counter()
        vdcgraph.simulate(model, duration=duration)
        ph["simulate"] = time.perf_counter() - t1
    print(json.dumps({"phases": ph, "cost": cost}))


def _whole(mode: str, args: argparse.Namespace, path: str) -> tuple[float, float, dict]:
    """(wall, CPU, child's report) of one fresh interpreter."""
    cmd = [sys.executable, __file__, "--child", mode, "--robot", args.robot, "--duration", str(args.duration),
           "--rate", str(args.rate), "--out", path]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, json.loads(out.stdout.strip().splitlines()[-1])


def _first_import(module: str) -> float:
    code = ("import vdcgraph, numpy, scipy.linalg, networkx, time; vdcgraph.simulate; "
            f"t = time.process_time(); import {module}; print(time.process_time() - t)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
    return float(out.stdout.strip())


def _best(runs: list[tuple]) -> tuple:
    """The run of least CPU time."""
    return min(runs, key=lambda r: r[1])


def _fmt(runs: list[tuple], i: int) -> str:
    return ", ".join(f"{r[i]:.3f}" for r in runs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default=str(ROOT / "robots" / "paper_system1.yaml"))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rate", type=float, default=60.0, help="shapes per simulated second")
    ap.add_argument("--realtime-duration", type=float, default=3.0, help="simulated time of the paced run [s]")
    ap.add_argument("--no-after-run", action="store_true", help="skip the after-the-run logger's runs")
    ap.add_argument("--child", choices=["plain", "rerun", "live"], help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(args.child, args.robot, args.duration, args.rate, args.out)
        return 0

    import numpy as np

    import vdcgraph
    from vdcgraph.viz import rerun_log

    model = vdcgraph.load_robot(args.robot)
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "run.rrd")
        # Whole processes, side by side.
        w_plain, w_live = [], []
        for _ in range(args.repeat):
            w_plain.append(_whole("plain", args, path))
            w_live.append(_whole("live", args, path))
        size_live = os.path.getsize(path)
        w_after = []
        if not args.no_after_run:
            w_after = [_whole("rerun", args, path) for _ in range(max(1, args.repeat // 2))]
        # In process, side by side (rerun imported, everything warm).
        import rerun

        from vdcgraph.viz.rerun_live import LiveLogger

        def plain() -> tuple[float, float, dict]:
            c, t = time.process_time(), time.perf_counter()
            vdcgraph.simulate(model, duration=args.duration)
            return time.perf_counter() - t, time.process_time() - c, {}

        def live(flows: bool | None = None) -> tuple[float, float, dict]:
            c, t = time.process_time(), time.perf_counter()
            stream, finish = rerun_log.open_stream(save=path, name=model.name)
            logger = LiveLogger(stream, rate_hz=args.rate, flows=flows)
            t1 = time.perf_counter()
            vdcgraph.simulate(model, duration=args.duration, rerun=logger)
            t2 = time.perf_counter()
            finish()
            t3 = time.perf_counter()
            return t3 - t, time.process_time() - c, {**logger.cost, "open": t1 - t, "simulate": t2 - t1,
                                                     "close file": t3 - t2, "blocks_n": logger.blocks,
                                                     "frames_n": logger.frames}

        live(), plain(), live(False)  # warm: the flows' first set-up imports scipy.interpolate
        i_plain, i_live, i_noflow = [], [], []
        for _ in range(args.repeat):
            i_plain.append(plain())
            i_live.append(live())
            i_noflow.append(live(False))
        # What handing the same data to Rerun costs at once, after the run: every scalar alone (one
        # send_columns per series), and the whole recording (log_run of a run with snapshots).
        every = rerun_log.snapshot_every(model.simulation.dt, args.rate)
        done = vdcgraph.simulate(model, duration=args.duration, snapshot_every=every)
        floor_series, floor_all = [], []
        for _ in range(min(3, args.repeat)):
            for out, fn in ((floor_series, lambda st: rerun_log._log_series(rerun, np, st, done)),
                            (floor_all, lambda st: rerun_log.log_run(done, st, rate_hz=args.rate))):
                c, t = time.process_time(), time.perf_counter()
                stream, finish = rerun_log.open_stream(save=path, name=model.name)
                fn(stream)
                finish()
                out.append((time.perf_counter() - t, time.process_time() - c))
        paced = []
        for _ in range(min(3, args.repeat)):
            t0 = time.perf_counter()
            r = vdcgraph.simulate(model, duration=args.realtime_duration, realtime=1.0)
            paced.append((r.summary["wall_time"], time.perf_counter() - t0))
    imp_rerun = min(_first_import("rerun, rerun.blueprint") for _ in range(3))
    imp_interp = min(_first_import("scipy.interpolate") for _ in range(3))
    load1 = os.getloadavg()[0]

    print(f"robot {model.name}, {args.duration:g} s simulated at dt {model.simulation.dt:g} s "
          f"({round(args.duration / model.simulation.dt) + 1} steps), shapes every {every} steps "
          f"(~{args.rate:g} Hz); load average {load0:.1f} -> {load1:.1f} on {os.cpu_count()} cores; "
          f"best of {args.repeat} (least CPU)")
    bp, bl = _best(w_plain), _best(w_live)
    ratio_wall = min(r[0] for r in w_live) / min(r[0] for r in w_plain)
    ratio_cpu = bl[1] / bp[1]
    print("whole process (fresh interpreter: import, load, simulate [streamed live into an .rrd])  [wall / CPU s]")
    print(f"  without Rerun    {min(r[0] for r in w_plain):.3f} / {bp[1]:.3f}   (wall runs {_fmt(w_plain, 0)})")
    print(f"  streamed live    {min(r[0] for r in w_live):.3f} / {bl[1]:.3f}   (wall runs {_fmt(w_live, 0)})")
    print(f"  ratio            {ratio_wall:.2f}x wall, {ratio_cpu:.2f}x CPU   (target <= 1.3x)")
    print("  phases of the best live child [wall s]: "
          + ", ".join(f"{k} {v:.3f}" for k, v in bl[2]["phases"].items()))
    print("  phases of the best plain child [wall s]: "
          + ", ".join(f"{k} {v:.3f}" for k, v in bp[2]["phases"].items()))
    print(f"  recording size   {size_live / 1e6:.1f} MB")
    print(f"first import (fresh interpreter, CPU s): rerun {imp_rerun:.3f}, scipy.interpolate {imp_interp:.3f}")
    ip, il, inf = _best(i_plain), _best(i_live), _best(i_noflow)
    print("in process (rerun imported, warm)  [wall / CPU s]")
    print(f"  simulate                 {min(r[0] for r in i_plain):.3f} / {ip[1]:.3f}")
    print(f"  streamed live            {min(r[0] for r in i_live):.3f} / {il[1]:.3f}   "
          f"ratio {min(r[0] for r in i_live) / min(r[0] for r in i_plain):.2f}x wall, {il[1] / ip[1]:.2f}x CPU")
    print(f"  streamed live, no flows  {min(r[0] for r in i_noflow):.3f} / {inf[1]:.3f}   "
          f"ratio {min(r[0] for r in i_noflow) / min(r[0] for r in i_plain):.2f}x wall, {inf[1] / ip[1]:.2f}x CPU")
    c = il[2]
    engine = c["simulate"] - c["start"] - c["take"] - c["blocks"] - c["finish"] - ip[0]
    print(f"  breakdown of the best live run [wall s, run's thread]: open stream {c['open']:.3f}, flows set-up "
          f"{c['start']:.3f}, engine over plain {engine:.3f}, keeping samples {c['take']:.3f}, "
          f"blocks {c['blocks'] - c['flows']:.3f} ({c['blocks_n']} blocks, {c['frames_n']} frames: "
          f"{1e6 * (c['blocks'] - c['flows']) / max(c['frames_n'], 1):.0f} us per frame with its 1 kHz scalars), "
          f"flows {c['flows']:.3f}, notes {c['finish']:.3f}, close file {c['close file']:.3f}")
    fs, fa = _best(floor_series), _best(floor_all)
    print(f"  the same data at once, after the run: its scalars alone {min(r[0] for r in floor_series):.3f} / "
          f"{fs[1]:.3f}, the whole recording (log_run) {min(r[0] for r in floor_all):.3f} / {fa[1]:.3f}  "
          "(file closed)")
    if w_after:
        ba = _best(w_after)
        print("after the run (whole process: simulate with snapshots, then log_run)  [wall / CPU s]")
        print(f"  with --rerun (before issue 12)  {min(r[0] for r in w_after):.3f} / {ba[1]:.3f}   ratio "
              f"{min(r[0] for r in w_after) / min(r[0] for r in w_plain):.2f}x wall, {ba[1] / bp[1]:.2f}x CPU")
    loop = [w for w, _ in paced]
    err = max(abs(w - args.realtime_duration) for w in loop) / args.realtime_duration
    print(f"real-time pacing ({args.realtime_duration:g} s simulated, realtime=1)")
    print(f"  loop wall time   {', '.join(f'{w:.3f}' for w in loop)} s   (worst {100 * err:.1f} % off; "
          "target within 10 %)")
    print(f"  with plant build {', '.join(f'{w:.3f}' for _, w in paced)} s")
    return 0 if ratio_wall <= 1.3 and err <= 0.10 else 1


if __name__ == "__main__":
    sys.exit(main())
