"""Upper bounds on everything in a robot file that sets how much time or memory a run takes.

Each bound is a named constant with its reason; the per-value ones are declared on the fields
(``param(..., le=MAX_SECTIONS)``), the ones that combine several values (steps = duration / dt, the memory
a run needs, flexible modes against the mesh) are checked by :func:`check_limits` at validate time and
again for command-line overrides. ``docs/format.md`` ("Limits") lists them with the same reasons.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from vdcgraph.description.schema import INVALID, Context, fmt
from vdcgraph.description.yaml_source import YMap, YNode

__all__ = [
    "MAX_CLOSED_LOOP_STATES",
    "MAX_DISTURBANCES",
    "MAX_SUBSYSTEMS",
    "MAX_ELEMENTS",
    "MAX_FILTER_ORDER",
    "MAX_PLANT_COORDINATES",
    "MAX_RUN_BYTES",
    "MAX_SECTIONS",
    "MAX_SERIES_ORDER",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "check_limits",
    "plant_coordinates",
    "run_bytes",
    "steps",
    "subsystem_table",
]

MAX_SUBSYSTEMS = 500
"""Subsystems of one robot: 25 times chain10's 21. The controller visits every subsystem at every step in
Python, so a step costs O(subsystems)."""

MAX_SECTIONS = 1_000
"""Controller sections N of a flexible link: 10 times the paper's N = 100. The march's set-up and steps grow
faster than N^2 (N = 100: 30 us a step; N = 1000: 4 s to build, 8 ms a step; N = 5000: 100 s to build)."""

MAX_ELEMENTS = 500
"""Plant beam elements per flexible link: 25 times the 20 that converge the first modes to 1e-5. The plant
is dense (a symmetric eigenproblem of size 2 x elements x links); 500 elements on one link take a few seconds
and 16 MB, 10 000 would need 3 GB."""

MAX_PLANT_COORDINATES = 2_000
"""Plant coordinates over all links (2 per element per link, plus the base's and the joints'): keeps the
plant's dense matrices under 32 MB each and its eigenproblem under about 10 s."""

MAX_SERIES_ORDER = 10
"""Series truncation K: the series needs time derivatives up to 2K + 1 of the tip signals from a jet filter
of order 2K + 2; beyond K = 10 (a jet of order 22) those derivatives are rounding noise amplified by
(2 pi f_c dt)^-k, and K = 2 is already the robust default."""

MAX_FILTER_ORDER = 32
"""Cascaded first-order low-passes of a damper or the tip low-pass: each adds a state and 90 degrees of
phase lag at high frequency; 4 is the default and more than 32 only delays the loop."""

MAX_DISTURBANCES = 100
"""External loads of one robot: each is sampled at every step and applied through the plant's response to
it; 100 is one at every port of a 50-link chain."""

MAX_SUBSTEPS = 100
"""Substeps per control period of the large-motion plant (either integrator): each is a nonlinear solve, so a
period costs O(substeps); 4 is the default."""

MAX_CLOSED_LOOP_STATES = 3_000
"""States of the closed loop (plant + controller) that ``stability`` analyses: it forms the dense one-sample
map and its eigenvectors, O(n^2) memory and O(n^3) time; 3000 states take about 0.5 GB and half a minute
(chain10 has 1004, a marching link about 2 per section)."""

MAX_STEPS = 2_000_000
"""Samples of one run, duration / dt + 1: 2000 s at the paper's 1 ms, 33 minutes of simulated time."""

MAX_RUN_BYTES = 1024**3
"""Estimated memory of a run's logs [bytes] (see :func:`run_bytes`): 1 GiB, half of the 2 GB a run may take,
the rest for the plant, the controller and Python."""


def steps(duration: float, dt: float) -> float:
    """Samples of a run, ``floor(duration / dt) + 1``, as a float (``inf`` when the ratio overflows)."""
    ratio = duration / dt
    return math.floor(ratio + 1e-9) + 1.0 if math.isfinite(ratio) else math.inf


def plant_coordinates(subsystems: Mapping[str, tuple[Any, Any]], elements: int) -> tuple[int, int]:
    """``(n_z, n_rigid)``: plant coordinates and rigid-body modes of a robot, without assembling it.

    ``subsystems`` maps names to ``(type, params)`` (:func:`subsystem_table`). Each type counts what it adds
    in :func:`vdcgraph.plant.assembly.assemble` (``behaviour.plant_coordinates``: 2 per free base, 1 per
    pivot, 1 per unlocked joint, which are the rigid-body modes; 2 per element of each flexible link).
    """
    n_z = n_rigid = 0
    for t, p in subsystems.values():
        z, r = t.behaviour.plant_coordinates(p, elements)
        n_z += z
        n_rigid += r
    return n_z, n_rigid


