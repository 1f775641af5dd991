"""The controller side: trajectories, filters, the VDC solver and the open-loop driver.

Never imports ``vdcgraph.plant``: the controller sees only measurements.
"""

from __future__ import annotations

from typing import Any

from vdcgraph.control.controller import LOG_NAMES, build_controller
from vdcgraph.control.linear import LinearController, compile_linear
from vdcgraph.control.open_loop import OpenLoop, build_open_loop
from vdcgraph.control.solver import GraphVDC

__all__ = ["LOG_NAMES", "GraphVDC", "LinearController", "OpenLoop", "build", "build_controller",
           "build_open_loop", "compile_linear", "log_names"]


def build(model: Any, dT: float | None = None) -> LinearController | OpenLoop:
    """The controller that ``model.controller.type`` asks for (``vdc`` or ``open_loop``)."""
    if model.controller.type == "open_loop":
        return build_open_loop(model)
    try:
        return build_controller(model, dT)
    except NotImplementedError as exc:
        # A valid description that asks for what the solver cannot do yet: say where, as for bad input.
        from vdcgraph.errors import ConfigError, Location

        raise ConfigError(f"{exc} (robot {model.name!r})", Location(str(model.source_path)), "controller") from exc


def log_names(ctrl: Any) -> tuple[str, ...]:
    """Names of the values the controller writes to its per-step log row."""
    names = getattr(ctrl, "log_names", None)
    return tuple(names) if names is not None else LOG_NAMES
