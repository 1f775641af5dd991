"""The top-level Python API: every public name resolves, dir() shows them, the package is typed."""

from __future__ import annotations

from pathlib import Path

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
