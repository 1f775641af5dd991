"""The top-level Python API: every public name resolves, dir() shows them, the package is typed."""

from __future__ import annotations

from pathlib import Path

import pytest

import vdcgraph


def test_every_public_name_resolves_and_dir_lists_them():
    for name in vdcgraph.__all__:
        assert getattr(vdcgraph, name) is not None, name
    assert dir(vdcgraph) == sorted(vdcgraph.__all__)
    assert {"load_robot", "simulate", "stability", "audit", "modes", "sweep"} <= set(vdcgraph.__all__)


def test_modes_are_the_plants_natural_frequencies():
    w, n_rigid = vdcgraph.modes(vdcgraph.load_robot("paper_system1"))
    assert n_rigid == 2 and w[0] == 0.0 and w[2] > 0.0


def test_package_is_typed():
    assert (Path(vdcgraph.__file__).parent / "py.typed").is_file()


DOCTESTED = ["vdcgraph", "vdcgraph.graph.load", "vdcgraph.simulation.result", "vdcgraph.simulation.runner",
             "vdcgraph.analysis.stability", "vdcgraph.plant"]
DOCTESTED_SLOW = ["vdcgraph.analysis.suggest", "vdcgraph.analysis.audit", "vdcgraph.sweeps.engine"]


@pytest.mark.parametrize("module", DOCTESTED + [pytest.param(m, marks=pytest.mark.slow) for m in DOCTESTED_SLOW])
def test_docstring_examples_run(module):
    """The numpydoc Examples of the public functions run as doctests (and would fail if they went stale)."""
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0, result


def test_public_functions_have_examples_and_typed_parameters():
    import inspect

    for name in ("load_robot", "simulate", "stability", "suggest", "audit", "modes", "sweep"):
        fn = getattr(vdcgraph, name)
        assert "Examples\n" in inspect.getdoc(fn), name
        params = inspect.signature(fn).parameters
        first = next(iter(params.values()))
        assert first.annotation not in ("Any", inspect.Parameter.empty), (name, first)
