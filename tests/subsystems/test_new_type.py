"""A new subsystem type is one module and one register line (issue 11, item 1): a massless rigid "spacer" is
declared entirely here, registered, loaded, assembled into the plant, given a law by the solver, drawn and
simulated, then unregistered; no vdcgraph module is touched.

Physics check: a spacer of length 0 is a weld, so the robot must run exactly as the bundled welded pair; a
spacer of length L moves its tip as V_T = [[1, L], [0, 1]] V_B.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import vdcgraph
from tests.conftest import ROBOTS
from vdcgraph.description.schema import param
from vdcgraph.graph.load import load_robot_text
from vdcgraph.subsystems import Behaviour, Port, SubsystemType, register, unregister


@dataclass(frozen=True, kw_only=True)
class SpacerParams:
    """length : float  distance from B to T along x [m] >= 0."""

    length: float = param("float", default=0.0, ge=0, le=1e4, unit="m", doc="distance from B to T")


class SpacerBehaviour(Behaviour):
    """A massless rigid bar: w_T = w_B + L theta_B, theta_T = theta_B; it measures w, theta at B."""

    sensor_order = 3
    units = {"w": "m", "theta": "rad"}  # noqa: RUF012 (a test's toy type)
    has_law = True

    def sensors(self, params: Any) -> tuple[str, ...]:
        return ("w", "theta")

    def assemble(self, sub: Any, kit: Any) -> None:
        w_b, th_b = kit.base_rows(sub)
        kit.port(sub, "T", (kit.comb((1.0, w_b), (sub.params.length, th_b)), th_b))
        kit.sensor(sub, "w", w_b)
        kit.sensor(sub, "theta", th_b)

    def vdc_node(self, sub: Any, kit: Any) -> Any:  # a rigid body element without inertia
        return kit.body(mass=0.0, inertia=0.0, com=0.0, meas=(kit.sensor("w"), kit.sensor("theta")))

    def lever_arm(self, params: Any, port: str) -> float:
        return float(params.length)

    def tip_offset(self, params: Any, port: str) -> float:
        return float(params.length)


SPACER = SubsystemType(name="test_spacer", params=SpacerParams, base_port=Port("B"), tip_ports=(Port("T"),),
                       doc="massless rigid spacer (test)", behaviour=SpacerBehaviour())


@pytest.fixture
def spacer():
    register(SPACER)  # the one register line
    yield SPACER
    unregister(SPACER.name)


def _with_spacer(length: float) -> str:
    text = (ROBOTS / "welded_pair.yaml").read_text()
    text = text.replace("  tip:\n    type: end_effector", f"  gap:\n    type: test_spacer\n    length: {length}\n"
                                                          "  tip:\n    type: end_effector")
    return text.replace("  - [half1.T, half2.B]", "  - [half1.T, gap.B]\n  - [gap.T, half2.B]")


def test_a_zero_spacer_runs_as_the_weld(spacer):
    weld = vdcgraph.load_robot(ROBOTS / "welded_pair.yaml")
    gap = load_robot_text(_with_spacer(0.0), "gap.yaml")
    assert gap.subsystem("gap").type_info is SPACER
    a = vdcgraph.simulate(weld, 1.0)
    b = vdcgraph.simulate(gap, 1.0)
    assert "gap.w" in b.series and "gap.w" not in a.series
    for name in ("half2.yl", "half1.y0", "f_B", "m_B"):
        x, y = np.asarray(a.series[name]), np.asarray(b.series[name])
        assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max(), name
    assert np.abs(np.asarray(a.series["half2.yl"])).max() > 1e-3  # it moved


def test_a_spacer_offsets_what_hangs_on_it(spacer):
    from vdcgraph.plant import build_plant
    from vdcgraph.viz.shapes import layout

    model = load_robot_text(_with_spacer(0.3), "gap.yaml")
    g, h2 = model.index("gap"), model.index("half2")
    assert layout(model)[(h2, "B")] == pytest.approx(0.75 + 0.3)
    asm = build_plant(model).assembly
    np.testing.assert_allclose(asm.port_rows(h2, "B"), np.array([[1.0, 0.3], [0.0, 1.0]]) @ asm.port_rows(g, "B"))
    result = vdcgraph.simulate(model, 1.0)
    assert np.isfinite(np.asarray(result.series["half2.yl"])).all()


def test_after_unregister_the_type_is_unknown():
    with pytest.raises(vdcgraph.ConfigError, match="unknown subsystem type 'test_spacer'"):
        load_robot_text(_with_spacer(0.0), "gap.yaml")
