"""The plant against physics: textbook beam frequencies, rigid-body motion, exact ZOH, an independent engine."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate

from tests.conftest import DATA

FREE_FREE = np.array([4.730041, 7.853205, 10.995608])
CLAMPED_FREE = np.array([1.875104, 4.694091, 7.854757])


def _omega_exact(beta_l: np.ndarray, EI: float, rho: float, l: float) -> np.ndarray:
    return beta_l**2 * np.sqrt(EI / (rho * l**4))


@pytest.mark.parametrize("robot", ["paper_system1.yaml", "paper_system2.yaml"])
def test_free_free_frequencies_match_textbook(robot_variant, robot):
    from vdcgraph.plant import natural_frequencies

    model = robot_variant(robot)
    link = model.of_type("flexible_link")[0].params
    omega, n_rigid = natural_frequencies(model)
    assert n_rigid == 2
    exact = _omega_exact(FREE_FREE, link.EI, link.rho, link.length)
    rel = omega[2:5] / exact - 1.0
    assert np.all(np.abs(rel) < 1e-4), rel


def test_clamped_free_frequencies_match_textbook():
    from vdcgraph.graph.load import load_robot_text
    from vdcgraph.plant import natural_frequencies

    model = load_robot_text("""
schema_version: 1
name: clamped_free
subsystems:
  base: {type: base, actuation: clamped}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5}
connections: [[base.T, link.B]]
controller: {type: open_loop}
plant: {elements: 20}
""", "clamped.yaml")
    omega, n_rigid = natural_frequencies(model)
    assert n_rigid == 0
    exact = _omega_exact(CLAMPED_FREE, 500.0, 0.95, 1.5)
    assert np.all(np.abs(omega[:3] / exact - 1.0) < 1e-4)


def test_frequencies_converge_at_fourth_order(robot_variant):
    from vdcgraph.plant import natural_frequencies

    errs = []
    for n in (10, 20):
        model = robot_variant("paper_system1.yaml", {"elements: 20": f"elements: {n}"})
        omega, _ = natural_frequencies(model)
        errs.append(abs(omega[4] / _omega_exact(FREE_FREE, 500.0, 0.95, 1.5)[2] - 1.0))
    order = np.log2(errs[0] / errs[1])
    assert 3.5 < order < 4.5, order


def test_constant_force_moves_mass_centre_as_rigid_body(robot_variant):
    from vdcgraph.plant import build_plant

    model = robot_variant("paper_system1.yaml", {"flexible_modes: 3": "flexible_modes: all"})
    plant = build_plant(model)
    rho, l, f = 0.95, 1.5, 0.7
    x = plant.initial_state()
    u = np.array([f, 0.0])
    steps = 2000
    for _ in range(steps):
        plant.step(x, u)
    z, _ = plant.physical(x)
    # Mass centre = (1/m) * integral rho w dx = (1/m) * 1^T M z with 1 the unit translation.
    mesh = plant.assembly.links[0]
    ones = np.zeros(2 * (mesh.n_elements + 1))
    ones[0::2] = 1.0
    translation = np.linalg.lstsq(mesh.T, ones, rcond=None)[0]
    centre = translation @ plant.assembly.M @ z / (rho * l)
    t = steps * plant.dt
    expected = f * t**2 / (2 * rho * l)
    assert abs(centre - expected) <= 1e-8 * expected


def test_zoh_step_equals_fine_integration(robot_variant):
    """The exact modal ZOH step equals a tightly integrated physical ODE M z'' + K z = B u, u held."""
    from vdcgraph.plant import build_plant

    model = robot_variant("paper_system1.yaml", {"flexible_modes: 3": "flexible_modes: all",
                                                  "elements: 20": "elements: 4"})
    plant = build_plant(model)
    asm = plant.assembly
    rng = np.random.default_rng(1)
    x = rng.normal(size=plant.n_state) * 1e-3
    u = np.array([0.3, -0.2])
    z0, zd0 = plant.physical(x)
    Minv = np.linalg.inv(asm.M)

    def rhs(_t, w):
        n = asm.n_z
        return np.concatenate([w[n:], Minv @ (asm.B @ u - asm.K @ w[:n])])

    sol = scipy.integrate.solve_ivp(rhs, (0.0, plant.dt), np.concatenate([z0, zd0]), method="DOP853",
                                    rtol=1e-12, atol=1e-15)
    plant.step(x, u)
    z1, zd1 = plant.physical(x)
    ref = sol.y[:, -1]
    scale = np.abs(ref).max()
    assert np.abs(np.concatenate([z1, zd1]) - ref).max() < 1e-8 * scale


def test_modal_damping_decays_at_zeta_omega(robot_variant):
    from vdcgraph.plant import build_plant

    model = robot_variant("paper_system1.yaml", {"zeta: 0.0": "zeta: 0.01"})
    plant = build_plant(model)
    x = plant.initial_state()
    i = plant.n_rigid  # first flexible mode
    x[i] = 1.0
    e0 = plant.energy(x)
    steps = 500
    for _ in range(steps):
        plant.step(x, np.zeros(2))
    rate = -np.log(plant.energy(x) / e0) / (2 * steps * plant.dt)
    assert rate == pytest.approx(0.01 * plant.omega[i], rel=2e-2)


def test_open_loop_matches_exudyn_reference(tmp_path):
    """System I under a sampled 20 Hz base force: the converged plant against Exudyn's ANCF result."""
    import vdcgraph

    ref = np.loadtxt(DATA / "exudyn_system1_force_zoh.csv", delimiter=",", skiprows=1)
    robot = tmp_path / "exudyn_case.yaml"
    robot.write_text(EXUDYN_CASE)
    result = vdcgraph.simulate(vdcgraph.load_robot(robot))
    assert result.t.size == ref.shape[0]
    np.testing.assert_allclose(result.t, ref[:, 0], atol=1e-9)
    for i, name in enumerate(("y0", "yp0", "yl", "ypl")):
        err = np.abs(result[name] - ref[:, 1 + i]).max() / np.abs(ref[:, 1 + i]).max()
        assert err < 1e-3, (name, err)


