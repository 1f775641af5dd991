"""Cost of Rerun logging: a 60 s run of paper_system1 with and without an .rrd recording; real-time pacing.

    python benchmarks/bench_rerun.py [--robot paper_system1] [--duration 60] [--repeat 3] [--rate 60]
                                     [--realtime-duration 3]

Four measurements, each variant run ``--repeat`` times (the best counts):

* **live streaming** (issue 12's criterion): a fresh interpreter runs ``simulate`` with the run streamed
  into an ``.rrd`` file while it is computed (``simulate(..., rerun=LiveLogger(stream))``, what
  ``vdcgraph simulate --rerun PATH.rrd`` does), against the same without Rerun, side by side. Target
  <= 1.3x.
* **real-time pacing**: ``simulate(..., realtime=1)`` on a ``--realtime-duration`` run; the loop's wall
  time (``summary["wall_time"]``) against the simulated time. Target within 10 %.

* **end to end** (the issue's criterion): a fresh interpreter does what ``vdcgraph simulate ROBOT`` does
  (import vdcgraph, load, simulate) versus the same with ``--rerun PATH.rrd`` (snapshots for the shapes,
  ``import rerun``, ``log_run``, file closed). The ratio must be <= 1.5.
* **in process**, for the breakdown: ``simulate`` alone, ``simulate`` with snapshots, the ``import rerun``
  cost (first import, measured in a fresh interpreter) and ``log_run`` until the file is closed.

Also prints the recording size. Exit status 0 when the end-to-end ratio is <= 1.5.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(mode: str, robot: str, duration: float, rate: float, path: str) -> None:
    """One end-to-end run in this (fresh) interpreter, as the command line would do it."""
    import vdcgraph
    from vdcgraph.viz import rerun_log

    model = vdcgraph.load_robot(robot)
    if mode == "live":
        from vdcgraph.viz.rerun_live import LiveLogger

        stream, finish = rerun_log.open_stream(save=path, name=model.name)
        vdcgraph.simulate(model, duration=duration, rerun=LiveLogger(stream, rate_hz=rate))
        finish()
        return
    every = rerun_log.snapshot_every(model.simulation.dt, rate) if mode == "rerun" else None
    result = vdcgraph.simulate(model, duration=duration, snapshot_every=every)
    if mode == "rerun":
        stream, finish = rerun_log.open_stream(save=path, name=model.name)
        rerun_log.log_run(result, stream, rate_hz=rate)
        finish()


def _end_to_end(mode: str, args: argparse.Namespace, path: str) -> float:
    cmd = [sys.executable, __file__, "--child", mode, "--robot", args.robot, "--duration", str(args.duration),
           "--rate", str(args.rate), "--out", path]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    return time.perf_counter() - t0


def _import_cost() -> float:
    code = ("import vdcgraph, numpy, scipy.linalg, networkx, time; vdcgraph.simulate; "
            "t = time.perf_counter(); import rerun, rerun.blueprint; print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=ROOT)
    return float(out.stdout.strip())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default=str(ROOT / "robots" / "paper_system1.yaml"))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rate", type=float, default=60.0, help="shapes per simulated second")
    ap.add_argument("--realtime-duration", type=float, default=3.0, help="simulated time of the paced run [s]")
    ap.add_argument("--child", choices=["plain", "rerun", "live"], help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(args.child, args.robot, args.duration, args.rate, args.out)
        return 0

    import vdcgraph
    from vdcgraph.viz import rerun_log

    model = vdcgraph.load_robot(args.robot)
    every = rerun_log.snapshot_every(model.simulation.dt, args.rate)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "run.rrd")
        e2e_plain = [_end_to_end("plain", args, path) for _ in range(args.repeat)]
        e2e_rerun = [_end_to_end("rerun", args, path) for _ in range(args.repeat)]
        size = os.path.getsize(path)
        # Side by side: plain and live alternate, so that a change of the machine's load hits both.
        e2e_plain2, e2e_live = [], []
        for _ in range(args.repeat):
            e2e_plain2.append(_end_to_end("plain", args, path))
            e2e_live.append(_end_to_end("live", args, path))
        size_live = os.path.getsize(path)
        paced = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = vdcgraph.simulate(model, duration=args.realtime_duration, realtime=1.0)
            paced.append((r.summary["wall_time"], time.perf_counter() - t0))
        imp = min(_import_cost() for _ in range(args.repeat))

        vdcgraph.simulate(model, duration=0.1)
        import rerun  # noqa: F401  (in process: the import is measured separately above)

        plain, snap, log = [], [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            vdcgraph.simulate(model, duration=args.duration)
            plain.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            result = vdcgraph.simulate(model, duration=args.duration, snapshot_every=every)
            t1 = time.perf_counter()
            stream, finish = rerun_log.open_stream(save=path, name=model.name)
            rerun_log.log_run(result, stream, rate_hz=args.rate)
            finish()
            t2 = time.perf_counter()
            snap.append(t1 - t0)
            log.append(t2 - t1)

    def runs(v: list[float]) -> str:
        return ", ".join(f"{t:.3f}" for t in v)

    ratio = min(e2e_rerun) / min(e2e_plain)
    print(f"robot {model.name}, {args.duration:g} s simulated at dt {model.simulation.dt:g} s "
          f"({round(args.duration / model.simulation.dt) + 1} steps), shapes every {every} steps "
          f"(~{args.rate:g} Hz)")
    print("end to end (fresh interpreter: import, load, simulate [, log to .rrd])")
    print(f"  without Rerun    {min(e2e_plain):.3f} s   (runs {runs(e2e_plain)})")
    print(f"  with --rerun     {min(e2e_rerun):.3f} s   (runs {runs(e2e_rerun)})")
    print(f"  ratio            {ratio:.2f}x   (target <= 1.5x)")
    print("in process")
    print(f"  simulate                      {min(plain):.3f} s   (runs {runs(plain)})")
    print(f"  simulate with snapshots       {min(snap):.3f} s   (runs {runs(snap)})")
    print(f"  import rerun (first time)     {imp:.3f} s")
    print(f"  log_run + close the file      {min(log):.3f} s   (runs {runs(log)})")
    print(f"  ratio (import included)       {(min(snap) + imp + min(log)) / min(plain):.2f}x")
    print(f"recording size  {size / 1e6:.1f} MB")
    live_ratio = min(e2e_live) / min(e2e_plain2)
    print("live streaming (fresh interpreter: import, load, simulate streaming into an .rrd as it goes)")
    print(f"  without Rerun    {min(e2e_plain2):.3f} s   (runs {runs(e2e_plain2)})")
    print(f"  streamed live    {min(e2e_live):.3f} s   (runs {runs(e2e_live)})")
    print(f"  ratio            {live_ratio:.2f}x   (target <= 1.3x)")
    print(f"  recording size   {size_live / 1e6:.1f} MB")
    loop = [w for w, _ in paced]
    err = max(abs(w - args.realtime_duration) for w in loop) / args.realtime_duration
    print(f"real-time pacing ({args.realtime_duration:g} s simulated, realtime=1)")
    print(f"  loop wall time   {runs(loop)} s   (worst {100 * err:.1f} % off; target within 10 %)")
    print(f"  with plant build {runs([w for _, w in paced])} s")
    ok = ratio <= 1.5 and live_ratio <= 1.3 and err <= 0.10
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
