"""The large-motion plant against physics: an independent geometrically exact engine, the linear plant in
the small-motion limit, the rigid two-link arm in the rigid limit, and conservation of energy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import vdcgraph
from tests.conftest import DATA, ROBOTS
from vdcgraph.errors import ConfigError
from vdcgraph.plant import LargeMotionPlant, build_plant, natural_frequencies

REFERENCE = DATA / "exudyn_large_pivot_rotation.csv"
COLUMNS = ("t", "tau", "theta0", "xl", "yl", "thetal", "wl")
# Reference column -> large-motion signal of robots/pivot_large_openloop.yaml.
SIGNALS = {"theta0": "pin.phi", "xl": "tip.x", "yl": "tip.y", "thetal": "tip.angle", "wl": "yl"}
A_PULSE, T_PULSE = 2.637034926, 2.0


def _reference() -> dict[str, np.ndarray]:
    data = np.loadtxt(REFERENCE, delimiter=",", skiprows=1)
    return {c: data[:, i] for i, c in enumerate(COLUMNS)}


def _pulse(t: np.ndarray, scale: float = 1.0) -> np.ndarray:
    return np.where(t <= T_PULSE, scale * A_PULSE * np.sin(2 * np.pi * t / T_PULSE), 0.0)


def _drive(plant, u: np.ndarray, x: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Measure then step with the held input u[k] (one row per sample); the sensors by name."""
    x = plant.initial_state() if x is None else x
    Y = np.zeros((u.shape[0], len(plant.sensor_names)))
    for k in range(u.shape[0]):
        Y[k] = plant.measure(x)
        plant.step(x, u[k])
    return {name: Y[:, i] for i, name in enumerate(plant.sensor_names)}


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# ------------------------------------------------------------------------------------ the reference


@pytest.mark.slow
def test_pivot_quarter_turn_matches_exudyn_with_zoh_torque():
    """The bundled robot as a user runs it (torque sampled every 1 ms and held) against the exact engine."""
    ref = _reference()
    result = vdcgraph.simulate(vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml"))
    assert result.t.size == ref["t"].size and not result.diverged
    np.testing.assert_allclose(result["m_B"], ref["tau"], atol=1e-9)  # the driver's samples are the torque
    for col, name in SIGNALS.items():
        err = _rel(result[name], ref[col])
        # Half a sample of hold delay alone is 5e-4...1e-3 of max|signal|.
        assert err < 5e-3, (col, err)
    assert abs(result["pin.phi"][2000] - 1.5707874) < 5e-3 * np.pi / 2  # a quarter turn at t = T


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["modal_hold", "midpoint"])
def test_pivot_quarter_turn_matches_exudyn_with_continuous_torque(integrator):
    """The torque sampled at the middle of each hold (second order in dt): the hold delay vanishes and the
    rigid motion and tip pose agree to a few 1e-6 of max|signal|, the tip deflection to 0.5 % with either
    integrator (measured w(l) 4.7e-4 modal_hold, 2.6e-3 midpoint at the default 4 substeps)."""
    ref = _reference()
    model = vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml")
    plant = build_plant(model.with_overrides(plant={"integrator": integrator}))
    assert plant.integrator == integrator
    assert isinstance(plant, LargeMotionPlant)
    t = ref["t"]
    y = _drive(plant, _pulse(t + 0.5 * plant.dt)[:, None])
    for col, name in SIGNALS.items():
        err = _rel(y[name], ref[col])
        assert err < (5e-3 if col == "wl" else 1e-4), (col, err)


# ------------------------------------------------------------------------------ small-motion limit


