"""The plant's coordinates as rows: what every type's ``behaviour.assemble`` adds, before any matrix.

The walk from the base to the tips gives every port the global (w, theta) rows of the independent
coordinates ``z`` (``{coordinate index: coefficient}``; an empty row is a zero coordinate), records the
beams and mass blocks that carry inertia, the sensors and the inputs. The plant
(:func:`vdcgraph.plant.assembly.assemble`) forms M, K, B, C from it; validate
(:func:`redundant_coordinates`) asks it, on a one-element mesh, whether every coordinate carries inertia of
its own: no numerics of the physics, only which coordinates move what.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Row", "RowKit", "dense", "redundant_coordinates", "walk_rows"]

Row = dict[int, float]
"""A row of the transformation: {coordinate index: coefficient}; an empty row is a zero coordinate."""


def dense(rows: list[Row], n_z: int) -> NDArray[np.float64]:
    """The rows as a dense (len(rows), n_z) matrix."""
    out = np.zeros((len(rows), n_z))
    for i, row in enumerate(rows):
        for j, c in row.items():
            out[i, j] += c
    return out


def _comb(*terms: tuple[float, Row]) -> Row:
    """The row sum of coefficient * row."""
    out: Row = {}
    for c, row in terms:
        for j, v in row.items():
            out[j] = out.get(j, 0.0) + c * v
    return {j: v for j, v in out.items() if v != 0.0}


class RowKit:
    """What a type's ``assemble`` hook builds the plant with (:meth:`~vdcgraph.subsystems.behaviour.Behaviour.assemble`).

    Rows are ``{coordinate index: coefficient}`` (an empty row is a zero coordinate). The kit keeps the
    walk's bookkeeping; the matrices are formed once the walk is done (:func:`assemble`).

    Attributes
    ----------
    elements : int
        Hermite elements per flexible beam (``plant.elements``).
    """

    def __init__(self, model: Any, elements: int | None = None) -> None:
        self.model = model
        self.elements = int(model.plant.elements if elements is None else elements)
        self._rho_scale = float(model.plant.rho_scale)
        self._EI_scale = float(model.plant.EI_scale)
        self._payload = (float(getattr(model.plant, "payload", 0.0)), float(getattr(model.plant, "payload_inertia", 0.0)))
        self._payload_at = getattr(getattr(model, "task", None), "end_effector", None)
        self.n_z = 0
        self.n_rigid = 0
        self.ports: dict[tuple[int, str], tuple[Row, Row]] = {}
        self.beams: list[tuple[int, float, int, float, float, int, list[Row]]] = []
        self.masses: list[tuple[Row, Row, NDArray[np.float64]]] = []
        self.hinges: dict[int, int] = {}
        self.inputs: dict[tuple[int, str], Row] = {}
        self.sensors: dict[tuple[int, str], Row] = {}
        self.owner: list[int] = []  # the subsystem whose hook made each coordinate
        self._current = -1

    comb = staticmethod(lambda *terms: _comb(*terms))

    def new(self) -> Row:
        """A new independent coordinate."""
        self.n_z += 1
        self.owner.append(self._current)
        return {self.n_z - 1: 1.0}

    def rigid(self, n: int) -> None:
        """Declare ``n`` zero-frequency modes (base freedoms, a hinge)."""
        self.n_rigid += n

    def base_rows(self, sub: Any) -> tuple[Row, Row]:
        """Global (w, theta) rows of the port ``sub``'s base port is cut to (a rigid cut passes them)."""
        return self.ports[(sub.index, sub.base_port)]

    def port(self, sub: Any, port: str, rows: tuple[Row, Row]) -> None:
        """Set the global (w, theta) rows of one of ``sub``'s tip ports."""
        self.ports[(sub.index, port)] = rows

    def beam(self, sub: Any, rows: list[Row], *, length: float, rho: float, EI: float, orientation: int) -> None:
        """A chain of ``elements`` Hermite beam elements on the local nodal rows ``rows``
        (w_0, theta_0, ..., w_n, theta_n); the plant's ``rho_scale``, ``EI_scale`` are applied here."""
        self.beams.append((sub.index, length, self.elements, rho * self._rho_scale, EI * self._EI_scale,
                           orientation, rows))

    def payload(self, sub: Any) -> tuple[float, float]:
        """The plant's payload ``(plant.payload [kg], plant.payload_inertia [kg m^2])`` if ``sub`` is the task's
        end effector, else ``(0, 0)``: inertia of the plant alone (the controller's model has none there)."""
        return self._payload if sub.name == self._payload_at else (0.0, 0.0)

    def mass(self, rows: tuple[Row, Row], M: NDArray[np.float64]) -> None:
        """A 2x2 mass block acting on the (w, theta) rows."""
        self.masses.append((rows[0], rows[1], M))

    def hinge(self, sub: Any, row: Row) -> None:
        """Record a joint's own coordinate (for the massless-coordinate error)."""
        self.hinges[sub.index] = next(iter(row))

    def sensor(self, sub: Any, quantity: str, row: Row) -> None:
        self.sensors[(sub.index, quantity)] = row

    def input(self, sub: Any, quantity: str, row: Row) -> None:
        """The generalized force of an actuator input on the coordinates."""
        self.inputs[(sub.index, quantity)] = row


