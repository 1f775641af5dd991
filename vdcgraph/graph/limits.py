"""What the VDC solver can do: the topology and option rules a robot must meet for ``controller.type: vdc``.

One list of rules, used twice: :func:`vdcgraph.graph.load.load_robot` reports every broken rule as a
located error when a robot is read (so ``vdcgraph validate`` knows what ``simulate`` can do), and the
solver (:func:`vdcgraph.control.solver.build_graph_solver`) refuses a model built around the checks.
The rules read only the compiled model's structure and parameters: no numerics. Rules 0, 1 (how many
end effectors), 6's and 7's section options and 8 are written here; the rest belong to the types they
concern (``behaviour.limits``: the end effector's carrier, the base's load, the bodies' place, the free
appendages, ``k_v``).

The rules (docs/format.md, "What the solver supports"):

0. every subsystem's type has a VDC law in the solver (``behaviour.has_law``);
1. exactly one end effector, at the tip of a flexible link (locked joints between count as welds);
2. every rigid body lies on the path from the base to the end effector;
3. a flexible link off that path (a free appendage) hangs directly on a rigid body and carries nothing;
4. the base carries a flexible link or a rigid body;
5. a pivot or clamped base carries no rigid body; a clamped base needs an actuated (unlocked) joint;
6. ``k_v > 0`` (distributed damping of the virtual beam) needs ``propagation: marching``;
7. ``controller.tip_lowpass`` belongs to the marching (the series filters the tip signals with its jet
   filter, ``jet_cutoff``);
8. with ``plant: {model: large_motion}`` (frames that turn through any angle, docs/theory.md section 6b):
   a pivot base carrying a serial chain ``link (-> joint -> link)* -> end effector`` of types the
   large-motion law handles (``behaviour.large_motion_law``), no rigid cuts (locked joints), every link
   orientation +1, and (with joints) ``propagation: series``. Rigid bodies, free or clamped bases and
   branches in large motion have no frame-to-frame law yet: such a robot runs in open loop only.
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


class LimitKit:
    """What a type's ``limits`` hook may ask about the robot (:meth:`~vdcgraph.subsystems.behaviour.Behaviour.limits`).

    Attributes
    ----------
    subsystems : tuple of SubsystemSpec
    end_effector : SubsystemSpec
        The task's end effector.
    propagation : str
        ``controller.propagation`` (``"marching"`` or ``"series"``).
    dt : float
        Control period [s].
    """

    def __init__(self, model: Any, end_effector: Any) -> None:
        self.model = model
        self.subsystems = model.subsystems
        self.end_effector = end_effector
        self.propagation = model.controller.propagation
        self.dt = float(model.simulation.dt)
        self._path = set()
        i = end_effector.index
        while i >= 0:
            self._path.add(i)
            i = self.subsystems[i].parent

    @staticmethod
    def behaviour(sub: Any) -> Any:
        return sub.type_info.behaviour

    def on_task_path(self, sub: Any) -> bool:
        """Whether ``sub`` lies on the path from the base to the end effector."""
        return sub.index in self._path

    def welded_parent(self, sub: Any) -> Any:
        """The parent of ``sub``, skipping rigid cuts (locked joints); None for the root."""
        p = sub.parent
        while p >= 0 and _rigid_cut(self.subsystems[p]):
            p = self.subsystems[p].parent
        return self.subsystems[p] if p >= 0 else None

    def through_welds(self, i: int) -> Any:
        """Subsystem ``i``, or what its chain of rigid cuts carries."""
        s = self.subsystems[i]
        while _rigid_cut(s) and s.children:
            s = self.subsystems[s.children[0]]
        return s


def _rigid_cut(sub: Any) -> bool:
    return bool(sub.type_info.behaviour.rigid_cut(sub.params))


def vdc_limits(model: Any) -> list[Limit]:
    """Every rule of the module notes that ``model`` breaks (empty: the solver can run it).

    The rules on the task's end effector and the section options are here; each type states its own
    (:meth:`~vdcgraph.subsystems.behaviour.Behaviour.limits`), in subsystem order.
    """
    if getattr(model.controller, "type", "vdc") != "vdc":
        return []
    out: list[Limit] = []
    subs = model.subsystems
    ees = [s for s in subs if s.type_info.carries_task]
    if len(ees) != 1:
        return [Limit("task.end_effector", f"the VDC solver needs exactly one end effector, the task: add an "
                                           f"end_effector at a link's tip, or set controller: {{type: open_loop}} "
                                           f"(got {len(ees)}: {', '.join(s.name for s in ees) or 'none'})")]
    kit = LimitKit(model, ees[0])
    lawless = [s for s in subs if not s.type_info.behaviour.has_law]
    for s in lawless:
        have = sorted(s.type_info.name for s in subs if s.type_info.behaviour.has_law)
        out.append(Limit(f"subsystems.{s.name}.type", f"the VDC solver has no law for subsystem type "
                                                      f"'{s.type}' yet (it has: {', '.join(have)})"))
    if lawless:
        return out
    # rule 1 before the others, as the module notes number them; then each type's own rules
    by_type = [(where, msg) for s in ees for where, msg in s.type_info.behaviour.limits(s, kit)]
    by_type += [(where, msg) for s in subs if not s.type_info.carries_task
                for where, msg in s.type_info.behaviour.limits(s, kit)]
    out += [Limit(where, msg) for where, msg in by_type]
    if getattr(getattr(model, "plant", None), "model", "small_motion") == "large_motion":
        out += _large_motion_limits(model)
    if model.controller.propagation == "series" and model.controller.tip_lowpass is not None:
        out.append(Limit("controller.tip_lowpass", "belongs to propagation: marching; the series filters the tip "
                                                   "signals with its jet filter (set jet_cutoff instead)"))
    return out


def _large_motion_limits(model: Any) -> list[Limit]:
    """Rule 8: what the large-motion VDC laws support (a pivot base carrying a serial chain)."""
    subs = model.subsystems
    root = subs[model.root]
    actuation = getattr(root.params, "actuation", "free")
    why = []
    if actuation != "pivot":
        why.append(f"a {actuation} base (supported: pivot)")
    others = sorted({s.type for s in subs if not s.type_info.behaviour.large_motion_law})
    if others:
        why.append(f"subsystems of type {', '.join(others)} (supported: none)")
    welds = [s.name for s in subs if s.index != root.index and _rigid_cut(s)]
    if welds:
        why.append(f"rigid cuts (locked joints: {', '.join(welds)}; supported: none)")
    # The chain alternates beams and hinges from the base to the end effector.
    i, hinges, beam_next = root.index, 0, True
    while not subs[i].type_info.carries_task:
        kids = subs[i].children
        if len(kids) != 1:
            why.append(f"{subs[i].name} carries {len(kids)} subsystems (supported: a serial chain)")
            break
        c = subs[kids[0]]
        beam = bool(c.type_info.behaviour.beam)
        if c.type_info.carries_task:
            if not subs[i].type_info.behaviour.beam:
                why.append(f"the end effector {c.name} after {subs[i].name} (supported: at a link's tip)")
            break
        if beam != beam_next:
            why.append(f"{c.name} after {subs[i].name} (supported: links and joints alternating, a link first)")
            break
        if beam and float(getattr(c.params, "orientation", 1)) != 1.0:
            why.append(f"the link {c.name} with orientation -1 (supported: +1)")
        hinges += not beam
        beam_next = not beam_next
        i = c.index
    if hinges and model.controller.propagation != "series":
        why.append(f"joints with propagation: {model.controller.propagation} (supported: series)")
    if not why:
        return []
    return [Limit("plant.model", "the VDC law for frames that turn (plant model 'large_motion') supports a "
                                 "pivot base carrying a serial chain link (-> joint -> link)* -> end effector; "
                                 f"this robot has {'; '.join(why)}: the frame-to-frame maps for it are not "
                                 "written yet (docs/theory.md section 6b); use controller: {type: open_loop}")]
