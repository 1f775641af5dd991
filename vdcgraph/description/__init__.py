"""The robot description: YAML with source marks, declarative schema checks, located errors.

It knows no subsystem type and no graph: :func:`vdcgraph.graph.load.load_robot` hands the loader the
registry of types and compiles what it reads.

Public API
----------
bundled_robot_path(name)          -> Path
bundled_robots()                  -> list of names

Every problem a user can cause raises :class:`~vdcgraph.errors.ConfigError` (several at once:
:class:`~vdcgraph.errors.ConfigErrors`), whose ``str`` is ``FILE:LINE:COL: PATH what is wrong (got X)``,
one line per problem. The format is described in ``docs/format.md``.
"""

from __future__ import annotations

from vdcgraph.description.loader import (
    bundled_robot_path,
    bundled_robots,
    read_description,
    read_source,
    resolve_robot_path,
)

__all__ = ["bundled_robot_path", "bundled_robots", "read_description", "read_source", "resolve_robot_path"]

