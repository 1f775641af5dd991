"""What a subsystem type provides besides its parameters and ports: its behaviour.

A type module subclasses :class:`Behaviour` and hands an instance to its :class:`~vdcgraph.subsystems.SubsystemType`
(``behaviour=``). The generic walks call the hooks and know no type by name:

======================  ===========================================  ==========================================
hook                    called by                                    says
======================  ===========================================  ==========================================
``sensors``, ``inputs`` :mod:`vdcgraph.graph.signals`                what the plant measures and the actuators
                                                                     take (names, units, order)
``assemble``            :func:`vdcgraph.graph.rows.walk_rows`        its plant coordinates, mass, stiffness,
                        (the plant; validate's redundancy check)     port rows, sensor and input rows
``plant_coordinates``   :func:`vdcgraph.description.limits.plant_coordinates`  how many it adds (size limits)
``vdc_node``,           :func:`vdcgraph.control.solver.build_graph_solver`  which law element of the solver it is,
``lever_arm``                                                        with its parameters; tip-port lever arms
``limits``              :func:`vdcgraph.graph.limits.vdc_limits`     what the solver cannot run (located)
``tip_offset``,         :mod:`vdcgraph.viz.shapes`                   where its tip ports lie, how its port
``ports_from_signals``,                                              motion follows from its signals, what is
``draw``, ``plot_tab``                                               drawn, which tab plots its signals
======================  ===========================================  ==========================================

Each hook receives the subsystem (a :class:`~vdcgraph.graph.model.SubsystemSpec`: ``name``, ``index``, ``params``,
``tip_ports`` ...) and a *kit*: an object of the calling walk that offers the primitives (a new plant coordinate,
a Hermite beam, a mass block; a solver law element; a drawn joint). The type composes them; the walk never asks
what type it holds. The kits are duck-typed and documented at their walks, so this package imports neither
the plant, the controller, the graph nor the viewer.

The capability flags (``beam``, ``rigid_cut``, ``hosts_appendages``, ``large_motion_law``) are what other types'
rules ask about a neighbour ("the end effector sits at the tip of a beam").
"""

from __future__ import annotations

from typing import Any, ClassVar

__all__ = ["Behaviour"]


class Behaviour:
    """Default behaviour: no signals, no plant coordinates, no law, drawn as nothing (override what applies).

    Attributes
    ----------
    sensor_order, input_order : int
        Rank of the type's signals among the others: the measured signals are grouped by rank, then in
        ``model.base_to_tip`` order (flexible links 0, joints 1, the base 2, rigid bodies 3, end effectors 4);
        the inputs likewise (the base 0, joints 1, rigid bodies 3).
    units : dict of str to str
        Unit of every quantity the type measures or takes.
    beam : bool
        It is a flexible beam (carries a required field; an end effector may sit at its tip).
    hosts_appendages : bool
        Free beams (off the task's path) may hang on it and are released by it (a rigid body).
    large_motion_law : bool
        The large-motion VDC law (frames that turn) handles it.
    bare_inputs : bool
        Its inputs are named by the bare quantity (``f_B``), not ``<subsystem>.<quantity>``.
    plot_tab : str
        Where viewers plot its own signals: ``"Link ends"``, ``"Joint"`` (the joint plots), ``"Rigid bodies"``.
    """

    sensor_order: int = 0
    input_order: int = 0
    bare_inputs: bool = False
    plot_tab: str = ""
    units: ClassVar[dict[str, str]] = {}
    beam: bool = False
    hosts_appendages: bool = False
    large_motion_law: bool = False

    # ---- signals (vdcgraph.graph.signals) ------------------------------------------------------------------
    def sensors(self, params: Any) -> tuple[str, ...]:
        """Quantities the small-motion plant measures on it, in order."""
        return ()

    def large_motion_sensors(self, params: Any) -> tuple[str, ...]:
        """Quantities the large-motion plant measures on it, in order."""
        return ()

    def inputs(self, params: Any) -> tuple[str, ...]:
        """Actuator inputs it takes (generalized forces), in order."""
        return ()

    def rigid_cut(self, params: Any) -> bool:
        """Whether the instance is a rigid cut (a weld: what hangs on it hangs on its parent)."""
        return False

    # ---- plant (vdcgraph.plant.assembly) -------------------------------------------------------------------
    def assemble(self, sub: Any, kit: Any) -> None:
        """Add its coordinates, inertia, stiffness, port, sensor and input rows to the plant (see the kit
        :class:`vdcgraph.graph.rows.RowKit`)."""
        raise NotImplementedError(f"the plant has no model of subsystem {sub.name!r} yet")

    def plant_coordinates(self, params: Any, elements: int) -> tuple[int, int]:
        """``(coordinates, rigid-body modes)`` its ``assemble`` adds, for the size limits at validate time
        (``params`` may be INVALID: read it with ``getattr`` defaults)."""
        return 0, 0

    # ---- VDC law (vdcgraph.control.solver) -----------------------------------------------------------------
    has_law: bool = False

    def lever_arm(self, params: Any, port: str) -> float:
        """Offset s of a tip port from the base port within the subsystem's rigid frame [m] (what hangs
        there moves as V_T = [[1, s], [0, 1]] V_B in the solver); 0 for a port without one."""
        return 0.0

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        """Its law element in the solver (see :class:`vdcgraph.control.solver.LawKit`); the root (a base)
        configures the solver instead and returns None."""
        raise NotImplementedError(f"the VDC solver has no law for subsystem {sub.name!r}")

    # ---- what the solver supports (vdcgraph.graph.limits) --------------------------------------------------
    def limits(self, sub: Any, kit: Any) -> list[tuple[str, str]]:
        """Rules of the solver it breaks, as ``(where, message)`` (see :class:`vdcgraph.graph.limits.LimitKit`)."""
        return []

    # ---- drawing (vdcgraph.viz.shapes) ---------------------------------------------------------------------
    def tip_offset(self, params: Any, port: str) -> float:
        """Abscissa of a tip port from its base port along the global x in the undeformed robot [m]."""
        return 0.0

    def ports_from_signals(self, sub: Any, base: Any, signal: Any) -> tuple[Any, dict[str, Any]]:
        """Global (w, theta) motion of its ports, each shape (2, m), from its measured signals.

        ``base`` is the motion of the port it is cut to (None when unknown); ``signal(quantity)`` is its own
        measured series of a quantity at the frames (None when not measured). Returns its own base port's
        motion (None: the same as ``base``) and its tip ports'.
        """
        return None, ({p: base for p in sub.tip_ports} if base is not None else {})

    def draw(self, sub: Any, kit: Any) -> None:
        """Add its drawn shapes (beams are drawn from the plant's meshes: nothing here)."""
        return None
