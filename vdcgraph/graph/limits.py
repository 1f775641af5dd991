"""What the VDC solver can do: the topology and option rules a robot must meet for ``controller.type: vdc``.

One list of rules, used twice: :func:`vdcgraph.graph.load.load_robot` reports every broken rule as a
located error when a robot is read (so ``vdcgraph validate`` knows what ``simulate`` can do), and the
solver (:func:`vdcgraph.control.solver.build_graph_solver`) refuses a model built around the checks.
The rules read only the compiled model's structure and parameters: no numerics.

The rules (docs/format.md, "What the solver supports"):

0. every subsystem's type has a VDC law in the solver;
1. exactly one end effector, at the tip of a flexible link (locked joints between count as welds);
2. every rigid body lies on the path from the base to the end effector;
3. a flexible link off that path (a free appendage) hangs directly on a rigid body and carries nothing;
4. the base carries a flexible link or a rigid body;
5. a pivot or clamped base carries no rigid body; a clamped base needs an actuated (unlocked) joint;
6. ``k_v > 0`` (distributed damping of the virtual beam) needs ``propagation: marching``;
7. ``controller.tip_lowpass`` belongs to the marching (the series filters the tip signals with its jet
   filter, ``jet_cutoff``);
8. with ``plant: {model: large_motion}`` (frames that turn through any angle, docs/theory.md section 6b):
   a pivot base carrying one flexible link (orientation +1) with the end effector at its tip. Joints,
   rigid bodies, free or clamped bases and chains of links in large motion need the frame-to-frame maps
   of section 6b that are not written yet: such a robot runs in open loop only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Limit", "vdc_limits"]


@dataclass(frozen=True)
class Limit:
    """One broken rule: where (a subsystem name, or a dotted section path) and what."""

    where: str  # "subsystems.<name>[.<key>]" or "<section>.<key>"
    message: str


# The subsystem types the solver has a law for (vdcgraph.control.solver).
_LAWS = frozenset({"base", "flexible_link", "revolute_joint", "rigid_body", "end_effector"})


def _welded_parent(model: Any, i: int) -> int:
    """The parent of subsystem ``i``, skipping locked joints (rigid cuts)."""
    p = model.subsystems[i].parent
    while p >= 0 and _locked(model.subsystems[p]):
        p = model.subsystems[p].parent
    return p


def _locked(sub: Any) -> bool:
    return sub.type == "revolute_joint" and bool(getattr(sub.params, "locked", False))


def vdc_limits(model: Any) -> list[Limit]:
    """Every rule of the module notes that ``model`` breaks (empty: the solver can run it)."""
    if getattr(model.controller, "type", "vdc") != "vdc":
        return []
    out: list[Limit] = []
    subs = model.subsystems
    ees = [s for s in subs if s.type == "end_effector"]
    if len(ees) != 1:
        return [Limit("task.end_effector", f"the VDC solver needs exactly one end effector, the task: add an "
                                           f"end_effector at a link's tip, or set controller: {{type: open_loop}} "
                                           f"(got {len(ees)}: {', '.join(s.name for s in ees) or 'none'})")]
    ee = ees[0]
    for s in subs:
        if s.type not in _LAWS:
            out.append(Limit(f"subsystems.{s.name}.type", f"the VDC solver has no law for subsystem type "
                                                          f"'{s.type}' yet (it has: {', '.join(sorted(_LAWS))})"))
    on_path = set()
    i = ee.index
    while i >= 0:
        on_path.add(i)
        i = subs[i].parent
    carrier = _welded_parent(model, ee.index)
    if carrier < 0 or subs[carrier].type != "flexible_link":
        got = subs[carrier].type if carrier >= 0 else "nothing"
        out.append(Limit(f"subsystems.{ee.name}", f"the end effector must sit at the tip of a flexible link "
                                                  f"(it sits on a {got})"))
    root = subs[model.root]
    carried = []
    for c in root.children:  # what the base carries, through locked joints
        j = c
        while _locked(subs[j]) and subs[j].children:
            j = subs[j].children[0]
        carried.append(subs[j].type)
    if not set(carried) & {"flexible_link", "rigid_body"}:
        out.append(Limit(f"subsystems.{root.name}", "the base must carry a flexible link or a rigid body "
                                                    f"(it carries {', '.join(sorted(set(carried))) or 'nothing'})"))
    actuation = getattr(root.params, "actuation", "free")
    bodies = [s for s in subs if s.type == "rigid_body"]
    if actuation != "free" and bodies:
        out.append(Limit(f"subsystems.{root.name}.actuation",
                         f"a {actuation} base with rigid bodies is not in the solver yet "
                         f"(bodies: {', '.join(b.name for b in bodies)}); use actuation: free"))
    if actuation == "clamped" and not any(s.type == "revolute_joint" and not _locked(s) for s in subs):
        out.append(Limit(f"subsystems.{root.name}.actuation", "a clamped base needs an actuated (unlocked) "
                                                              "revolute joint to move the robot"))
    for b in bodies:
        if b.index not in on_path:
            out.append(Limit(f"subsystems.{b.name}", "every rigid body must lie on the path from the base to "
                                                     f"the end effector ({ee.name}); this one is off it"))
    for s in subs:
        if s.type != "flexible_link":
            continue
        if s.index not in on_path:
            parent = _welded_parent(model, s.index)
            if parent < 0 or subs[parent].type != "rigid_body" or s.children:
                out.append(Limit(f"subsystems.{s.name}", "a flexible link off the path to the end effector (a free "
                                                         "appendage) must hang directly on a rigid body and "
                                                         "carry nothing"))
        if float(getattr(s.params, "k_v", 0.0)) > 0.0 and model.controller.propagation != "marching":
            out.append(Limit(f"subsystems.{s.name}.k_v", "must be 0 with propagation: series, which assumes it "
                                                         f"(k_v > 0 needs propagation: marching) (got {s.params.k_v:g})"))
    if getattr(getattr(model, "plant", None), "model", "small_motion") == "large_motion":
        out += _large_motion_limits(model)
    if model.controller.propagation == "series" and model.controller.tip_lowpass is not None:
        out.append(Limit("controller.tip_lowpass", "belongs to propagation: marching; the series filters the tip "
                                                   "signals with its jet filter (set jet_cutoff instead)"))
    return out


def _large_motion_limits(model: Any) -> list[Limit]:
    """Rule 8: what the large-motion VDC law supports (a pivot base carrying one flexible link)."""
    subs = model.subsystems
    root = subs[model.root]
    links = [s for s in subs if s.type == "flexible_link"]
    others = sorted({s.type for s in subs if s.type not in ("base", "flexible_link", "end_effector")})
    actuation = getattr(root.params, "actuation", "free")
    why = []
    if actuation != "pivot":
        why.append(f"a {actuation} base (supported: pivot)")
    if len(links) != 1:
        why.append(f"{len(links)} flexible links (supported: one)")
    if others:
        why.append(f"subsystems of type {', '.join(others)} (supported: none)")
    if len(links) == 1 and float(getattr(links[0].params, "orientation", 1)) != 1.0:
        why.append("a link with orientation -1 (supported: +1)")
    if not why:
        return []
    return [Limit("plant.model", "the VDC law for frames that turn (plant model 'large_motion') supports a "
                                 "pivot base carrying one flexible link with the end effector at its tip; "
                                 f"this robot has {'; '.join(why)}: the frame-to-frame maps for it are not "
                                 "written yet (docs/theory.md section 6b); use controller: {type: open_loop}")]
