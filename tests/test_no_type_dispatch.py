"""No subsystem-type dispatch outside vdcgraph/subsystems/ (issue 11, item 2): the generic walks call the types'
behaviour hooks. Found on the syntax tree: a comparison with a registered type's name (``sub.type ==
"rigid_body"``, ``type_name in ("base", ...)``), ``of_type("<type>")``, and a comparison of the solver's
element ``kind`` with an element name."""

from __future__ import annotations

import ast

from tests.conftest import ROOT
from vdcgraph.subsystems import SUBSYSTEM_TYPES

PKG = ROOT / "vdcgraph"
LAW_KINDS = {"link", "joint", "body", "ee", "weld"}

# Owned by issue 14/15/16 work in progress (the large-motion formulation, the audit rewrite) or by a helper
# working on that file now; each goes when its owner moves it to the types' hooks.
EXEMPT = {
    "plant/large_motion.py": "large-motion plant: per-type coordinates and drawing still chosen by name (open, issue 11)",
    "control/large_motion.py": "large-motion law: finds its link by type name (open, issue 11)",
    "control/baseline.py": "rigid computed torque: finds links by type name (open, issue 11)",
    "viz/large_motion_view.py": "large-motion view: a table of type names to glyphs (open, issue 11)",
    "analysis/": "the audit: its joint and budget views dispatch on type names (open, issue 11/16)",
    "simulation/runner.py": "of_type('end_effector') in the summary (open, issue 11)",
}


AMBIGUOUS = {"base"}


def _typeish(node: ast.AST) -> bool:
    """``x.type``, ``x.type_name``, ``type_name``: an expression that holds a type's name."""
    name = node.attr if isinstance(node, ast.Attribute) else node.id if isinstance(node, ast.Name) else ""
    return name == "type" or "type_name" in name


def _names(node: ast.AST) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return set().union(*(_names(e) for e in node.elts)) if node.elts else set()
    return set()


def _dispatch(tree: ast.AST) -> list[tuple[int, str]]:
    types = set(SUBSYSTEM_TYPES)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            literals = set().union(*(_names(s) for s in sides))
            if not any(_typeish(s) for s in sides):
                literals -= AMBIGUOUS  # "base" is a port role too (want == "base")
            if literals & types:
                out.append((node.lineno, f"compares with type name(s) {sorted(literals & types)}"))
            kinds = [s for s in sides if isinstance(s, (ast.Name, ast.Attribute))
                     and (s.id if isinstance(s, ast.Name) else s.attr) == "kind"]
            if kinds and literals & LAW_KINDS:
                out.append((node.lineno, f"dispatches on a law element kind {sorted(literals & LAW_KINDS)}"))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "of_type"
              and node.args and _names(node.args[0]) & types):
            out.append((node.lineno, "of_type(<a type name>)"))
    return out


def _exempt(rel: str) -> bool:
    return any(rel == k or (k.endswith("/") and rel.startswith(k)) for k in EXEMPT)


def test_no_type_dispatch_outside_the_type_modules():
    found = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).as_posix()
        if rel.startswith("subsystems/") or _exempt(rel):
            continue
        found += [f"vdcgraph/{rel}:{line}: {what}" for line, what in _dispatch(ast.parse(path.read_text()))]
    assert not found, "\n".join(found)


def test_the_check_sees_dispatch():
    code = ('if sub.type == "rigid_body": pass\nif type_name in ("base", "x"): pass\nm.of_type("end_effector")\n'
            'if n.kind == "link": pass\nif controller.type == "open_loop": pass\nif kind == "sine": pass\n'
            'if want == "base": pass\nif s.type != "base": pass\n')
    assert [line for line, _ in _dispatch(ast.parse(code))] == [1, 2, 3, 4, 8]


def test_every_exemption_still_has_dispatch():
    for rel in EXEMPT:
        paths = sorted((PKG / rel).rglob("*.py")) if rel.endswith("/") else [PKG / rel]
        assert any(_dispatch(ast.parse(p.read_text())) for p in paths), f"{rel} is clean now: drop its exemption"


def test_one_copy_of_the_hermite_element_matrices():
    """The consistent mass (rho h / 420 [156 22h 54 -13h ...]) and the bending stiffness are written once, in
    fem/hermite.py; plant, solver, viewer and audit import them (issue 11, item 4)."""
    marks = ("420.0", "156.0", "156 ", "/ 420")
    holders = sorted(p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")
                     if any(m in p.read_text() for m in marks))
    assert holders == ["fem/hermite.py"], holders
