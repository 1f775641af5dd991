"""The end effector's tip wrench gains (49)-(50) and the ``disturbances:`` section: accepted, defaulted,
refused with a location."""

from __future__ import annotations

from desc_helpers import VALID, at, errors

from vdcgraph.description.sections import ConstantSignal, Disturbance, RampSignal
from vdcgraph.graph.load import load_robot_text


def test_tip_wrench_gains_default_to_zero_and_are_read():
    m = load_robot_text(VALID, "x.yaml")
    p = m.subsystem("tip").params
    assert (p.k_fv, p.k_fI, p.k_mv, p.k_mI) == (0.0, 0.0, 0.0, 0.0)
    text = VALID.replace("    lambda_m: 1.0\n", "    lambda_m: 1.0\n    k_fv: 1e-3\n    k_fI: 0.01\n"
                                                 "    k_mv: 5.7e-5\n    k_mI: 0.057\n")
    p = load_robot_text(text, "x.yaml").subsystem("tip").params
    assert (p.k_fv, p.k_fI, p.k_mv, p.k_mI) == (1e-3, 0.01, 5.7e-5, 0.057)  # 1e-3 read as a number


def test_negative_tip_wrench_gain_is_a_located_error():
    text = VALID.replace("    lambda_m: 1.0\n", "    lambda_m: 1.0\n    k_fI: -0.01\n")
    lines = errors(text)
    assert len(lines) == 1
    assert lines[0].startswith(at(text, "-0.01") + ": subsystems.tip.k_fI")
    assert "(got -0.01)" in lines[0]


def test_disturbances_section():
    text = VALID + ("disturbances:\n  push:\n    port: tip.B\n    force: {type: ramp, value: 1e-3, duration: 2}\n"
                    "  twist:\n    port: link.T\n    moment: {type: sine, amplitude: 0.1, frequency: 2}\n")
    m = load_robot_text(text, "x.yaml")
    assert m.disturbances["push"] == Disturbance(port="tip.B", force=RampSignal(value=1e-3, duration=2.0))
    assert m.disturbances["twist"].force == ConstantSignal()
    assert load_robot_text(VALID, "x.yaml").disturbances == {}
    assert m.to_dict()["disturbances"]["push"]["force"]["type"] == "ramp"


def test_disturbance_errors_are_located():
    text = VALID + ("disturbances:\n  a:\n    port: tipp.B\n  b:\n    port: link.X\n  c:\n    port: base.T\n"
                    "  d:\n    port: tip.B\n    force: {type: ramp, value: 1.0, duration: 0}\n  e:\n    port: nodot\n")
    lines = errors(text)
    assert any(ln.startswith(at(text, "tipp.B") + ": disturbances.a.port") and "did you mean 'tip'" in ln
               for ln in lines), lines
    assert any(ln.startswith(at(text, "link.X") + ": disturbances.b.port") and "no port 'X'" in ln for ln in lines)
    assert any(ln.startswith(at(text, "base.T", nth=1) + ": disturbances.c.port") and "is the base" in ln for ln in lines)
    assert any("disturbances.d.force.duration" in ln and "(got 0)" in ln for ln in lines), lines
    assert any(ln.startswith(at(text, "nodot") + ": disturbances.e.port") for ln in lines)
