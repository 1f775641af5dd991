"""The lifted and the modal-block (structured) engines against the reference loop.

"Agree to round-off" is measured against the loop's own sensitivity to round-off: the same reference loop
with its controller matrix perturbed by one unit in the last place moves the results by ``pert``; the lifted
engine's difference from the reference loop must stay within a small multiple of that (measured: 0.4x to 20x
on the bundled robots; the marching robots and chain10 are the most sensitive), and below an absolute 1e-4
of each signal's scale.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import vdcgraph
from tests.conftest import ROBOTS
from vdcgraph import control
from vdcgraph import plant as plant_mod

SMALL_MOTION = sorted(p.stem for p in ROBOTS.glob("*.yaml")
                      if "large" not in p.stem)  # the large-motion robots have no one-sample matrix


def _rel(a, b) -> float:
    return max(float(np.abs(a.series[k] - b.series[k]).max()) / (float(np.abs(a.series[k]).max()) or 1.0)
               for k in a.series)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["lifted", "structured"])
@pytest.mark.parametrize("name", SMALL_MOTION)
def test_lifted_agrees_with_the_reference_loop_to_round_off(name, engine):
    model = vdcgraph.load_robot(ROBOTS / f"{name}.yaml")
    P, C = plant_mod.build_plant(model), control.build(model)
    T = 0.3 if name == "chain10" else 1.0
    ref = vdcgraph.simulate(model, duration=T, plant=P, controller=C, engine="reference")
    lifted = vdcgraph.simulate(model, duration=T, plant=P, controller=C, engine=engine)
    M = C.M * (1.0 + np.finfo(float).eps * np.random.default_rng(1).standard_normal(C.M.shape))
    Cp = dataclasses.replace(C, M=M, _z=np.zeros(M.shape[1]), _out=np.zeros(M.shape[0]))
    pert = vdcgraph.simulate(model, duration=T, plant=P, controller=Cp, engine="reference")
    assert lifted.t.size == ref.t.size and not lifted.diverged
    assert set(lifted.series) == set(ref.series)
    d, sensitivity = _rel(ref, lifted), _rel(ref, pert)
    assert d <= max(100.0 * sensitivity, 1e-13), (d, sensitivity)
    assert d < 1e-4


@pytest.mark.slow
def test_noise_loads_and_snapshots(robot_variant):
    """Pregenerated noise (same stream), an external load and snapshots of (x_k, s_(k+1)) as the loop has them."""
    push = ("\ndisturbances:\n  push:\n    port: tip.B\n"
            "    force: {type: ramp, value: 1.0e-3, start: 0.2, duration: 0.3}\n"
            "sensors: {noise: {yl: 1.0e-6, ypl: 1.0e-6}, seed: 7}\n")
    model = robot_variant("system1_robust.yaml", extra=push)
    a = vdcgraph.simulate(model, duration=0.8, snapshot_every=37, engine="reference")
    b = vdcgraph.simulate(model, duration=0.8, snapshot_every=37, engine="lifted")
    assert _rel(a, b) < 1e-8
    assert a.summary["command_noise_rms_f_B"] == pytest.approx(b.summary["command_noise_rms_f_B"], rel=1e-6)
    np.testing.assert_array_equal(a.snapshots["k"], b.snapshots["k"])
    for key in ("x", "s"):
        scale = np.abs(a.snapshots[key]).max(axis=0) + 1e-300
        assert (np.abs(a.snapshots[key] - b.snapshots[key]) / scale).max() < 1e-7


@pytest.mark.slow
def test_divergence_is_the_reference_loops(robot_variant):
    """A diverging run trips the guard and is run again by the reference loop: the same stop, the same data."""
    model = robot_variant("paper_system1.yaml", {"flexible_modes: 3": "flexible_modes: all"})
    a = vdcgraph.simulate(model, duration=60.0, engine="reference")
    b = vdcgraph.simulate(model, duration=60.0, engine="auto")  # long enough for auto to lift it
    assert a.diverged and b.diverged
    assert a.summary["diverged_at"] == b.summary["diverged_at"]
    assert a.summary["diverged_reason"] == b.summary["diverged_reason"]
    np.testing.assert_array_equal(a["f_B"], b["f_B"])
    with pytest.raises(ValueError, match="lifted"):
        vdcgraph.simulate(model, duration=60.0, engine="lifted")


def test_quantization_and_observers_take_the_reference_loop(robot_variant):
    model = robot_variant("system1_robust.yaml", extra="\nsensors: {quantization: 1.0e-7}\n")
    a = vdcgraph.simulate(model, duration=0.2, engine="reference")
    b = vdcgraph.simulate(model, duration=0.2, engine="auto")
    np.testing.assert_array_equal(a["f_B"], b["f_B"])
    with pytest.raises(ValueError, match="quantization"):
        vdcgraph.simulate(model, duration=0.2, engine="lifted")
    seen = []
    vdcgraph.simulate(vdcgraph.load_robot(ROBOTS / "system1_robust.yaml"), duration=0.01,
                      observer=lambda k, x, s, y, u: seen.append(k), engine="auto")
    assert seen == list(range(11))  # 0.01 s: samples 0 .. 10


def test_open_loop_is_lifted_too():
    """The open-loop driver (u = r, no state) takes the lifted engine: the Exudyn reference beam's case."""
    text = (ROBOTS / "system1_robust.yaml").read_text()
    from vdcgraph.graph.load import load_robot_text

    text = text.split("controller:")[0].replace("task:", "x_task:").split("x_task:")[0]
    text += ("controller:\n  type: open_loop\n  force: {type: sine, amplitude: 0.05, frequency: 3.0, phase: 0.0}\n"
             "plant: {elements: 20, flexible_modes: all, zeta: 0.002}\nsimulation: {dt: 1e-3, duration: 0.5}\n")
    model = load_robot_text(text, "open.yaml")
    a = vdcgraph.simulate(model, engine="reference")
    b = vdcgraph.simulate(model, engine="lifted")
    assert _rel(a, b) < 1e-10
    assert math.isfinite(float(b["yl"][-1])) and abs(b["yl"]).max() > 0