def _small_pairs(big: dict, lin: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Large-motion signal and its linear-plant counterpart. The linear plant measures in the fixed frame:
    base slope, tip displacement and slope; the tip x (axially rigid) and the tangent-frame deflection follow
    from them to second order."""
    w_lin = lin["yl"] - 1.5 * lin["yp0"]
    x_lin = 1.5 * np.cos(lin["yp0"]) - w_lin * np.sin(lin["yp0"])
    return {"theta0": (big["pin.phi"], lin["yp0"]), "xl": (big["tip.x"], x_lin), "yl": (big["tip.y"], lin["yl"]),
            "thetal": (big["tip.angle"], lin["ypl"]), "wl": (big["yl"], w_lin)}


@pytest.mark.slow
def test_small_motion_limit_equals_linear_plant():
    """At 1e-3 of the torque, with every mode of the mesh kept, the large-motion plant is the linear plant
    (the linear part of its step is the exact zero-order hold), and both are the reference scaled."""
    ref = _reference()
    model = vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml")
    u = _pulse(ref["t"], 1e-3)[:, None]
    big = _drive(build_plant(model.with_overrides(plant={"link_modes": "all"})), u)
    lin = _drive(build_plant(model.with_overrides(plant={"model": "small_motion"})), u)
    for col, (b, s) in _small_pairs(big, lin).items():
        err = _rel(b, s)
        assert err < 1e-4, (col, err)  # measured 9e-10 (base angle), 4e-7 (tip y: l sin theta), 4e-7 (w(l))
        if col not in ("xl", "yl"):  # l sin(theta0) and l cos(theta0) do not scale; angles and deflection do
            assert _rel(s, 1e-3 * ref[col]) < 5e-3, col


def test_step_is_the_exact_hold_of_its_linearization():
    """With the bundled 8 modes, at 1e-3 of the torque, the plant equals the exact zero-order hold of its own
    linearization about the straight robot (a matrix exponential): the step adds no error of its own to the
    linear part, whatever the stiffness of the modes (here omega dt up to 11.6)."""
    ref = _reference()
    plant = build_plant(vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml"))
    n = plant.n_coordinates
    u = _pulse(ref["t"], 1e-3)[:, None]
    big = _drive(plant, u)
    M, _, B = plant.dynamics(np.zeros(n), np.zeros(n))
    A = np.zeros((2 * n + 1, 2 * n + 1))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -np.linalg.solve(M, np.diag(plant._K))
    A[n:2 * n, 2 * n] = np.linalg.solve(M, B[:, 0])
    E = scipy.linalg.expm(A * plant.dt)
    link = plant.link_names.index("link")
    tip = plant._links[link].modes.tip
    s = np.zeros(2 * n + 1)
    ys = np.zeros((u.shape[0], 2))
    for k in range(u.shape[0]):
        ys[k] = s[plant.index("pin.phi")], tip @ s[plant._links[link].cols]
        s[2 * n] = u[k, 0]
        s = E @ s
    assert np.abs(plant.omega * plant.dt).max() > 5.0  # stiff modes, far beyond the midpoint rule's reach
    assert _rel(big["pin.phi"], ys[:, 0]) < 1e-5  # measured 2.3e-9
    assert _rel(big["yl"], ys[:, 1]) < 1e-4  # measured 1.7e-6 (what is left: the 1e-3 nonlinearity)


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.7, 1.0, 1.3, 10.0])
def test_oscillator_step_equals_the_matrix_exponential(zeta):
    """The closed-form modal hold (every damping regime, rigid and soft modes) against expm."""
    from vdcgraph.plant.oscillator import oscillator_step

    h = 1e-3
    omega = np.array([0.0, 1e-4, 1.0, 35.9, 5670.0, 1.2e5])
    st = oscillator_step(omega, np.full(omega.size, zeta), h)
    for i, w in enumerate(omega):
        A = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * zeta * w, 1.0], [0.0, 0.0, 0.0]]) * h
        E = scipy.linalg.expm(A)
        got = np.array([[st.a11[i], st.a12[i], st.b1[i]], [st.a21[i], st.a22[i], st.b2[i]]])
        # Each entry to 1e-9 of its own size, or of the largest (expm's own round-off is relative to it).
        np.testing.assert_allclose(got, E[:2], rtol=1e-9, atol=1e-10 * np.abs(E[:2]).max(), err_msg=f"{w}")


@pytest.mark.parametrize("robot", ["pivot_large_openloop.yaml", "two_link_arm.yaml", "spacecraft.yaml",
                                   "welded_pair.yaml", "clamped"])
def test_linearized_spectrum_equals_small_motion_plant(robot, tmp_path):
    """About the straight robot at rest, with every mode of each link kept, the large-motion plant's mass and
    stiffness span the same finite-element space as the linear plant: the same natural frequencies."""
    if robot == "clamped":
        text = (ROBOTS / "pivot_large_openloop.yaml").read_text()
        text = text.replace("actuation: pivot", "actuation: clamped").replace("    k_mB: 0 ", "    # ")
        text = text.replace("  moment: {type: sine", "  # moment: {type: sine")
        (tmp_path / "clamped.yaml").write_text(text)
        model = vdcgraph.load_robot(tmp_path / "clamped.yaml")
    else:
        model = vdcgraph.load_robot(ROBOTS / robot)
    big = build_plant(model.with_overrides(controller={"type": "open_loop"},
                                           plant={"model": "large_motion", "link_modes": "all"}))
    n = big.n_coordinates
    M, h, _ = big.dynamics(np.zeros(n), np.zeros(n))
    assert np.abs(h).max() == 0.0
    lam = scipy.linalg.eigh(np.diag(big._K), M, eigvals_only=True)
    w_big = np.sqrt(np.clip(lam, 0.0, None))
    w_lin, n_rigid = natural_frequencies(model)
    flex_lin = w_lin[n_rigid:]
    assert flex_lin.size >= 40
    flex_big = w_big[w_big > 1e-6 * flex_lin[0]]  # a free base adds its axial translation (rigid)
    assert flex_big.size == flex_lin.size
    assert np.abs(flex_big / flex_lin - 1.0).max() < 1e-8
    # The modes the step integrates exactly are these (rigid ones first, exactly zero).
    Phi, om = big.linear_modes(M)
    np.testing.assert_allclose(Phi.T @ M @ Phi, np.eye(n), atol=1e-8)  # frequencies over 9 decades: 1e-9
    assert np.abs(np.sort(om[om > 1e-6 * flex_lin[0]]) / flex_lin - 1.0).max() < 1e-8


@pytest.mark.parametrize("integrator", ["modal_hold", "midpoint"])
@pytest.mark.parametrize("robot", ["two_link", "spacecraft.yaml"])
def test_compiled_kernels_equal_the_numpy_reference(robot, integrator, tmp_path, monkeypatch):
    """The numba kernels (vdcgraph/plant/large_motion_kernel.py) and the numpy reference: the dynamics to
    round-off, the propagator to the eigensolvers' round-off, 200 steps to the iteration's tolerance."""
    import vdcgraph.plant.large_motion as lm

    if robot == "two_link":
        path = tmp_path / "two_link.yaml"
        path.write_text(TWO_LINK.replace("EI_scale: 1.0e6, link_modes: 3", "zeta: 0.01"))
        model = vdcgraph.load_robot(path)
    else:
        model = vdcgraph.load_robot(ROBOTS / robot).with_overrides(controller={"type": "open_loop"},
                                                                  plant={"model": "large_motion"})
    model = model.with_overrides(plant={"integrator": integrator})
    fast = lm.build_large_motion_plant(model, compiled=True)
    ref = lm.build_large_motion_plant(model, compiled=False)
    assert fast.compiled and not ref.compiled and fast.integrator == ref.integrator == integrator
    monkeypatch.setattr(lm, "_NEWTON_TOL", 1e-13)
    n = fast.n_coordinates
    x = fast.initial_state()
    x[n:][fast._rigid_mask] = 0.5  # every base freedom and joint under way [m/s, rad/s]
    y = x.copy()
    u = np.full(len(fast.input_names), 0.3)
    for k in range(200):
        if k % 50 == 0:  # along the way, in motion
            for a, b in zip(fast.dynamics(x[:n], x[n:]), ref.dynamics(x[:n], x[n:])):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-13 * max(np.abs(b).max(), 1.0))
            M = ref.dynamics(x[:n], x[n:])[0]
            fast._cache.clear()
            ref._cache.clear()
            # (Dr = D - its modal diagonal: to round-off of D itself)
            for a, b in zip(fast._propagator(M, 2.5e-4), ref._propagator(M, 2.5e-4)):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * max(np.abs(b).max(), np.abs(ref._D).max()))
        fast.step(x, u)
        ref.step(y, u)
    assert np.abs(y[n:][~ref._rigid_mask]).max() > 1e-3  # it moved and deflected
    np.testing.assert_allclose(x, y, rtol=0, atol=1e-8 * np.abs(y).max())  # measured 1.9e-9


# ------------------------------------------------------------------------------------- rigid limit

TWO_LINK = """
schema_version: 1
name: rigid_two_link
subsystems:
  shoulder: {type: base, actuation: pivot, k_mB: 0}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75}
  elbow: {type: revolute_joint, k_q: 0, lambda_q: 0}
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.75}
  tip: {type: end_effector, lambda_f: 0, lambda_m: 0}
