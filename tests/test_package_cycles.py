"""The packages of vdcgraph import each other without cycles (issue 11, item 5).

Every ``import``/``from ... import`` in every module counts, at any depth: a function-level import is a
dependency as real as a top-level one (it only moves the failure to run time). Nodes are the sub-packages
(``vdcgraph.graph``) and the top-level modules (``vdcgraph.errors``).
"""

from __future__ import annotations

import ast

import networkx as nx
import pytest

from tests.conftest import ROOT

PKG = ROOT / "vdcgraph"

# The core must lie on no cycle at all.
CORE = {"description", "subsystems", "graph", "fem", "plant", "control", "errors", "files", "interrupts"}

# Edges left on purpose, each with its reason; remove an entry when its reason goes.
EXEMPT_EDGES: dict[tuple[str, str], str] = {}

# Cycles among the outer packages, owned by other work in progress (issue 11 item 7: argparse and the audit
# move out of analysis/viz; the runner's viewer hooks): allowed to exist only among these.
OUTER_IN_PROGRESS = {"analysis", "cli", "simulation", "sweeps", "viz"}


def _node(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "vdcgraph" or len(parts) < 2:
        return None
    return parts[1]


def _graph() -> tuple[nx.DiGraph, dict[tuple[str, str], list[str]]]:
    g = nx.DiGraph()
    where: dict[tuple[str, str], list[str]] = {}
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG)
        src = rel.parts[0].removesuffix(".py") if len(rel.parts) == 1 else rel.parts[0]
        g.add_node(src)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            elif isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            else:
                continue
            for m in mods:
                dst = _node(m)
                if dst is not None and dst != src:
                    g.add_edge(src, dst)
                    where.setdefault((src, dst), []).append(f"{rel}:{node.lineno}")
    return g, where


@pytest.mark.slow
def test_function_level_imports_are_seen():
    _, where = _graph()  # graph.model's type_info imports the registry inside a method
    assert ("graph", "subsystems") in where


def test_the_core_packages_lie_on_no_cycle():
    g, where = _graph()
    for edge in EXEMPT_EDGES:
        assert edge in where, f"exempt edge {edge} no longer exists: remove it from EXEMPT_EDGES"
        g.remove_edge(*edge)
    for scc in nx.strongly_connected_components(g):
        if len(scc) < 2:
            continue
        cycle = nx.find_cycle(g.subgraph(scc))
        detail = "; ".join(f"{a} -> {b} at {', '.join(where[(a, b)][:3])}" for a, b in cycle)
        assert not scc & CORE, f"package cycle through the core {sorted(scc)}: {detail}"
        assert scc <= OUTER_IN_PROGRESS, f"package cycle {sorted(scc)}: {detail}"


def test_description_knows_no_type_and_no_graph():
    _, where = _graph()
    assert ("description", "subsystems") not in where, where.get(("description", "subsystems"))
    assert ("description", "graph") not in where, where.get(("description", "graph"))


def test_load_robot_has_one_home():
    import vdcgraph
    import vdcgraph.description as description
    from vdcgraph.graph import load

    assert vdcgraph.load_robot is load.load_robot
    assert not hasattr(description, "load_robot")  # the compatibility re-export is gone: one way in
