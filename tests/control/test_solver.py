"""The graph solver: equal to the seed's single-link law, welds, joints, a pivot, chains (issue 5)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from tests.oracle.single_link import build_single_link
from vdcgraph.analysis.stability import stability
from vdcgraph.control import build_controller
from vdcgraph.control.solver import build_graph_solver
from vdcgraph.plant import build_plant


def _drive(ctrl, meas, ref):
    """Run a controller open loop on a measurement sequence; returns its commands."""
    s = ctrl.initial_state(meas[0])
    u = np.zeros(len(ctrl.input_names) if hasattr(ctrl, "input_names") else 2)
    out = np.zeros((meas.shape[0], u.size))
    for k in range(meas.shape[0]):
        ctrl.step(s, meas[k], ref[k], u)
        out[k] = u
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_system1", "system1_robust", "paper_system2", "system2_robust"])
def test_graph_solver_equals_single_link_law(name):
    """The one path every robot takes equals the oracle (tests/oracle/single_link.py: an independent
    reading of the seed paper's single-link law) to 1e-12."""
    model = vdcgraph.load_robot(name)
    plant = build_plant(model)
    single = build_single_link(model)
    graph = build_graph_solver(model, model.simulation.dt)
    r = vdcgraph.simulate(model, duration=2.0)
    meas = np.column_stack([r[n] for n in plant.sensor_names])
    a = _drive(single, meas, single.reference(r.t))
    b = _drive(graph, meas, graph.reference(r.t))
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


def _welded_measurements(r):
    """A welded pair's eight measurements from a single link's four (the middle ones are unused)."""
    mid = np.zeros_like(r["y0"])
    return np.column_stack([r["y0"], r["yp0"], mid, mid, mid, mid, r["yl"], r["ypl"]])


@pytest.mark.slow
@pytest.mark.parametrize("method", ["marching", "series"])
def test_welded_halves_equal_one_link(robot_variant, method):
    """Marching with N/2 sections per half against N: the same law; the series splits exactly too."""
    replace = {} if method == "series" else {"propagation: series": "propagation: marching"}
    welded = robot_variant("welded_pair.yaml", replace)
    single = robot_variant("system1_robust.yaml", replace)
    r = vdcgraph.simulate(single, duration=3.0)
    cw = build_controller(welded, compiled=False)
    cs = build_controller(single, compiled=False)
    assert sum(ln.N for ln in cw.links) == sum(ln.N for ln in cs.links)
    a = _drive(cs, np.column_stack([r[n] for n in ("y0", "yp0", "yl", "ypl")]), cs.reference(r.t))
    b = _drive(cw, _welded_measurements(r), cw.reference(r.t))
    assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()


def test_welded_closed_loop_equals_single_link():
    rw = vdcgraph.simulate(vdcgraph.load_robot("welded_pair"), duration=20.0)
    rs = vdcgraph.simulate(vdcgraph.load_robot("system1_robust"), duration=20.0)
    assert np.abs(rw["half2.yl"] - rs["yl"]).max() < 1e-8


@pytest.mark.slow
def test_two_link_arm_is_certified_and_tracks():
    model = vdcgraph.load_robot("two_link_arm")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model)
    assert r.summary["max_tip_error"] <= 1e-4
    # Issue 5 asked 1e-7 m at 60 s: with 0.2 x Table 1's base gains it reaches 5.2e-8 m.
    assert abs(r["tip_error"][-1]) <= 1e-7
    assert 0.0 < r.summary["peak_joint.tau"] < 0.02


def test_pivot_releases_the_tip_slope_so_the_base_stays_put():
    model = vdcgraph.load_robot("rotary_arm")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model, duration=10.0)
    assert np.abs(r["y_r0"]).max() < 1e-12  # the required base position is held at the pivot
    assert r.summary["max_tip_error"] < 1e-4 and "peak_f_B" not in r.summary
    link = model.of_type("flexible_link")[0].params
    assert r["ypl"][-1] == pytest.approx(r["y_d"][-1] / link.length, rel=1e-2)  # rotated as a whole


@pytest.mark.slow
def test_chain10_is_certified_stable_and_runs():
    model = vdcgraph.load_robot("chain10")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model, duration=6.0)
    assert not r.diverged and r.summary["max_tip_error"] < 1e-4


def test_spacecraft_hub_with_a_released_appendage():
    """Rigid hub, task on the right appendage, the left one free: its tip values are released."""
    model = vdcgraph.load_robot("spacecraft")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model, duration=15.0)
    assert not r.diverged and r.summary["max_tip_error"] < 1e-4
    total = 50.0 + 2 * 2.0 * 3.0  # hub + two appendages [kg]
    a = np.abs(np.gradient(np.gradient(r["y_d"], r.t), r.t)).max()
    assert r.summary["peak_f_B"] == pytest.approx(total * a, rel=0.05)  # the whole craft translates
    left = r["left.yl"] - r["left.y0"] - 3.0 * r["left.yp0"]  # flexible part of the free tip
    assert 0.0 < np.abs(left).max() < 1e-3