connections:
  - [shoulder.T, link1.B]
  - [link1.T, elbow.B]
  - [elbow.T, link2.B]
  - [link2.T, tip.B]
controller:
  type: open_loop
  moment: {type: constant, value: 0.3}
  torques:
    elbow: {type: constant, value: -0.08}
plant: {model: large_motion, EI_scale: 1.0e6, link_modes: 3}
simulation: {dt: 1e-3, duration: 1.5}
"""


@pytest.mark.slow
@pytest.mark.parametrize("integrator", ["modal_hold", "midpoint"])
def test_rigid_limit_equals_closed_form_two_link_arm(tmp_path, integrator):
    """EI x 1e6: shoulder and elbow follow the rigid two-link arm's equations of motion under the torques."""
    path = tmp_path / "rigid_two_link.yaml"
    path.write_text(TWO_LINK.replace("link_modes: 3}", f"link_modes: 3, integrator: {integrator}}}"))
    result = vdcgraph.simulate(vdcgraph.load_robot(path))
    m, L, tau1, tau2 = 0.95 * 0.75, 0.75, 0.3, -0.08
    I, h = m * L**2 / 3, m * L**2 / 2

    def rhs(_t, s):
        _th, q, thd, qd = s
        Mm = np.array([[2 * I + m * L**2 + 2 * h * np.cos(q), I + h * np.cos(q)], [I + h * np.cos(q), I]])
        f = np.array([tau1 + h * np.sin(q) * (2 * thd * qd + qd**2), tau2 - h * np.sin(q) * thd**2])
        return np.concatenate([[thd, qd], np.linalg.solve(Mm, f)])

    sol = scipy.integrate.solve_ivp(rhs, (0.0, result.t[-1]), np.zeros(4), t_eval=result.t, method="DOP853",
                                    rtol=1e-12, atol=1e-14)
    theta, q = sol.y[0], sol.y[1]
    assert np.abs(theta).max() > 1.0 and np.abs(q).max() > 1.0  # large angles, not a linear check
    assert _rel(result["shoulder.phi"], theta) < 1e-4
    assert _rel(result["elbow.q"], q) < 1e-4
    assert _rel(result["elbow.qd"], sol.y[3]) < 1e-4
    # The tip is where the rigid arm puts it.
    x_tip = L * np.cos(theta) + L * np.cos(theta + q)
    assert np.abs(result["tip.x"] - x_tip).max() < 1e-4 * 2 * L


