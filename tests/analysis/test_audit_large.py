"""The audit of large-motion runs (issue 15's Audit item, docs/theory.md section 6b "Audit"): every inner cut
from both sides on the law's values and with the plant's actual wrench, the hub law and port, the joint, the end
effector's budget and every link's budget (judged); the sum of nu (reported, not judged)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis import audit_large
from vdcgraph.analysis.audit import audit


@pytest.fixture(scope="module")
def two_link():
    return audit(vdcgraph.load_robot("two_link_large"), 1.0)


def test_two_link_large_cut_flows_agree_from_both_sides(two_link):
    r = two_link
    assert r.meta["scope"] == audit_large.SCOPE and "sum of nu" in r.meta["not_audited"]
    assert "scope: large-motion audit" in r.text()
    c = r.check("cut.1")
    assert c.verdict == "pass", c.reason
    assert c.details["wrench_rel"] < 1e-9 and c.details["power_rel"] < 0.02 and c.details["scale_J"] > 1e-6
    assert r.check("hub.law").value < 1e-6 and r.verdict == "pass"


def test_two_link_large_cut_with_the_actual_wrench(two_link):
    """p_B of link 2 - p_T of link 1 with the plant's force on link 2 (its momentum rate) and the motor torque
    equals the joint's term: the actual wrench's part of the cut flow, from both sides."""
    c = two_link.check("cut.1.actual")
    assert c.verdict == "pass", c.reason
    assert c.details["power_rel"] < 0.02 and c.details["scale_J"] > 1e-7
    j = two_link.check("joint.elbow.dissipation")
    assert j.verdict in ("pass", "warn") and j.details["gross_J"] > 0.0


def test_flow_subintervals_follow_the_stiffest_mode():
    """sub: the least even count >= 4 with omega_max dT / sub <= MAX_TURN; rotary_large keeps its 8, the chain
    (its joints' massless roots, 54624 rad/s) gets 32."""
    from vdcgraph.plant import build_plant

    got = {}
    for name in ("rotary_large", "two_link_large"):
        m = vdcgraph.load_robot(name)
        got[name] = audit_large.flow_subintervals(build_plant(m).max_frequency(), float(m.simulation.dt))
    assert got == {"rotary_large": 8, "two_link_large": 32}
    assert audit_large.flow_subintervals(1.0, 1e-3) == 4


def test_chain_link_budgets_are_judged_and_pass(two_link):
    """Each link of the chain closes its budget on the sub-intervals its stiffest mode asks for (1 s: link1
    about 0.05 %, link2 0.4 % of their power scale; on 8 sub-intervals link2 was 34 %, on 16 11 %)."""
    for name in ("link1", "link2"):
        b = two_link.check(f"budget.{name}")
        assert b.details["judged"] is True and b.details["sub"] == 32
        assert b.verdict == "pass" and b.value < 0.02, b.reason
        assert b.details["nu_max_J"] > 0.0 and b.details["power_scale_J"] > 0.0
    assert "nu.link1" in two_link.series and two_link.series["nu.total"].min() >= 0.0
    assert two_link.check("global.nu").details["judged"] is False


def test_a_wrong_frame_transform_fails_the_cut(monkeypatch):
    """The check can fail: the joint angle with the wrong sign (frame A's rows turned the other way)."""
    turn = audit_large._to_b
    monkeypatch.setattr(audit_large, "_to_b", lambda v, q: turn(v, -q))
    r = audit(vdcgraph.load_robot("two_link_large"), 0.5)
    assert r.check("cut.1").verdict == "fail" and r.check("cut.1").details["wrench_rel"] > 0.1


@pytest.mark.slow
def test_a_wrong_plant_velocity_fails_the_actual_cut(monkeypatch):
    """The actual-wrench check can fail: the links' deflection rates read at half their value (link 1's tip
    then moves differently from link 2's base). Any actual force F_A = U F_B passes it (Newton's third law is
    built in); what it checks is the two sides' velocity errors against it and the motor torque's moment."""
    from vdcgraph.plant.large_motion import LargeMotionPlant

    points = LargeMotionPlant.link_points

    def half_rate(self, x, link, fields):
        out = points(self, x, link, fields)
        return out | {"wt": 0.5 * out["wt"]}

    monkeypatch.setattr(LargeMotionPlant, "link_points", half_rate)
    r = audit(vdcgraph.load_robot("two_link_large"), 0.5)
    assert r.check("cut.1.actual").verdict != "pass", r.check("cut.1.actual").reason


def _rotary(monkeypatch=None, law_rho=1.0):
    """rotary_large audited over 1 s; with ``law_rho`` != 1 the law's series (its required field from the tip to
    the base, hence its base moment m_Br) is built with that multiple of the link's rho: a mutated link law."""
    if law_rho != 1.0:
        from vdcgraph.control import large_motion
        from vdcgraph.control.series import series_jet_transfer

        build = large_motion.build_graph_solver

        def mutated(model, dT):
            s = build(model, dT)
            for ln in s.links:
                ln.T = series_jet_transfer(s.K, law_rho * ln.rho, ln.EI, ln.length)
            return s

        monkeypatch.setattr(large_motion, "build_graph_solver", mutated)
    return audit(vdcgraph.load_robot("rotary_large"), 1.0)


def test_rotary_large_hub_law_port_and_budgets():
    r = _rotary()
    assert r.check("hub.law").verdict == "pass" and r.check("hub.law").value < 1e-6
    assert r.check("outer.hub").details["gross_J"] > 0.0
    assert not [c for c in r.checks if c.kind == "cut"]  # one link on a pivot: no inner cut
    assert np.isfinite(r.check("outer.hub").value)
    b = r.check("budget.link")  # judged: it closes (0.32 % over 3 s; the plant's own step 0.05 %)
    assert b.details["judged"] is True and b.verdict == "pass" and b.value < 0.02, b.reason
    assert b.details["nu_max_J"] > 0.0 and b.details["scale_J"] > 1e-6
    assert "pass  budget.link" in r.text()
    assert r.check("budget.tip").verdict == "pass" and r.verdict == "pass"


def test_a_mutated_link_law_fails_its_budget(monkeypatch):
    """The link budget can fail: the law's required field built with half the link's rho (its base moment no
    longer the field's) leaves nu's rate unbalanced; the hub law's identity still holds (it is the hub's)."""
    r = _rotary(monkeypatch, law_rho=0.5)
    assert r.check("hub.law").verdict == "pass"
    b = r.check("budget.link")
    assert b.verdict != "pass" and b.value > 0.02, b.reason


def test_a_mutated_chain_link_law_fails_that_links_budget(monkeypatch):
    """A chain's judged budget can fail, at the responsible link: link2's series built with half its rho (its
    required field, hence the wrench it asks of the elbow, no longer its dynamics') fails budget.link2 (0.5 s: 97 %
    of its power scale) while link1's budget and the elbow cut's two sides still agree."""
    from vdcgraph.control import large_motion
    from vdcgraph.control.series import series_jet_transfer

    build = large_motion.build_chain_controller

    def mutated(model, dT):
        s = build(model, dT)
        ln = s.links[1]
        ln.T = series_jet_transfer(int(model.controller.series_order), 0.5 * ln.rho, ln.EI, ln.length)
        return s

    monkeypatch.setattr(large_motion, "build_chain_controller", mutated)
    r = audit(vdcgraph.load_robot("two_link_large"), 0.5)
    assert r.check("budget.link2").verdict == "fail" and r.check("budget.link2").value > 0.25
    assert r.check("budget.link1").verdict == "pass" and r.check("cut.1").verdict == "pass"
