"""The compiled, immutable robot model.

Compiled once from a checked description; everything a 1 kHz loop needs is here as plain numbers, tuples
and read-only index arrays: nothing downstream queries networkx (:meth:`Model.graph` rebuilds a graph on
demand for ``describe`` and analysis only).

Subsystem indices follow the order of ``subsystems:`` in the file; cut indices follow ``connections:``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from vdcgraph.description.damping import PlantSet as _empty_plant_set
from vdcgraph.description.limits import check_limits, subsystem_table
from vdcgraph.description.loader import RobotDescription, resolve_task
from vdcgraph.description.schema import INVALID, Context
from vdcgraph.description.sections import (
    SECTION_SPECS,
    ControllerConfig,
    PlantConfig,
    SensorConfig,
    SimulationConfig,
    TaskConfig,
    check_sections,
)
from vdcgraph.description.yaml_source import from_python
from vdcgraph.errors import ConfigError

if TYPE_CHECKING:  # imported where a graph is made: a cached model (vdcgraph.simulation.cache) needs no networkx
    import networkx as nx

__all__ = ["SECTION_NAMES", "Cut", "Model", "SubsystemSpec", "compile_description"]

SECTION_NAMES = tuple(SECTION_SPECS)


@dataclass(frozen=True)
class SubsystemSpec:
    """One subsystem of the compiled model.

    Attributes
    ----------
    index : int
        Position in ``Model.subsystems`` (order of the file).
    name : str
    type : str
        Registry name of its type (``"flexible_link"``); see :attr:`type_info`.
    params : dataclass
        The type's frozen parameter dataclass (e.g. ``FlexibleLinkParams``).
    parent : int
        Index of the parent, -1 for the root.
    base_port : str or None
        Name of its base port (``"B"``), None for a type without one (the base).
    tip_ports : tuple of str
        Names of all its declared tip ports, connected or free, in declaration order.
    children : tuple of int
        Indices of the subsystems hanging from it, in tip-port order.
    base_cut : int
        Index of the cut at its base port, -1 for the root.
    tip_cuts : tuple of int
        Cut index at each of ``tip_ports`` (aligned with it), -1 for a free port.
    """

    index: int
    name: str
    type: str
    params: Any
    parent: int
    base_port: str | None
    tip_ports: tuple[str, ...]
    children: tuple[int, ...]
    base_cut: int = -1
    tip_cuts: tuple[int, ...] = ()

    @property
    def type_info(self) -> Any:
        """The :class:`~vdcgraph.subsystems.SubsystemType` (ports, dimensions, placement)."""
        from vdcgraph.subsystems import SUBSYSTEM_TYPES

        return SUBSYSTEM_TYPES[self.type]


@dataclass(frozen=True)
class Cut:
    """A cut joining a tip port of ``upstream`` to the base port of ``downstream`` (same V and F)."""

    index: int
    upstream: int
    upstream_port: str
    downstream: int
    downstream_port: str


def _readonly(values: list[int]) -> np.ndarray:
    a = np.asarray(values, dtype=np.intp)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Model:
    """A compiled robot (immutable; compare models by ``source_hash`` or ``to_dict()``).

    Attributes
    ----------
    name, description : str
    source_path : str
        Absolute path of the robot file ('' when loaded from text).
    source_text : str
        The YAML as read.
    source_hash : str
        SHA-256 (hex) of the file's bytes.
    subsystems : tuple of SubsystemSpec
    cuts : tuple of Cut
    base_to_tip : ndarray of int, read-only
        Subsystem indices, parents before children (``nx.topological_generations`` flattened, each
        generation by index).
    tip_to_base : ndarray of int, read-only
        The reverse: children before parents.
    parent : ndarray of int, read-only
        ``parent[i]`` of each subsystem, -1 for the root.
    root : int
    task, controller, plant, sensors, simulation
        Frozen section dataclasses, defaults filled in.
    disturbances : dict of str to Disturbance
        External loads on the plant by name (empty: none).

    Notes
    -----
    To change sections (e.g. from the command line) use :meth:`with_overrides`, which re-validates;
    ``dataclasses.replace(model, plant=dataclasses.replace(model.plant, zeta=0.01))`` also works but skips
    the checks.
    """

    name: str
    description: str
    source_path: str
    source_text: str
    source_hash: str
    subsystems: tuple[SubsystemSpec, ...]
    cuts: tuple[Cut, ...]
    base_to_tip: np.ndarray
    tip_to_base: np.ndarray
    parent: np.ndarray
    root: int
    task: TaskConfig
    controller: ControllerConfig
    plant: PlantConfig
    sensors: SensorConfig
    simulation: SimulationConfig
    disturbances: dict[str, Any] = field(default_factory=dict)
    plant_set: Any = field(default_factory=_empty_plant_set)  # PlantSet (issue 17): plants to certify on
    _by_name: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", {s.name: s.index for s in self.subsystems})

    # ---------------------------------------------------------------------------------- look-ups

    def index(self, name: str) -> int:
        """Index of the subsystem called ``name`` (KeyError listing the names if there is none)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no subsystem {name!r} (subsystems: {', '.join(self._by_name)})") from None

    def subsystem(self, name: str) -> SubsystemSpec:
        return self.subsystems[self.index(name)]

    def of_type(self, type_name: str) -> tuple[SubsystemSpec, ...]:
        """The subsystems of one type, in index order."""
        return tuple(s for s in self.subsystems if s.type == type_name)

    def graph(self) -> nx.DiGraph:
        """A fresh networkx DiGraph parent -> child (nodes by name; for describe and analysis only)."""
        import networkx as nx

        g = nx.DiGraph(name=self.name)
        for s in self.subsystems:
            g.add_node(s.name, index=s.index, type=s.type, params=s.params)
        for c in self.cuts:
            g.add_edge(self.subsystems[c.upstream].name, self.subsystems[c.downstream].name, cut=c.index,
                       upstream_port=c.upstream_port, downstream_port=c.downstream_port)
        return g

    # ---------------------------------------------------------------------------------- changes

    def with_overrides(self, *, origin: str = "<override>", **sections: Any) -> Model:
        """A copy with some sections changed and re-validated (values, cross-section rules and limits).

        Each keyword is a section name (``task``, ``controller``, ``plant``, ``sensors``, ``simulation``)
        and either a mapping merged into the current values (``plant={"zeta": 0.01}``; a mapping with a
        different ``type`` replaces the old value instead) or a complete section dataclass. ``origin``
        says where the changes come from in error messages (``"--duration 1e+09"``).

        Raises
        ------
        ConfigError
            For an unknown section or any invalid value (located at ``origin``).
        """
        ctx = Context(origin)
        new: dict[str, Any] = {}
        for key, change in sections.items():
            if key not in SECTION_SPECS:
                raise ConfigError(f"'{key}' is not a section (sections: {', '.join(SECTION_SPECS)})")
            if dataclasses.is_dataclass(change) and not isinstance(change, type):
                data = dataclasses.asdict(change)
            elif isinstance(change, Mapping):
                data = _merge(_section_data(getattr(self, key)), change)
            else:
                raise TypeError(f"override of {key} must be a mapping or a {key} dataclass, "
                                f"not {type(change).__name__}")
            new[key] = SECTION_SPECS[key].convert(from_python(data, origin), key, ctx)
        merged = {k: new.get(k, getattr(self, k)) for k in SECTION_SPECS}
        check_sections(merged, {}, ctx)
        if new.get("task", INVALID) is not INVALID:
            types = {s.name: s.type_info for s in self.subsystems}
            task = new["task"]
            if task.end_effector is None:
                task = dataclasses.replace(task, end_effector=self.task.end_effector)
            new["task"] = resolve_task(task, types, None, ctx,
                                       params={s.name: s.params for s in self.subsystems})
        ctx.raise_if_errors()
        return _within_limits(dataclasses.replace(self, **new), ctx)

    def with_params(self, **subsystems: Mapping[str, Any]) -> Model:
        """A copy with some subsystems' parameters changed and re-validated.

        Each keyword is a subsystem name and a mapping merged into its parameters
        (``link={"EI": 250.0}``), checked by the subsystem type's spec as if it had been written in the
        file. Parameters that change the ports (a rigid body's ``tips``) cannot be changed this way: the
        tree would change.

        Raises
        ------
        ConfigError
            For an unknown subsystem or parameter, or any invalid value (located at ``<override>``).
        """
        from vdcgraph.description.schema import did_you_mean

        ctx = Context("<override>")
        specs = list(self.subsystems)
        for name, change in subsystems.items():
            if name not in self._by_name:
                ctx.error(None, name, f"is not a subsystem{did_you_mean(name, self._by_name)} "
                                      f"(subsystems: {', '.join(self._by_name)})")
                continue
            s = specs[self._by_name[name]]
            spec = s.type_info.spec
            # Only the declared fields go back through the spec (a params dataclass may hold fixed extras).
            data = {k: v for k, v in _merge(dataclasses.asdict(s.params), change).items()
                    if k in spec.fields or k not in dataclasses.asdict(s.params)}
            params = spec.convert(from_python(data), f"subsystems.{name}", ctx)
            if params is INVALID:
                continue
            if tuple(p.name for p in s.type_info.tips(params)) != s.tip_ports:
                ctx.error(None, f"subsystems.{name}", "cannot change its ports in an override "
                                                       "(the tree would change)")
                continue
            specs[s.index] = dataclasses.replace(s, params=params)
        ctx.raise_if_errors()
        # The task may refer to a parameter (a trajectory for a joint that is now locked).
        resolve_task(self.task, {s.name: s.type_info for s in specs}, None, ctx,
                     params={s.name: s.params for s in specs})
        ctx.raise_if_errors()
        return _within_limits(dataclasses.replace(self, subsystems=tuple(specs)), ctx)

    # ---------------------------------------------------------------------------------- export

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data: what ``vdcgraph describe --json`` prints."""
        names = [s.name for s in self.subsystems]
        return {
            "name": self.name,
            "description": self.description,
            "source_path": self.source_path,
            "source_hash": self.source_hash,
            "subsystems": [
                {"index": s.index, "name": s.name, "type": s.type, "parent": s.parent,
                 "parent_name": names[s.parent] if s.parent >= 0 else None,
                 "base_port": s.base_port, "tip_ports": list(s.tip_ports), "children": list(s.children),
                 "base_cut": s.base_cut, "tip_cuts": list(s.tip_cuts),
                 "params": dataclasses.asdict(s.params)}
                for s in self.subsystems
            ],
            "cuts": [
                {"index": c.index, "upstream": names[c.upstream], "upstream_port": c.upstream_port,
                 "downstream": names[c.downstream], "downstream_port": c.downstream_port,
                 "upstream_index": c.upstream, "downstream_index": c.downstream}
                for c in self.cuts
            ],
            "root": names[self.root],
            "base_to_tip": [names[i] for i in self.base_to_tip],
            "tip_to_base": [names[i] for i in self.tip_to_base],
            **{k: _section_data(getattr(self, k)) for k in SECTION_SPECS},
        }


def _section_data(value: Any) -> dict[str, Any]:
    """Plain data of a section: a dataclass, or a mapping of names to dataclasses (``disturbances``)."""
    if isinstance(value, dict):
        return {k: dataclasses.asdict(v) for k, v in value.items()}
    return dataclasses.asdict(value)


def _within_limits(changed: Model, ctx: Context) -> Model:
    """``changed`` if the VDC solver can run it and it stays within the size limits (steps, plant size,
    memory: :func:`~vdcgraph.description.limits.check_limits`), else every limit it crosses as a located
    error."""
    from vdcgraph.graph.limits import vdc_limits
    from vdcgraph.graph.rows import redundant_coordinates

    check_limits({k: getattr(changed, k) for k in SECTION_SPECS}, {}, subsystem_table(changed.subsystems), ctx)
    for where, message in redundant_coordinates(changed):
        ctx.error(None, where, message)
    for limit in vdc_limits(changed):
        ctx.error(None, limit.where, limit.message)
    ctx.raise_if_errors()
    return changed


def _merge(base: dict[str, Any], change: Mapping[str, Any]) -> dict[str, Any]:
    if "type" in change and change["type"] != base.get("type"):
        return dict(change)
    out = dict(base)
    for k, v in change.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            out[k] = dataclasses.asdict(v)
        else:
            out[k] = v
    return out


def compile_description(desc: RobotDescription, g: nx.DiGraph) -> Model:
    """Compile a description that passed every check (and its graph from ``build_graph``)."""
    import networkx as nx

    index = {s.name: i for i, s in enumerate(desc.subsystems)}
    parent = [-1] * len(desc.subsystems)
    base_cut = [-1] * len(desc.subsystems)
    tip_cut: dict[tuple[int, str], int] = {}
    cuts = []
    for k, c in enumerate(desc.connections):
        up, down = index[c.upstream], index[c.downstream]
        cuts.append(Cut(k, up, c.upstream_port, down, c.downstream_port))
        parent[down] = up
        base_cut[down] = k
        tip_cut[(up, c.upstream_port)] = k
    specs = []
    for i, s in enumerate(desc.subsystems):
        tips = tuple(p.name for p in s.type.tips(s.params))
        tcuts = tuple(tip_cut.get((i, p), -1) for p in tips)
        specs.append(SubsystemSpec(
            index=i, name=s.name, type=s.type.name, params=s.params, parent=parent[i],
            base_port=s.type.base_port.name if s.type.base_port is not None else None,
            tip_ports=tips, children=tuple(cuts[k].downstream for k in tcuts if k >= 0),
            base_cut=base_cut[i], tip_cuts=tcuts,
        ))
    order = [index[n] for gen in nx.topological_generations(g) for n in sorted(gen, key=index.__getitem__)]
    roots = [i for i, p in enumerate(parent) if p < 0]
    return Model(
        name=desc.name, description=desc.description, source_path=desc.source_path,
        source_text=desc.source_text, source_hash=desc.source_hash,
        subsystems=tuple(specs), cuts=tuple(cuts),
        base_to_tip=_readonly(order), tip_to_base=_readonly(order[::-1]), parent=_readonly(parent),
        root=roots[0], **{k: desc.sections[k] for k in SECTION_SPECS},
    )