# ------------------------------------------------------------------------------------------ energy


@pytest.mark.slow
@pytest.mark.parametrize(("integrator", "modes"), [("modal_hold", 4), ("midpoint", 8)])
def test_energy_conserved_spinning_deflected_link(integrator, modes):
    """No load, no damping, a spin of 2 rad/s and a deflected first mode: energy constant to 1e-6 over 10 s.
    Measured: modal_hold 1.9e-8 with 4 modes (4.4e-6 with 8: its fast modes lose the exchange, see
    docs/large_motion.md, Energy); midpoint 3.7e-7 with the bundled 8."""
    model = vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml").with_overrides(
        plant={"link_modes": modes, "integrator": integrator})
    plant = build_plant(model)
    n = plant.n_coordinates
    x = plant.initial_state()
    x[n + plant.index("pin.phi")] = 2.0  # [rad/s]
    x[plant.index("link.eta1")] = 2e-3  # tip deflection about 3.4 mm
    e0 = plant.energy(x)
    u = np.zeros(1)
    worst = 0.0
    for k in range(10_000):
        plant.step(x, u)
        if k % 500 == 499:
            worst = max(worst, abs(plant.energy(x) / e0 - 1.0))
    assert x[plant.index("pin.phi")] > 19.0  # it did spin three turns
    assert worst < 1e-6, worst


