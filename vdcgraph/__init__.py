"""vdcgraph: virtual decomposition control of robots with flexible links, declared as a graph.

>>> import vdcgraph
>>> model = vdcgraph.load_robot("system1_robust")          # a bundled robot, or a YAML path
>>> vdcgraph.stability(model).verdict                      # the exact certificate, before running
'stable'
>>> result = vdcgraph.simulate(model, duration=0.5)        # [s]
>>> result.columns()[6]                                    # (name, meaning, unit) of each column
('tip_error', 'tip error y_d - y(l) (large_motion: distance from the desired tip in the plane)', 'm')

The public entry points are imported lazily so that ``import vdcgraph`` stays fast: numpy, scipy and
networkx are loaded only when a robot is loaded or simulated; rerun and matplotlib only when asked for,
dask and pyarrow only when a sweep runs.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "load_robot", "load_robot_text", "simulate", "stability", "suggest", "audit", "modes",
           "sweep", "bundled_robots", "SimulationResult", "ConfigError", "DivergenceError"]

_LAZY = {
    "load_robot": ("vdcgraph.graph.load", "load_robot"),
    "load_robot_text": ("vdcgraph.graph.load", "load_robot_text"),
    "simulate": ("vdcgraph.simulation", "simulate"),
    "stability": ("vdcgraph.analysis.stability", "stability"),
    "suggest": ("vdcgraph.analysis.suggest", "suggest"),
    "bundled_robots": ("vdcgraph.description", "bundled_robots"),
    "SimulationResult": ("vdcgraph.simulation.result", "SimulationResult"),
    "audit": ("vdcgraph.analysis.audit", "audit"),
    "modes": ("vdcgraph.plant", "natural_frequencies"),
    "sweep": ("vdcgraph.sweeps.engine", "sweep"),
    "ConfigError": ("vdcgraph.errors", "ConfigError"),
    "DivergenceError": ("vdcgraph.errors", "DivergenceError"),
}


def __dir__() -> list[str]:
    # What a user can call, not the module's plumbing.
    return sorted(__all__)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'vdcgraph' has no attribute {name!r}")
