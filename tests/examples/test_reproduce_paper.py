"""The reproduction example doubles as a test: its numbers against issue 3's bounds and the rigid body."""

from __future__ import annotations

import importlib.util

import pytest

from tests.conftest import ROOT


def _load():
    spec = importlib.util.spec_from_file_location("reproduce_paper", ROOT / "examples" / "reproduce_paper.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_reproduction_numbers_and_figures(tmp_path):
    mod = _load()
    results = mod.run_paper()
    rows = {r["system"]: r for r in mod.summary_rows(results)}
    for label, end_bound in (("System I", 1e-5), ("System II", 1e-6)):
        r = rows[label]
        assert r["max_tip_error"] < 5e-4
        assert r["final_tip_error"] < end_bound
        assert r["final_tip_angle"] < 1e-5
        # Peak commands are the rigid-body inertia values (docs/theory.md section 3: 0.043 N / 2.4 N).
        assert abs(r["peak_f_B"] / r["peak_f_rigid"] - 1) < 0.1
        assert abs(r["peak_m_B"] / r["peak_m_rigid"] - 1) < 0.1
    assert abs(rows["System I"]["peak_f_B"] - 0.043) < 0.002
    assert abs(rows["System II"]["peak_f_B"] - 2.4) < 0.1
    paths = mod.plot(results, tmp_path)
    assert len(paths) == 6 and all(p.stat().st_size > 10_000 for p in paths)
    assert "max_tip_error" in mod.table(list(rows.values()))