# Bars: midpoint as before the modal hold (measured 1.3e-9 energy; the momenta, quadratic invariants, to
# the iteration's tolerance); modal_hold the 1e-6 (measured 3.0e-7 energy, 1.6e-7 momenta).
@pytest.mark.parametrize(("integrator", "bar"), [("modal_hold", 1e-6), ("midpoint", 1e-8)])
def test_energy_and_momentum_conserved_free_floating_spacecraft(integrator, bar):
    """Free base, rigid hub, links pointing both ways: spin, drift and deflection keep the energy, the linear
    momentum and the angular momentum about the fixed origin (1 s)."""
    model = vdcgraph.load_robot(ROBOTS / "spacecraft.yaml").with_overrides(
        controller={"type": "open_loop"},
        plant={"model": "large_motion", "link_modes": 4, "zeta": 0.0, "integrator": integrator})
    plant = build_plant(model)
    n = plant.n_coordinates
    x = plant.initial_state()
    x[n + plant.index("base.phi")] = 0.5
    x[n + plant.index("base.x")] = 0.2
    x[plant.index("left.eta1")] = 0.02
    x[plant.index("right.eta2")] = -0.005
    ix, iy, ip = plant.index("base.x"), plant.index("base.y"), plant.index("base.phi")

    def momenta(x):
        M, _, _ = plant.dynamics(x[:n], x[n:])
        p = M @ x[n:]  # conjugate to the base's x, y (cyclic) and to its angle about the base point
        return np.array([p[ix], p[iy], p[ip] + x[ix] * p[iy] - x[iy] * p[ix]])

    e0, p0 = plant.energy(x), momenta(x)
    for _ in range(1000):
        plant.step(x, np.zeros(len(plant.input_names)))
    assert abs(plant.energy(x) / e0 - 1.0) < bar
    assert x[ix] > 0.1 and x[ip] > 0.3  # it did drift (0.2 m/s) and turn (0.5 rad/s) for 1 s
    np.testing.assert_allclose(momenta(x), p0, rtol=0, atol=bar * np.abs(p0).max())


# -------------------------------------------------------------------------------- the description


def _write(tmp_path, text: str):
    p = tmp_path / "robot.yaml"
    p.write_text(text)
    return p


def test_bad_plant_model_is_a_located_error(tmp_path):
    text = TWO_LINK.replace("plant: {model: large_motion,", "plant: {model: large_motoin,")
    with pytest.raises(ConfigError) as err:
        vdcgraph.load_robot(_write(tmp_path, text))
    msg = str(err.value)
    assert "robot.yaml:20:16:" in msg and "plant.model" in msg and "large_motoin" in msg and "large_motion" in msg


def test_bad_integrator_is_a_located_error(tmp_path):
    text = TWO_LINK.replace("link_modes: 3}", "link_modes: 3, integrator: midpiont}")
    with pytest.raises(ConfigError) as err:
        vdcgraph.load_robot(_write(tmp_path, text))
    msg = str(err.value)
    assert "robot.yaml:20:" in msg and "plant.integrator" in msg and "midpiont" in msg and "modal_hold" in msg


