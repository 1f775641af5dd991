"""Tracking of the large-motion VDC law on robots/rotary_large.yaml (run on demand, not in the tests).

    python benchmarks/bench_large_vdc.py

Prints, for the quarter turn in 2 s (docs/theory.md section 6b): the max tip error in the plane during the
move and 5 s after it, and the peak hub torque, for the file as it is, at plant EI x0.8 / x1.25, at plant
zeta 0, with the centrifugal stiffening off and on the linear plant (the cost of the terms the law drops);
then the same move under the rigid-body computed-torque baseline (``vdcgraph/control/baseline.py``) with
the residual tip deflection after the move side by side.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

import vdcgraph
from vdcgraph.control.baseline import RigidComputedTorque

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "rotary_large.yaml"
MOVE, SETTLED = 2.0, 7.0  # [s]

VARIANTS = {
    "as in the file": {},
    "plant EI x0.8": {"zeta: 0.002": "zeta: 0.002\n  EI_scale: 0.8"},
    "plant EI x1.25": {"zeta: 0.002": "zeta: 0.002\n  EI_scale: 1.25"},
    "plant zeta 0": {"zeta: 0.002": "zeta: 0.0"},
    "no centrifugal stiffening": {"centrifugal_stiffening: true": "centrifugal_stiffening: false"},
}


def _load(changes: dict[str, str], folder: Path) -> object:
    text = ROBOT.read_text()
    for old, new in changes.items():
        text = text.replace(old, new)
    path = folder / "rotary_large.yaml"
    path.write_text(text)
    return vdcgraph.load_robot(path).with_overrides(simulation={"duration": SETTLED + 0.5})


def _row(name: str, r: object) -> None:
    t, e = r.t, np.abs(r.series["tip_error"])  # type: ignore[attr-defined]
    S = r.series  # type: ignore[attr-defined]
    w_l = S["yl"] if "hub.phi" in S else S["yl"] - 1.5 * S["yp0"]  # the linear plant's y is global
    ring = np.abs(w_l[t >= MOVE]).max()
    print(f"{name:28s} {e[t <= MOVE].max():10.3e} {e[t >= SETTLED].max():10.3e} {ring:12.3e} "
          f"{r.summary['peak_m_B']:8.3f} {'DIVERGED' if r.summary['diverged'] else ''}")  # type: ignore[attr-defined]


def main() -> None:
    print(f"{'rotary_large':28s} {'move [m]':>10s} {'+5 s [m]':>10s} {'|w(l)| after':>12s} {'m_B [N m]':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, changes in VARIANTS.items():
            _row(name, vdcgraph.simulate(_load(changes, folder)))
        model = _load({}, folder)
        _row("linear plant (tip error in y)", vdcgraph.simulate(model.with_overrides(plant={"model": "small_motion"})))
        _row("rigid computed torque w_c 5", vdcgraph.simulate(model, controller=RigidComputedTorque.of(model, w_c=5.0)))


if __name__ == "__main__":
    main()
