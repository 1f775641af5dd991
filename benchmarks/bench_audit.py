"""Budget residuals of the power-flow audit (issue 6 closing note) and its cost.

Marching on the converged damped plant (zeta 0.01, lp4@10 Hz damper, 4th-order 5 Hz tip low-pass; docs/theory.md section 3)
at N = 50, 100, 200, and the series law of the robust robots at K = 1, 2, 3.

    python benchmarks/bench_audit.py [duration]
"""

from __future__ import annotations

import re
import sys
import time

import vdcgraph
from vdcgraph.analysis.audit import audit
from vdcgraph.graph.load import load_robot_text

MARCH = {"plant": {"zeta": 0.01, "flexible_modes": "all"},
         "controller": {"propagation": "marching", "base_damper": {"type": "filtered", "order": 4, "cutoff": 10.0},
                        "tip_lowpass": {"order": 4, "cutoff": 5.0}}}


def with_sections(name: str, N: int):
    m = vdcgraph.load_robot(name)
    return load_robot_text(re.sub(r"(sections:\s*)\d+", rf"\g<1>{N}", m.source_text), f"{name}.yaml")


def row(label: str, model, T: float) -> None:
    t0 = time.perf_counter()
    r = audit(model, T, mesh_study=False)
    wall = time.perf_counter() - t0
    b, c0, c1 = r.check("budget.link"), r.check("cut.base.T->link.B"), r.check("cut.link.T->tip.B")
    o = r.check("outer.base.T")
    print(f"{label:28s} budget {100 * b.value:7.3f} % ({b.details['abs_J']:.2e} J)  "
          f"F_Br mismatch {100 * max(c0.details['wrench_rel_f'], c0.details['wrench_rel_m']):6.3f} %  "
          f"cut B {100 * c0.details['power_rel']:6.2f} %  cut T {100 * c1.details['power_rel']:6.2f} %  "
          f"base law {100 * o.details.get('law_ratio', o.value):+7.2f} %  [{r.verdict}, {wall:.1f} s]")


def main() -> None:
    T = float(sys.argv[1]) if len(sys.argv) > 1 else 6.0
    for system, robust in (("paper_system1", "system1_robust"), ("paper_system2", "system2_robust")):
        for N in (50, 100, 200):
            row(f"{system} march N={N}", with_sections(system, N).with_overrides(**MARCH), T)
        for K in (1, 2, 3):
            row(f"{robust} series K={K}", vdcgraph.load_robot(robust).with_overrides(
                controller={"series_order": K}), T)
        row(f"{system} (as filed)", vdcgraph.load_robot(system), T)


if __name__ == "__main__":
    main()
