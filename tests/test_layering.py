"""The house rules of the layout (README, Layout), checked on the source: plant and controller never import each other,
and nothing below the CLI knows Rerun or matplotlib except the viewer and the report modules."""

from __future__ import annotations

import ast

import pytest

from tests.conftest import ROOT

PKG = ROOT / "vdcgraph"


def _imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            yield node.module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name


def _modules(folder):
    return sorted((PKG / folder).rglob("*.py"))


def test_plant_and_control_never_import_each_other():
    for path in _modules("plant"):
        assert not [m for m in _imports(path) if m.startswith("vdcgraph.control")], path
    for path in _modules("control"):
        assert not [m for m in _imports(path) if m.startswith("vdcgraph.plant")], path


@pytest.mark.slow
def test_viewers_and_plots_stay_at_the_edges():
    allowed = {PKG / "viz", PKG / "analysis" / "report.py", PKG / "sweeps" / "report.py"}
    for path in PKG.rglob("*.py"):
        if any(path == a or a in path.parents for a in allowed):
            continue
        bad = [m for m in _imports(path) if m.split(".")[0] in ("rerun", "matplotlib")]
        assert not bad, (path, bad)
