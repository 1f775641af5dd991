"""vdcgraph: virtual decomposition control of robots with flexible links, declared as a graph.

The public entry points are imported lazily so that ``import vdcgraph`` stays fast: numpy, scipy and
networkx are loaded only when a robot is loaded or simulated; rerun and matplotlib only when asked for,
dask and pyarrow only when a sweep runs.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "load_robot", "load_robot_text", "simulate", "stability", "audit", "modes", "sweep",
           "ConfigError", "DivergenceError"]

_LAZY = {
    "load_robot": ("vdcgraph.graph.load", "load_robot"),
    "load_robot_text": ("vdcgraph.graph.load", "load_robot_text"),
    "simulate": ("vdcgraph.simulation", "simulate"),
    "stability": ("vdcgraph.analysis.stability", "stability"),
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
