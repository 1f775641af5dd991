"""The plant: a converged finite-element model of the robot graph, integrated exactly at the control period.

It shares no code with the controller (``vdcgraph.control``); both read only the compiled model and the
neutral math in ``vdcgraph.fem``. Usage follows the model/data split::

    plant = build_plant(model)          # immutable, compiled once
    x = plant.initial_state()           # flat modal state [q, qd]
    y = plant.measure(x)                # what the controller may see
    plant.step(x, u)                    # one zero-order-hold period, in place
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from vdcgraph.fem.hermite import field_matrix
from vdcgraph.plant.assembly import Assembly, LinkMesh, assemble
from vdcgraph.plant.large_motion import LargeMotionPlant, build_large_motion_plant
from vdcgraph.plant.modal import ZOH, Modes, modes, zoh

if TYPE_CHECKING:
    from vdcgraph.graph.model import Model

__all__ = ["Plant", "LargeMotionPlant", "build_plant", "natural_frequencies", "Assembly", "LinkMesh"]


@dataclass(frozen=True)
class Plant:
    """Compiled plant: modal matrices, exact ZOH coefficients and sensor maps.

    Attributes
    ----------
    dt : float
        Zero-order-hold period [s].
    omega, zeta : ndarray
        Retained modes' natural frequencies [rad/s] and damping ratios [-].
    Phi : ndarray, shape (n_z, n_modes)
        Retained mode shapes (physical coordinates ``z = Phi q``).
    C : ndarray, shape (n_sensors, n_modes)
        Measured signals as a function of ``q``, rows in the order of
        :func:`vdcgraph.graph.signals.sensor_names` (per flexible link ``y(0), y'(0), y(l), y'(l)`` in its
        local frame [m, rad]; joint angles q [rad]; rigid-body ``w, theta`` at B [m, rad]).
    sensor_names : tuple of str
    input_names : tuple of str
        Columns of the inputs, in the order of :func:`vdcgraph.graph.signals.input_names`
        (``("f_B", "m_B")`` for a free base [N, N m]; then joint torques, body forces and moments).
    assembly : Assembly
        The physical model (M, K, B, link meshes) it was built from.
    n_rigid : int
        Rigid-body modes among the retained ones.
    """

    dt: float
    omega: NDArray[np.float64]
    zeta: NDArray[np.float64]
    Phi: NDArray[np.float64]
    C: NDArray[np.float64]
    sensor_names: tuple[str, ...]
    input_names: tuple[str, ...]
    assembly: Assembly
    n_rigid: int
    _zoh: ZOH

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    @property
    def n_state(self) -> int:
        return 2 * self.n_modes

    def initial_state(self) -> NDArray[np.float64]:
        """At rest and undeformed."""
        return np.zeros(self.n_state)

    def measure(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Sensor values ``C q`` [m, rad]."""
        return self.C @ x[: self.n_modes]

    def step(self, x: NDArray[np.float64], u: NDArray[np.float64]) -> None:
        """Advance ``x`` in place by one period with the input ``u`` held (exact).

        The modal oscillators are decoupled, so the step costs O(n_modes): ``[q, qd]`` is viewed as a
        (2, n) array and updated with the diagonal and anti-diagonal of every 2x2 transition matrix.
        """
        xs = x.reshape(2, -1)
        z = self._zoh
        cross = z.anti * xs[::-1]
        xs *= z.diag
        xs += cross
        xs += (z.bd @ u).reshape(2, -1)

    def load_input(self, subsystem: int, port: str) -> NDArray[np.float64]:
        """(2 n_modes, 2): the ZOH step's response to an external lateral force [N] and moment [N m] held
        over one period at a port (``x += G @ [f, m]`` after :meth:`step`); for disturbances."""
        G = self.Phi.T @ self.assembly.port_rows(subsystem, port).T  # generalized forces of (f, m)
        return zoh(self.omega, self.zeta, G, self.dt).bd

    def discrete_matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Dense ``(Ad, Bd)`` of ``x+ = Ad x + Bd u`` (for stability analysis)."""
        return self._zoh.matrices()

    def physical(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Physical coordinates and velocities ``(z, zd)``."""
        n = self.n_modes
        return self.Phi @ x[:n], self.Phi @ x[n:]

    def field_operator(self, link: int, x_points: NDArray[np.float64], derivative: int = 0) -> NDArray[np.float64]:
        """Matrix mapping ``q`` (or ``qd``) to a link's field ``y^(derivative)`` at ``x_points``.

        Parameters
        ----------
        link : int
            Position of the link in ``assembly.links`` (graph order).
        x_points : ndarray
            Points along the link [m].
        derivative : int
            0 for y [m], 1 for y' [rad], 2 for y'' [1/m].
        """
        mesh = self.assembly.links[link]
        return field_matrix(mesh.length, mesh.n_elements, x_points, derivative) @ mesh.T @ self.Phi

    def port_operator(self, subsystem: int, port: str) -> NDArray[np.float64]:
        """(2, n_modes): global lateral displacement [m] and slope [rad] of a port as a function of ``q``."""
        return self.assembly.port_rows(subsystem, port) @ self.Phi

    def energy(self, x: NDArray[np.float64]) -> float:
        """Kinetic plus strain energy of the retained modes [J]."""
        n = self.n_modes
        return 0.5 * float(x[n:] @ x[n:] + (self.omega**2) @ (x[:n] ** 2))


