"""The modal-block engine (``engine="structured"``: the plant's response batched per block in its modal basis,
vdcgraph/simulation/modal_blocks.py) against the reference loop, with what the loop carries: noise, external
loads, snapshots of (x_k, s_(k+1)), runs that are no whole number of blocks."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph import control
from vdcgraph import plant as plant_mod
from vdcgraph.simulation import modal_blocks, runner

LOADED = ("\ndisturbances:\n  push:\n    port: tip.B\n"
          "    force: {type: ramp, value: 1.0e-3, start: 0.05, duration: 0.1}\n"
          "    moment: {type: sine, amplitude: 1.0e-4, frequency: 7.0}\n"
          "sensors: {noise: {yl: 1.0e-6, ypl: 1.0e-6}, seed: 3}\n")


def _rel(a, b) -> float:
    return max(float(np.abs(a.series[k] - b.series[k]).max()) / (float(np.abs(a.series[k]).max()) or 1.0)
               for k in a.series)


@pytest.mark.slow
def test_agrees_with_the_reference_loop_with_noise_loads_and_snapshots(robot_variant):
    model = robot_variant("two_link_arm.yaml", extra=LOADED)
    P, C = plant_mod.build_plant(model), control.build(model)
    T = 0.2 + 0.0137  # 214 samples: no whole number of blocks of 16
    a = vdcgraph.simulate(model, duration=T, plant=P, controller=C, engine="reference", snapshot_every=23)
    b = vdcgraph.simulate(model, duration=T, plant=P, controller=C, engine="structured", snapshot_every=23)
    assert b.summary["engine"] == "structured" and b.t.size == a.t.size == 214
    assert abs(a["f_B"]).max() > 0 and set(a.series) == set(b.series)
    assert _rel(a, b) < 1e-9
    np.testing.assert_array_equal(a.snapshots["k"], b.snapshots["k"])
    for key in ("x", "s"):
        scale = np.abs(a.snapshots[key]).max() + 1e-300
        assert np.abs(a.snapshots[key] - b.snapshots[key]).max() < 1e-9 * scale


@pytest.mark.parametrize("L", [1, 5, 16])
def test_any_block_length_is_the_same_run(L):
    """(B1)-(B3) hold for any block: the marches with 1, 5 and 16 samples per block agree to round-off."""
    model = vdcgraph.load_robot("two_link_arm")
    P, C = plant_mod.build_plant(model), control.build(model)
    n = 203
    t = np.arange(n) * P.dt
    ref = C.reference(t)
    x = P.initial_state()
    s = C.initial_state(P.measure(x))
    out = []
    for blocks in (modal_blocks.modal_blocks(P, C, L=L), modal_blocks.modal_blocks(P, C, L=7)):
        y = np.zeros((n, len(P.sensor_names)))
        logs = np.zeros((n, len(control.log_names(C))))
        u = np.zeros((n, len(P.input_names)))
        k_end, _ = modal_blocks.run(blocks, x, s, ref, None, np.zeros((n, 0)), y, logs, u)
        assert k_end == n
        out.append((y, logs, u))
    for p, q in zip(*out):
        assert np.abs(p - q).max() <= 1e-11 * np.abs(p).max()


def test_without_numba_the_sparse_sample_runs(monkeypatch):
    model = vdcgraph.load_robot("two_link_arm")
    a = vdcgraph.simulate(model, duration=0.1, engine="structured")
    monkeypatch.setattr(runner, "_numba_available", lambda: False)
    b = vdcgraph.simulate(model, duration=0.1, engine="structured")
    assert _rel(a, b) < 1e-10


def test_a_diverging_run_is_the_reference_loops(robot_variant):
    """An unstable loop: the fast run trips the guard, the reference loop runs it again."""
    model = robot_variant("paper_system1.yaml", {"flexible_modes: 3": "flexible_modes: all"})
    a = vdcgraph.simulate(model, duration=20.0, engine="reference")
    assert a.diverged
    with pytest.raises(ValueError, match="divergence"):
        vdcgraph.simulate(model, duration=20.0, engine="structured")