def test_structured_engine_on_a_chain():
    """chain10 (1004 states): the sparse-controller sample, snapshots included, is the reference's."""
    model = vdcgraph.load_robot(ROBOTS / "chain10.yaml")
    P, C = plant_mod.build_plant(model), control.build(model)
    a = vdcgraph.simulate(model, duration=0.3, plant=P, controller=C, engine="reference", snapshot_every=50)
    b = vdcgraph.simulate(model, duration=0.3, plant=P, controller=C, engine="auto", snapshot_every=50)
    assert _rel(a, b) < 1e-8
    for key in ("x", "s"):
        np.testing.assert_allclose(b.snapshots[key], a.snapshots[key], rtol=0,
                                   atol=1e-9 * np.abs(a.snapshots[key]).max())


@pytest.mark.parametrize("engine", ["lifted", "structured"])
def test_interrupt_and_progress(monkeypatch, engine):
    """A stop request ends a fast run at a block boundary with what was computed; progress is reported."""
    from vdcgraph import interrupts

    model = vdcgraph.load_robot(ROBOTS / "system1_robust.yaml")
    calls = []
    r = vdcgraph.simulate(model, duration=5.0, engine=engine, progress=lambda k, n: calls.append((k, n)))
    assert calls[0] == (0, 5001) and calls[-1] == (5001, 5001) and 10 <= len(calls) <= 200
    assert not r.summary["interrupted"]
    monkeypatch.setattr(interrupts._STATE, "signum", 15)
    r = vdcgraph.simulate(model, duration=5.0, engine=engine)
    assert r.summary["interrupted"] and r.t.size == 0