def run_bytes(n_steps: float, subsystems: Mapping[str, tuple[Any, Any]], n_z: int, *,
              audit: bool = False, loads: int = 0) -> float:
    """Estimated memory of a run's logs [bytes]: 8 bytes x steps x numbers kept per step.

    A run logs about 6 columns per subsystem, each held about 12 times over (logs, references, noise,
    series, the CSV table), and the plant state and its velocity (4 n_z). The audit also records every
    port's flows and the fields of the sections: about 500 numbers per subsystem per step, plus 2 per
    section. Each external load adds its sampled force and moment (6 numbers with copies). Calibrated on
    the bundled robots (a 60 s run of paper_system1 takes 41 MB, a 20 s audit
    of system1_robust 240 MB) and rounded up.
    """
    per_step = 72 * len(subsystems) + 4 * n_z + 6 * loads
    if audit:
        sections = sum(int(getattr(p, "sections", 0) or 0) for _, p in subsystems.values())  # a link's N
        per_step += 500 * len(subsystems) + 2 * sections
    return 8.0 * n_steps * per_step


def _node(nodes: Mapping[str, YNode | None], *keys: str) -> YNode | None:
    where = nodes.get(keys[0])
    for k in keys[1:]:
        if isinstance(where, YMap) and k in where.items:
            where = where.items[k]
    return where


def check_limits(sections: Mapping[str, Any], nodes: Mapping[str, YNode | None],
                 subsystems: Mapping[str, tuple[str, Any]], ctx: Context, *, what: str = "") -> None:
    """Record an error for each combined bound a robot exceeds (steps, plant size, memory, modes).

    Parameters
    ----------
    sections : mapping
        The checked sections (``simulation``, ``plant``); INVALID ones are skipped.
    nodes : mapping
        Their YAML nodes, for locations (empty for command-line overrides).
    subsystems : mapping of str to (type name, params)
        Every subsystem with valid parameters.
    ctx : Context
    what : str
        How the duration was given, for messages (``" (--duration)"``).
    """
    sim, plant = sections.get("simulation"), sections.get("plant")
    if sim is None or sim is INVALID:
        return
    n = steps(sim.duration, sim.dt)
    where = _node(nodes, "simulation", "duration")
    if n > MAX_STEPS:
        ctx.error(where, "simulation.duration",
                  f"makes duration / dt = {fmt(n - 1)} steps, more than the {MAX_STEPS} a run may take "
                  f"(each step is logged in memory; got duration {fmt(sim.duration)} s{what}, "
                  f"dt {fmt(sim.dt)} s)")
        return
    if plant is None or plant is INVALID or any(p is INVALID for _, p in subsystems.values()):
        return
    n_z, n_rigid = plant_coordinates(subsystems, int(plant.elements))
    if n_z > MAX_PLANT_COORDINATES:
        ctx.error(_node(nodes, "plant", "elements"), "plant.elements",
                  f"makes {n_z} plant coordinates over the robot's links, more than {MAX_PLANT_COORDINATES} "
                  f"(the plant is dense: its eigenproblem grows as the cube; got {plant.elements} elements "
                  "per link)")
        return
    flexible = n_z - n_rigid
    if plant.flexible_modes != "all" and int(plant.flexible_modes) > flexible:
        ctx.error(_node(nodes, "plant", "flexible_modes"), "plant.flexible_modes",
                  f"asks for more flexible modes than the mesh has: {plant.elements} elements per link give "
                  f"{flexible} (got {plant.flexible_modes}; write 'all' to keep every mode)")
    loads = sections.get("disturbances")
    need = run_bytes(n, subsystems, n_z, loads=len(loads) if isinstance(loads, dict) else 0)
    if need > MAX_RUN_BYTES:
        ctx.error(where, "simulation.duration",
                  f"makes a run of {fmt(n)} steps whose logs would need about {need / 2**30:.1f} GiB, more "
                  f"than the {MAX_RUN_BYTES / 2**30:g} GiB a run may take (got duration {fmt(sim.duration)} s"
                  f"{what}, dt {fmt(sim.dt)} s; shorten the run or lengthen dt)")


def subsystem_table(entries: Any) -> dict[str, tuple[Any, Any]]:
    """``name -> (type, params)`` of a description's or a model's subsystems (INVALID params kept; a subsystem
    of unknown type left out). ``type`` is the :class:`~vdcgraph.subsystems.SubsystemType`."""
    out: dict[str, tuple[Any, Any]] = {}
    for s in entries:
        t = getattr(s, "type_info", None) or getattr(s, "type", None)
        if t is None or isinstance(t, str):
            continue
        out[s.name] = (t, s.params)
    return out

