"""The robust law on a converged, lightly damped plant (issue 4's numbers; docs/theory.md section 3b)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.stability import stability
from vdcgraph.control.trajectory import trajectory_jet

ROBUST = {"system1_robust": (60.0, 1e-7), "system2_robust": (30.0, 1e-9)}

VARIATIONS = {
    "plant mesh 10": {"plant": {"elements": 10}},
    "plant mesh 40": {"plant": {"elements": 40}},
    "dT 0.5 ms": {"simulation": {"dt": 0.5e-3}},
    "dT 2 ms": {"simulation": {"dt": 2e-3}},
    "EI x0.8": {"plant": {"EI_scale": 0.8}},
    "EI x1.25": {"plant": {"EI_scale": 1.25}},
    "rho x0.8": {"plant": {"rho_scale": 0.8}},
    "rho x1.25": {"plant": {"rho_scale": 1.25}},
}


@pytest.fixture(scope="module", params=sorted(ROBUST))
def robust_run(request):
    model = vdcgraph.load_robot(request.param)
    return request.param, model, vdcgraph.simulate(model)


@pytest.mark.slow
def test_certified_stable_and_tracks(robust_run):
    name, model, r = robust_run
    assert stability(model).spectral_radius < 1.0
    assert not r.diverged and r.t[-1] == pytest.approx(ROBUST[name][0])
    assert r.summary["max_tip_error"] <= 5e-5
    assert abs(r["tip_error"][-1]) <= ROBUST[name][1]


def test_peak_commands_are_rigid_body_inertia(robust_run):
    _, model, r = robust_run
    link = model.of_type("flexible_link")[0].params
    a = trajectory_jet(model.task.trajectory, r.t, 2)[2]
    f_rigid = link.rho * link.length * np.abs(a).max()
    assert r.summary["peak_f_B"] == pytest.approx(f_rigid, rel=0.05)
    assert r.summary["peak_m_B"] == pytest.approx(f_rigid * link.length / 2, rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ROBUST))
@pytest.mark.parametrize("variation", sorted(VARIATIONS))
def test_stable_under_plant_and_period_changes(name, variation):
    model = vdcgraph.load_robot(name).with_overrides(**VARIATIONS[variation])
    assert stability(model).verdict == "stable"


@pytest.mark.parametrize("name", sorted(ROBUST))
def test_undamped_plant_is_slowly_unstable_through_aliased_modes(name):
    report = stability(vdcgraph.load_robot(name).with_overrides(plant={"zeta": 0.0}))
    worst = report.least_stable[0]
    assert report.verdict == "unstable"
    assert 1e-4 < worst.growth_rate < 1e-2  # of order 1e-3 /s (docs/theory.md section 3b: 2.9e-3, 2.2e-3)
    assert "aliased to" in worst.where


def test_series_is_far_quieter_than_marching_under_sensor_noise():
    """1e-6 m / 1e-6 rad white noise on the four measurements: command noise RMS, both methods."""
    noise = {"noise": {"y0": 1e-6, "yp0": 1e-6, "yl": 1e-6, "ypl": 1e-6}, "seed": 3}
    rms = {}
    for name in ("paper_system1", "system1_robust"):
        s = vdcgraph.simulate(vdcgraph.load_robot(name).with_overrides(sensors=noise), duration=5.0).summary
        rms[name] = s["command_noise_rms_f_B"]
        assert s["command_noise_rms_f_B"] > 0.0 and s["command_noise_rms_m_B"] > 0.0
    assert rms["system1_robust"] < 1e-3 * rms["paper_system1"]


def test_joint_angle_noise_reaches_the_joint_torque():
    model = vdcgraph.load_robot("two_link_arm").with_overrides(sensors={"noise": {"q": 1e-6}, "seed": 1})
    s = vdcgraph.simulate(model, duration=2.0).summary
    assert s["sensor_noise_std"]["joint.q"] == 1e-6 and s["sensor_noise_std"]["link2.yl"] == 0.0
    assert s["command_noise_rms_joint.tau"] > 0.0