CLAMPED_ARM = """
schema_version: 1
name: clamped_arm
subsystems:
  base: {type: base, actuation: clamped}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  joint: {type: revolute_joint, k_q: 0.1, lambda_q: 0.1}
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, link1.B], [link1.T, joint.B], [joint.T, link2.B], [link2.T, tip.B]]
task: {trajectory: {type: rest_to_rest, distance: 0.05, duration: 5.0}}
controller: {propagation: series, base_damper: {type: filtered, order: 4, cutoff: 10.0}}
plant: {elements: 20, flexible_modes: all, zeta: 0.002}
simulation: {dt: 1e-3, duration: 10}
"""


@pytest.mark.slow
def test_clamped_base_releases_tip_slope_and_joint_angle():
    """A clamped first link: the required base position and slope stay zero, the joint moves the arm."""
    from vdcgraph.graph.load import load_robot_text

    model = load_robot_text(CLAMPED_ARM, "clamped_arm.yaml")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model)
    assert np.abs(r["y_r0"]).max() < 1e-12 and np.abs(r["yp_r0"]).max() < 1e-12
    assert r.summary["max_tip_error"] < 1e-4
    # The second link rotates about the joint as a rigid body: tau = (m l^2 / 3) * qdd.
    qdd = np.gradient(np.gradient(r["joint.q"], r.t), r.t)
    inertia = 0.95 * 0.75 * 0.75**2 / 3
    assert r.summary["peak_joint.tau"] == pytest.approx(inertia * np.abs(qdd).max(), rel=0.1)


PAYLOAD_ARM = """
schema_version: 1
name: payload_arm
subsystems:
  base: {type: base, actuation: free, k_fB: 1.0, k_mB: 2.45}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  payload: {type: rigid_body, mass: 1.0, inertia: 0.01, com: 0.05, length: 0.1, tips: {T: 0.1}, ACTUATION}
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, link1.B], [link1.T, payload.B], [payload.T, link2.B], [link2.T, tip.B]]
task: {trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0}}
plant: {elements: 20, flexible_modes: all, zeta: 0.002}
simulation: {dt: 1e-3, duration: 8}
"""


@pytest.mark.slow
@pytest.mark.parametrize("actuated", [False, True])
def test_payload_mid_arm_carries_its_own_inertia_when_actuated(actuated):
    """A 1 kg payload between two links: unactuated, the base pushes links and payload (2.425 kg);
    with its own thrusters it carries its 1 kg and the base only the links' 1.425 kg."""
    from vdcgraph.graph.load import load_robot_text

    act = "actuated: true, k_f: 1.0, k_m: 0.1" if actuated else "actuated: false"
    model = load_robot_text(PAYLOAD_ARM.replace("ACTUATION", act), "payload_arm.yaml")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model)
    a = np.abs(np.gradient(np.gradient(r["y_d"], r.t), r.t)).max()
    assert r.summary["max_tip_error"] < 1e-4
    assert r.summary["peak_f_B"] == pytest.approx((1.425 if actuated else 2.425) * a, rel=0.05)
    if actuated:
        assert r.summary["peak_payload.f"] == pytest.approx(1.0 * a, rel=0.05)


TINY_BODY = """
schema_version: 1
name: t
subsystems:
  base: {type: base, actuation: free, k_fB: 1.0, k_mB: 2.45}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  MID
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: CONN
task: {trajectory: {type: rest_to_rest, distance: 0.1, duration: 5.0}}
controller: {propagation: PROP, base_damper: backward_difference}
plant: {elements: 10, flexible_modes: 3}
simulation: {dt: 1e-3, duration: 8}
"""


@pytest.mark.parametrize("method", ["marching", "series"])
def test_a_massless_point_body_is_a_weld(method):
    """A rigid body of (almost) no mass and no length between two links changes nothing: both
    propagation methods pass through the body law (required acceleration by (46) for the marching)."""
    from vdcgraph.graph.load import load_robot_text

    text = TINY_BODY.replace("PROP", method)
    weld = text.replace("  MID\n", "").replace("CONN", "[[base.T, link1.B], [link1.T, link2.B], [link2.T, tip.B]]")
    body = text.replace("MID", "hub: {type: rigid_body, mass: 1.0e-9, inertia: 1.0e-12, tips: {T: 0.0}}").replace(
        "CONN", "[[base.T, link1.B], [link1.T, hub.B], [hub.T, link2.B], [link2.T, tip.B]]")
    rw = vdcgraph.simulate(load_robot_text(weld, "weld.yaml"))
    rb = vdcgraph.simulate(load_robot_text(body, "body.yaml"))
    assert np.abs(rb["link2.yl"] - rw["link2.yl"]).max() < 1e-8
    assert np.abs(rb["f_B"] - rw["f_B"]).max() < 1e-6 * np.abs(rw["f_B"]).max()
