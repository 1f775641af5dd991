"""Tree checks: cycles, roots, disconnected graphs, required ports; the networkx graph."""

from __future__ import annotations

import pytest

from vdcgraph.errors import ConfigError
from vdcgraph.graph.load import load_robot_text

HEAD = """\
schema_version: 1
name: g
subsystems:
"""
BASE = "  base: {type: base, k_fB: 1, k_mB: 1}\n"


def link(name: str) -> str:
    return f"  {name}: {{type: flexible_link, rho: 1, EI: 2, length: 0.5}}\n"


TIP = "  tip: {type: end_effector, lambda_f: 1, lambda_m: 1}\n"


def doc(subsystems: str, connections: list[str]) -> str:
    return HEAD + subsystems + "connections:\n" + "".join(f"  - {c}\n" for c in connections)


def lines(text: str) -> list[str]:
    with pytest.raises(ConfigError) as info:
        load_robot_text(text, "g.yaml")
    return str(info.value).splitlines()


def loc(text: str, needle: str) -> str:
    pos = text.index(needle)
    return f"g.yaml:{text.count(chr(10), 0, pos) + 1}:{pos - text.rfind(chr(10), 0, pos)}"


def test_cycle_without_a_root():
    text = doc(link("l1") + link("l2"), ["[l1.T, l2.B]", "[l2.T, l1.B]"])
    assert lines(text) == [
        "g.yaml:4:3: subsystems have no root: every subsystem hangs from another, so the connections form a "
        "cycle (a robot needs one base at its root)",
        f"{loc(text, '[l1.T')}: connections[0] closes a cycle (l1 -> l2 -> l1); a robot graph must be a tree",
    ]


def test_cycle_beside_a_rooted_tree():
    text = doc(BASE + link("l0") + link("l1") + link("l2"), ["[base.T, l0.B]", "[l1.T, l2.B]", "[l2.T, l1.B]"])
    assert lines(text) == [f"{loc(text, '[l1.T')}: connections[1] closes a cycle (l1 -> l2 -> l1); a robot "
                           "graph must be a tree"]


def test_disconnected_piece_hangs_from_nothing():
    text = doc(BASE + link("link") + TIP + link("stray"), ["[base.T, link.B]", "[link.T, tip.B]"])
    assert lines(text) == [f"{loc(text, 'stray')}: subsystems.stray hangs from nothing: connect its port B to a "
                           "tip port upstream (only a base can be the root)"]


def test_two_roots():
    text = doc(BASE + link("link") + "  base2: {type: base, k_fB: 1, k_mB: 1}\n" + link("link2"),
               ["[base.T, link.B]", "[base2.T, link2.B]"])
    assert lines(text) == [f"{loc(text, 'base2:')}: subsystems.base2 is a second root: the graph is disconnected, "
                           "with roots base, base2; a robot is one tree with exactly one root"]


def test_no_base_at_all():
    text = doc(link("link") + TIP, ["[link.T, tip.B]"])
    assert lines(text) == [f"{loc(text, 'link:')}: subsystems.link hangs from nothing: connect its port B to a "
                           "tip port upstream (only a base can be the root)"]


def test_required_base_port_left_free():
    text = HEAD + BASE + "connections: []\n"
    assert lines(text) == [f"{loc(text, 'base:')}: port base.T must be connected (drives the base port of the "
                           "first subsystem); add a connection [base.T, <subsystem>.B]"]


def test_a_free_link_tip_is_fine():
    text = doc(BASE + link("link"), ["[base.T, link.B]"])
    m = load_robot_text(text + "controller: {type: open_loop}\n", "g.yaml")  # no task: not a VDC robot
    assert m.subsystem("link").tip_cuts == (-1,) and m.subsystem("link").children == ()
    assert m.task.end_effector is None
    assert any("exactly one end effector" in ln and "open_loop" in ln for ln in lines(text))  # as a VDC robot


def test_graph_has_subsystems_and_cuts():
    m = load_robot_text(doc(BASE + link("link") + TIP, ["[base.T, link.B]", "[link.T, tip.B]"]), "g.yaml")
    g = m.graph()
    assert list(g.nodes) == ["base", "link", "tip"]
    assert g.edges["link", "tip"] == {"cut": 1, "upstream_port": "T", "downstream_port": "B"}
    assert g.nodes["link"]["params"].length == 0.5
