"""A test-only subsystem type with two tip ports, to build branched trees."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from vdcgraph.description.schema import param
from vdcgraph.subsystems import Behaviour, Port, SubsystemType, register, unregister


@dataclass(frozen=True, kw_only=True)
class HubParams:
    """A rigid hub (test only): ``mass`` [kg] > 0."""

    mass: float = param("float", gt=0, unit="kg", doc="mass")


class HubBehaviour(Behaviour):
    """In the plant: a point mass with a small inertia at B, both tips at B; no VDC law."""

    def assemble(self, sub: Any, kit: Any) -> None:
        rows = kit.base_rows(sub)
        kit.mass(rows, np.diag([sub.params.mass, 1e-3 * sub.params.mass]))
        for port in sub.tip_ports:
            kit.port(sub, port, rows)


HUB = SubsystemType(name="test_hub", params=HubParams, base_port=Port("B"),
                    tip_ports=(Port("T1"), Port("T2")), root="never", leaf="may", doc="test hub",
                    massive=True, behaviour=HubBehaviour())


@pytest.fixture
def hub_type():
    register(HUB)
    try:
        yield HUB
    finally:
        unregister(HUB.name)
