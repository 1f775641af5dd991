"""Every bundled robot validates, is certified stable, and simulates (issue 5: 'everything else follows')."""

from __future__ import annotations

import pytest

import vdcgraph
from tests.conftest import ROBOTS
from vdcgraph.analysis.stability import stability
from vdcgraph.cli import main

NAMES = sorted(p.stem for p in ROBOTS.glob("*.yaml"))


def test_all_bundled_robots_are_here():
    assert {"paper_system1", "paper_system2", "system1_robust", "system2_robust", "two_link_arm", "welded_pair",
            "rotary_arm", "spacecraft", "chain10"} <= set(NAMES)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_validate_describe_modes(name, capsys):
    assert main(["validate", str(ROBOTS / f"{name}.yaml")]) == 0
    assert main(["describe", name, "--json"]) == 0
    assert main(["modes", name, "--count", "4"]) == 0
    capsys.readouterr()


OPEN_LOOP = {"pivot_large_openloop"}  # plant demonstrations: no controller to certify
# Certified and simulated with stricter bars by another test: chain10 by tests/control/test_solver.py::
# test_chain10_is_certified_stable_and_runs (the same stability() verdict, and 6 s not diverged with
# max_tip_error < 1e-4, which holds for the first 2 s and the 1e-3 below).
COVERED = {"chain10"}


@pytest.mark.parametrize("name", sorted(OPEN_LOOP))
def test_open_loop_robots_simulate(name):
    r = vdcgraph.simulate(vdcgraph.load_robot(name), duration=0.2)
    assert not r.diverged


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in NAMES if n not in OPEN_LOOP | COVERED])
def test_certified_stable_and_simulates(name):
    model = vdcgraph.load_robot(name)
    # A large-motion robot: its small-motion model is the frozen linearization at rest (not a certificate of
    # the loop while the frame spins; docs/theory.md section 6b); the run is on the large-motion plant.
    frozen = model.with_overrides(plant={"model": "small_motion"}) if model.plant.model == "large_motion" else model
    report = stability(frozen)
    assert report.verdict == "stable", report.text()
    r = vdcgraph.simulate(model, duration=2.0)
    assert not r.diverged
    assert r.summary["max_tip_error"] < 1e-3