def walk_rows(model: Any, elements: int | None = None) -> RowKit:
    """Walk the model base to tips: each base port gets the rows of the port it is cut to (a rigid cut), then
    its type adds its part (``behaviour.assemble``). ``elements`` overrides ``plant.elements``."""
    kit = RowKit(model, elements)
    for idx in model.base_to_tip:
        sub = model.subsystems[int(idx)]
        if sub.base_cut >= 0:
            cut = model.cuts[sub.base_cut]
            kit.ports[(sub.index, sub.base_port)] = kit.ports[(cut.upstream, cut.upstream_port)]
        kit._current = sub.index
        sub.type_info.behaviour.assemble(sub, kit)
    return kit


def redundant_coordinates(model: Any) -> list[tuple[str, str]]:
    """``(where, message)`` when some motion of the coordinates moves nothing with inertia: the plant's mass
    matrix would be singular (two subsystems that move the same way with nothing massive between them,
    e.g. an unlocked joint right on a base that turns), or when a type has no plant model at all. Empty when
    the plant can be built.

    Beams (free-free consistent mass: positive definite on their nodal DOFs) and mass blocks (M_B positive
    definite) carry inertia on their rows; M is singular exactly when those rows, stacked, have a null
    space. Checked on a one-element mesh (which coordinates move what does not depend on the mesh).
    """
    from vdcgraph.subsystems.behaviour import Behaviour

    missing = [s for s in model.subsystems if type(s.type_info.behaviour).assemble is Behaviour.assemble]
    if missing:  # a type that declares no plant contribution: nothing to simulate
        return [(f"subsystems.{s.name}.type", f"the plant has no model of subsystem type '{s.type}' yet (its "
                                              "behaviour has no assemble)") for s in missing]
    kit = walk_rows(model, elements=1)
    if kit.n_z == 0:
        return []
    rows = [r for *_, beam_rows in kit.beams for r in beam_rows] + [r for w, th, _ in kit.masses for r in (w, th)]
    A = dense(rows, kit.n_z) if rows else np.zeros((0, kit.n_z))
    _, sv, Vt = np.linalg.svd(A) if A.shape[0] else (None, np.zeros(0), np.eye(kit.n_z))
    rank = int((sv > 1e-9 * (sv.max() if sv.size else 1.0)).sum())
    if rank == kit.n_z:
        return []
    null = Vt[rank:]
    coords = sorted({int(j) for v in null for j in np.flatnonzero(np.abs(v) > 1e-9 * np.abs(v).max())})
    order = {int(i): k for k, i in enumerate(model.base_to_tip)}
    owners = sorted({kit.owner[j] for j in coords}, key=order.__getitem__)
    last = model.subsystems[owners[-1]]
    others = [model.subsystems[i].name for i in owners[:-1]]
    whose = f"that of {', '.join(others)}" if others else "no inertia"
    return [(f"subsystems.{last.name}", f"its motion duplicates {whose}: nothing with inertia lies between them, "
                                        "so the plant's mass matrix would be singular; put a flexible link or a "
                                        "rigid body between them, or lock it")]
