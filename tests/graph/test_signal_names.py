"""One rule for the names of the measured signals (graph.signals), used by the plant, the solver and the
viewer alike (issue 11: the rule was written three ways and two of them were wrong)."""

from __future__ import annotations

import warnings

import numpy as np

import vdcgraph
from vdcgraph.graph.load import load_robot_text
from vdcgraph.graph.signals import sensor_names

LOCKED_BEFORE_LINK = """
schema_version: 1
name: locked1
subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  j: {type: revolute_joint, k_q: 0.1, lambda_q: 0.1, locked: true}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, sections: 50}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, j.B], [j.T, link.B], [link.T, tip.B]]
task: {trajectory: {type: rest_to_rest, distance: 0.05, duration: 2.0}}
plant: {elements: 10, zeta: 0.002}
simulation: {duration: 1}
"""

HUB_AND_LINK = """
schema_version: 1
name: hub1
subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  hub: {type: rigid_body, mass: 1.0, inertia: 0.01, tips: {T: 0.1}}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, sections: 50}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, hub.B], [hub.T, link.B], [link.T, tip.B]]
task: {trajectory: {type: rest_to_rest, distance: 0.05, duration: 2.0}}
plant: {elements: 10, zeta: 0.002}
simulation: {duration: 1}
"""


def test_one_link_with_a_locked_joint_runs_like_one_link():
    """A locked joint is a weld: one link, bare names, and the solver finds its measurements."""
    model = load_robot_text(LOCKED_BEFORE_LINK, "locked1.yaml")
    assert sensor_names(model) == ("y0", "yp0", "yl", "ypl")
    r = vdcgraph.simulate(model)
    plain = load_robot_text(LOCKED_BEFORE_LINK.replace("  j: {type: revolute_joint, k_q: 0.1, lambda_q: 0.1, locked: true}\n", "")
                            .replace("[[base.T, j.B], [j.T, link.B]", "[[base.T, link.B]"), "plain.yaml")
    p = vdcgraph.simulate(plain)
    assert not r.diverged
    np.testing.assert_allclose(r["tip_error"], p["tip_error"], rtol=0, atol=1e-12)


def test_hub_and_one_link_viewer_draws_the_link_without_snapshots():
    from vdcgraph.viz.shapes import robot_frames

    model = load_robot_text(HUB_AND_LINK, "hub1.yaml")
    assert "link.y0" in sensor_names(model)
    from vdcgraph.graph.signals import sensor_index

    assert sensor_index(model)[(model.index("link"), "yl")] == sensor_names(model).index("link.yl")
    r = vdcgraph.simulate(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        frames = robot_frames(r, rate_hz=20.0)
    names = [ln.name for ln in frames.links]
    assert names == ["link"]