def _full_modes(asm: Assembly) -> Modes:
    return modes(asm.M, asm.K, asm.n_rigid)


def natural_frequencies(model: Model) -> tuple[NDArray[np.float64], int]:
    """All natural frequencies of the plant mesh [rad/s] and the number of rigid modes.

    Parameters
    ----------
    model : vdcgraph.graph.Model
        The compiled robot; its ``plant`` section gives the mesh (``flexible_modes`` is not applied).

    Returns
    -------
    omega : ndarray
        Natural frequencies [rad/s], ascending, the rigid-body modes (0) first.
    n_rigid : int
        How many of them are rigid-body modes.

    Examples
    --------
    >>> import vdcgraph
    >>> omega, n_rigid = vdcgraph.modes(vdcgraph.load_robot("paper_system1"))
    >>> n_rigid, round(float(omega[2]) / (2 * 3.141592653589793), 2)   # first flexible mode [Hz]
    (2, 36.31)
    """
    m = _full_modes(assemble(model))
    return m.omega, m.n_rigid


def build_plant(model: Any, dt: float | None = None) -> Plant | LargeMotionPlant:
    """Compile the plant of a robot model (the formulation ``model.plant.model`` names).

    Parameters
    ----------
    model : vdcgraph.graph.Model
        Compiled robot; ``model.plant`` gives elements, ``flexible_modes`` (``"all"`` or K), ``zeta``, and
        the formulation ``model``: ``small_motion`` (this module's :class:`Plant`) or ``large_motion``
        (:class:`~vdcgraph.plant.large_motion.LargeMotionPlant`).
    dt : float, optional
        Hold period [s]; default ``model.simulation.dt``.
    """
    cfg = model.plant
    if getattr(cfg, "model", "small_motion") == "large_motion":
        return build_large_motion_plant(model, dt)
    dt = float(model.simulation.dt if dt is None else dt)
    asm = assemble(model)
    m = _full_modes(asm)
    keep = m.omega.size
    if cfg.flexible_modes != "all":
        keep = min(keep, m.n_rigid + int(cfg.flexible_modes))
    omega = m.omega[:keep]
    Phi = m.Phi[:, :keep]
    zeta = np.where(np.arange(keep) < m.n_rigid, 0.0, float(cfg.zeta))
    G = Phi.T @ asm.B
    C = asm.Cz @ Phi
    return Plant(
        dt=dt, omega=omega, zeta=zeta, Phi=Phi, C=C, sensor_names=asm.sensor_names,
        input_names=asm.input_names, assembly=asm, n_rigid=m.n_rigid, _zoh=zoh(omega, zeta, G, dt),
    )
