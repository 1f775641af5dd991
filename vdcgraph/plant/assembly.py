"""Assembly of a robot graph into one finite-element model ``M zdd + D zd + K z = B u``.

The independent coordinates ``z`` are built by walking the graph from the base to the tips. Every port
carries a lateral displacement and a slope *in the global frame*, each a linear combination of ``z`` (a
row of a transformation matrix). Each type adds its part through a kit of rows (its ``behaviour.assemble``,
in its own module; the walk and the kit are :mod:`vdcgraph.graph.rows`, which validate also runs to find
redundant coordinates); this module forms the matrices. What the bundled types do is summarized here. Constraints are
eliminated by construction, not by penalties:

- a rigid cut gives the downstream base port the very rows of the upstream tip port, so welded links
  share their nodal DOFs;
- a fixed pivot or a clamp leaves a row empty (the coordinate is zero);
- a ``flexible_link`` adds its interior and tip nodal DOFs; its local slopes are ``orientation`` times the
  global ones (lateral displacements are the same);
- an unlocked ``revolute_joint`` adds one hinge coordinate q: its T has the rows of its B, with q added to
  the slope; the motor torque is the generalized force on q (equal and opposite moments on the two sides).
  A locked joint is a rigid cut;
- a ``rigid_body`` adds no coordinate: its 2x2 mass block M_B = [[m, m c], [m c, J_B]] acts on the rows
  of its B, and its tip i gets the rows (w_B + s_i theta_B, theta_B);
- an ``end_effector`` is a massless free tip.

Inputs (actuator generalized forces) and sensors follow the order of :mod:`vdcgraph.graph.signals`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.fem.hermite import link_matrices
from vdcgraph.graph.rows import dense, walk_rows
from vdcgraph.graph.signals import input_signals, sensor_signals

__all__ = ["Assembly", "LinkMesh", "assemble"]



@dataclass(frozen=True)
class LinkMesh:
    """Where a flexible link's nodal DOFs live in the global coordinates.

    Attributes
    ----------
    subsystem : int
        Index of the link in the model.
    length : float
        Link length [m].
    n_elements : int
        Number of Hermite elements.
    T : ndarray, shape (2 * (n_elements + 1), n_z)
        Local nodal DOFs ``(w_0, theta_0, ..., w_n, theta_n)`` (the link's own frame, orientation
        applied) as a function of ``z``.
    orientation : int
        +1 or -1: the link's local x along or against the global x.
    M, K : ndarray, shape (2 * (n_elements + 1),) * 2
        The link's own mass and stiffness in its local nodal DOFs (the plant's ``rho_scale``, ``EI_scale``
        applied): the assembly adds ``T^T M T``, ``T^T K T``; the audit measures the link's energies with them.
    """

    subsystem: int
    length: float
    n_elements: int
    T: NDArray[np.float64]
    orientation: int = 1
    M: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    K: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)), repr=False)


@dataclass(frozen=True)
class Assembly:
    """Physical second-order model of the whole robot (undamped; damping is added modally).

    Attributes
    ----------
    M, K : ndarray, shape (n_z, n_z)
        Mass and stiffness matrices.
    B : ndarray, shape (n_z, n_inputs)
        Generalized forces of the actuator inputs, columns in ``input_names`` order.
    input_names : tuple of str
    links : tuple of LinkMesh
        Flexible links in ``model.base_to_tip`` order.
    n_z : int
    Cz : ndarray, shape (n_sensors, n_z)
        Measured signals as a function of ``z``, rows in ``sensor_names`` order.
    sensor_names : tuple of str
    ports : dict
        ``(subsystem index, port name) -> ndarray (2, n_z)``: global lateral displacement and slope of
        every port (base port of a subsystem included) as a function of ``z``.
    hinges : dict
        Unlocked joint index -> its coordinate index in ``z``.
    n_rigid : int
        Number of zero-frequency modes the structure has (base freedoms plus one per unlocked joint).
    """

    M: NDArray[np.float64]
    K: NDArray[np.float64]
    B: NDArray[np.float64]
    input_names: tuple[str, ...]
    links: tuple[LinkMesh, ...]
    n_z: int
    Cz: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    sensor_names: tuple[str, ...] = ()
    ports: dict = field(default_factory=dict)
    hinges: dict = field(default_factory=dict)
    n_rigid: int | None = None

    def port_rows(self, subsystem: int, port: str) -> NDArray[np.float64]:
        """(2, n_z): global displacement and slope of a port as a function of ``z``."""
        return self.ports[(subsystem, port)]


def assemble(model: Any) -> Assembly:
    """Assemble the plant's mass, stiffness, input and sensor matrices from a compiled model.

    A walk from the base to the tips: every subsystem's base port gets the rows of the port it is cut to,
    then its type adds what it contributes (:meth:`~vdcgraph.subsystems.behaviour.Behaviour.assemble`, with
    a :class:`~vdcgraph.graph.rows.RowKit`: :func:`~vdcgraph.graph.rows.walk_rows`).

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The compiled robot. ``model.plant`` supplies ``elements`` per link and the ``EI_scale`` and
        ``rho_scale`` by which the plant may differ from the controller's parameters.

    Returns
    -------
    Assembly

    Raises
    ------
    ValueError
        If a coordinate carries no inertia (e.g. an unlocked joint with nothing massive downstream), so
        that the mass matrix would be singular.
    """
    kit = walk_rows(model)
    n_z, hinges = kit.n_z, kit.hinges

    M = np.zeros((n_z, n_z))
    K = np.zeros((n_z, n_z))
    links = []
    for sub_index, length, n_el, rho, EI, o, rows in kit.beams:
        T = dense(rows, n_z)
        Ml, Kl = link_matrices(rho, EI, length, n_el)
        # T is identity on the link's own DOFs and sparse on its base pair: use only the columns it touches.
        cols = np.flatnonzero(np.any(T != 0.0, axis=0))
        Tc = T[:, cols]
        M[np.ix_(cols, cols)] += Tc.T @ Ml @ Tc
        K[np.ix_(cols, cols)] += Tc.T @ Kl @ Tc
        links.append(LinkMesh(sub_index, length, n_el, T, o, Ml, Kl))
    for w_b, th_b, MB in kit.masses:
        R = dense([w_b, th_b], n_z)
        M += R.T @ MB @ R

    massless = np.flatnonzero(np.abs(np.diag(M)) <= 0.0)
    if massless.size:
        where = [model.subsystems[j].name for j, k in hinges.items() if k in set(massless.tolist())]
        what = f" (the hinge of {', '.join(where)})" if where else ""
        raise ValueError(f"{model.name}: coordinate(s) {massless.tolist()}{what} carry no inertia: put a link "
                         "or a rigid body downstream of every unlocked joint and actuated base")

    sig_in = input_signals(model)
    sig_out = sensor_signals(model)
    B = dense([kit.inputs[(s.subsystem, s.quantity)] for s in sig_in], n_z).T
    Cz = dense([kit.sensors[(s.subsystem, s.quantity)] for s in sig_out], n_z)
    dense_ports = {key: dense(list(rows), n_z) for key, rows in kit.ports.items()}
    return Assembly(M=M, K=K, B=B, input_names=tuple(s.name for s in sig_in), links=tuple(links), n_z=n_z,
                    Cz=Cz, sensor_names=tuple(s.name for s in sig_out), ports=dense_ports, hinges=hinges,
                    n_rigid=kit.n_rigid)
