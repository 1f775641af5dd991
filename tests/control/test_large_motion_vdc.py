"""VDC for flexible links whose frames turn (docs/theory.md section 6b), on the large-motion plant.

robots/rotary_large.yaml: System I on a pivot turned by pi/2 in 2 s; robots/two_link_large.yaml below. Issue 15's bars: tip error in the
plane at most 1 mm during the move and 1e-5 m 5 s after it; robust at EI x0.8 / x1.25; the small-motion
limit equals today's linear controller; a rigid computed-torque law tracks worse (docs/large_motion.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.control import build_controller
from vdcgraph.control.baseline import RigidComputedTorque, RigidComputedTorqueTwoLink, rigid_two_link_torques
from vdcgraph.control.large_chain import CUT_ROWS
from vdcgraph.errors import ConfigError

MOVE = 2.0  # [s] the move's duration
SETTLED = MOVE + 5.0  # [s] 5 s after it


def _errors(result):
    t, e = result.t, result.series["tip_error"]
    return float(e[t <= MOVE].max()), float(e[t >= SETTLED].max())


@pytest.mark.slow
def test_tracks_the_quarter_turn(robot_variant):
    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": SETTLED + 0.5})
    r = vdcgraph.simulate(model)
    assert not r.summary["diverged"]
    during, after = _errors(r)
    assert during <= 1.0e-3, during  # measured 5.17e-4 m
    assert after <= 1.0e-5, after  # measured 8.7e-10 m
    # It did turn by a quarter turn, and the error is a distance in the plane (not the body-frame y).
    assert r.series["hub.phi"][-1] == pytest.approx(np.pi / 2, abs=1e-6)
    assert np.hypot(r.series["tip.x"][-1], r.series["tip.y"][-1] - 1.5) < 1e-5
    # The rigid rod needs J max(theta_d,tt) = 1.06875 x 7.513 (pi/2) / 2^2 = 3.153 N m; measured 3.152 N m.
    assert 3.0 < r.summary["peak_m_B"] < 3.3


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["EI_scale: 0.8", "EI_scale: 1.25"])
def test_robust_to_the_stiffness(robot_variant, plant):
    model = robot_variant("rotary_large.yaml", {"zeta: 0.002": f"zeta: 0.002\n  {plant}"})
    r = vdcgraph.simulate(model.with_overrides(simulation={"duration": SETTLED + 0.5}))
    assert not r.summary["diverged"]
    during, after = _errors(r)
    assert during <= 1.0e-3 and after <= 1.0e-5, (during, after)  # measured 8.66e-4 / 3.01e-4; 1.3e-9 / 5.1e-10


@pytest.mark.slow
def test_compiled_equals_readable(robot_variant):
    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": 1.0})
    slow = vdcgraph.simulate(model, controller=build_controller(model, compiled=False))
    fast = vdcgraph.simulate(model)
    assert np.abs(slow["m_B"] - fast["m_B"]).max() <= 1e-9 * np.abs(fast["m_B"]).max()


@pytest.mark.slow
def test_small_motion_limit_equals_the_linear_controller(robot_variant):
    """At 1e-3 of the motion: the large-motion controller's commands are today's linear controller's.

    (a) Same motion: the large-motion run's measurements, lifted by the small-motion kinematics written
    out here (Y(l) = l phi + w(l), Y'(l) = phi + w'(l), Y'(0) = phi), drive today's controller of the same
    robot built for the small-motion plant; its commands equal the large-motion controller's.
    (b) Each on its own plant, closed loop: equal to the plants' own agreement (docs/large_motion.md:
    a few 1e-6).
    """
    model = robot_variant("rotary_large.yaml", {"distance: 2.356194490": "distance: 0.002356194490"})
    model = model.with_overrides(simulation={"duration": 3.0})
    big = vdcgraph.simulate(model)
    small_model = model.with_overrides(plant={"model": "small_motion"})
    lin = build_controller(small_model)
    S = big.series
    y = np.column_stack([0.0 * S["hub.phi"], S["hub.phi"], 1.5 * S["hub.phi"] + S["yl"], S["hub.phi"] + S["ypl"]])
    ref = lin.reference(big.t)
    s = lin.initial_state(y[0])
    u = np.zeros(1)
    m_lin = np.zeros(big.t.size)
    for k in range(big.t.size):
        lin.step(s, y[k], ref[k], u)
        m_lin[k] = u[0]
    peak = np.abs(S["m_B"]).max()
    assert peak > 1e-3  # a real command (3.15e-3 N m)
    assert np.abs(S["m_B"] - m_lin).max() <= 1e-6 * peak
    own = vdcgraph.simulate(small_model)
    assert np.abs(S["m_B"] - own["m_B"]).max() <= 1e-5 * peak  # measured 6.5e-6: the plants' agreement


@pytest.mark.slow
def test_rigid_computed_torque_tracks_worse(robot_variant):
    """Versus doing nothing: the same move under rigid-body computed torque (same plant, same filter). It
    tracks 6x worse; it leaves the link ringing only a little more (1.4x: on the plant with the exact modal
    hold, issue 14; the earlier midpoint plant showed 7x, most of it its own aliasing of the stiff modes)."""
    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": 3.0})
    vdc = vdcgraph.simulate(model)
    ct = vdcgraph.simulate(model, controller=RigidComputedTorque.of(model, w_c=5.0))
    after = vdc.t >= MOVE
    ring_vdc, ring_ct = (float(np.abs(r.series["yl"][after]).max()) for r in (vdc, ct))
    assert ring_ct > 1.2 * ring_vdc, (ring_ct, ring_vdc)  # measured 2.0e-5 m vs 1.41e-5 m
    assert ct.series["tip_error"][~after].max() > 4.0 * vdc.series["tip_error"][~after].max()  # 3.08 vs 0.52 mm


def test_what_is_not_supported_is_refused_located(robot_variant):
    with pytest.raises(ConfigError) as err:
        robot_variant("rotary_large.yaml", {"actuation: pivot ": "actuation: free\n    k_fB: 1\n   "})
    msg = str(err.value)
    assert "rotary_large.yaml:" in msg and "plant.model" in msg and "free base" in msg and "open_loop" in msg


def test_stability_and_audit_refuse_the_large_motion_plant_located(capsys):
    from vdcgraph.cli import main

    # (the audit of a large-motion run is a cut-flow audit now: tests/analysis/test_audit_large.py)
    for command in ("stability",):
        assert main([command, "rotary_large"]) == 2
        err = capsys.readouterr().err
        assert "rotary_large.yaml" in err and "small_motion" in err and "Traceback" not in err


# ------------------------------------------------------------------------------------ two links (chain law)
# robots/two_link_large.yaml: two 0.75 m System I links, shoulder (pivot hub) and elbow each 1 rad in 3 s.
# Issue 15's bars: tip error in the plane at most 2 mm during the move and 1e-5 m 5 s after it.

MOVE2 = 3.0
SETTLED2 = MOVE2 + 5.0


def _errors2(result):
    t, e = result.t, result.series["tip_error"]
    return float(e[t <= MOVE2].max()), float(e[t >= SETTLED2].max())


@pytest.fixture(scope="module")
def two_link_run():
    model = vdcgraph.load_robot("two_link_large").with_overrides(simulation={"duration": SETTLED2 + 0.3})
    return vdcgraph.simulate(model)


def test_two_links_track_the_joint_move(two_link_run):
    r = two_link_run
    assert not r.summary["diverged"]
    during, after = _errors2(r)
    assert during <= 2.0e-3, during  # measured 2.72e-4 m
    assert after <= 1.0e-5, after  # measured 7.0e-9 m
    assert r.series["hub.phi"][-1] == pytest.approx(1.0, abs=1e-6)
    assert r.series["elbow.q"][-1] == pytest.approx(1.0, abs=1e-6)
    # The tip where the rigid arm at (1, 1) rad puts it: the error is a distance in the plane.
    x, y = 0.75 * (np.cos(1.0) + np.cos(2.0)), 0.75 * (np.sin(1.0) + np.sin(2.0))
    assert np.hypot(r.series["tip.x"][-1] - x, r.series["tip.y"][-1] - y) < 1e-5
    assert 1.0 < r.summary["peak_m_B"] < 1.3  # measured 1.161 N m (rigid arm: 1.160 N m)


@pytest.mark.slow
@pytest.mark.parametrize("plant", ["EI_scale: 0.8", "EI_scale: 1.25"])
def test_two_links_robust_to_the_stiffness(robot_variant, plant):
    model = robot_variant("two_link_large.yaml", {"zeta: 0.002": f"zeta: 0.002\n  {plant}"})
    r = vdcgraph.simulate(model.with_overrides(simulation={"duration": SETTLED2 + 0.3}))
    assert not r.summary["diverged"]
    during, after = _errors2(r)
    assert during <= 2.0e-3 and after <= 1.0e-5, (during, after)  # measured 3.63e-4 / 2.07e-4; 9.3e-9 / 5.2e-9


def _lifted_small_motion(S):
    """The small-motion controller's measurements from a large-motion run (the lift written out: each
    link's base and tip position and slope in the fixed frame, to first order)."""
    phi, q = S["hub.phi"], S["elbow.q"]
    y1l, y1p = 0.75 * phi + S["link1.yl"], phi + S["link1.ypl"]
    y2p0 = y1p + q
    y2l, y2p = y1l + 0.75 * y2p0 + S["link2.yl"], y2p0 + S["link2.ypl"]
    return np.column_stack([0.0 * phi, phi, y1l, y1p, y1l, y2p0, y2l, y2p, q])


