"""The plant of a robot graph against physics: rigid cuts, locked and free hinges, a pinned base, rigid
bodies, mirrored links, and the scale case (issue 5; docs/theory.md sections 4 and 5)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.graph.load import load_robot_text
from vdcgraph.plant import build_plant, natural_frequencies

RHO, EI = 0.95, 500.0
PINNED_FREE = np.array([3.926602, 7.068583, 10.210176])
FREE_FREE = np.array([4.730041, 7.853205, 10.995608, 14.137165])


def _omega(beta_l, l, rho=RHO, ei=EI):
    return np.asarray(beta_l) ** 2 * np.sqrt(ei / (rho * l**4))


def _robot(subsystems: str, connections: str, *, elements: int = 20, extra: str = "") :
    text = f"""
schema_version: 1
name: test
subsystems:
{subsystems}
connections:
{connections}
controller: {{type: open_loop}}
plant: {{elements: {elements}, flexible_modes: all, zeta: 0}}
simulation: {{dt: 1e-3, duration: 1.0}}
{extra}
"""
    return load_robot_text(text)


def _link(name: str, length: float, **kw) -> str:
    more = "".join(f", {k}: {v}" for k, v in kw.items())
    return f"  {name}: {{type: flexible_link, rho: {RHO}, EI: {EI}, length: {length}{more}}}\n"


BASE_FREE = "  base: {type: base, actuation: free, k_fB: 0, k_mB: 0}\n"


def _one_link(actuation: str = "free", elements: int = 20, length: float = 1.5):
    base = {"free": BASE_FREE, "pivot": "  base: {type: base, actuation: pivot, k_mB: 0}\n",
            "clamped": "  base: {type: base, actuation: clamped}\n"}[actuation]
    return _robot(base + _link("link", length), "  - [base.T, link.B]", elements=elements)


def _two_halves(joint: str | None, actuation: str = "free", elements: int = 10):
    """System I cut into two 0.75 m halves, welded (joint None) or through a revolute joint."""
    base = {"free": BASE_FREE, "pivot": "  base: {type: base, actuation: pivot, k_mB: 0}\n"}[actuation]
    subs = base + _link("a", 0.75) + _link("b", 0.75)
    if joint is None:
        cons = "  - [base.T, a.B]\n  - [a.T, b.B]"
    else:
        subs += f"  j: {{type: revolute_joint, {joint}}}\n"
        cons = "  - [base.T, a.B]\n  - [a.T, j.B]\n  - [j.T, b.B]"
    return _robot(subs, cons, elements=elements)


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0))


# ---------------------------------------------------------------------------------------- cuts, joints


def test_welded_halves_have_the_frequencies_of_one_link():
    one, _ = natural_frequencies(_one_link(elements=20))
    two, n_rigid = natural_frequencies(_two_halves(None, elements=10))
    assert n_rigid == 2 and one.size == two.size
    assert _rel(two[2:], one[2:]) < 1e-9


def test_bundled_welded_pair_equals_system1_robust():
    one, _ = natural_frequencies(vdcgraph.load_robot("system1_robust"))
    two, _ = natural_frequencies(vdcgraph.load_robot("welded_pair"))
    assert _rel(two[2:], one[2:]) < 1e-9


def test_locked_joint_is_a_rigid_cut():
    one, _ = natural_frequencies(_one_link(elements=20))
    locked = _two_halves("locked: true", elements=10)
    two, n_rigid = natural_frequencies(locked)
    assert n_rigid == 2 and _rel(two[2:], one[2:]) < 1e-9
    plant = build_plant(locked)
    assert plant.input_names == ("f_B", "m_B") and not any(n.startswith("j.") for n in plant.sensor_names)


def test_free_hinge_adds_a_zero_mode_and_the_hinged_pair_frequencies():
    """Two equal free-free halves on a free hinge (no torque): 3 rigid modes; the flexible ones are the
    antisymmetric modes of the whole free-free beam (the hinge carries no moment there) and the symmetric
    ones, each half a free-free beam of l/2 (beta l = 2 * 4.730041, 2 * 7.853205)."""
    model = _two_halves("k_q: 0, lambda_q: 0", elements=20)
    omega, n_rigid = natural_frequencies(model)
    assert n_rigid == 3
    assert np.all(omega[3:] > 100.0)
    expected = np.sort(np.concatenate([_omega(FREE_FREE[[1, 3]], 1.5), _omega(2 * FREE_FREE[[0, 1]], 1.5)]))
    assert _rel(omega[3:7], expected) < 2e-4


def test_joint_torque_is_an_internal_pair_of_moments():
    """A motor torque alone leaves the mass centre and the angular momentum of the robot at rest."""
    model = _two_halves("k_q: 0, lambda_q: 0", elements=10)
    plant = build_plant(model)
    asm = plant.assembly
    assert plant.input_names == ("f_B", "m_B", "j.tau") and plant.sensor_names[-1] == "j.q"
    x = plant.initial_state()
    for _ in range(300):
        plant.step(x, np.array([0.0, 0.0, 0.2]))
    z, zd = plant.physical(x)
    # Rigid translation and rotation about the base, in the coordinates: base (w, theta), nodes, q.
    trans, rot = _rigid_vectors(model, asm)
    scale = np.abs(asm.M @ zd).sum()
    assert abs(trans @ asm.M @ zd) < 1e-10 * scale and abs(rot @ asm.M @ zd) < 1e-10 * scale
    q = plant.measure(x)[-1]
    assert q > 1e-4  # the hinge did open, in the direction of the torque
    # The measured q is the slope jump across the joint.
    jump = asm.port_rows(model.index("j"), "T")[1] - asm.port_rows(model.index("j"), "B")[1]
    assert jump @ z == pytest.approx(q, rel=1e-12)


def _rigid_vectors(model, asm):
    """z of a unit rigid translation and of a unit rigid rotation about x = 0 (least squares on the
    links' nodal DOFs, which determine z completely)."""
    rows, t_rhs, r_rhs = [], [], []
    for mesh in asm.links:
        sub = model.subsystems[mesh.subsystem]
        x0 = 0.0 if sub.name == "a" else 0.75
        xs = x0 + np.linspace(0.0, mesh.length, mesh.n_elements + 1)
        rows.append(mesh.T)
        t_rhs.append(np.ravel(np.column_stack([np.ones_like(xs), np.zeros_like(xs)])))
        r_rhs.append(np.ravel(np.column_stack([xs, np.ones_like(xs)])))
    A = np.vstack(rows)
    trans = np.linalg.lstsq(A, np.concatenate(t_rhs), rcond=None)[0]
    rot = np.linalg.lstsq(A, np.concatenate(r_rhs), rcond=None)[0]
    assert np.allclose(A @ trans, np.concatenate(t_rhs)) and np.allclose(A @ rot, np.concatenate(r_rhs))
    return trans, rot


# ---------------------------------------------------------------------------------------------- bases


def test_pivot_base_gives_the_pinned_free_frequencies():
    omega, n_rigid = natural_frequencies(_one_link("pivot"))
    assert n_rigid == 1
    assert _rel(omega[1:4], _omega(PINNED_FREE, 1.5)) < 1e-4
    plant = build_plant(_one_link("pivot"))
    assert plant.input_names == ("m_B",) and plant.sensor_names == ("y0", "yp0", "yl", "ypl")
    x = plant.initial_state()
    for _ in range(100):
        plant.step(x, np.array([1.0]))
    assert plant.measure(x)[0] == 0.0  # y(0) = 0 on the pivot
    assert plant.measure(x)[1] > 0.0


def test_bundled_rotary_arm_is_pinned_free():
    omega, n_rigid = natural_frequencies(vdcgraph.load_robot("rotary_arm"))
    assert n_rigid == 1 and _rel(omega[1:4], _omega(PINNED_FREE, 1.5)) < 1e-4


def test_hinge_on_a_clamped_base_is_a_pivot():
    model = _robot("  base: {type: base, actuation: clamped}\n  j: {type: revolute_joint, k_q: 0, lambda_q: 0}\n"
                   + _link("link", 1.5), "  - [base.T, j.B]\n  - [j.T, link.B]")
    omega, n_rigid = natural_frequencies(model)
    assert n_rigid == 1 and _rel(omega[1:4], _omega(PINNED_FREE, 1.5)) < 1e-4
    assert build_plant(model).input_names == ("j.tau",)


# ------------------------------------------------------------------------------------------ rigid bodies


def _body(c: float = 0.2, actuated: bool = False) :
    act = ", actuated: true, k_f: 0, k_m: 0" if actuated else ""
    return _robot(BASE_FREE + f"  body: {{type: rigid_body, mass: 3.0, inertia: 0.7, com: {c}, "
                  f"tips: {{T: 0.4}}{act}}}\n", "  - [base.T, body.B]")


def test_rigid_body_alone_moves_as_M_B_says():
    m, J, c = 3.0, 0.7, 0.2
    model = _body(c)
    plant = build_plant(model)
    assert plant.n_modes == 2 and plant.n_rigid == 2
    assert plant.sensor_names == ("body.w", "body.theta")
    MB = np.array([[m, m * c], [m * c, J]])
    for F in (np.array([0.7, 0.0]), np.array([0.0, 0.3]), np.array([0.5, -0.2])):
        x = plant.initial_state()
        steps = 1500
        for _ in range(steps):
            plant.step(x, F)
        t = steps * plant.dt
        w, th = plant.measure(x)
        expected = np.linalg.solve(MB, F) * t**2 / 2
        np.testing.assert_allclose([w, th], expected, rtol=1e-10, atol=1e-14)
        if F[1] == 0.0:  # a force alone moves the mass centre as f t^2 / (2 m)
            assert w + c * th == pytest.approx(F[0] * t**2 / (2 * m), rel=1e-10)
        # The tip moves as U V_B.
        tip = plant.port_operator(model.index("body"), "T") @ x[: plant.n_modes]
        np.testing.assert_allclose(tip, [w + 0.4 * th, th], rtol=1e-12)


def test_actuated_body_inputs_act_at_B():
    model = _body(actuated=True)
    plant = build_plant(model)
    assert plant.input_names == ("f_B", "m_B", "body.f", "body.m")
    B = plant.assembly.B
    np.testing.assert_array_equal(B[:, 2:], B[:, :2])  # the body's B coincides with the base's T


def test_hub_with_symmetric_appendages_has_symmetric_and_antisymmetric_modes():
    """A centred hub with equal appendages on both sides (the left one pointing in -x): every flexible
    mode is symmetric (the two appendages move alike in their local frames) or antisymmetric (opposite)."""
    model = _robot(BASE_FREE + "  hub: {type: rigid_body, mass: 50, inertia: 10, tips: {L: -0.5, R: 0.5}}\n"
                   + _link("left", 3.0, orientation=-1) + _link("right", 3.0),
                   "  - [base.T, hub.B]\n  - [hub.L, left.B]\n  - [hub.R, right.B]", elements=12)
    plant = build_plant(model)
    assert plant.n_rigid == 2
    left, right = plant.assembly.links
    assert (left.orientation, right.orientation) == (-1, 1)
    kinds = []
    for i in range(plant.n_rigid, plant.n_modes):
        a, b = left.T @ plant.Phi[:, i], right.T @ plant.Phi[:, i]
        scale = max(np.abs(a).max(), np.abs(b).max())
        if np.abs(a - b).max() < 1e-7 * scale:
            kinds.append("sym")
            hub = plant.port_operator(model.index("hub"), "B")[:, i]
            assert abs(hub[1]) < 1e-7 * scale  # a symmetric mode does not rotate the hub
        elif np.abs(a + b).max() < 1e-7 * scale:
            kinds.append("anti")
            hub = plant.port_operator(model.index("hub"), "B")[:, i]
            assert abs(hub[0]) < 1e-7 * scale  # an antisymmetric one does not translate it
        else:
            kinds.append("mixed")
    assert "mixed" not in kinds
    assert kinds.count("sym") == kinds.count("anti") == (plant.n_modes - 2) // 2
    # The hub's tips carry its motion: the appendages' base slopes in the global frame are the hub's.
    for name, link in (("L", left), ("R", right)):
        port = plant.port_operator(model.index("hub"), name)
        np.testing.assert_allclose(link.T[1] @ plant.Phi, link.orientation * port[1], atol=1e-12)


def test_bundled_spacecraft_is_symmetric():
    model = vdcgraph.load_robot("spacecraft")
    plant = build_plant(model)
    assert plant.n_rigid == 2
    assert plant.sensor_names[-2:] == ("hub.w", "hub.theta") and plant.input_names == ("f_B", "m_B")


# ------------------------------------------------------------------------------------------ orientation


def test_orientation_minus_one_mirrors_a_link():
    plus = _robot(BASE_FREE + _link("link", 1.5), "  - [base.T, link.B]", elements=10)
    minus = _robot(BASE_FREE + _link("link", 1.5, orientation=-1), "  - [base.T, link.B]", elements=10)
    w_p, _ = natural_frequencies(plus)
    w_m, _ = natural_frequencies(minus)
    assert _rel(w_m[2:], w_p[2:]) < 1e-12
    # Mirror: the -1 link under (f, m) reads in its local frame what the +1 link reads under (f, -m).
    P, Q = build_plant(plus), build_plant(minus)
    xp, xm = P.initial_state(), Q.initial_state()
    for _ in range(200):
        P.step(xp, np.array([0.3, -0.1]))
        Q.step(xm, np.array([0.3, 0.1]))
    np.testing.assert_allclose(Q.measure(xm), P.measure(xp), rtol=1e-9, atol=1e-15)


# --------------------------------------------------------------------------------------------- scale


@pytest.mark.slow
def test_chain10_assembles_and_locks_into_one_link():
    # (its assembly time is a benchmark's business: benchmarks/bench_simulation.py, not a timed test)
    model = vdcgraph.load_robot("chain10")
    plant = build_plant(model)
    assert plant.assembly.n_z == 411 and plant.n_rigid == 11
    assert len(plant.sensor_names) == 10 * 4 + 9 and len(plant.input_names) == 2 + 9
    assert plant.omega[11] > 100.0
    # All nine joints locked: one 7.5 m link of 200 elements.
    text = model.source_text.replace("    lambda_q: 0.1        # [1/s]", "    lambda_q: 0.1\n    locked: true")
    locked = load_robot_text(text)
    w_locked, n_rigid = natural_frequencies(locked)
    w_one, _ = natural_frequencies(_one_link(elements=200, length=7.5))
    assert n_rigid == 2 and _rel(w_locked[2:40], w_one[2:40]) < 1e-9
    assert _rel(w_one[2:6], _omega(FREE_FREE, 7.5)) < 1e-5


def test_massless_hinge_is_refused():
    # At validate time (a located error), no longer when the plant is assembled.
    with pytest.raises(ValueError, match=r"subsystems.j moves with nothing massive below it .* carry no inertia"):
        _robot(BASE_FREE + _link("link", 1.5) + "  j: {type: revolute_joint, k_q: 0, lambda_q: 0}\n",
               "  - [base.T, link.B]\n  - [link.T, j.B]")


@pytest.mark.parametrize("robot", ["paper_system1", "system1_robust", "welded_pair", "two_link_arm",
                                   "rotary_arm", "spacecraft", "chain10"])
def test_plant_signals_follow_the_neutral_order(robot):
    from vdcgraph.graph.signals import input_names, sensor_names

    model = vdcgraph.load_robot(robot)
    plant = build_plant(model)
    assert plant.sensor_names == sensor_names(model) and plant.C.shape[0] == len(plant.sensor_names)
    assert plant.input_names == input_names(model) and plant.assembly.B.shape[1] == len(plant.input_names)
