"""The hostile-input corpus (issue 20) under pytest: one test per case of :mod:`tests.hostile.corpus`.

Each case is a subprocess with a 2 GB address-space limit and a timeout; see the corpus module for what
"clean" means. By default the cases of ``corpus.QUICK`` run (every kind, about 20 s of CPU); all of them with
``VDCGRAPH_SLOW=1``, and always with ``python tests/hostile/corpus.py`` (run by ``.ci/run``).

The selected cases run once, :data:`JOBS` at a time, in a module fixture (each case is an independent
subprocess, most of whose time is its interpreter's start-up: two at a time use both cores); each case's test
then checks its own outcome, so that every case still passes or fails by itself.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import corpus

SLOW = os.environ.get("VDCGRAPH_SLOW") == "1"
CASES = corpus.cases()
# Only the cases that run are collected (no skipped tests): the others run in tests/hostile/corpus.py.
RUN = [c for c in CASES if SLOW or c.id in corpus.QUICK]
JOBS = 2


@pytest.fixture(scope="module")
def outcomes(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict[str, corpus.Outcome]:
    """The outcome of every selected case of test_case_is_clean (only those: ``-k`` runs just its cases)."""
    wanted = {item.callspec.params["case"].id for item in request.session.items
              if item.module is request.module and getattr(item, "originalname", "") == "test_case_is_clean"}
    chosen = [c for c in RUN if c.id in wanted]
    return {case.id: o for case, o in corpus.run_cases(chosen, JOBS, scratch=lambda c: tmp_path_factory.mktemp(c.id))}


@pytest.mark.slow
@pytest.mark.parametrize("case", RUN, ids=[c.id for c in RUN])
def test_case_is_clean(case: corpus.Case, outcomes: dict[str, corpus.Outcome]) -> None:
    outcome = outcomes[case.id]
    assert corpus.problems(case, outcome) == [], outcome.stderr[-2000:]


def test_every_kind_has_a_case() -> None:
    kinds = {c.kind for c in CASES}
    assert kinds == {"names", "limits", "flags", "numbers", "out", "run_dir", "accepts"}
    assert all(sum(c.kind == k and c.id in corpus.QUICK for c in CASES) >= 1 for k in kinds)
    assert {c.id for c in CASES} >= corpus.QUICK


@pytest.mark.slow
def test_the_harness_sees_a_bad_case(tmp_path: Path) -> None:
    """The checks can fail: a write outside the output folder, a wrong exit status, a traceback."""
    case = corpus.Case("harness.outside", "names", ["simulate", "{in}/r.yaml", "--quiet", "--out", "{root}/x"],
                       {"r.yaml": corpus.minimal()}, expect=(2,), out="runs")
    why = corpus.problems(case, corpus.run_case(case, tmp_path))
    assert any("wrote outside" in w for w in why) and any("exit 0" in w for w in why)
    case = corpus.Case("harness.traceback", "limits", ["validate", "{in}/r.yaml"],
                       {"r.yaml": corpus.minimal()}, expect=(0,))
    case.argv = ["--version"]  # exits 0, prints no traceback: clean
    assert corpus.problems(case, corpus.run_case(case, tmp_path / "b")) == []