def test_two_links_small_motion_limit_equals_the_linear_controller(robot_variant):
    """At 1e-3 of the motion the chain law's commands are today's linear controller's (same measurements)."""
    model = robot_variant("two_link_large.yaml", {"distance: 2.25,": "distance: 2.25e-3,",
                                                  "distance: 1.0,": "distance: 1.0e-3,"})
    model = model.with_overrides(simulation={"duration": 4.0})
    big = vdcgraph.simulate(model)
    lin = build_controller(model.with_overrides(plant={"model": "small_motion"}))
    Y = _lifted_small_motion(big.series)
    ref = lin.reference(big.t)
    s = lin.initial_state(Y[0])
    u = np.zeros(2)
    cmd = np.zeros((big.t.size, 2))
    for k in range(big.t.size):
        lin.step(s, Y[k], ref[k], u)
        cmd[k] = u
    for i, name in enumerate(("m_B", "elbow.tau")):
        peak = np.abs(big[name]).max()
        assert peak > 3e-4  # real commands (1.17e-3, 3.9e-4 N m)
        assert np.abs(big[name] - cmd[:, i]).max() <= 1e-6 * peak  # measured 1.5e-7, 2.5e-7


def test_two_links_rigid_limit_equals_rigid_inverse_dynamics(robot_variant):
    """EI x 1e6 (plant and law): the torques are the closed-form rigid two-link inverse dynamics to 1 %."""
    model = robot_variant("two_link_large.yaml", {"EI: 500": "EI: 5.0e8"}).with_overrides(
        simulation={"duration": MOVE2 + 0.2})
    r = vdcgraph.simulate(model)
    assert not r.summary["diverged"]
    qd = r.controller.desired_angles(r.controller.reference(r.t))
    t1, t2 = rigid_two_link_torques(0.95 * 0.75, 0.75, qd[:, 0, :3].T, qd[:, 1, :3].T)
    for name, closed in (("m_B", t1), ("elbow.tau", t2)):
        peak = np.abs(closed).max()
        assert np.abs(r[name] - closed).max() <= 0.01 * peak, name  # measured 0.17 %, 0.15 %
    # The Coriolis and centripetal terms matter at this speed: without them the elbow is off by far more.
    h = 0.95 * 0.75**3 / 2  # m L^2 / 2
    no_coriolis = t2 - h * np.sin(qd[:, 1, 0]) * qd[:, 0, 1] ** 2
    assert np.abs(r["elbow.tau"] - no_coriolis).max() > 0.05 * np.abs(t2).max()


