"""From a robot file to a compiled :class:`~vdcgraph.graph.model.Model`: read, check, build the tree, compile.

This is where the description (YAML, schema, located errors; :mod:`vdcgraph.description`), the subsystem
types (:mod:`vdcgraph.subsystems`) and the graph meet: the loader is handed the registry of types, so the
description layer imports neither the types nor the graph.

Public API
----------
load_robot(path)                  -> Model   (a file path, or the name of a bundled robot)
load_robot_text(text, filename)   -> Model

Every problem a user can cause raises :class:`~vdcgraph.errors.ConfigError` (several at once:
:class:`~vdcgraph.errors.ConfigErrors`), whose ``str`` is ``FILE:LINE:COL: PATH what is wrong (got X)``,
one line per problem. The format is described in ``docs/format.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vdcgraph.description.loader import read_description, read_source, resolve_robot_path
from vdcgraph.graph.build import build_graph, check_tree
from vdcgraph.graph.limits import vdc_limits
from vdcgraph.graph.model import Model, compile_description
from vdcgraph.graph.rows import redundant_coordinates
from vdcgraph.subsystems import SUBSYSTEM_TYPES

__all__ = ["load_robot", "load_robot_text"]


def load_robot(path: str | Path, *, types: Mapping[str, Any] | None = None) -> Model:
    """Load, check and compile a robot file.

    Parameters
    ----------
    path : str or Path
        A YAML file, or the name of a bundled robot (``"paper_system1"``).
    types : mapping of str to SubsystemType, optional
        The subsystem types the file may use; default the registry :data:`vdcgraph.subsystems.SUBSYSTEM_TYPES`.

    Returns
    -------
    Model
        The compiled, immutable model.

    Raises
    ------
    ConfigError
        For a missing or unreadable file and for every problem in it (all independent problems together,
        as a :class:`~vdcgraph.errors.ConfigErrors`).

    Examples
    --------
    >>> import vdcgraph
    >>> model = vdcgraph.load_robot("two_link_arm")    # a bundled robot by name, or a path
    >>> [s.name for s in model.subsystems]
    ['base', 'link1', 'joint', 'link2', 'tip']
    >>> model.subsystem("link1").params.EI            # [N m^2]
    500.0
    """
    p = resolve_robot_path(path)
    display = str(path) if Path(path).exists() else str(p)
    text, data = read_source(p, display)
    return _compile(text, display, source_path=str(p.resolve()), data=data, base_dir=str(p.resolve().parent),
                    types=types)


def load_robot_text(text: str, filename: str = "<string>", *, base_dir: str | Path | None = None,
                    types: Mapping[str, Any] | None = None) -> Model:
    """Check and compile a robot given as YAML text.

    Parameters
    ----------
    text : str
        The YAML document.
    filename : str
        Name shown in error locations. Relative paths in the document (CSV signals) are resolved from
        ``base_dir``, else from the directory of ``filename`` if it exists, else the current directory.
    types : mapping of str to SubsystemType, optional
        As for :func:`load_robot`.
    """
    if base_dir is None:
        parent = Path(filename).parent
        base_dir = parent if filename and not filename.startswith("<") and parent.is_dir() else Path.cwd()
    return _compile(text, filename, source_path="", data=None, base_dir=str(Path(base_dir).resolve()), types=types)


def _compile(text: str, display: str, *, source_path: str, data: bytes | None, base_dir: str,
             types: Mapping[str, Any] | None) -> Model:
    desc, ctx = read_description(text, display, types=SUBSYSTEM_TYPES if types is None else types,
                                 source_path=source_path, data=data, base_dir=base_dir)
    graph = None
    if desc.connections_ok and not any(s.type is None for s in desc.subsystems) and desc.subsystems:
        graph = build_graph(desc)
        check_tree(desc, graph, ctx)
    ctx.raise_if_errors()
    assert graph is not None
    model = compile_description(desc, graph)
    # What the plant and the VDC solver cannot do is an error of the file, found here rather than when a
    # run starts.
    for where, message in redundant_coordinates(model):
        ctx.error(desc.locate(where), where, message)
    for limit in vdc_limits(model):
        ctx.error(desc.locate(limit.where), limit.where, limit.message)
    if not ctx.errors:  # a tip path's reach and singularities, on a chain the law accepts
        from vdcgraph.description.path_geometry import path_errors

        for where, message in path_errors(model):
            ctx.error(desc.locate(where), where, message)
    from vdcgraph.description.damping import damping_channel_errors
    from vdcgraph.description.sections import payload_errors
    from vdcgraph.graph.signals import input_names

    for where, message in damping_channel_errors(model, input_names(model)) + payload_errors(model):
        ctx.error(desc.locate(where), where, message)  # controller.damping's channels, the plant's payload
    ctx.raise_if_errors()
    return model
