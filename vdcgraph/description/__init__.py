"""The robot description: YAML with source marks, declarative schema checks, located errors.

It knows no subsystem type and no graph: :func:`vdcgraph.graph.load.load_robot` hands the loader the
registry of types and compiles what it reads.

Public API
----------
bundled_robot_path(name)          -> Path
bundled_robots()                  -> list of names
load_robot, load_robot_text       compatibility re-exports of :mod:`vdcgraph.graph.load` (see below)

Every problem a user can cause raises :class:`~vdcgraph.errors.ConfigError` (several at once:
:class:`~vdcgraph.errors.ConfigErrors`), whose ``str`` is ``FILE:LINE:COL: PATH what is wrong (got X)``,
one line per problem. The format is described in ``docs/format.md``.
"""

from __future__ import annotations

from typing import Any

from vdcgraph.description.loader import (
    bundled_robot_path,
    bundled_robots,
    read_description,
    read_source,
    resolve_robot_path,
)

__all__ = ["bundled_robot_path", "bundled_robots", "read_description", "read_source", "resolve_robot_path"]


def __getattr__(name: str) -> Any:
    # Compatibility: ``from vdcgraph.description import load_robot`` (cli.py, analysis/audit.py, sweeps/) keeps
    # working until those import vdcgraph.graph.load. The one edge description -> graph left; the package
    # cycle test (tests/test_package_cycles.py) lists it. Use vdcgraph.load_robot or vdcgraph.graph.load.
    if name in ("load_robot", "load_robot_text"):
        from vdcgraph.graph import load

        return getattr(load, name)
    raise AttributeError(f"module 'vdcgraph.description' has no attribute {name!r}")
