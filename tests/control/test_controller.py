"""The controller: compiled matrix form equals the readable step; the laws do what (47)-(52) say."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.control import LOG_NAMES, build_controller
from vdcgraph.plant import build_plant

VARIANTS = {
    "paper": {},
    "position form, filtered damper, tip low-pass": {
        "base_force_law: velocity": "base_force_law: position",
        "base_damper: backward_difference": "base_damper: {type: filtered, order: 4, cutoff: 10.0}\n"
                                            "  tip_lowpass: {order: 2, cutoff: 5.0}",
    },
    "k_v > 0": {"k_v: 0 ": "k_v: 0.05 "},
}


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_compiled_equals_readable_on_a_run(robot_variant, variant):
    model = robot_variant("paper_system1.yaml", VARIANTS[variant])
    plant = build_plant(model)
    fast = build_controller(model)
    slow = build_controller(model, compiled=False)
    t = np.arange(3000) * model.simulation.dt
    ref = slow.reference(t)
    x = plant.initial_state()
    s1 = fast.initial_state(plant.measure(x))
    s2 = s1.copy()
    u1, u2 = np.zeros(2), np.zeros(2)
    l1, l2 = np.zeros(len(LOG_NAMES)), np.zeros(len(LOG_NAMES))
    worst = 0.0
    for k in range(t.size):
        y = plant.measure(x)
        fast.step(s1, y, ref[k], u1, l1)
        slow.step(s2, y, ref[k], u2, l2)
        worst = max(worst, float(np.abs(u1 - u2).max()), float(np.abs(l1 - l2).max()))
        plant.step(x, u2)
    # Same arithmetic in another order: equal to round-off times the march's amplification (docs/theory.md
    # section 3b measures 1e9 for the marching), which here leaves about 1e-6 of the command scale.
    scale = float(np.abs(u2).max())
    assert worst < 1e-5 * scale, worst


def test_base_damper_acts_on_velocity_error():
    """(51)-(52) with a known state: f_B - f_Br = k_fB (yd_r(0) - yd(0)), m_B - m_Br likewise."""
    model = vdcgraph.load_robot("paper_system2")
    ctrl = build_controller(model, compiled=False)
    s = ctrl.initial_state(np.zeros(4))
    u, log = np.zeros(2), np.zeros(len(LOG_NAMES))
    meas = np.array([1e-4, -2e-5, 3e-5, 1e-5])
    ctrl.step(s, meas, np.array([0.0, 0.0]), u, log)
    names = dict(zip(LOG_NAMES, log))
    vd = meas / model.simulation.dt  # (38) from rest
    assert u[0] == pytest.approx(names["f_Br"] + ctrl.k_fB * (names["yd_r0"] - vd[0]), rel=1e-12)
    assert u[1] == pytest.approx(names["m_Br"] + ctrl.k_mB * (names["ydp_r0"] - vd[1]), rel=1e-12)
    # (47)-(48): the required tip velocities from the tip errors.
    assert names["yd_rl"] == pytest.approx(ctrl.tip.lambda_f * (0.0 - meas[2]))
    assert names["ydp_rl"] == pytest.approx(ctrl.tip.lambda_m * (0.0 - meas[3]))


@pytest.mark.parametrize("name", ["paper_system1", "system2_robust"])
def test_tip_wrench_law_is_49_50(name):
    """(49)-(50): f_Tr = k_fv e_f + k_fI int e_f, m_Tr likewise, the integral accumulating dT e per sample."""
    model = vdcgraph.load_robot(name)
    ctrl = build_controller(model, compiled=False)
    p = ctrl.tip
    assert min(p.k_fv, p.k_fI, p.k_mv, p.k_mI) > 0.0  # Table 1's gains
    dT = model.simulation.dt
    s = ctrl.initial_state(np.zeros(4))
    u, log = np.zeros(2), np.zeros(len(LOG_NAMES))
    ref = np.zeros(ctrl.n_ref)
    integral = np.zeros(2)
    prev = np.zeros(4)
    for meas in (np.array([0.0, 0.0, 3e-5, 1e-5]), np.array([0.0, 0.0, 5e-5, -2e-5])):
        ctrl.step(s, meas, ref, u, log)
        names = dict(zip(LOG_NAMES, log))
        vd = (meas - prev) / dT
        prev = meas
        e = np.array([names["yd_rl"] - vd[2], names["ydp_rl"] - vd[3]])
        integral += dT * e
        assert names["int_ef"] == pytest.approx(integral[0], rel=1e-12)
        assert names["f_Tr"] == pytest.approx(p.k_fv * e[0] + p.k_fI * integral[0], rel=1e-12)
        assert names["m_Tr"] == pytest.approx(p.k_mv * e[1] + p.k_mI * integral[1], rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_one_path_equals_the_single_link_oracle_in_closed_loop(robot_variant, variant):
    """k_v > 0 and the tip low-pass in the graph solver: on the paper's link it equals the oracle (the former
    single-link controller, tests/oracle/single_link.py) along a closed-loop run, to 1e-12 of the commands."""
    from tests.oracle.single_link import build_single_link

    model = robot_variant("paper_system1.yaml", VARIANTS[variant])
    plant = build_plant(model)
    graph, oracle = build_controller(model, compiled=False), build_single_link(model)
    t = np.arange(2000) * model.simulation.dt
    rg, ro = graph.reference(t), oracle.reference(t)
    x = plant.initial_state()
    sg, so = graph.initial_state(plant.measure(x)), oracle.initial_state(plant.measure(x))
    ug, uo = np.zeros(2), np.zeros(2)
    lg, lo = np.zeros(len(graph.log_names)), np.zeros(len(LOG_NAMES))
    worst = scale = 0.0
    for k in range(t.size):
        y = plant.measure(x)
        graph.step(sg, y, rg[k], ug, lg)
        oracle.step(so, y, ro[k], uo, lo)
        worst = max(worst, float(np.abs(ug - uo).max()), float(np.abs(lg[: lo.size] - lo).max()))
        scale = max(scale, float(np.abs(uo).max()))
        plant.step(x, uo)
    assert worst <= 1e-12 * scale, (worst, scale)
