"""The power-flow audit on multi-link robots (issue 6 on the graph solver of issue 5): the joint law's identity
across the joint (issue 5's number), a joint law that injects power, budgets of links and rigid bodies."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.audit import audit, record
from vdcgraph.control import build_controller, compile_linear
from vdcgraph.control.solver import GraphVDC

T = 3.0


@pytest.fixture(scope="module")
def two_link():
    model = vdcgraph.load_robot("two_link_arm")
    result, flows = record(model, T)
    return model, result, flows, audit(model, T, result_flows=(result, flows))


def _law_term(model, result, flows):
    """-k_q e_q (qd_r - qd), computed here from the log and the plant, independently of the audit."""
    src = result.controller.source
    j = src.joints[0]
    q = result.series["joint.q"]
    vd = np.concatenate([[0.0], np.diff(q) / src.dT])
    e = result.series["joint.qd_r"] - vd
    s = np.zeros(j.order)
    e_q = np.empty_like(e)
    for k, x in enumerate(e):  # the damper: j.order first-order low-passes with pole j.pole
        for i in range(j.order):
            x = j.pole * s[i] + (1.0 - j.pole) * x
            s[i] = x
        e_q[k] = x
    n = flows.t.size  # the audit's samples are k = 1 .. n_run - 2
    return j.k_q, e_q[1:n + 1], result.series["joint.qd_r"][1:n + 1]


@pytest.mark.slow
def test_joint_identity_of_issue_5_to_1e10(two_link):
    """At the joint, p_B2 - p_T1 = -k_q * (the law's filtered velocity error) * (qd_r - qd) at every step."""
    model, result, flows, _ = two_link
    k_q, e_q, qd_r = _law_term(model, result, flows)
    j = flows.joints[0]
    qd = j["qd"]  # the plant's true hinge rate (difference of the joint's port rows), as in p
    p_B2, p_T1 = flows.p["joint.T"], flows.p["joint.B"]
    law = -k_q * e_q * (qd_r - qd)
    scale = np.max(np.abs(p_B2) + np.abs(p_T1))
    assert scale > 0 and np.abs(law).max() > 1e-3 * scale  # not a trivially zero comparison
    assert np.max(np.abs((p_B2 - p_T1) - law)) <= 1e-10 * scale
    # the moment the plant's physics gives at link 2's base is the motor torque, to round-off
    assert np.abs(j["m_physics"] - j["tau"]).max() <= 1e-10 * np.abs(j["tau"]).max()
    c = two_link[3].check("cut.link1.T->joint->link2.B")
    assert c.verdict == "pass" and c.value <= 1e-10


@pytest.mark.slow
def test_two_link_cuts_budgets_and_verdicts(two_link):
    r = two_link[3]
    assert r.exit_code == 0
    for cid in ("cut.base.T->link1.B", "cut.link1.T->joint.B", "cut.joint.T->link2.B", "cut.link2.T->tip.B",
                "budget.link1", "budget.link2"):
        assert r.check(cid).verdict == "pass", r.check(cid).reason
        # the tip's required velocity reaches the series field through the jet filter: 0.5 % of the robot's
        # velocity scale there, 1e-3 elsewhere
        assert r.check(cid).value <= (1e-2 if cid.endswith("tip.B") else 1e-3)
    # the budgets close far inside the tolerance (measured ~1e-5 of the power scale)
    assert r.check("budget.link1").details["abs_J"] < 1e-2 * r.check("budget.link1").details["nu_max_J"]
    # the filtered joint damper is not pointwise passive: an honest warn, not a pass and not a fail
    assert r.check("joint.joint.dissipation").verdict in ("pass", "warn")


class _InjectingJoint(GraphVDC):
    """The joint law with the sign of k_q's term flipped: tau = tau_r - k_q e_q."""

    def step(self, s, meas, ref, u, log=None):
        log = np.zeros(len(self.log_names)) if log is None else log
        super().step(s, meas, ref, u, log)
        n_base = len(u) - len(self.joints)
        for i in range(len(self.joints)):
            tau_r, tau = log[10 + 4 * i + 2], log[10 + 4 * i + 3]
            u[n_base + i] = 2.0 * tau_r - tau
            log[10 + 4 * i + 3] = u[n_base + i]


@pytest.mark.slow
def test_joint_law_that_injects_power_fails_at_the_joint():
    model = vdcgraph.load_robot("two_link_arm")
    ctrl = build_controller(model, compiled=False)
    mutant = _InjectingJoint(**{f: getattr(ctrl, f) for f in ctrl.__dataclass_fields__ if f != "blocks"})
    C = compile_linear(mutant, n_meas=mutant.n_meas, n_u=len(mutant.input_names), n_log=len(mutant.log_names))
    r = audit(model, T, controller=C)
    assert r.exit_code == 1
    c = r.check("cut.link1.T->joint->link2.B")
    assert c.verdict == "fail" and "not tau_r + k_q e_q" in c.reason
    assert r.check("joint.joint.dissipation").verdict == "fail"
    # the rest of the argument is intact: the required wrenches, the links' budgets
    for cid in ("cut.link1.T->joint.B", "cut.joint.T->link2.B", "budget.link1", "budget.link2"):
        assert r.check(cid).verdict == "pass", r.check(cid).reason
    assert {c.id for c in r.failing()} <= {"cut.link1.T->joint->link2.B", "joint.joint.dissipation"}


@pytest.mark.slow
def test_welded_pair_audits_like_the_single_link():
    """Two welded halves: the same outer-port energies as system1_robust's one link, a rigid cut that agrees."""
    pair = audit(vdcgraph.load_robot("welded_pair"), T)
    one = audit(vdcgraph.load_robot("system1_robust"), T, mesh_study=False)
    a, b = pair.check("outer.base.T").details, one.check("outer.base.T").details
    assert a["net_J"] == pytest.approx(b["net_J"], rel=1e-3, abs=1e-14)
    assert a["gross_J"] == pytest.approx(b["gross_J"], rel=1e-3)
    assert pair.check("cut.half1.T->half2.B").verdict == "pass"
    assert pair.check("cut.half1.T->half2.B").details["wrench_rel_f"] < 1e-4
    assert pair.exit_code == 0


@pytest.mark.slow
def test_spacecraft_body_and_free_appendage():
    r = audit(vdcgraph.load_robot("spacecraft"), T)
    assert r.exit_code == 0
    for cid in ("budget.hub", "budget.left", "budget.right", "cut.base.T->hub.B", "cut.hub.L->left.B",
                "cut.hub.R->right.B"):
        assert r.check(cid).verdict == "pass", r.check(cid).reason
    left = r.check("outer.left.T")  # the released free tip: never a "wrong sign", its cause is named
    assert left.verdict != "fail" and left.details["mechanism"] == "released tip values"
    assert all(c.cause != "unexplained" for c in r.checks if c.verdict != "pass"), r.text()


@pytest.mark.slow
def test_graph_end_effector_budget_holds_the_integral_terms():
    """welded_pair carries Table 1's tip wrench gains: the graph audit's end-effector budget includes the
    integral terms' nu and passes."""
    r = audit(vdcgraph.load_robot("welded_pair"), 6.0)
    b = r.check("budget.tip")
    assert b.verdict == "pass", b.reason
    assert b.details["nu_max_J"] > 0.0


@pytest.mark.slow
def test_marching_graph_robot_audits():
    """The graph audit takes the marching too (rows re-derived from the state before each step, the stored
    fields on the plant's nodes): welded_pair with the march on a damped converged plant; its budgets close,
    its interior cut (a weld) agrees from both sides, and it equals the single link's audit of the same law."""
    march = {"plant": {"zeta": 0.01}, "controller": {"propagation": "marching", "tip_lowpass": {"order": 4, "cutoff": 5.0}}}
    r = audit(vdcgraph.load_robot("welded_pair").with_overrides(**march), 6.0, mesh_study=False)
    for cid in ("budget.half1", "budget.half2", "budget.tip"):
        assert r.check(cid).verdict == "pass", r.check(cid).reason
    weld = r.check("cut.half1.T->half2.B")
    assert weld.verdict == "pass", weld.reason
    one = audit(vdcgraph.load_robot("system1_robust").with_overrides(**march), 6.0, mesh_study=False)
    assert r.check("outer.base.T").value == pytest.approx(one.check("outer.base.T").value, abs=0.02)


def _system2_halves(cutoff: float):
    """System II (Table 1, robust law) cut into two welded 3.4 m halves."""
    from vdcgraph.graph.load import load_robot_text

    text = vdcgraph.load_robot("system2_robust").source_text
    text = text.replace("  link:\n", "  half1:\n").replace("length: 6.8 ", "length: 3.4 ").replace(
        "sections: 100 ", "sections: 50  ")
    half2 = "  half2: {type: flexible_link, rho: 11.8, EI: 1.08e7, length: 3.4, sections: 50, k_v: 0}\n"
    text = text.replace("  tip:\n", half2 + "  tip:\n", 1)
    text = text.replace("[base.T, link.B]", "[base.T, half1.B]").replace(
        "[link.T, tip.B]", "[half1.T, half2.B]\n  - [half2.T, tip.B]")
    return load_robot_text(text, "system2_halves.yaml").with_overrides(controller={"jet_cutoff": cutoff})


@pytest.mark.slow
def test_tip_cut_mismatch_is_the_jet_filter():
    """System II's large integral gain k_mI makes the end effector's unfiltered tip wrench and the one the
    series field takes (through the jet filter) differ: a warn whose cause is named, and which shrinks as
    the jet filter's cutoff rises (the cause made to go away)."""
    lo = audit(_system2_halves(5.0), 3.0, mesh_study=False).check("cut.half2.T->tip.B")
    hi = audit(_system2_halves(20.0), 3.0, mesh_study=False).check("cut.half2.T->tip.B")
    assert lo.verdict == "warn" and "jet filter" in lo.reason, lo.reason
    assert hi.value < 0.5 * lo.value, (hi.value, lo.value)


# ------------------------------------------------------------------------------------- issue 16

CHAIN3 = """
schema_version: 1
name: chain3
description: "three flexible links and two actuated joints on a free-floating base (audit tests)"
subsystems:
  base: {type: base, actuation: free, k_fB: 1.0, k_mB: 0.5}
  link1: {type: flexible_link, rho: 0.95, EI: 500, length: 0.5, sections: 25, k_v: 0}
  joint1:
    type: revolute_joint
    k_q: 0.1
    lambda_q: 0.1
    damper: {type: filtered, order: 4, cutoff: 10.0}
  link2: {type: flexible_link, rho: 0.95, EI: 500, length: 0.5, sections: 25, k_v: 0}
  joint2:
    type: revolute_joint
    k_q: 0.1
    lambda_q: 0.1
    damper: {type: filtered, order: 4, cutoff: 10.0}
  link3: {type: flexible_link, rho: 0.95, EI: 500, length: 0.5, sections: 25, k_v: 0}
  tip: {type: end_effector, lambda_f: 0.1, lambda_m: 0.1}
connections:
  - [base.T, link1.B]
  - [link1.T, joint1.B]
  - [joint1.T, link2.B]
  - [link2.T, joint2.B]
  - [joint2.T, link3.B]
  - [link3.T, tip.B]
task:
  end_effector: tip
  trajectory: {type: rest_to_rest, distance: 0.1, duration: 2.0, start: 0.0}
controller:
  type: vdc
  propagation: series
  series_order: 2
  jet_cutoff: 5.0
  base_force_law: velocity
  base_damper: {type: filtered, order: 4, cutoff: 10.0}
plant: {elements: 8, flexible_modes: all, zeta: 0.002}
simulation: {dt: 1e-3, duration: 3.0}
"""

MARCH = {"plant": {"zeta": 0.01}, "controller": {"propagation": "marching", "tip_lowpass": {"order": 4, "cutoff": 5.0}}}


def _chain3(**overrides):
    from vdcgraph.graph.load import load_robot_text

    m = load_robot_text(CHAIN3, "chain3.yaml")
    return m.with_overrides(**overrides) if overrides else m


class _OneJointInjects(GraphVDC):
    """The second joint's law with the sign of its k_q term flipped: tau_2 = tau_r2 - k_q e_q2."""

    which = 1

    def step(self, s, meas, ref, u, log=None):
        log = np.zeros(len(self.log_names)) if log is None else log
        super().step(s, meas, ref, u, log)
        n_base = len(u) - len(self.joints)
        i = self.which
        tau_r, tau = log[10 + 4 * i + 2], log[10 + 4 * i + 3]
        u[n_base + i] = 2.0 * tau_r - tau
        log[10 + 4 * i + 3] = u[n_base + i]


def _mutant(model, cls):
    ctrl = build_controller(model, compiled=False)
    m = cls(**{f: getattr(ctrl, f) for f in ctrl.__dataclass_fields__ if f != "blocks"})
    return compile_linear(m, n_meas=m.n_meas, n_u=len(m.input_names), n_log=len(m.log_names))


@pytest.mark.parametrize("propagation", ["series", "marching"])
def test_wrong_sign_on_one_of_two_joints_fails_at_that_joint(propagation):
    """A chain of three links and two joints: the law of joint2 with the wrong sign fails at joint2's cut
    and dissipation, and nowhere at joint1, for both propagations."""
    model = _chain3(**(MARCH if propagation == "marching" else {}))
    good = audit(model, 2.0, mesh_study=False)
    assert good.check("cut.link1.T->joint1->link2.B").verdict == "pass"
    assert good.check("cut.link2.T->joint2->link3.B").verdict == "pass"
    r = audit(model, 2.0, controller=_mutant(model, _OneJointInjects))
    bad = r.check("cut.link2.T->joint2->link3.B")
    assert bad.verdict == "fail" and "not tau_r + k_q e_q" in bad.reason, bad.reason
    assert r.check("joint.joint2.dissipation").verdict == "fail"
    assert r.check("cut.link1.T->joint1->link2.B").verdict == "pass"
    assert r.check("joint.joint1.dissipation").verdict != "fail"


@pytest.mark.parametrize("block", [97, 400])
def test_streaming_blocks_give_the_whole_run_audit(block, monkeypatch):
    """The audit streams the run in blocks; the checks do not depend on where the blocks end (to round-off
    of each check's own scale), for both propagations."""
    import vdcgraph.analysis.audit_graph as ag

    for model in (_chain3(), _chain3(**MARCH)):
        one = audit(model, 1.5, mesh_study=False)  # 1501 steps: blocks of 1000 and the rest
        orig = ag.GraphRecorder.__init__
        monkeypatch.setattr(ag.GraphRecorder, "__init__", lambda self, *a, **k: orig(self, *a, **{**k, "block": block}))
        many = audit(model, 1.5, mesh_study=False)
        monkeypatch.undo()
        for a, b in zip(one.checks, many.checks, strict=True):
            assert (a.id, a.verdict) == (b.id, b.verdict)
            assert b.value == pytest.approx(a.value, rel=1e-6, abs=1e-9), a.id


@pytest.mark.parametrize("propagation", ["series", "marching"])
def test_live_flows_equal_the_audit_series(propagation):
    """The live view's flows (audit_live.SampledFlows at every 50th step, as the Rerun logger drives it)
    equal the audit's series at the same steps to 1e-9 of the run's peak flow (p) or stored energy (nu)
    (issue 12)."""
    from vdcgraph.analysis.audit_live import SampledFlows
    from vdcgraph.plant import build_plant

    model = _chain3(**(MARCH if propagation == "marching" else {}))
    T = 1.0
    rep = audit(model, T, mesh_study=False)
    P, C = build_plant(model), vdcgraph.control.build(model)
    sf = SampledFlows(model, P, C, C.reference(np.arange(int(T / model.simulation.dt) + 1) * model.simulation.dt), 50)
    got: dict[str, list] = {}
    steps = []

    class Obs:
        def bind(self, run):
            self.run = run

        def __call__(self, k, x, s, y, u):
            if sf.wants(k):
                sf.record(k, x, s, u)
            if k % 200 == 199:
                ks, vals = sf.compute(k + 1, self.run.series)
                steps.extend(ks)
                for n_, v in vals.items():
                    got.setdefault(n_, []).extend(v)

    vdcgraph.simulate(model, duration=T, plant=P, controller=C, observer=Obs())
    steps = np.asarray(steps)
    assert steps.size >= 10
    names = [n_ for n_ in got if n_ in rep.series]
    assert {"p.base.T", "p.joint1.B", "p.link3.T", "nu.link2"} <= set(names)
    scale = {kind: max(np.abs(np.asarray(rep.series[n_])).max() for n_ in names if n_.startswith(kind))
             for kind in ("p.", "nu.")}
    assert scale["p."] > 0 and scale["nu."] > 0
    for n_ in names:
        want = np.asarray(rep.series[n_])[steps - 1]  # the audit's samples start at step 1
        assert np.abs(np.asarray(got[n_]) - want).max() <= 1e-9 * scale[n_[: n_.index(".") + 1]], n_


def _blend_c7(t, start, duration, order):
    """A rest-to-rest blend with seven continuous derivatives (degree 15: I_tau(8, 8)), in place of the septic."""
    import math

    t = np.asarray(t, dtype=float)
    tau = np.clip((t - start) / duration, 0.0, 1.0)
    x = np.polynomial.Polynomial([0.0, 1.0])
    P = sum(math.comb(15, j) * x**j * (1 - x) ** (15 - j) for j in range(8, 16))
    inside = (t > start) & (t < start + duration)
    out = np.array([np.where(inside, P.deriv(n)(tau) / duration**n, 0.0) for n in range(order + 1)])
    out[0] = np.where(inside, P(tau), (t >= start + duration).astype(float))
    return out


@pytest.mark.slow
def test_chain10_base_cut_residual_is_the_trajectory_corners(monkeypatch):
    """chain10 (series K = 2, a septic move of 5 s): the base cut and link 1's budget are beyond their pass
    tolerance only through the intervals where the move starts and ends (the septic is C^3, the series field takes
    the move's derivatives up to 2K = 4 in its value: it jumps there in one sample). The same move with a C^7
    blend removes the cause: the cut passes on its own, its wrench mismatch 1.2 % -> below 0.1 %. (Measured
    besides: link 1's budget with the C^7 blend at K = 2 is the series truncation, 3.9 %, 0.06 % at K = 3.)"""
    import vdcgraph.analysis.audit_graph as ag
    import vdcgraph.control.trajectory as tj
    from vdcgraph.analysis.audit import TOLERANCES, evaluate_graph

    model = vdcgraph.load_robot("chain10")
    checks, _, _ = evaluate_graph(record(model, 5.2)[1])
    by = {c.id: c for c in checks}
    cut = by["cut.base.T->link1.B"]
    assert cut.verdict == "warn" and cut.cause == "trajectory corners", cut.reason
    assert cut.details["value_off_corners"] < TOLERANCES["cut_power"]["pass"]
    assert cut.details["corner_times_s"] == pytest.approx([0.001, 4.997], abs=0.004)
    assert by["budget.link1"].cause == "trajectory corners"
    assert all(c.cause != "unexplained" for c in checks if c.verdict != "pass"), [c.id for c in checks if c.cause == "unexplained"]

    monkeypatch.setattr(tj, "septic_jet", _blend_c7)
    monkeypatch.setattr(ag, "REST_TO_REST_SMOOTHNESS", 7)
    checks, _, _ = evaluate_graph(record(model, 5.2)[1])
    smooth = {c.id: c for c in checks}["cut.base.T->link1.B"]
    assert smooth.verdict == "pass" and smooth.details["wrench_rel_f"] < 1e-3 < cut.details["wrench_rel_f"]
    assert all(c.cause != "trajectory corners" for c in checks)


# one of each kind in the quick subset (a free single link, a rigid body with two appendages, a march), the rest slow
SMALL_MOTION = ["system1_robust", "spacecraft", "paper_system1"] + [
    pytest.param(n, marks=pytest.mark.slow) for n in ("system2_robust", "system1_damped", "system2_damped",
                                                        "two_link_arm", "welded_pair", "rotary_arm", "paper_system2")]


@pytest.mark.parametrize("name", SMALL_MOTION)
def test_audit_on_the_lifted_engine_is_the_step_by_step_audit(name):
    """The audit follows the default engine: the lifted engine hands the recorder whole chunks of states
    (lifted.block_states), the reference loop calls it at every step. Both audits of the same robot give the
    same flows (every interval energy's running sum, every nu) to 1e-9 of the run's power scale and the same
    verdicts and causes. The paper systems' march differentiates its state twice in time, which amplifies
    round-off: the two engines' commands differ by about 1e-6 of their peaks after 1.2 s, and there the bound is
    10 x that gap, what the runs themselves allow.
    (chain10's closed loop is too large to lift: its audit runs the reference loop.)"""
    from vdcgraph.analysis.audit import evaluate_graph

    model = vdcgraph.load_robot(name)
    ref, f_ref = record(model, 1.2, engine="reference")
    lif, f_lif = record(model, 1.2, engine="lifted")
    assert ref.summary["engine"] == "reference" and lif.summary["engine"] == "lifted"
    P = ref.plant
    gap = max(float(np.abs(ref.series[k] - lif.series[k]).max()) / max(float(np.abs(ref.series[k]).max()), 1e-300)
              for k in P.sensor_names + P.input_names)  # what the plant measures and takes
    tol = max(1e-9, 10.0 * gap)
    assert gap < (1e-5 if name.startswith("paper") else 1e-8)  # the engines agree: not a loose test
    scale = sum(float(np.abs(w).sum()) for k, w in f_ref.W.items() if k.count(".") == 1)
    assert scale > 0.0 and f_ref.W.keys() == f_lif.W.keys()
    for k, w in f_ref.W.items():
        assert np.abs(np.cumsum(w - f_lif.W[k])).max() <= tol * scale, k
    for k, nu in f_ref.nu.items():
        assert np.abs(nu - f_lif.nu[k]).max() <= tol * max(float(np.abs(nu).max()), 1e-9 * scale), k
    c_ref, _, _ = evaluate_graph(f_ref)
    c_lif, _, _ = evaluate_graph(f_lif)
    assert [(c.id, c.verdict, c.cause) for c in c_ref] == [(c.id, c.verdict, c.cause) for c in c_lif]


@pytest.mark.parametrize(("n", "m"), [(3, 7), (17, 33), (200, 40)])
def test_march_projector_spline_is_scipys_not_a_knot(n, m):
    """The marching audit's own spline (written out so that scipy.interpolate is not imported) equals
    scipy's not-a-knot CubicSpline, values and slopes, to round-off; a spline of 3 points is refused."""
    from scipy.interpolate import CubicSpline

    from vdcgraph.analysis.audit_graph import not_a_knot_spline_maps

    xc, xn = np.linspace(0.0, 1.5, n + 1), np.linspace(0.0, 1.5, m + 1)
    cs = CubicSpline(xc, np.eye(n + 1), axis=0, bc_type="not-a-knot")
    val, slope = not_a_knot_spline_maps(1.5, n, xn)
    assert np.abs(val - cs(xn)).max() < 1e-12
    assert np.abs(slope - cs(xn, 1)).max() < 1e-12 * np.abs(cs(xn, 1)).max()
    with pytest.raises(ValueError, match="at least 4 points"):
        not_a_knot_spline_maps(1.5, 2, xn)