EXUDYN_CASE = """
schema_version: 1
name: exudyn_system1_force_zoh
description: System I, free-free, under u_k = sin(2 pi 20 Hz t_k) N held for 1 ms (tests/data README)
subsystems:
  base: {type: base, actuation: free, k_fB: 0, k_mB: 0}
  link: {type: flexible_link, rho: 0.95, EI: 500, length: 1.5, sections: 100}
  tip: {type: end_effector, lambda_f: 0, lambda_m: 0}
connections:
  - [base.T, link.B]
  - [link.T, tip.B]
task:
  trajectory: {type: hold}
controller:
  type: open_loop
  force: {type: sine, amplitude: 1.0, frequency: 20.0}
plant: {elements: 20, flexible_modes: all, zeta: 0}
simulation: {dt: 1e-3, duration: 0.5}
"""


def _tip_body_roots(alpha: float, beta: float, count: int = 2) -> np.ndarray:
    """Roots lambda = k l of a clamped-free Euler-Bernoulli beam carrying at its tip a mass m = alpha rho l and
    a rotary inertia J = beta rho l^3. X = a (cosh kx - cos kx) + b (sinh kx - sin kx) satisfies the clamp;
    Hamilton's principle gives at l: EI X''' = -m w^2 X and EI X'' = J w^2 X' (w^2 = EI k^4 / rho), i.e.
    X'''/k^3 + alpha lam X = 0 and X''/k^2 - beta lam^3 X'/k = 0; the roots of their determinant, bracketed."""
    import scipy.optimize

    def det(lam: float) -> float:
        ch, sh, c, s = np.cosh(lam), np.sinh(lam), np.cos(lam), np.sin(lam)
        # X, X', X'', X''' at l (per unit k^n) for the shapes (cosh - cos) and (sinh - sin)
        X = np.array([ch - c, sh - s])
        X1 = np.array([sh + s, ch - c])
        X2 = np.array([ch + c, sh + s])
        X3 = np.array([sh - s, ch + c])
        rows = np.array([X3 + alpha * lam * X, X2 - beta * lam**3 * X1])
        return float(np.linalg.det(rows)) / np.cosh(lam) ** 2

    grid = np.linspace(0.05, 12.0, 4000)
    vals = [det(x) for x in grid]
    roots = [scipy.optimize.brentq(det, grid[i], grid[i + 1], xtol=1e-14)
             for i in range(grid.size - 1) if vals[i] * vals[i + 1] < 0]
    return np.array(roots[:count])


@pytest.mark.parametrize("payload, inertia", [(0.0, 0.0), (0.7125, 0.0), (2.85, 0.0), (0.7125, 0.2)])
def test_payload_lowers_the_clamped_free_frequencies_as_the_tip_body_equation(payload, inertia):
    """plant.payload (and payload_inertia) at the end effector against the clamped-free beam with a tip body:
    for a point mass the textbook equation 1 + cos(bl) cosh(bl) + (m / (rho l)) bl (cos bl sinh bl -
    sin bl cosh bl) = 0, and with rotary inertia its extension, both from the determinant of the tip conditions
    and checked against the published equations; the first two modes to 1e-5 (20 elements)."""
    from vdcgraph.graph.load import load_robot_text
    from vdcgraph.plant import natural_frequencies

    rho, EI, l = 0.95, 500.0, 1.5
    model = load_robot_text(f"""
schema_version: 1
name: clamped_payload
subsystems:
  base: {{type: base, actuation: clamped}}
  link: {{type: flexible_link, rho: {rho}, EI: {EI}, length: {l}}}
  tip: {{type: end_effector, lambda_f: 0, lambda_m: 0}}
connections: [[base.T, link.B], [link.T, tip.B]]
controller: {{type: open_loop}}
plant: {{elements: 20, payload: {payload}, payload_inertia: {inertia}}}
""", "payload.yaml")
    alpha, beta = payload / (rho * l), inertia / (rho * l**3)
    lam = _tip_body_roots(alpha, beta)
    for b in lam:  # the published frequency equation of a tip mass with rotary inertia (beta = 0: the one above)
        c, s, ch, sh = np.cos(b), np.sin(b), np.cosh(b), np.sinh(b)
        eq = 1 + c * ch + alpha * b * (c * sh - s * ch) - beta * b**3 * (ch * s + sh * c) + alpha * beta * b**4 * (1 - c * ch)
        assert abs(eq) < 1e-9 * ch
    if payload == inertia == 0.0:
        assert np.allclose(lam, CLAMPED_FREE[:2], atol=1e-6)
    omega, n_rigid = natural_frequencies(model)
    assert n_rigid == 0
    exact = _omega_exact(lam, EI, rho, l)
    assert np.all(np.abs(omega[:2] / exact - 1.0) < 1e-5), (omega[:2], exact)
    if payload:  # a real shift, far beyond the tolerance: half and twice the link's mass lower mode 1 by 30-50 %
        assert omega[0] < 0.8 * _omega_exact(CLAMPED_FREE[:1], EI, rho, l)[0]
