"""The multi-link subsystem types in YAML: revolute_joint, rigid_body (per-instance tip ports),
flexible_link orientation, and task.joints."""

from __future__ import annotations

import dataclasses

import pytest
from desc_helpers import errors

from vdcgraph.description.sections import FilteredDamper, Hold, RestToRest
from vdcgraph.graph.load import load_robot_text
from vdcgraph.subsystems import SUBSYSTEM_TYPES

HEAD = """\
schema_version: 1
name: t
subsystems:
  base: {type: base, k_fB: 1.0, k_mB: 1.0}
"""
LINK = "{type: flexible_link, rho: 0.95, EI: 500, length: 0.75}"


def arm(joint: str = "{type: revolute_joint, k_q: 0.1, lambda_q: 0.1}", task: str = "") -> str:
    return (HEAD + f"  a: {LINK}\n  j: {joint}\n  b: {LINK}\n  tip: {{type: end_effector, lambda_f: 0.1, "
            "lambda_m: 0.1}\nconnections:\n  - [base.T, a.B]\n  - [a.T, j.B]\n  - [j.T, b.B]\n  - [b.T, tip.B]\n"
            + task)


def hub(tips: str = "{L: -0.5, R: 0.5}", more: str = "", cons: str = "") -> str:
    return (HEAD + f"  hub: {{type: rigid_body, mass: 50, inertia: 10, tips: {tips}{more}}}\n"
            f"  left: {{type: flexible_link, rho: 2, EI: 1e4, length: 3, orientation: -1}}\n"
            f"  right: {LINK}\n"
            "connections:\n  - [base.T, hub.B]\n  - [hub.L, left.B]\n  - [hub.R, right.B]\n" + cons
            + "controller: {type: open_loop}\n")  # no end effector: a plant without a VDC task


def test_revolute_joint_defaults_and_task_joints():
    m = load_robot_text(arm(task="task:\n  joints:\n    j: {type: rest_to_rest, distance: 0.2, duration: 2}\n"))
    j = m.subsystem("j")
    assert j.type == "revolute_joint" and j.tip_ports == ("T",)
    assert j.params.damper == FilteredDamper(order=4, cutoff=10.0) and j.params.locked is False
    assert m.task.joints == {"j": RestToRest(distance=0.2, duration=2.0, start=0.0)}
    assert m.task.joint_trajectory("j") == m.task.joints["j"]
    assert load_robot_text(arm()).task.joint_trajectory("j") == Hold()
    # Overrides keep (and re-check) the joints.
    m2 = m.with_overrides(task={"trajectory": {"type": "hold"}})
    assert m2.task.joints == m.task.joints
    assert dataclasses.asdict(m.task)["joints"]["j"]["distance"] == 0.2


def test_joint_gains_required_unless_locked():
    assert errors(arm("{type: revolute_joint, k_q: 0.1}"))[0].endswith(
        "subsystems.j is missing the required key 'lambda_q' (needed for an unlocked joint)")
    m = load_robot_text(arm("{type: revolute_joint, locked: true}"))
    assert m.subsystem("j").params.locked is True


def test_task_joints_must_name_unlocked_joints():
    bad = errors(arm(task="task:\n  joints:\n    a: {type: hold}\n    jj: {type: hold}\n"))
    assert "task.joints.a 'a' is a flexible_link, not a joint (joints: j)" in bad[0]
    assert "task.joints.jj names no subsystem 'jj'; did you mean 'j'?" in bad[1]
    locked = errors(arm("{type: revolute_joint, locked: true}", task="task:\n  joints:\n    j: {type: hold}\n"))
    assert "task.joints.j 'j' is locked" in locked[0]


def test_rigid_body_tip_ports_come_from_its_parameters():
    m = load_robot_text(hub())
    h = m.subsystem("hub")
    assert h.tip_ports == ("L", "R") and h.params.tips == {"L": -0.5, "R": 0.5}
    assert h.params.offset("L") == -0.5 and h.children == (m.index("left"), m.index("right"))
    assert h.tip_cuts == (1, 2)
    assert m.subsystem("left").params.orientation == -1 and m.subsystem("right").params.orientation == 1
    assert SUBSYSTEM_TYPES["rigid_body"].ports_text(h.params) == "B (base), L (tip), R (tip)"
    # A port the body does not declare.
    bad = errors(hub(cons="  - [hub.X, tip.B]\n").replace("  right:", "  tip: {type: end_effector, "
                                                          "lambda_f: 0, lambda_m: 0}\n  right:"))
    assert any("'hub' (rigid_body) has no port 'X' (its ports: B (base), L (tip), R (tip))" in e for e in bad)


@pytest.mark.parametrize("change, message", [
    ("{}", "subsystems.hub.tips must have at least 1 entry (got 0)"),
    ("{B: 0.1}", "subsystems.hub.tips.B is reserved and cannot be a tip port name (reserved: B)"),
    ("{1x: 0.1}", "subsystems.hub.tips.1x is not a valid tip port name"),
    ("{L: far}", "subsystems.hub.tips.L must be a number"),
])
def test_rigid_body_tips_are_checked(change, message):
    assert any(message in e for e in errors(hub(tips=change)))


def test_rigid_body_cross_checks():
    assert any("subsystems.hub.inertia must exceed mass * com^2 = 50 kg m^2" in e
               for e in errors(hub(more=", com: 1.0")))
    assert any("subsystems.hub.k_f has no meaning for a body that is not actuated" in e
               for e in errors(hub(more=", k_f: 1")))
    assert any("subsystems.hub is missing the required key 'k_m' (needed for an actuated body)" in e
               for e in errors(hub(more=", actuated: true, k_f: 1")))
    m = load_robot_text(hub(more=", actuated: true, k_f: 1, k_m: 2"))
    assert (m.subsystem("hub").params.k_f, m.subsystem("hub").params.k_m) == (1.0, 2.0)


def test_orientation_is_plus_or_minus_one():
    assert any("orientation must be +1 or -1 (got 0)" in e
               for e in errors(hub().replace("orientation: -1", "orientation: 0")))
    assert any("orientation must be <= 1 (got 2)" in e
               for e in errors(hub().replace("orientation: -1", "orientation: 2")))
