"""Certification over a plant set and the damping metric (issue 17), on the bundled damped robots.

The Done-when of issue 17, checked on the tuned files as they are (the tuning itself is not run here):
worst-case mode-1 damping >= 0.05 over the 59 members (3 x 3 grid + 50 random; System II: 77, its grid
and samples also over a payload of 0 to 4 kg), every member certified
stable with vibration growth <= -0.05 /s; the standard move's max tip error within 10 % of the untuned
law's; after a base impulse the tip vibration falls 10x at least 10 times faster than untuned.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tests.conftest import ROBOTS
from vdcgraph import control
from vdcgraph import plant as plant_mod
from vdcgraph.analysis.plant_set import (
    certify_plant_set,
    closed_loop,
    eigen,
    flexible_hz,
    impulse_decay,
    mode_damping,
)
from vdcgraph.analysis.stability import closed_loop_matrix, stability
from vdcgraph.cli import main
from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot, load_robot_text

DAMPED = ["system1_damped", "system2_damped"]


def _untuned(model):
    return dataclasses.replace(model, controller=dataclasses.replace(model.controller, damping={}))


def test_matrix_closed_loop_equals_the_stepped_one():
    model = load_robot(ROBOTS / "system1_damped.yaml")
    P, C = plant_mod.build_plant(model), control.build(model)
    A1, _ = closed_loop_matrix(P, C)
    A2 = closed_loop(P, C)
    assert np.abs(A1 - A2).max() <= 1e-12 * np.abs(A1).max()


def test_metric_is_the_plant_damping_without_paths():
    model = load_robot(ROBOTS / "system1_robust.yaml")
    P, C = plant_mod.build_plant(model), control.build(model)
    lam, part = eigen(closed_loop(P, C))
    z = mode_damping(lam, P.dt, flexible_hz(P, 2), 0.3, part, P.omega / (2 * math.pi))
    flex = stability(model).flexible_modes
    assert z[0] == pytest.approx(flex[0]["closed_loop_zeta"], rel=1e-6)
    assert z[1] == pytest.approx(flex[1]["closed_loop_zeta"], rel=1e-6)
    assert abs(z[0] - 0.002) < 5e-4  # the plant's own zeta: the robust law barely damps mode 1
    # without the participation filter, modes above Nyquist aliased into the band count (lower values)
    assert mode_damping(lam, P.dt, flexible_hz(P, 1), 0.3)[0] <= z[0]


def test_members_grid_and_samples():
    model = load_robot(ROBOTS / "system1_damped.yaml")
    members = model.plant_set.members(model.plant)
    assert len(members) == 59
    assert members == model.plant_set.members(model.plant)  # seeded
    assert {(m["zeta"], m["EI_scale"]) for m in members[:9]} == {
        (z, e) for z in (5e-4, 2e-3, 1e-2) for e in (0.8, 1.0, 1.25)}
    for m in members[9:]:
        assert 5e-4 <= m["zeta"] <= 1e-2 and 0.8 <= m["EI_scale"] <= 1.25 and m["rho_scale"] == 1.0


@pytest.mark.parametrize("name", DAMPED)
def test_certified_on_every_member_with_worst_mode1_damping_above_005(name):
    model = load_robot(ROBOTS / f"{name}.yaml")
    rep = certify_plant_set(model)
    assert rep.verdict == "stable", rep.text()
    assert len(rep.members) == {"system1_damped": 59, "system2_damped": 77}[name]  # System II: payloads 0-4 kg
    assert max(m.vibration_growth for m in rep.members) <= -0.05, rep.text()
    assert rep.mode_minimum(0) >= 0.05, rep.text()
    untuned = certify_plant_set(_untuned(model), [m.params for m in rep.members[:9]])
    assert untuned.mode_minimum(0) < 0.005  # the plant's own damping, about


# Issue 17 asks 10x for both (measured: System I 11.8x, System II 22.5x: its PPF pair damps mode 2, a
# quarter of the impulse's tip motion).
IMPULSE_SPEEDUP = {"system1_damped": 10.0, "system2_damped": 10.0}


@pytest.mark.parametrize("name", DAMPED)
def test_tracking_within_ten_percent_and_impulse_ten_times_faster(name):
    from vdcgraph.analysis.tune import impulse_check, tracking_check

    model = load_robot(ROBOTS / f"{name}.yaml")
    track = tracking_check(_untuned(model), model)
    assert track["ratio"] <= 1.10, track
    imp = impulse_check(_untuned(model), model)
    assert math.isfinite(imp["tuned_t10"])
    assert imp["speedup"] >= IMPULSE_SPEEDUP[name], {k: v for k, v in imp.items() if k not in ("t", "tuned", "untuned")}


def test_impulse_decay_of_one_lightly_damped_mode():
    # the untuned law leaves mode 1 at about the plant's zeta: 10x in about ln(10) / (zeta omega_1)
    model = load_robot(ROBOTS / "system1_robust.yaml")
    P, C = plant_mod.build_plant(model), control.build(model)
    _, _, t10 = impulse_decay(P, C, duration=12.0)
    w1 = P.omega[P.n_rigid]
    assert 0.5 * math.log(10) / (0.002 * w1) < t10 < 1.5 * math.log(10) / (0.002 * w1)


def test_cli_plant_set(capsys):
    assert main(["stability", str(ROBOTS / "system1_damped.yaml"), "--plant-set"]) == 0
    out = capsys.readouterr().out
    assert "59 of 59 certified stable" in out and "worst member" in out and "least-stable eigenvalue" in out


def test_bad_plant_set_is_located():
    text = (ROBOTS / "system1_damped.yaml").read_text().replace("count: 50", "count: -3")
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "p.yaml")
    assert str(info.value).startswith("p.yaml:") and "count" in str(info.value)
    text = (ROBOTS / "system1_damped.yaml").read_text().replace("{log_uniform: [5.0e-4, 1.0e-2]}",
                                                               "{log_uniform: [0, 1.0e-2]}")
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "p.yaml")
    assert "0 < a" in str(info.value)


def test_tuned_text_writes_the_numbers_over_the_file():
    from vdcgraph.analysis.tune import tuned_text

    model = load_robot(ROBOTS / "system1_damped.yaml")
    changed = {ch: tuple(dataclasses.replace(p, gain=2.5 * p.gain, frequency=p.frequency * 1.1) for p in paths)
               for ch, paths in model.controller.damping.items()}
    text = tuned_text(model, changed)
    assert text.count("\n") == model.source_text.count("\n") and "# mode 1 [N s/m" in text
    again = load_robot_text(text, "t.yaml").controller.damping
    for ch, paths in changed.items():
        for p, q in zip(paths, again[ch]):
            assert q.gain == pytest.approx(p.gain, rel=1e-5) and q.frequency == pytest.approx(p.frequency, rel=1e-5)
            assert q.mix == p.mix and q.zeta == p.zeta


def test_optimize_keeps_the_paths_and_does_not_get_worse():
    from vdcgraph.analysis.tune import optimize

    model = load_robot(ROBOTS / "system1_damped.yaml")
    nominal = [{"EI_scale": 1.0, "rho_scale": 1.0, "zeta": 0.002}]
    _, f_start, _ = optimize(model, max_evals=1, members=nominal)
    tuned, f_tuned, n = optimize(model, max_evals=12, members=nominal)
    assert set(tuned) == set(model.controller.damping) and n >= 12
    assert [type(p) for p in tuned["f_B"]] == [type(p) for p in model.controller.damping["f_B"]]
    assert f_tuned >= f_start - 1e-12


def test_cli_tune_bad_flags(capsys):
    assert main(["tune", str(ROBOTS / "system1_damped.yaml"), "--evals", "0"]) == 2
    assert "--evals" in capsys.readouterr().err


def test_cli_tune_needs_paths(tmp_path, capsys):
    assert main(["tune", str(ROBOTS / "system1_robust.yaml"), "--evals", "5", "--out", str(tmp_path / "t")]) == 2
    assert "controller.damping is empty" in capsys.readouterr().err


def test_payload_members_change_the_plant_only():
    """plant_set: {grid: {payload: [...]}}: each member's plant carries the payload at the end effector (its
    first flexible frequency drops as a free-free beam's with a tip mass), the controller is the file's."""
    text = (ROBOTS / "system1_damped.yaml").read_text()
    grid = "  grid:\n    zeta: [5.0e-4, 2.0e-3, 1.0e-2]\n    EI_scale: [0.8, 1.0, 1.25]\n"
    assert grid in text
    text = text.replace(grid, "  grid:\n    payload: [0.0, 0.1425]\n    payload_inertia: [0.0, 1.0e-3]\n").replace(
        "count: 50", "count: 3").replace("EI_scale: {uniform: [0.8, 1.25]}", "payload: {uniform: [0.0, 0.2]}")
    model = load_robot_text(text, "payload_set.yaml")
    members = model.plant_set.members(model.plant)
    assert [(m["payload"], m["payload_inertia"]) for m in members[:4]] == [
        (0.0, 0.0), (0.0, 1e-3), (0.1425, 0.0), (0.1425, 1e-3)]
    assert all(0.0 <= m["payload"] <= 0.2 for m in members[4:]) and len({m["payload"] for m in members[4:]}) == 3
    rep = certify_plant_set(model, members[:3])
    f1 = [m.mode_hz[0] for m in rep.members]
    assert f1[1] < f1[0] and f1[2] < f1[0]  # inertia and mass both lower mode 1
    assert f1[2] < 0.95 * f1[0]  # a tenth of the link's 1.425 kg at a free tip: mode 1 drops by several %
    nominal = plant_mod.build_plant(model)
    heavy = plant_mod.build_plant(dataclasses.replace(model, plant=dataclasses.replace(model.plant, payload=0.1425)))
    assert heavy.assembly.M.sum() == pytest.approx(nominal.assembly.M.sum() + 0.1425, rel=1e-12)  # sum: the mass
    assert "payload" in rep.text()


def test_payload_on_the_large_motion_plant_is_located():
    text = (ROBOTS / "rotary_large.yaml").read_text()
    assert "plant:\n" in text
    text = text.replace("plant:\n", "plant:\n  payload: 0.5\n", 1)
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "p.yaml")
    assert str(info.value).startswith("p.yaml:") and "plant.payload" in str(info.value) and "small-motion" in str(info.value)
