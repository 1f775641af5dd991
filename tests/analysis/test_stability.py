"""The stability certificate: the spectral radii of docs/theory.md section 3 with Table 1's gains, and agreement
with simulate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.stability import stability
from vdcgraph.cli import main


def _converged(name: str):
    return vdcgraph.load_robot(name).with_overrides(plant={"flexible_modes": "all"})


@pytest.mark.slow
@pytest.mark.parametrize("name, radius, freq", [("paper_system1", 1.61, 500.0), ("paper_system2", 1.12, 403.0)])
def test_paper_law_unstable_on_converged_plant(name, radius, freq):
    """The printed law with Table 1's eight gains on the converged undamped plant: radius about 1.61 at
    500 Hz (System I) and 1.12 at about 403 Hz (System II)."""
    report = stability(_converged(name))
    assert report.verdict == "unstable"
    assert report.spectral_radius == pytest.approx(radius, abs=0.01)
    assert report.least_stable[0].frequency_hz == pytest.approx(freq, abs=3.0)
    assert report.least_stable[0].where.startswith("plant mode")


@pytest.mark.slow
def test_robust_law_slowest_eigenvalue_is_the_integral_mode():
    """The robust law with Table 1 (System I): stable, and its slowest eigenvalue (growth about -1.4e-3 /s)
    belongs to the integral terms of (49)-(50): without k_fI and k_mI it is gone."""
    model = vdcgraph.load_robot("system1_robust")
    report = stability(model)
    assert report.verdict == "stable"
    slowest = report.least_stable[0]
    assert slowest.frequency_hz == 0.0
    assert slowest.growth_rate == pytest.approx(-1.4e-3, rel=0.05)
    tip = model.subsystem("tip").params
    without = dataclasses.replace(tip, k_fI=0.0, k_mI=0.0)
    subs = tuple(dataclasses.replace(s, params=without) if s.name == "tip" else s for s in model.subsystems)
    other = stability(dataclasses.replace(model, subsystems=subs))
    assert other.verdict == "stable"
    assert all(abs(e.growth_rate - slowest.growth_rate) > 0.2 * abs(slowest.growth_rate)
               for e in other.least_stable)


def test_slow_integral_mode_is_not_taken_for_structural():
    """System II's tip integral (49) (k_fI = 0.108 N/m) is a genuine slow mode, 4.8e-7 from 1 per sample: its
    coupling to the plant is so small that the null-space count of structural directions can include it
    (system2_damped, whose band-pass filter states are badly scaled, has one count too many). It must stay
    the least-stable eigenvalue, the damping paths (no gain at 0 Hz) must not move it, and without k_fI and
    k_mI it must be gone; only eigenvalues at 1 to round-off are structural."""
    robust = stability(vdcgraph.load_robot("system2_robust"))
    damped_model = vdcgraph.load_robot("system2_damped")
    damped = stability(damped_model)
    for r in (robust, damped):
        slowest = r.least_stable[0]
        assert slowest.where == "controller: integral of the tip velocity error (49)"
        assert 1.0 - slowest.magnitude == pytest.approx(4.8e-7, rel=0.05)
        assert r.spectral_radius == slowest.magnitude
        assert len(r.structural) == 2
        assert all(abs(complex(e.real, e.imag) - 1.0) < 1e-9 for e in r.structural)
    assert 1.0 - damped.spectral_radius == pytest.approx(1.0 - robust.spectral_radius, rel=1e-3)
    tip = damped_model.subsystem("tip").params
    without = dataclasses.replace(tip, k_fI=0.0, k_mI=0.0)
    subs = tuple(dataclasses.replace(s, params=without) if s.name == "tip" else s for s in damped_model.subsystems)
    other = stability(dataclasses.replace(damped_model, subsystems=subs))
    assert other.spectral_radius < 1.0 - 1e-4  # the next-slowest modes: 5e-4 from 1


@pytest.mark.parametrize("name", ["paper_system1", "paper_system2"])
def test_paper_law_stable_on_truncated_plant(name):
    report = stability(vdcgraph.load_robot(name))
    assert report.verdict == "stable"
    assert report.spectral_radius < 1.0
    # The stored field's rigid offsets are exact unit eigenvalues, named and set aside.
    assert len(report.structural) == 2
    assert all(abs(e.magnitude - 1.0) < 1e-6 for e in report.structural)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_system1", "paper_system2"])
def test_predicted_growth_matches_simulation(name):
    """An unstable loop diverges in simulate at the certified rate (within 20 %)."""
    model = _converged(name)
    report = stability(model)
    predicted = report.least_stable[0].growth_rate
    r = vdcgraph.simulate(model, duration=2.0)
    assert r.diverged
    # Growth of the command envelope over the last stretch before the blow-up, where the least-stable
    # eigenvalue dominates everything else.
    env = np.abs(np.column_stack([r["f_B"], r["m_B"]])).max(axis=1)
    k1 = env.size - 1
    k0 = max(1, k1 - int(0.25 / (report.least_stable[0].growth_rate * model.simulation.dt)) - 5)
    k0 = min(k0, k1 - 10)
    seg = np.log(np.maximum.accumulate(env[k0:k1]))
    measured = np.polyfit(r.t[k0:k1], seg, 1)[0]
    assert measured == pytest.approx(predicted, rel=0.2)


def test_stable_loop_stays_bounded():
    model = vdcgraph.load_robot("paper_system2")
    assert stability(model).verdict == "stable"
    r = vdcgraph.simulate(model, duration=30.0)
    assert not r.diverged and np.abs(r["tip_error"]).max() < 1e-3


def test_cli_exit_status_follows_verdict(capsys):
    assert main(["stability", "paper_system1"]) == 0
    assert "STABLE" in capsys.readouterr().out
    assert main(["stability", "paper_system1", "--plant-modes", "all", "--json"]) == 1
    assert '"verdict": "unstable"' in capsys.readouterr().out
