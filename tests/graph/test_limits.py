"""What the solver cannot do is a located error when the robot is read (issue 11: ``validate`` said ok and
``simulate`` failed later), and the CLI reports it like any bad input (exit 2, no traceback)."""

from __future__ import annotations

import pytest

from vdcgraph.cli import main
from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot_text

HEAD = "schema_version: 1\nname: t\n"
ONE = HEAD + """subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, K_V}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, link.B], [link.T, tip.B]]
CONTROLLER
"""


def _errors(text: str) -> list[str]:
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "x.yaml")
    return str(info.value).splitlines()


def _line_of(text: str, needle: str) -> int:
    return text[: text.index(needle)].count("\n") + 1


def test_tip_lowpass_with_the_series_is_refused_where_it_is_written():
    text = ONE.replace(", K_V", "").replace("CONTROLLER", "controller:\n  propagation: series\n"
                                                          "  tip_lowpass: {order: 2, cutoff: 5.0}")
    (line,) = _errors(text)
    assert line.startswith(f"x.yaml:{_line_of(text, '{order: 2')}:")
    assert "controller.tip_lowpass" in line and "jet_cutoff" in line
    ok = text.replace("propagation: series", "propagation: marching")
    assert load_robot_text(ok, "x.yaml").controller.tip_lowpass is not None


def test_k_v_needs_the_marching():
    text = ONE.replace("K_V", "k_v: 0.05").replace("CONTROLLER", "controller: {propagation: series}")
    (line,) = _errors(text)
    assert line.startswith(f"x.yaml:{_line_of(text, '0.05')}:") and "subsystems.link.k_v" in line
    assert "(got 0.05)" in line
    load_robot_text(text.replace("propagation: series", "propagation: marching"), "x.yaml")


def test_override_to_the_series_is_checked_too():
    model = load_robot_text(ONE.replace("K_V", "k_v: 0.05").replace("CONTROLLER", "controller: {propagation: marching}"),
                            "x.yaml")
    with pytest.raises(ConfigError, match="k_v > 0 needs propagation: marching"):
        model.with_overrides(controller={"propagation": "series"})


TREE = HEAD + """subsystems:
  base: {type: base, actuation: ACT, k_mB: 2.5}
  hub: {type: rigid_body, mass: 1.0, inertia: 0.1, tips: {T: 0.1, S: -0.1}}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5}
  side: {type: flexible_link, rho: 0.95, EI: 500, length: 0.5}
  side2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.5}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, hub.B], [hub.T, link.B], [hub.S, side.B], [side.T, side2.B], [link.T, tip.B]]
"""


def test_topology_limits_are_located_at_the_subsystem():
    lines = _errors(TREE.replace("ACT", "pivot"))  # (a pivot takes no k_fB: none is given)
    assert any(f"x.yaml:{_line_of(TREE, '  side:') }:" in ln and "free appendage" in ln for ln in lines), lines
    assert any("subsystems.base.actuation" in ln and "pivot base with rigid bodies" in ln for ln in lines), lines


def test_end_effector_on_a_rigid_body_is_refused():
    text = HEAD + """subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5}
  payload: {type: rigid_body, mass: 1.0, inertia: 0.1, tips: {T: 0.1}}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, link.B], [link.T, payload.B], [payload.T, tip.B]]
"""
    (line,) = _errors(text)
    assert line.startswith(f"x.yaml:{_line_of(text, '  tip:')}:") and "tip of a flexible link" in line


def test_validate_reports_a_limit_with_exit_2(tmp_path, capsys):
    p = tmp_path / "lp.yaml"
    p.write_text(ONE.replace(", K_V", "").replace("CONTROLLER", "controller:\n  tip_lowpass: {order: 2, cutoff: 5.0}"))
    assert main(["validate", str(p)]) == 2
    err = capsys.readouterr().err
    assert "controller.tip_lowpass" in err and "Traceback" not in err


def test_a_joint_damper_above_nyquist_is_refused_where_it_is_written():
    """As controller.base_damper's: the joint damper's low-pass is sampled at dt (before: accepted, and its
    pole exp(-2 pi f_c dt) taken for a cutoff the sampled loop cannot have)."""
    from tests.conftest import ROBOTS

    text = (ROBOTS / "two_link_arm.yaml").read_text().replace("cutoff: 10.0}   # 4 x", "cutoff: 600.0}   # 4 x")
    (line,) = _errors(text)
    assert line.startswith(f"x.yaml:{_line_of(text, '600.0')}:") and "subsystems.joint" in line
    assert "Nyquist" in line and "(got 600)" in line


REDUNDANT = HEAD + """subsystems:
  base: {type: base, actuation: free, k_fB: 5.0, k_mB: 2.5}
  j: {type: revolute_joint, k_q: 1.0, lambda_q: 1.0}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections: [[base.T, j.B], [j.T, link.B], [link.T, tip.B]]
controller: {type: open_loop}
"""


def test_a_joint_that_turns_with_the_base_is_refused_where_it_is_written():
    """Before: validate said ok and simulate died in scipy's eigh (LinAlgError: the mass matrix is singular,
    the base's slope and the joint's q turn the link the same way)."""
    (line,) = _errors(REDUNDANT)
    assert line.startswith(f"x.yaml:{_line_of(REDUNDANT, '  j:')}:") and "subsystems.j" in line
    assert "duplicates that of base" in line and "singular" in line
    load_robot_text(REDUNDANT.replace("actuation: free, k_fB: 5.0, k_mB: 2.5", "actuation: clamped"), "x.yaml")
    ok = load_robot_text(REDUNDANT.replace("k_q: 1.0, lambda_q: 1.0", "locked: true"), "x.yaml")
    with pytest.raises(ConfigError, match="duplicates that of base"):
        ok.with_params(j={"locked": False, "k_q": 1.0, "lambda_q": 1.0})


def test_a_type_without_a_plant_model_is_refused_at_validate(hub_type):
    import dataclasses

    from tests.graph.test_model_compile import BRANCH
    from vdcgraph.subsystems import Behaviour, register

    register(dataclasses.replace(hub_type, behaviour=Behaviour()), replace=True)
    (line,) = _errors(BRANCH)
    assert line.startswith(f"x.yaml:{_line_of(BRANCH, 'test_hub')}:") and "no model of subsystem type 'test_hub'" in line
