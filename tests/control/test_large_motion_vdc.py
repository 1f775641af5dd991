"""VDC for a flexible link whose frame turns (docs/theory.md section 6b), on the large-motion plant.

robots/rotary_large.yaml: System I on a pivot turned by pi/2 in 2 s. Issue 15's bars: tip error in the
plane at most 1 mm during the move and 1e-5 m 5 s after it; robust at EI x0.8 / x1.25; the small-motion
limit equals today's linear controller; a rigid computed-torque law leaves the link ringing.
"""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.control import build_controller
from vdcgraph.control.baseline import RigidComputedTorque
from vdcgraph.errors import ConfigError

MOVE = 2.0  # [s] the move's duration
SETTLED = MOVE + 5.0  # [s] 5 s after it


def _errors(result):
    t, e = result.t, result.series["tip_error"]
    return float(e[t <= MOVE].max()), float(e[t >= SETTLED].max())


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


@pytest.mark.parametrize("plant", ["EI_scale: 0.8", "EI_scale: 1.25"])
def test_robust_to_the_stiffness(robot_variant, plant):
    model = robot_variant("rotary_large.yaml", {"zeta: 0.002": f"zeta: 0.002\n  {plant}"})
    r = vdcgraph.simulate(model.with_overrides(simulation={"duration": SETTLED + 0.5}))
    assert not r.summary["diverged"]
    during, after = _errors(r)
    assert during <= 1.0e-3 and after <= 1.0e-5, (during, after)  # measured 8.66e-4 / 3.01e-4; 1.3e-9 / 5.1e-10


def test_compiled_equals_readable(robot_variant):
    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": 1.0})
    slow = vdcgraph.simulate(model, controller=build_controller(model, compiled=False))
    fast = vdcgraph.simulate(model)
    assert np.abs(slow["m_B"] - fast["m_B"]).max() <= 1e-9 * np.abs(fast["m_B"]).max()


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


def test_rigid_computed_torque_leaves_the_link_ringing(robot_variant):
    """Versus doing nothing: the same move under rigid-body computed torque (same plant, same filter)."""
    model = robot_variant("rotary_large.yaml").with_overrides(simulation={"duration": 3.0})
    vdc = vdcgraph.simulate(model)
    ct = vdcgraph.simulate(model, controller=RigidComputedTorque.of(model, w_c=5.0))
    after = vdc.t >= MOVE
    ring_vdc, ring_ct = (float(np.abs(r.series["yl"][after]).max()) for r in (vdc, ct))
    assert ring_ct > 4.0 * ring_vdc, (ring_ct, ring_vdc)  # measured 1.04e-4 m vs 1.46e-5 m
    assert ct.series["tip_error"][~after].max() > 5.0 * vdc.series["tip_error"][~after].max()  # 6.3 vs 0.52 mm


def test_what_is_not_supported_is_refused_located(robot_variant):
    with pytest.raises(ConfigError) as err:
        robot_variant("rotary_large.yaml", {"actuation: pivot ": "actuation: free\n    k_fB: 1\n   "})
    msg = str(err.value)
    assert "rotary_large.yaml:" in msg and "plant.model" in msg and "free base" in msg and "open_loop" in msg


def test_stability_and_audit_refuse_the_large_motion_plant_located(capsys):
    from vdcgraph.cli import main

    for command in ("stability", "audit"):
        assert main([command, "rotary_large"]) == 2
        err = capsys.readouterr().err
        assert "rotary_large.yaml" in err and "small_motion" in err and "Traceback" not in err
