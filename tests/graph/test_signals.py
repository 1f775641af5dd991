"""Neutral signal naming shared by plant and controller (vdcgraph.graph.signals)."""

from __future__ import annotations

import pytest

import vdcgraph
from vdcgraph.graph.load import load_robot_text
from vdcgraph.graph.signals import input_names, input_signals, sensor_names, sensor_signals


def test_single_link_keeps_the_bare_names():
    m = vdcgraph.load_robot("paper_system1")
    assert sensor_names(m) == ("y0", "yp0", "yl", "ypl")
    assert input_names(m) == ("f_B", "m_B")
    assert [s.unit for s in sensor_signals(m)] == ["m", "rad", "m", "rad"]


def test_two_link_arm():
    m = vdcgraph.load_robot("two_link_arm")
    assert sensor_names(m) == tuple(f"link{i}.{q}" for i in (1, 2) for q in ("y0", "yp0", "yl", "ypl")) + \
        ("joint.q",)
    assert input_names(m) == ("f_B", "m_B", "joint.tau")
    tau = input_signals(m)[-1]
    assert (tau.subsystem, tau.quantity, tau.unit) == (m.index("joint"), "tau", "N m")


def test_welded_pair_and_rotary_arm():
    assert sensor_names(vdcgraph.load_robot("welded_pair"))[:4] == ("half1.y0", "half1.yp0", "half1.yl",
                                                                    "half1.ypl")
    assert input_names(vdcgraph.load_robot("rotary_arm")) == ("m_B",)


def test_spacecraft_bodies_after_links_in_base_to_tip_order():
    m = vdcgraph.load_robot("spacecraft")
    names = sensor_names(m)
    assert names[:4] == ("left.y0", "left.yp0", "left.yl", "left.ypl")
    assert names[4:8] == ("right.y0", "right.yp0", "right.yl", "right.ypl")
    assert names[8:] == ("hub.w", "hub.theta")


def test_chain10_counts_and_order():
    m = vdcgraph.load_robot("chain10")
    names = sensor_names(m)
    assert len(names) == 49 and names[-9:] == tuple(f"joint{i}.q" for i in range(1, 10))
    assert input_names(m) == ("f_B", "m_B") + tuple(f"joint{i}.tau" for i in range(1, 10))


@pytest.mark.parametrize("base, inputs", [
    ("{type: base, actuation: clamped}", ()),
    ("{type: base, actuation: pivot, k_mB: 1}", ("m_B",)),
])
def test_locked_joints_clamped_base_and_actuated_bodies(base, inputs):
    text = f"""
schema_version: 1
name: t
subsystems:
  base: {base}
  body: {{type: rigid_body, mass: 1, inertia: 1, tips: {{T: 0.1}}, actuated: true, k_f: 1, k_m: 1}}
  a: {{type: flexible_link, rho: 1, EI: 1, length: 1}}
  j: {{type: revolute_joint, locked: true}}
  b: {{type: flexible_link, rho: 1, EI: 1, length: 1}}
connections:
  - [base.T, body.B]
  - [body.T, a.B]
  - [a.T, j.B]
  - [j.T, b.B]
controller: {{type: open_loop}}   # the plant's signals only: no task, and rigid bodies on a pivot or clamp
"""
    m = load_robot_text(text)
    assert input_names(m) == inputs + ("body.f", "body.m")
    assert sensor_names(m) == tuple(f"{n}.{q}" for n in "ab" for q in ("y0", "yp0", "yl", "ypl")) + \
        ("body.w", "body.theta")
