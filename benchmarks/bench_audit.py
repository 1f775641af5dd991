"""Cost and verdicts of the power-flow audit on every bundled robot (issue 16), side by side in one run.

For each robot, in its own subprocess (so that the peak resident memory is the audit's): a warm-up audit
(imports, caches), then ``simulate`` with the default engine (``engine="auto"``: lifted, structured or the
reference loop, whichever applies; the fastest of three runs) and ``audit`` of the same duration, which runs on
that same engine (CPU time, ``time.process_time``); the peak resident set size of the process after the audit
(``ru_maxrss``: imports and the simulation's own logs included); the engine the audit ran on, its verdict and the
named causes of its warns and fails. ``--reference`` also times the audit on the step-by-step reference loop
(``engine="reference"``, the definition it is tested against; after the memory is read).

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_audit.py [DURATION] [ROBOT ...]

DURATION defaults to each robot's own ``simulation.duration``; ``--phases`` adds the verdict per phase.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def one(name: str, duration: float | None, reference: bool = False) -> dict:
    import resource
    import time

    import vdcgraph
    from vdcgraph.analysis.audit import audit
    from vdcgraph.errors import ConfigError

    model = vdcgraph.load_robot(name)
    T = float(model.simulation.duration if duration is None else duration)
    try:
        audit(model, min(T, 0.05), mesh_study=False)  # warm-up: imports, caches
    except ConfigError as exc:
        return {"robot": name, "T": T, "skipped": str(exc).splitlines()[0][:90]}
    t_sim = []
    for _ in range(3):
        t0 = time.process_time()
        vdcgraph.simulate(model, duration=T)  # the default engine: what `vdcgraph simulate` runs
        t_sim.append(time.process_time() - t0)
    t0 = time.process_time()
    r = audit(model, T, mesh_study=False)
    t_audit = time.process_time() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # [MiB] (Linux: KiB)
    t_ref = None
    if reference and r.meta.get("engine") not in (None, "reference"):
        from vdcgraph.analysis.audit import record

        t0 = time.process_time()
        record(model, T, engine="reference")
        t_ref = time.process_time() - t0
    causes = sorted({f"{c.id}: {c.cause or 'unexplained'}" for c in r.checks if c.verdict != "pass"})
    phases = {k: v for k, v in r.meta.get("phases", {}).items()}
    return {"robot": name, "T": T, "sim": min(t_sim), "audit": t_audit, "ref": t_ref, "rss": rss,
            "engine": r.meta.get("engine", "-"), "verdict": r.verdict, "causes": causes, "phases": phases}


def main() -> None:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if args and args[0] == "one":
        print(json.dumps(one(args[1], float(args[2]) if args[2] != "-" else None, "--reference" in sys.argv)))
        return
    duration = None
    if args and args[0].replace(".", "", 1).isdigit():
        duration = float(args.pop(0))
    names = args or sorted(p.stem for p in (ROOT / "robots").glob("*.yaml"))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    ref = "--reference" in sys.argv
    print(f"{'robot':22s} {'T [s]':>6s} {'sim [s]':>8s} {'audit [s]':>9s} {'ratio':>6s} "
          + (f"{'ref [s]':>8s} " if ref else "") + f"{'peak MiB':>8s} {'engine':10s} verdict  causes")
    for name in names:
        out = subprocess.run([sys.executable, __file__, "one", name, "-" if duration is None else str(duration)]
                             + (["--reference"] if ref else []), capture_output=True, text=True, env=env, cwd=ROOT)
        if out.returncode != 0:
            print(f"{name:22s} error: {out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode}")
            continue
        d = json.loads(out.stdout.strip().splitlines()[-1])
        if "skipped" in d:
            print(f"{name:22s} {d['T']:6.0f}  not audited: {d['skipped']}")
            continue
        print(f"{name:22s} {d['T']:6.0f} {d['sim']:8.2f} {d['audit']:9.2f} {d['audit'] / d['sim']:6.2f} "
              + (f"{d['ref'] if d['ref'] is not None else float('nan'):8.2f} " if ref else "")
              + f"{d['rss']:8.0f} {d['engine']:10s} {d['verdict']:7s}  {'; '.join(d['causes']) or '-'}")
        if "--phases" in sys.argv:
            for ph, v in d["phases"].items():
                print(f"{'':22s}   phase {ph}: {v}")


if __name__ == "__main__":
    main()
