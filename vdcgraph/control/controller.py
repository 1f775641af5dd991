"""The VDC controller of any robot: the graph solver, compiled to one matrix for the 1 kHz loop.

Every robot, the seed paper's single link included, takes this one path: the solver walks the compiled
model (:mod:`vdcgraph.control.solver`), and :func:`build_controller` compiles its readable step into
``[s+; u; log] = M [s; y; r]`` (:mod:`vdcgraph.control.linear`).
"""

from __future__ import annotations

from typing import Any

from vdcgraph.control.damping import with_damping
from vdcgraph.control.linear import LinearController, compile_linear
from vdcgraph.control.solver import LOG_NAMES, GraphVDC, build_graph_solver
from vdcgraph.errors import ConfigError

__all__ = ["LOG_NAMES", "build_controller"]


def build_controller(model: Any, dT: float | None = None, *, compiled: bool = True) -> GraphVDC | LinearController:
    """Build the VDC controller of a robot model.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        Compiled robot (``controller.type: vdc``).
    dT : float, optional
        Control period [s]; default ``model.simulation.dt``.
    compiled : bool
        Return the controller compiled to one matrix (the fast path; default) or the readable solver.

    Notes
    -----
    With ``plant: {model: large_motion}`` it is the large-motion law of docs/theory.md section 6b
    (:mod:`vdcgraph.control.large_motion`): today's solver on the measurements lifted from the body frames.
    """
    dT = float(model.simulation.dt if dT is None else dT)
    if getattr(model.plant, "model", "small_motion") == "large_motion":
        from vdcgraph.control.large_motion import build_large_motion_controller

        return build_large_motion_controller(model, dT, compiled=compiled)  # type: ignore[return-value]
    solver = build_graph_solver(model, dT)
    damping = getattr(model.controller, "damping", None)  # active paths in parallel (control/damping.py)
    if not compiled:
        return with_damping(solver, damping)
    try:
        return with_damping(compile_linear(solver, n_meas=solver.n_meas, n_u=len(solver.input_names),
                                           n_log=len(solver.log_names)), damping)
    except ConfigError as exc:  # say which robot
        raise ConfigError(f"{model.source_path or model.name}: {exc.message}") from None
