"""A new subsystem type is one module and one register line (issue 11, item 1): a massless rigid "spacer" is
declared entirely here, registered, loaded, assembled into the plant, given a law by the solver, drawn and
simulated, then unregistered; no vdcgraph module is touched.

Physics check: a spacer of length 0 is a weld, so the robot must run exactly as the bundled welded pair; a
spacer of length L moves its tip as V_T = [[1, L], [0, 1]] V_B.

A prismatic joint (a lateral slider) is the same amount of code: the solver's one-coordinate joint element on
the lateral row of the port (axis 0) instead of the slope; it tracks its q_d while the tip tracks y_d (with
the law put on the wrong row, axis 1, q ends at 0.003 m instead of 0.05 m: the test fails).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import vdcgraph
from tests.conftest import ROBOTS
from vdcgraph.description.schema import param
from vdcgraph.description.sections import BASE_DAMPER, FilteredDamper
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


# ---- a prismatic joint: the joint law element on the lateral row (axis 0), one module's worth of code ------

@dataclass(frozen=True, kw_only=True)
class SliderParams:
    """k_q : float  velocity gain [N s/m]; lambda_q : float  position-error gain [1/s]; damper."""

    k_q: float = param("float", ge=0, unit="N s/m", doc="slider velocity gain")
    lambda_q: float = param("float", ge=0, unit="1/s", doc="slider position-error gain")
    damper: Any = param(BASE_DAMPER, default=FilteredDamper(), doc="slider damper")


class SliderBehaviour(Behaviour):
    """A massless lateral slider: w_T = w_B + q, theta_T = theta_B; its force tau is the generalized force on q
    (the lateral force passes through it, so p_T - p_B = qd tau)."""

    sensor_order = 1
    input_order = 1
    units = {"q": "m", "tau": "N"}  # noqa: RUF012 (a test's toy type)
    has_law = True

    def sensors(self, params: Any) -> tuple[str, ...]:
        return ("q",)

    def inputs(self, params: Any) -> tuple[str, ...]:
        return ("tau",)

    def plant_coordinates(self, params: Any, elements: int) -> tuple[int, int]:
        return 1, 1

    def assemble(self, sub: Any, kit: Any) -> None:
        w_b, th_b = kit.base_rows(sub)
        q = kit.new()
        kit.rigid(1)
        kit.hinge(sub, q)
        kit.port(sub, "T", (kit.comb((1.0, w_b), (1.0, q)), th_b))
        kit.sensor(sub, "q", q)
        kit.input(sub, "tau", q)

    def vdc_node(self, sub: Any, kit: Any) -> Any:
        p = sub.params
        return kit.joint(axis=0, k_q=p.k_q, lambda_q=p.lambda_q, damper=p.damper, meas=(kit.sensor("q"),))


SLIDER = SubsystemType(name="test_slider", params=SliderParams, base_port=Port("B"), tip_ports=(Port("T"),),
                       doc="lateral slider (test)", joint=True, moves=lambda p: True, behaviour=SliderBehaviour())

SLIDING_ARM = (ROBOTS / "rotary_arm.yaml").read_text().replace(
    "length: 1.5", "length: 0.75").replace("elements: 20", "elements: 8").replace("sections: 100", "sections: 50").replace(
    "  tip:\n    type: end_effector",
    "  slide:\n    type: test_slider\n    k_q: 0.2\n    lambda_q: 0.5\n"
    "  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75, sections: 50}\n"
    "  tip:\n    type: end_effector").replace(
    "  - [link.T, tip.B]", "  - [link.T, slide.B]\n  - [slide.T, link2.B]\n  - [link2.T, tip.B]").replace(
    "  end_effector: tip\n", "  end_effector: tip\n  joints: {slide: {type: rest_to_rest, distance: 0.05, "
                             "duration: 3.0, start: 0.0}}\n")


@pytest.fixture
def slider():
    register(SLIDER)
    yield SLIDER
    unregister(SLIDER.name)


def test_a_prismatic_joint_is_one_module_too(slider):
    """A pivoted arm cut in two by a slider: it shifts the outer half by q_d = 0.05 m while the tip follows its
    own y_d (the pivot turns the arm to make up for it); the closed loop is stable and both tasks are met."""
    from vdcgraph.analysis.stability import stability

    model = load_robot_text(SLIDING_ARM, "slide.yaml")
    assert stability(model).spectral_radius < 1.0
    r = vdcgraph.simulate(model, 12.0)
    q = np.asarray(r.series["slide.q"])
    err = np.asarray(r.series["tip_error"])
    # measured (18:40 UTC): q(12 s) = 0.0499982 m, |tip error| 1.4e-6 m at 12 s, at most 2.0e-5 m on the way
    assert q[-1] == pytest.approx(0.05, abs=1e-4)
    assert abs(err[-1]) < 1e-4 and np.abs(err).max() < 1e-3
