"""The cut-flow audit of large-motion runs (issue 15's Audit item): every inner cut from both sides, the hub
law and the hub port, labelled as what it is (the budgets need the plant's internal cut wrenches)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis import audit_large
from vdcgraph.analysis.audit import audit


@pytest.fixture(scope="module")
def two_link():
    return audit(vdcgraph.load_robot("two_link_large"), 3.0)


def test_two_link_large_cut_flows_agree_from_both_sides(two_link):
    r = two_link
    assert r.meta["scope"] == audit_large.SCOPE and "budgets" in r.meta["not_audited"]
    assert "scope: cut-flow audit" in r.text()
    c = r.check("cut.1")
    assert c.verdict == "pass", c.reason
    assert c.details["wrench_rel"] < 1e-9 and c.details["power_rel"] < 0.02 and c.details["scale_J"] > 1e-5
    assert r.check("hub.law").value < 1e-6 and r.verdict == "pass"


def test_a_wrong_frame_transform_fails_the_cut(monkeypatch):
    """The check can fail: the joint angle with the wrong sign (frame A's rows turned the other way)."""
    turn = audit_large._to_b
    monkeypatch.setattr(audit_large, "_to_b", lambda v, q: turn(v, -q))
    r = audit(vdcgraph.load_robot("two_link_large"), 3.0)
    assert r.check("cut.1").verdict == "fail" and r.check("cut.1").details["wrench_rel"] > 0.1


def test_rotary_large_hub_law_and_port():
    r = audit(vdcgraph.load_robot("rotary_large"), 1.0)
    assert r.check("hub.law").verdict == "pass" and r.check("hub.law").value < 1e-6
    assert r.check("outer.hub").details["gross_J"] > 0.0
    assert not [c for c in r.checks if c.kind == "cut"]  # one link on a pivot: no inner cut
    assert np.isfinite(r.check("outer.hub").value)
