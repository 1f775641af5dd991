"""Robots made of values at the edges of the documented limits, run through ``simulate`` and ``stability``.

Every value a robot file accepts must end in a result, a divergence (exit 3), an unstable verdict (exit 1)
or a one-line refusal (exit 2): never a traceback, a numpy warning, a hang or a blow-up. Each robot is
drawn from a seeded generator and run as a :class:`corpus.Case` (same subprocess, memory limit and checks
as the corpus). ``python tests/hostile/fuzz.py --seed 1 --count 40`` prints one line per bad run and the
counts; a bad run's robot is printed so that it can become a corpus case.
"""

from __future__ import annotations

import argparse
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import corpus

# Each key: values at both ends of its bound and one ordinary value.
LINK = {"rho": ["1e-6", "1e12", "0.95"], "EI": ["1e-6", "1e12", "500"], "length": ["1e-3", "1e4", "1.5"],
        "sections": ["2", "1000", "100"]}
GAINS = ["k_fB: 1.0, k_mB: 2.45", "k_fB: 1e12, k_mB: 0", "k_fB: 0, k_mB: 1e12"]
TIP = ["lambda_f: 0.1, lambda_m: 0.1", "lambda_f: 1e12, lambda_m: 1e12", "lambda_f: 0, lambda_m: 0"]
SECTIONS = [
    ["controller: {type: vdc, propagation: marching}", "controller: {type: vdc, series_order: 10}",
     "controller: {type: vdc, base_damper: {type: filtered, order: 32, cutoff: 499}, tip_lowpass: {order: 32}}",
     ""],
    ["plant: {elements: 1, zeta: 10}", "plant: {elements: 500, flexible_modes: 3}",
     "plant: {EI_scale: 1e-6, rho_scale: 1e6}", "plant: {EI_scale: 1e6, rho_scale: 1e-6, zeta: 0}", ""],
    ["simulation: {dt: 1e-9, duration: 1e-7}", "simulation: {dt: 1, duration: 3}",
     "simulation: {dt: 1e-3, duration: 0.05}"],
    ["task: {trajectory: {type: sine, amplitude: 1e12, frequency: 1e12, ramp: 0}}",
     "task: {trajectory: {type: rest_to_rest, distance: -1e12, duration: 1e-12}}",
     "sensors: {noise: {yl: 1e12}, quantization: 1e-300}", ""],
]


def robot(rng: random.Random) -> str:
    """One robot text drawn from the edges above."""
    kw = {k: rng.choice(v) for k, v in LINK.items()}
    rest = "\n".join(x for x in (rng.choice(options) for options in SECTIONS) if x)
    text = corpus.minimal(rest=rest, **kw)
    return (text.replace("k_fB: 1.0, k_mB: 2.45", rng.choice(GAINS))
            .replace("lambda_f: 0.1, lambda_m: 0.1", rng.choice(TIP)))


def cases(seed: int, count: int) -> list[corpus.Case]:
    rng = random.Random(seed)
    out = []
    for i in range(count):
        text = robot(rng)
        out.append(corpus.Case(f"fuzz.{seed}.{i}.simulate", "fuzz", ["simulate", "{in}/r.yaml", "--quiet"],
                               {"r.yaml": text}, expect=(0, 2, 3), out="runs", timeout=90,
                               check=corpus.no_text("Warning")))
        out.append(corpus.Case(f"fuzz.{seed}.{i}.stability", "fuzz", ["stability", "{in}/r.yaml"],
                               {"r.yaml": text}, expect=(0, 1, 2), timeout=90, check=corpus.no_text("Warning")))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--count", type=int, default=20, help="robots to draw (each run twice)")
    ap.add_argument("--jobs", type=int, default=1, metavar="N", help="run N cases at a time (default 1)")
    a = ap.parse_args()
    chosen = cases(a.seed, a.count)
    bad = 0
    for case, o in corpus.run_cases(chosen, a.jobs):
        why = corpus.problems(case, o)
        if why:
            bad += 1
            print(f"BAD {case.id} rc={o.rc} {o.seconds:.1f}s: {'; '.join(why)}\n{case.files['r.yaml']}", flush=True)
    print(f"tried {len(chosen)}, clean {len(chosen) - bad}, bad {bad}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