def test_two_links_rigid_computed_torque_tracks_worse(two_link_run):
    """Versus doing nothing: rigid computed torque on the same plant and move (same filter on its feedback).
    Both are compared up to half a second after the move, so computed torque is run that long only."""
    model = two_link_run.model.with_overrides(simulation={"duration": MOVE2 + 0.5})
    ct = vdcgraph.simulate(model, controller=RigidComputedTorqueTwoLink.of(model, w_c=5.0))
    assert not ct.summary["diverged"]
    t = ct.t
    e_vdc, e_ct = two_link_run.series["tip_error"][:t.size], ct.series["tip_error"]
    assert np.array_equal(two_link_run.t[:t.size], t)
    assert e_ct[t <= MOVE2].max() > 4.0 * e_vdc[t <= MOVE2].max()  # measured 1.39 mm vs 0.27 mm
    after = (t >= MOVE2) & (t <= MOVE2 + 0.5)
    assert e_ct[after].max() > 1.3 * e_vdc[after].max()  # measured 2.83e-4 m vs 1.81e-4 m


def test_two_links_fast_move_versus_computed_torque(robot_variant):
    """The same joint move in 1 s instead of 3 s (docs/large_motion.md, "Versus doing nothing"): VDC tracks
    better during the move and in the half second after it, and its link rings less then; after that the
    two laws leave about the same deflection (and 5 s after, computed torque's tip error is the smaller:
    1.7e-8 vs 5.3e-8 m)."""
    fast = {"duration: 3.0, start: 0.0}   #": "duration: 1.0, start: 0.0}   #",
            "duration: 3.0, start: 0.0}     #": "duration: 1.0, start: 0.0}     #"}
    model = robot_variant("two_link_large.yaml", fast).with_overrides(simulation={"duration": 2.5})
    vdc = vdcgraph.simulate(model)
    ct = vdcgraph.simulate(model, controller=RigidComputedTorqueTwoLink.of(model, w_c=5.0))
    assert not vdc.summary["diverged"] and not ct.summary["diverged"]
    t = vdc.t
    during, just_after, later = t <= 1.0, (t >= 1.0) & (t <= 1.5), t >= 1.5

    def peak(r, name, k):
        return float(np.abs(r.series[name][k]).max())

    assert peak(ct, "tip_error", during) > 3.0 * peak(vdc, "tip_error", during)  # measured 14.6 vs 2.61 mm
    assert peak(ct, "tip_error", just_after) > 5.0 * peak(vdc, "tip_error", just_after)  # 4.76 vs 0.69 mm
    assert peak(ct, "link1.yl", just_after) > 2.0 * peak(vdc, "link1.yl", just_after)  # 1.81e-4 vs 5.7e-5 m
    ratio = peak(ct, "link1.yl", later) / peak(vdc, "link1.yl", later)
    assert 0.5 < ratio < 1.5, ratio  # 1.63e-5 vs 1.82e-5 m (to 2.5 s): no advantage left either way


