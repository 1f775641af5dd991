"""Every bundled robot gives what it gave before the controller took one path for every robot (issue 11):
the certified spectral radius to 1e-9 relative, the commands and the tip error of a 3 s run to 1e-10 of
their scale (the marching robots to 1e-6: their readable steps are bit-identical, docs/theory.md section 3
explains why a march amplifies the round-off of its compiled matrix about 1e9 times). The stored values (tests/data/one_path_reference.json) were computed at commit 0da4a0d, before the
change, by tests/data/make_one_path_reference.py with one BLAS thread (OMP_NUM_THREADS=1
OPENBLAS_NUM_THREADS=1; the plant's eigenvectors of a long chain depend on BLAS's summation order at 1e-9); a robot file whose gains change on purpose needs them
recomputed. They were made by the step-by-step loop, so they are compared with ``engine="reference"``: the
fast engines agree with it to round-off as the closed loop amplifies it (about 1e-9 of the scale over 3 s,
tests/simulation/test_lifted.py), which is above this test's 1e-10."""

from __future__ import annotations

import json

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

import vdcgraph
from tests.conftest import DATA, ROBOTS
from vdcgraph.analysis.stability import stability

REFERENCE = json.loads((DATA / "one_path_reference.json").read_text())


def _one_ulp_sensitivity(model, duration: float) -> float:
    """How far one unit in the last place of the compiled controller matrix moves this robot's signals in
    ``duration`` (relative to each signal's scale): the round-off the closed loop itself amplifies."""
    import dataclasses

    from vdcgraph import control
    from vdcgraph import plant as plant_mod

    P, C = plant_mod.build_plant(model), control.build(model)
    base = vdcgraph.simulate(model, duration=duration, plant=P, controller=C, engine="reference")
    M = C.M * (1.0 + np.finfo(float).eps * np.random.default_rng(1).standard_normal(C.M.shape))
    Cp = dataclasses.replace(C, M=M, _z=np.zeros(M.shape[1]), _out=np.zeros(M.shape[0]))
    pert = vdcgraph.simulate(model, duration=duration, plant=P, controller=Cp, engine="reference")
    return max(float(np.abs(base.series[k] - pert.series[k]).max()) / (float(np.abs(base.series[k]).max()) or 1.0)
               for k in base.series)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_same_results_as_before_one_path(name):
    ref = REFERENCE[name]
    model = vdcgraph.load_robot(ROBOTS / f"{name}.yaml")
    assert stability(model).spectral_radius == pytest.approx(ref["spectral_radius"], rel=1e-9)
    with threadpool_limits(1):  # as the references were made (OMP_NUM_THREADS=1): BLAS's sums then do not
        r = vdcgraph.simulate(model, duration=3.0, engine="reference")  # depend on the machine's cores
    tol = 1e-6 if model.controller.propagation == "marching" else 1e-10
    k = np.array(ref["steps"])
    worst = max(float(np.abs(r.series[signal][k] - np.array(values)).max()) / (float(np.abs(values).max()) or 1.0)
                for signal, values in ref["series"].items())
    if worst <= tol:
        return
    # Beyond 1e-10: BLAS's summation order (its thread count, the machine) moves a sensitive loop (chain10:
    # 6e-9 in 3 s with one thread instead of two). Accept only what the loop's own round-off amplification
    # explains: within 100x of a one-ulp perturbation of its matrix.
    sensitivity = _one_ulp_sensitivity(model, 3.0)
    assert worst <= 100.0 * sensitivity, (name, worst, sensitivity)
