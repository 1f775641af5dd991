"""The robot as a graph of subsystems (nodes) and cuts (edges), and its compiled immutable model.

:func:`compile_description` turns a checked :class:`~vdcgraph.description.loader.RobotDescription` into
a :class:`Model`; :func:`vdcgraph.graph.load.load_robot` does the whole way from a file.
"""

from __future__ import annotations

from vdcgraph.graph.build import build_graph, check_tree
from vdcgraph.graph.model import Cut, Model, SubsystemSpec, compile_description
from vdcgraph.graph.signals import input_names, sensor_names

__all__ = ["Cut", "Model", "SubsystemSpec", "build_graph", "check_tree", "compile_description", "input_names",
           "sensor_names"]