def test_two_links_cut_flows_agree_from_both_sides(two_link_run):
    """The elbow cut's logged V_r, V, F_r on link 1's tip (frame A) and link 2's base (frame B): the wrenches
    are F_A = U F_B, the velocity errors U^T dV_A = dV_B (translation) and dV_B - dV_A = the joint's rate
    error (rotation), so p = (V_r - V).(F_r - F) agrees from both sides for any F with F_A = U F_B."""
    S, t = two_link_run.series, two_link_run.t
    k = t <= MOVE2 + 1.0

    def rows(side, v):
        return np.column_stack([S[f"cut1.{side}.{v}_{q}"][k] for q in CUT_ROWS])

    q = S["cut1.U"][k]
    c, s = np.cos(q), np.sin(q)

    def to_b(v):
        return np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]])

    FA, FB = rows("A", "F_r"), rows("B", "F_r")
    assert np.abs(FB).max() > 0.1  # the cut carries link 2's inertia (N)
    assert np.abs(to_b(FA) - FB).max() <= 1e-12 * np.abs(FB).max()
    assert np.abs(to_b(rows("A", "V_r")) - rows("B", "V_r"))[:, :2].max() <= 1e-12
    dA, dB = rows("A", "V_r") - rows("A", "V"), rows("B", "V_r") - rows("B", "V")
    scale = np.abs(dB[:, :2]).max()
    assert scale > 1e-5
    assert np.abs(to_b(dA)[:, :2] - dB[:, :2]).max() <= 2e-3 * scale  # measured 7.6e-4 (backward differences)
    pA, pB = (dA * FA).sum(axis=1), (dB * FB).sum(axis=1)
    joint = (dB[:, 2] - dA[:, 2]) * FB[:, 2]  # the joint's own term (the rotation rate error times m)
    assert np.abs(pA + joint - pB).max() <= 2e-3 * np.abs(pB).max()
    # The rotation rows differ by the elbow's rate error relative to q_d: the law's (q_r - q_d) rate minus
    # the backward difference (38) of the measured q - q_d.
    C = two_link_run.controller
    q_d = C.desired_angles(C.reference(t))[:, 1, :2]
    rel = S["elbow.q"] - q_d[:, 0]
    rate = np.diff(rel, prepend=rel[0]) / 1e-3
    assert np.abs((dB[:, 2] - dA[:, 2]) - (S["elbow.qd_r"] - q_d[:, 1] - rate)[k])[5:].max() <= 1e-9


