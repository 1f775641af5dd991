"""The seed paper's setting, closed loop: the numbers issue 3 asks for, checked against physics.

Rigid-body check: a free beam that translates with the tip's desired acceleration a(t) needs the force
rho l a at its base and, so as not to rotate, the moment rho l a l / 2 about the base (the force acts
l/2 behind the mass centre).
"""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from tests.conftest import ROBOTS
from vdcgraph.control.trajectory import trajectory_jet

CASES = {
    # robot, end time, bound on |tip error| there [m]
    "paper_system1.yaml": (60.0, 1e-5),
    "paper_system2.yaml": (30.0, 1e-6),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def paper_run(request):
    model = vdcgraph.load_robot(ROBOTS / request.param)
    return request.param, model, vdcgraph.simulate(model, duration=CASES[request.param][0])


@pytest.mark.slow
def test_tracks_rest_to_rest(paper_run):
    name, _, r = paper_run
    assert not r.diverged
    assert r.summary["max_tip_error"] < 5e-4
    assert abs(r["tip_error"][-1]) < CASES[name][1]
    assert abs(r["ypl"][-1]) < 1e-5


@pytest.mark.slow
def test_commands_equal_rigid_body_inertia(paper_run):
    _, model, r = paper_run
    link = model.of_type("flexible_link")[0].params
    traj = model.task.trajectory
    a = trajectory_jet(traj, r.t, 2)[2]
    move = (r.t >= traj.start) & (r.t <= traj.start + traj.duration)
    mass = link.rho * link.length
    f_rigid = mass * a
    m_rigid = mass * a * link.length / 2
    scale_f = np.abs(f_rigid).max()
    assert np.abs(r["f_B"][move] - f_rigid[move]).max() < 0.1 * scale_f
    assert np.abs(r["m_B"][move] - m_rigid[move]).max() < 0.1 * np.abs(m_rigid).max()


@pytest.mark.parametrize("name", sorted(CASES))
def test_printed_law_diverges_on_converged_plant(robot_variant, name):
    model = robot_variant(name, {"flexible_modes: 3" if "1" in name else "flexible_modes: 1": "flexible_modes: all"})
    r = vdcgraph.simulate(model, duration=10.0)
    assert r.diverged
    assert 0.0 < r.summary["diverged_at"] < 10.0
    assert np.isfinite(r["f_B"]).all()  # what was kept before the blow-up is finite
