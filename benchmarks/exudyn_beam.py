"""The Exudyn side of the whole-process comparison (benchmarks/bench_startup.py): the 0.5 s open-loop run of the
System I beam of tests/data/exudyn_system1_force_zoh.md, run in a Python that has Exudyn (``pip install
exudyn``; vdcgraph does not need it), e.g. ``python benchmarks/exudyn_beam.py --elements 16 --step 2.5e-4``.

Exudyn's planar ANCF cable (32 elements in the stored reference), free-free, rho = 0.95 kg/m, EI = 500 N m^2,
l = 1.5 m, a lateral base force u_k = sin(2 pi 20 Hz t_k) N held over [t_k, t_k + 1 ms). Its fair settings are
the fast ones of its documentation: implicit trapezoidal rule (Newmark beta = 1/4, gamma = 1/2, no numerical
dissipation), modified Newton, sparse linear solver (EigenSparse), a fixed step dividing the 1 ms hold (so a
force jump falls on a step boundary; the load is evaluated at the end of each step, so each step carries the
hold it lies in).

Prints one JSON line: the in-process times [s] (build, solve; best of --repeat) and max|error| / max|signal|
of y(0), y'(0), y(l), y'(l) against the stored reference (which is itself good to ~3e-5 / 6e-5 of max|signal|
against a continuum solution). With --out, also writes the four signals as CSV (what a whole-process run
writes, like vdcgraph's timeseries.csv).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

REF = Path(__file__).resolve().parents[1] / "tests" / "data" / "exudyn_system1_force_zoh.csv"
RHO, EI, LENGTH, EA = 0.95, 500.0, 1.5, 1.0e6  # EA [N]: practically inextensible (first axial mode 342 Hz)
DT, T_END = 1e-3, 0.5
RTOL, ATOL = 1e-6, 1e-7


def held_force(t: float) -> float:
    """u_k for the hold that the step ending at t lies in [N]."""
    k = max(0, math.floor((t - 1e-9) / DT))
    return math.sin(2 * math.pi * 20.0 * k * DT)


def run(n_elements: int, step: float, rtol: float = RTOL, atol: float = ATOL, ea: float = EA
        ) -> tuple[float, float, np.ndarray]:
    """Build and solve once: (build [s], solve [s], signals (501, 5): t, y0, yp0, yl, ypl)."""
    import exudyn as exu
    from exudyn.itemInterface import (
        LoadForceVector,
        MarkerNodePosition,
        NodePoint2DSlope1,
        ObjectANCFCable2D,
        SensorNode,
    )

    t0 = time.perf_counter()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    h = LENGTH / n_elements
    nodes = [mbs.AddNode(NodePoint2DSlope1(referenceCoordinates=[i * h, 0.0, 1.0, 0.0])) for i in range(n_elements + 1)]
    for i in range(n_elements):
        mbs.AddObject(ObjectANCFCable2D(length=h, massPerLength=RHO, bendingStiffness=EI, axialStiffness=ea,
                                        nodeNumbers=[nodes[i], nodes[i + 1]]))
    marker = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[0]))
    mbs.AddLoad(LoadForceVector(markerNumber=marker, loadVector=[0.0, 0.0, 0.0],
                                loadVectorUserFunction=lambda mbs, t, load: [0.0, held_force(t), 0.0]))
    sensors = [mbs.AddSensor(SensorNode(nodeNumber=n, storeInternal=True, writeToFile=False,
                                        outputVariableType=exu.OutputVariableType.Coordinates))
               for n in (nodes[0], nodes[-1])]
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.timeIntegration.numberOfSteps = round(T_END / step)
    s.timeIntegration.endTime = T_END
    s.timeIntegration.generalizedAlpha.useNewmark = True
    s.timeIntegration.generalizedAlpha.newmarkBeta = 0.25
    s.timeIntegration.generalizedAlpha.newmarkGamma = 0.5
    s.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    s.timeIntegration.newton.useModifiedNewton = True
    # Newton's default tolerances (relative 1e-8, absolute 1e-10) are below the round-off floor of the residual
    # (~5e-8 N; 1e-8 still fails with 32 elements): it never converges and halves its step (100 s for 0.5 s). The
    # results do not move with these tolerances (nor with EA = 1e7 and 1e-7) to the digits the errors show.
    s.timeIntegration.newton.relativeTolerance = rtol
    s.timeIntegration.newton.absoluteTolerance = atol
    s.timeIntegration.adaptiveStep = False
    s.timeIntegration.verboseMode = 0
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    s.solution.file.write = False
    s.solution.sensors.writePeriod = DT
    s.show.computationTime = False
    s.show.statistics = False
    t1 = time.perf_counter()
    exu.SolveDynamic(mbs, s)
    t2 = time.perf_counter()
    grid = np.arange(round(T_END / DT) + 1) * DT
    cols = [grid]
    for sen in sensors:
        data = mbs.GetSensorStoredData(sen)  # t and the displacements of x, y, x', y' at the write times
        idx = np.clip(np.searchsorted(data[:, 0], grid - 0.5 * step), 0, data.shape[0] - 1)
        cols += [data[idx, 2], np.arctan2(data[idx, 4], 1.0 + data[idx, 3])]  # displacements of [x, y, x', y']
    return t1 - t0, t2 - t1, np.column_stack(cols)


def errors(sig: np.ndarray) -> dict[str, float]:
    """max|error| / max|signal| of each signal against the stored reference."""
    ref = np.loadtxt(REF, delimiter=",", skiprows=1)
    return {name: float(np.abs(sig[:, 1 + i] - ref[:, 1 + i]).max() / np.abs(ref[:, 1 + i]).max())
            for i, name in enumerate(("y0", "yp0", "yl", "ypl"))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=16)
    ap.add_argument("--step", type=float, default=2.5e-4, help="time step [s] (divides 1 ms)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--rtol", type=float, default=RTOL, help="Newton's relative tolerance")
    ap.add_argument("--atol", type=float, default=ATOL, help="Newton's absolute tolerance [N]")
    ap.add_argument("--EA", type=float, default=EA, help="axial stiffness [N]")
    ap.add_argument("--out", help="write t,y0,yp0,yl,ypl to this CSV")
    a = ap.parse_args()
    best_build = best_solve = math.inf
    for _ in range(a.repeat):
        build, solve, sig = run(a.elements, a.step, a.rtol, a.atol, a.EA)
        best_build, best_solve = min(best_build, build), min(best_solve, solve)
    if a.out:
        np.savetxt(a.out, sig, delimiter=",", fmt="%.12g", header="t,y0,yp0,yl,ypl", comments="")
    print(json.dumps({"elements": a.elements, "step": a.step, "rtol": a.rtol, "atol": a.atol, "EA": a.EA, "build_s": best_build, "solve_s": best_solve,
                      "in_process_s": best_build + best_solve, "errors": errors(sig)}))


if __name__ == "__main__":
    main()
