"""Every bundled robot gives what it gave before the controller took one path for every robot (issue 11):
the certified spectral radius to 1e-9 relative, the commands and the tip error of a 3 s run to 1e-10 of
their scale (the marching robots to 1e-6: their readable steps are bit-identical, docs/theory.md section 3
explains why a march amplifies the round-off of its compiled matrix about 1e9 times). The stored values (tests/data/one_path_reference.json) were computed at commit 0da4a0d, before the
change, by tests/data/make_one_path_reference.py; a robot file whose gains change on purpose needs them
recomputed. They were made by the step-by-step loop, so they are compared with ``engine="reference"``: the
fast engines agree with it to round-off as the closed loop amplifies it (about 1e-9 of the scale over 3 s,
tests/simulation/test_lifted.py), which is above this test's 1e-10."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vdcgraph
from tests.conftest import DATA, ROBOTS
from vdcgraph.analysis.stability import stability

REFERENCE = json.loads((DATA / "one_path_reference.json").read_text())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_same_results_as_before_one_path(name):
    ref = REFERENCE[name]
    model = vdcgraph.load_robot(ROBOTS / f"{name}.yaml")
    assert stability(model).spectral_radius == pytest.approx(ref["spectral_radius"], rel=1e-9)
    r = vdcgraph.simulate(model, duration=3.0, engine="reference")
    tol = 1e-6 if model.controller.propagation == "marching" else 1e-10
    k = np.array(ref["steps"])
    for signal, values in ref["series"].items():
        want = np.array(values)
        scale = float(np.abs(want).max()) or 1.0
        np.testing.assert_allclose(r.series[signal][k], want, rtol=0, atol=tol * scale, err_msg=signal)