def test_two_links_frozen_time_curve():
    """The frozen-time spectral radius along the move (not a certificate; the runs above confirm it)."""
    from vdcgraph.analysis.frozen_time import frozen_time_radius

    curve = frozen_time_radius(vdcgraph.load_robot("two_link_large"), [0.0, 1.5, 3.0])
    assert "NOT a certificate" in curve.text()
    assert (curve.radius < 1.0).all(), curve.text()  # measured 0.998338, 0.999813, 0.998542


def test_rotary_hub_cut_flows_from_both_sides(robot_variant):
    """rotary_large's hub cut from the link's side (its logged required base rate omega_r = ydp_r0 and
    moment m_Br, the lifted hub rate (38)) and from the hub's (its law m_B = m_Br + k_mB LP(omega_r - omega)):
    the logged values are the ones the hub law acts on, so p = (omega_r - omega)(m_Br - m_B) is one number."""
    from vdcgraph.control.filters import lowpass_pole

    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": 1.0})
    r = vdcgraph.simulate(model)
    S = r.series
    assert np.abs(S["yd_r0"]).max() <= 1e-12  # the pin: no lateral required velocity at the base (released)
    omega = np.diff(S["hub.phi"], prepend=S["hub.phi"][0]) / 1e-3
    e = S["ydp_r0"] - omega
    a = lowpass_pole(10.0, 1e-3)
    lp = e.copy()
    for _ in range(4):  # the robot's base_damper: 4 first-order low-passes at 10 Hz
        y, out = 0.0, np.zeros_like(lp)
        for k, v in enumerate(lp):
            y = a * y + (1.0 - a) * v
            out[k] = y
        lp = out
    assert np.abs(S["m_B"] - S["m_Br"] - 2.5 * lp).max() <= 1e-9 * np.abs(S["m_B"]).max()
    p_link = e * (S["m_Br"] - S["m_B"])
    assert np.abs(p_link).max() > 0.0 and np.abs(p_link + 2.5 * e * lp).max() <= 1e-9 * np.abs(p_link).max()


def test_jet_products_and_rotations():
    """The chain law's jet arithmetic: Leibniz products against polynomial products, sin/cos of q(t) = w t + c
    against w^k sin(w t + c + k pi/2), and of a quadratic q(t) against the chain rule written out."""
    import math

    from numpy.polynomial import polynomial as P

    from vdcgraph.control.large_chain import leibniz, sin_cos_jets

    fac = np.array([math.factorial(k) for k in range(6)], dtype=float)
    g, x = np.array([1.0, 2, 3, 4, 5, 6]), np.array([0.5, -1, 2, 0.3, 1, 2])
    assert np.abs(leibniz(g) @ x - P.polymul(g / fac, x / fac)[:6] * fac).max() <= 1e-12
    w, c0 = 0.8, 0.3
    s, c = sin_cos_jets(np.array([c0, w, 0, 0, 0, 0]))
    k = np.arange(6)
    assert np.abs(s - w**k * np.sin(c0 + k * np.pi / 2)).max() <= 1e-15
    assert np.abs(c - w**k * np.cos(c0 + k * np.pi / 2)).max() <= 1e-15
    a, b = 0.7, 0.4  # q = c0 + a t + b t^2 at t = 0: (sin q)'' = cos q q'' - sin q q'^2
    s, c = sin_cos_jets(np.array([c0, a, 2 * b, 0, 0, 0]))
    assert s[2] == pytest.approx(np.cos(c0) * 2 * b - np.sin(c0) * a**2, rel=1e-14)
    assert s[3] == pytest.approx(-np.sin(c0) * a * 2 * b * 3 - np.cos(c0) * a**3, rel=1e-14)
