"""Active damping paths (issue 17): discretization, the compiled form against the readable one, the log and
the summary's energy, and located errors for bad paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import ROBOTS
from vdcgraph.control import build_controller, compile_linear
from vdcgraph.control.damping import discretize
from vdcgraph.description.damping import BandPass, Ppf
from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot, load_robot_text

PATH = "  base_damper: {type: filtered, order: 4, cutoff: 10.0}   # 4 x first order at 10 Hz on the velocity errors\n"


def _text(damping: str) -> str:
    text = (ROBOTS / "system1_robust.yaml").read_text()
    assert PATH in text
    return text.replace(PATH, PATH + damping)


def test_zoh_is_exact_for_a_first_order_lag():
    a, dT = 37.0, 1e-3
    A, B, C, D = discretize(np.array([a]), np.array([1.0, a]), dT)
    # step response of a / (s + a) sampled: 1 - exp(-a t) (exact under a held input)
    x, y = np.zeros(1), []
    for _ in range(50):
        y.append(float((C @ x + D[:, 0])[0]))
        x = A @ x + B[:, 0]
    t = np.arange(50) * dT
    assert np.allclose(y, 1.0 - np.exp(-a * t), atol=1e-12)


def test_band_pass_is_the_gain_at_its_centre_and_ppf_matches_the_issue():
    bp = BandPass(gain=7.0, frequency=36.0, zeta=0.3)
    num, den = bp.transfer()
    s = 2j * math.pi * 36.0
    assert abs(np.polyval(num, s) / np.polyval(den, s) - 7.0) < 1e-9
    assert abs(np.polyval(num, 10 * s) / np.polyval(den, 10 * s)) < 7.0 * 0.07
    ppf = Ppf(gain=2.0, frequency=30.0, zeta=0.2, corner=5.0)
    wf, wh = 2 * math.pi * 30.0, 2 * math.pi * 5.0
    num, den = ppf.transfer()
    s = 1j * 40.0
    expect = -2.0 * wf**3 * s / ((s + wh) ** 2 * (s * s + 2 * 0.2 * wf * s + wf * wf))
    assert abs(np.polyval(num, s) / np.polyval(den, s) - expect) < 1e-9 * abs(expect)


def test_compiled_equals_readable_and_paths_act():
    model = load_robot(ROBOTS / "system1_damped.yaml")
    fast = build_controller(model)
    readable = build_controller(model, compiled=False)
    probed = compile_linear(readable, n_meas=readable.n_meas, n_u=len(readable.input_names),
                            n_log=len(readable.log_names))
    assert fast.M.shape == probed.M.shape
    assert np.abs(fast.M - probed.M).max() <= 1e-12 * np.abs(fast.M).max()
    bare = load_robot(ROBOTS / "system1_robust.yaml")
    base = build_controller(bare)
    assert fast.n_state > base.n_state and fast.n_log == base.n_log + 2
    assert "damping.f_B" in fast.log_names and "damping.m_B" in fast.log_names


def test_damping_output_is_logged_and_its_work_summed():
    from vdcgraph.simulation import simulate

    model = load_robot(ROBOTS / "system1_damped.yaml")
    res = simulate(model, duration=1.0)
    d = res.series["damping.f_B"]
    assert np.abs(d).max() > 0.0
    s = res.summary
    x = res.series["y0"]
    assert s["damping_energy_f_B"] == pytest.approx(float(np.sum(d[:-1] * np.diff(x))), rel=1e-12)
    assert s["damping_energy"] == pytest.approx(s["damping_energy_f_B"] + s["damping_energy_m_B"])
    # The applied command column includes the path: f_B - damping.f_B is the VDC law's own command.
    bare = simulate(load_robot(ROBOTS / "system1_robust.yaml"), duration=1.0)
    assert "damping_energy" not in bare.summary
    assert np.abs(res.series["f_B"] - d).max() > 0


@pytest.mark.parametrize("damping, where, message", [
    ("  damping:\n    f_B: {type: band_pass, gain: 1, frequency: 600}\n", ":", "Nyquist"),
    ("  damping:\n    f_B: {type: transfer_function, num: [1], den: [1, -2]}\n", ":", "left half-plane"),
    ("  damping:\n    f_B: {type: transfer_function, num: [1, 0, 0], den: [1, 2]}\n", ":", "proper"),
    ("  damping:\n    elbow: {type: band_pass, gain: 1, frequency: 30}\n", ":", "not an actuated channel"),
    ("  damping:\n    f_B: {type: band_pass, gain: -1, frequency: 30}\n", ":", ">= 0"),
    ("  damping:\n    f_B: {type: notch, gain: 1}\n", ":", "not a known damping path type"),
    ("  damping:\n    f_B: {type: band_pass, gain: 1, frequency: 30, mix: {q9: 1}}\n", ":", "not an actuated channel"),
])
def test_bad_paths_are_located_errors(damping, where, message):
    with pytest.raises(ConfigError) as info:
        load_robot_text(_text(damping), "r.yaml")
    text = str(info.value)
    assert message in text, text
    loc = text.split(" ")[0]
    file, line, col = loc.rstrip(":").split(":")[:3]
    assert file == "r.yaml" and int(line) > 40 and int(col) >= 1, text


def test_a_user_transfer_function_equals_the_same_band_pass():
    w = 2 * math.pi * 30.0
    a = load_robot_text(_text("  damping:\n    f_B: {type: band_pass, gain: 3, frequency: 30, zeta: 0.4}\n"), "a.yaml")
    b = load_robot_text(_text(f"  damping:\n    f_B: {{type: transfer_function, num: [{3 * 0.8 * w!r}, 0], "
                              f"den: [1, {0.8 * w!r}, {w * w!r}]}}\n"), "b.yaml")
    Ma, Mb = build_controller(a).M, build_controller(b).M
    assert np.allclose(Ma, Mb, rtol=1e-9, atol=1e-9 * np.abs(Ma).max())


def test_a_static_gain_path_has_no_state():
    """A transfer function of degree 0 is a gain: no filter state (tf2ss's realization would add one at s = 0,
    a unit eigenvalue of the closed loop that stability would have to set aside)."""
    from vdcgraph.analysis.stability import stability

    A, B, C, D = discretize(np.array([0.0, 3.0]), np.array([2.0]), 1e-3)
    assert A.shape == (0, 0) and B.shape == (0, 1) and C.shape == (1, 0) and D[0, 0] == 1.5
    model = load_robot_text(_text("  damping: {f_B: {type: transfer_function, num: [0.5], den: [1.0]}}\n"), "g.yaml")
    bare = load_robot(ROBOTS / "system1_robust.yaml")
    assert build_controller(model).n_state == build_controller(bare).n_state
    rep = stability(model)
    assert rep.verdict == "stable" and len(rep.structural) == 2
