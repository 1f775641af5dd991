"""The robot description as a networkx graph, and the checks that make it a tree.

Nodes are subsystems (keyed by name, with their ``index``, ``type``, ``params``); a directed edge
parent -> child is a cut, carrying ``cut`` (its index), ``upstream_port`` and ``downstream_port``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vdcgraph.description.loader import RobotDescription
from vdcgraph.description.schema import INVALID, Context

if TYPE_CHECKING:  # imported where a graph is built: a cached model (vdcgraph.simulation.cache) needs no networkx
    import networkx as nx

__all__ = ["build_graph", "check_tree"]


def _a(word: str) -> str:
    return ("an " if word[:1].lower() in "aeiou" else "a ") + word


def build_graph(desc: RobotDescription) -> nx.DiGraph:
    """The DiGraph of a description whose subsystems and connections were checked one by one."""
    import networkx as nx

    g = nx.DiGraph(name=desc.name)
    for i, s in enumerate(desc.subsystems):
        g.add_node(s.name, index=i, type=s.type.name if s.type is not None else None, params=s.params)
    for k, c in enumerate(desc.connections):
        g.add_edge(c.upstream, c.downstream, cut=k, upstream_port=c.upstream_port,
                   downstream_port=c.downstream_port)
    return g


def _check_inertia(desc: RobotDescription, g: nx.DiGraph, ctx: Context) -> None:
    """A subsystem that adds plant coordinates (a free base, an unlocked joint) needs inertia below it."""
    import networkx as nx

    entries = {s.name: s for s in desc.subsystems}
    for s in desc.subsystems:
        t = s.type
        if t.moves is None or s.params is INVALID or not t.moves(s.params) or s.name not in g:
            continue
        below = nx.descendants(g, s.name)
        if not any(entries[n].type.massive for n in below if n in entries):
            ctx.error(s.location, f"subsystems.{s.name}",
                      f"moves with nothing massive below it ({', '.join(below) or 'nothing'} hang(s) from it): "
                      "its coordinates would carry no inertia; connect a flexible link or a rigid body downstream"
                      + (" or lock it" if t.joint else ""))


def check_tree(desc: RobotDescription, g: nx.DiGraph, ctx: Context) -> None:
    """Record an error for every way the graph fails to be one tree rooted at a base.

    Checks: a subsystem hanging from nothing that may not be a root; more than one root (a disconnected
    graph); no root at all; cycles; required tip ports left free; a must-be-leaf type with children.
    Assumes each port is used at most once (checked by the loader), so every in-degree is <= 1.
    """
    import networkx as nx

    n_errors = len(ctx.errors)
    entries = {s.name: s for s in desc.subsystems}
    root_types = sorted({s.type.name for s in desc.subsystems if s.type.root != "never"}) or ["base"]
    for s in desc.subsystems:
        t = s.type
        path = f"subsystems.{s.name}"
        if g.in_degree(s.name) == 0 and t.root == "never":
            port = t.base_port.name if t.base_port is not None else "B"
            ctx.error(s.location, path, f"hangs from nothing: connect its port {port} to a tip port upstream "
                                        f"(only a {' or '.join(root_types)} can be the root)")
        if g.in_degree(s.name) > 0 and t.root == "must":
            ctx.error(s.location, path, f"is {_a(t.name)}, which must be the root, but it hangs from "
                                        f"{next(iter(g.predecessors(s.name)))}")
        if g.out_degree(s.name) > 0 and t.leaf == "must":
            ctx.error(s.location, path, f"is {_a(t.name)}, which must be a leaf, but "
                                        f"{', '.join(g.successors(s.name))} hang(s) from it")
        used = {d["upstream_port"] for _, _, d in g.out_edges(s.name, data=True)}
        for p in t.tips(s.params):
            if p.required and p.name not in used:
                ctx.error(s.location, f"{path}.{p.name}",
                          f"port {s.name}.{p.name} must be connected ({p.doc or 'required port'}); "
                          f"add a connection [{s.name}.{p.name}, <subsystem>.B]", prefix=False)

    roots = [n for n in g.nodes if g.in_degree(n) == 0]
    valid_roots = [n for n in roots if entries[n].type.root != "never"]
    if len(valid_roots) > 1:
        second = entries[valid_roots[1]]
        ctx.error(second.location, f"subsystems.{second.name}",
                  f"is a second root: the graph is disconnected, with roots {', '.join(valid_roots)}; "
                  "a robot is one tree with exactly one root")
    if not roots and g.number_of_nodes():
        ctx.error(desc.subsystems_location, "subsystems",
                  "have no root: every subsystem hangs from another, so the connections form a cycle "
                  f"(a robot needs one {' or '.join(root_types)} at its root)")
    by_index = {k: c for k, c in enumerate(desc.connections)}
    for comp in nx.weakly_connected_components(g):
        if any(g.in_degree(n) == 0 for n in comp):
            continue
        cycle = nx.find_cycle(g.subgraph(comp))
        cuts = sorted(g.edges[u, v]["cut"] for u, v in cycle)
        first = by_index[cuts[0]]
        chain = " -> ".join([cycle[0][0]] + [v for _, v in cycle])
        ctx.error(first.location, f"connections[{first.index}]",
                  f"closes a cycle ({chain}); a robot graph must be a tree")
    if len(ctx.errors) == n_errors:  # a consequence of the tree's shape: judged on a well-formed tree only
        _check_inertia(desc, g, ctx)
