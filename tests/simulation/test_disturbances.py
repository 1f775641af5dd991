"""External loads (``disturbances:``) act on the plant only; the tip wrench laws' integral terms (49)-(50)
remove the steady tip error such a load leaves under the law without them."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.stability import stability

PUSH = ("\ndisturbances:\n  push:\n    port: tip.B\n"
        "    force: {type: ramp, value: 1.0e-3, start: 0.5, duration: 1.0}   # [N]\n")


FREE_LINK = """
schema_version: 1
name: pushed
subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, link.B], [link.T, tip.B]]
controller: {type: open_loop}
plant: {elements: 20, flexible_modes: all}
disturbances:
  push: {port: tip.B, force: {type: constant, value: 2.0e-3}}
"""


def test_constant_tip_force_moves_the_mass_centre_as_newton_says():
    """Open loop, no actuator input, a constant lateral force F at the free tip: the mass centre of the
    1.5 m link moves as F t^2 / (2 rho l), however it bends (the robot's momentum)."""
    from vdcgraph.graph.load import load_robot_text

    model = load_robot_text(FREE_LINK, "pushed.yaml")
    r = vdcgraph.simulate(model, duration=0.5, snapshot_every=250)
    k, state = int(r.snapshots["k"][-1]), r.snapshots["x"][-1]  # the state at t_k: loaded over [0, t_k)
    x = np.linspace(0.0, 1.5, 601)
    y = r.plant.field_operator(0, x) @ state[: r.plant.n_modes]
    centre = np.trapezoid(y, x) / 1.5
    t = k * model.simulation.dt
    assert t == pytest.approx(0.5)
    assert centre == pytest.approx(2.0e-3 * t**2 / (2.0 * 0.95 * 1.5), rel=1e-6)
    assert np.ptp(y) > 1e-3 * abs(centre)  # and it does bend: the load is at the tip, not at the centre


def _hold(robot_variant, extra_replacements=None):
    repl = {"distance: 0.1 ": "distance: 0.0 "}
    repl.update(extra_replacements or {})
    return robot_variant("system1_robust.yaml", repl, extra=PUSH)


def _steady(model, T):
    r = vdcgraph.simulate(model, duration=T)
    assert not r.diverged
    e = r["tip_error"]
    return float(np.abs(e[-1])), float(np.ptp(e[int(0.8 * e.size):]))


@pytest.mark.slow
def test_integral_terms_remove_the_steady_tip_error(robot_variant):
    """A 1 mN tip force held on System I (robust law, holding the tip at 0): without k_fI, k_mI the tip
    settles at a constant error; with them the error decays at the integral mode's certified rate
    (Table 1's k_fI, k_mI: about -1.4e-3 /s, slow) and vanishes with larger integral gains."""
    T = 40.0
    none = _hold(robot_variant, {"k_fI: 0.01 ": "k_fI: 0.0  ", "k_mI: 0.057 ": "k_mI: 0.0   "})
    e_none, drift = _steady(none, T)
    assert e_none > 1e-3 and drift < 0.05 * e_none  # a steady error that stays (the 0.1 /s loops settle)
    table1 = _hold(robot_variant)
    e_t1, _ = _steady(table1, T)
    assert e_t1 < 0.5 * e_none
    fast = _hold(robot_variant, {"k_fI: 0.01 ": "k_fI: 3.0  ", "k_mI: 0.057 ": "k_mI: 17.1  "})
    assert stability(fast).verdict == "stable"
    e_fast, _ = _steady(fast, T)
    assert e_fast < 1e-2 * e_none


def test_audit_refuses_disturbances_with_a_clear_error():
    from vdcgraph.analysis.audit import audit
    from vdcgraph.errors import ConfigError
    from vdcgraph.graph.load import load_robot_text

    with pytest.raises(ConfigError, match="does not model external loads"):
        audit(load_robot_text(FREE_LINK, "pushed.yaml"), 0.1)