def test_large_motion_with_vdc_controller_is_refused(tmp_path):
    # A pivot chain is in the large-motion law (rule 8); a clamped base is not.
    text = TWO_LINK.replace("  type: open_loop\n  moment: {type: constant, value: 0.3}\n  torques:\n"
                            "    elbow: {type: constant, value: -0.08}\n", "  type: vdc\n")
    text = text.replace("actuation: pivot, k_mB: 0", "actuation: clamped")
    with pytest.raises(ConfigError) as err:
        vdcgraph.load_robot(_write(tmp_path, text))
    assert "plant.model" in str(err.value) and "open_loop" in str(err.value) and ":" in str(err.value).split()[0]


@pytest.mark.slow
def test_external_loads_in_the_small_motion_limit_equal_the_linear_plant(tmp_path):
    """A tip force and moment (disturbances:) act on the large-motion plant as on the linear one."""
    text = (ROBOTS / "pivot_large_openloop.yaml").read_text().replace("amplitude: 2.637034926",
                                                                     "amplitude: 0.002637034926")
    quiet = vdcgraph.simulate(vdcgraph.load_robot(_write(tmp_path, text)), duration=1.0)
    text += ("disturbances:\n  push: {port: tip.B, force: {type: sine, amplitude: 0.002, frequency: 3}, "
             "moment: {type: constant, value: -0.0005}}\n")
    model = vdcgraph.load_robot(_write(tmp_path, text)).with_overrides(simulation={"duration": 1.0})
    big = vdcgraph.simulate(model)
    lin = vdcgraph.simulate(model.with_overrides(plant={"model": "small_motion"}))
    assert _rel(quiet["tip.y"], big["tip.y"]) > 0.05  # the loads matter (12 % of the tip motion in 1 s)
    # A step moment at the tip excites every mode: the clamped-mode basis and the midpoint rule converge
    # more slowly there than for the pin torque alone.
    assert _rel(big["tip.y"], lin["yl"]) < 1e-4
    assert _rel(big["pin.phi"], lin["yp0"]) < 5e-4
    assert _rel(big["tip.angle"], lin["ypl"]) < 1e-3


def test_torque_for_a_non_joint_is_a_located_error(tmp_path):
    text = TWO_LINK.replace("    elbow: {type: constant", "    link2: {type: constant")
    with pytest.raises(ConfigError) as err:
        vdcgraph.load_robot(_write(tmp_path, text))
    msg = str(err.value)
    assert "robot.yaml:19:5:" in msg and "controller.torques.link2" in msg and "elbow" in msg


@pytest.mark.slow
def test_csv_driver_on_a_joint_equals_the_sine_driver(tmp_path):
    """The same torque samples through the CSV driver and the sine driver give the same motion."""
    t = np.arange(301) * 1e-3
    (tmp_path / "tau.csv").write_text("t,tau\n" + "\n".join(f"{a:.4f},{0.05 * np.sin(2 * np.pi * 3 * a):.17g}"
                                                              for a in t) + "\n")
    base = TWO_LINK.replace("EI_scale: 1.0e6, ", "").replace("duration: 1.5", "duration: 0.3")
    sine = base.replace("elbow: {type: constant, value: -0.08}", "elbow: {type: sine, amplitude: 0.05, frequency: 3}")
    csv = base.replace("elbow: {type: constant, value: -0.08}", "elbow: {type: csv, file: tau.csv, column: tau}")
    a = vdcgraph.simulate(vdcgraph.load_robot(_write(tmp_path, sine)))
    b = vdcgraph.simulate(vdcgraph.load_robot(_write(tmp_path, csv)))
    assert np.abs(a["elbow.tau"]).max() > 0.04
    np.testing.assert_allclose(a["elbow.tau"], b["elbow.tau"], atol=1e-15)
    np.testing.assert_allclose(a["tip.y"], b["tip.y"], atol=1e-12)
    assert np.abs(a["elbow.q"]).max() > 1e-3


def test_describe_shows_the_large_motion_geometry(capsys):
    from vdcgraph.cli import main

    assert main(["describe", str(ROBOTS / "pivot_large_openloop.yaml")]) == 0
    out = capsys.readouterr().out
    assert "large-motion plant" in out and "(1.5, 0)" in out and "pin.phi, and 8 modal amplitudes" in out
