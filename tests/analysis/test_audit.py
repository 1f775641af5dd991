"""The power-flow audit (issue 6): verdicts on the bundled robots, explained residuals, mutated controllers,
the CLI hooks and saved runs. Short runs (6 s) so that the file stays fast."""

from __future__ import annotations

import json

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.audit import TOLERANCES, audit, audit_run_dir
from vdcgraph.control import build_controller, compile_linear
from vdcgraph.errors import ConfigError

T = 6.0
CONVERGED_MARCH = {"plant": {"zeta": 0.01, "flexible_modes": "all"},
                   "controller": {"base_damper": {"type": "filtered", "order": 4, "cutoff": 10.0},
                                  "tip_lowpass": {"order": 4, "cutoff": 5.0}}}


@pytest.fixture(scope="module")
def robust1():
    return audit(vdcgraph.load_robot("system1_robust"), T)


def test_robust_robot_cuts_and_budget_hold(robust1):
    r = robust1
    assert r.verdict != "fail" and r.exit_code == 0
    for cid in ("cut.base.T->link.B", "cut.link.T->tip.B", "budget.link"):
        assert r.check(cid).verdict == "pass", r.check(cid).reason
    assert r.check("budget.link").value <= 0.02
    assert r.check("cut.base.T->link.B").details["wrench_rel_f"] < 1e-3


def test_robust_base_port_is_honest_about_sampling(robust1):
    c = robust1.check("outer.base.T")
    # the law on its sampled values is (nearly) dissipative; the held command's staircase is not passive
    assert c.details["law_ratio"] <= 0.25
    assert "ZOH" in c.reason and c.verdict in ("pass", "warn")


def test_converged_marching_budget_within_two_percent():
    model = vdcgraph.load_robot("paper_system1").with_overrides(**CONVERGED_MARCH)
    r = audit(model, T, mesh_study=False)
    b = r.check("budget.link")
    assert b.value <= 0.02, b.reason
    # the march's required wrench is not its field's, at O(dx) (about 2 % at N = 100)
    cut = r.check("cut.base.T->link.B")
    assert 0.005 < max(cut.details["wrench_rel_f"], cut.details["wrench_rel_m"]) < 0.05


def test_truncated_paper_plant_residual_is_explained_by_truncation():
    r = audit(vdcgraph.load_robot("paper_system1"), T, mesh_study=False)
    b = r.check("budget.link")
    assert b.value > 0.05
    assert "truncation" in b.reason
    assert b.details["explained_truncation"] == pytest.approx(b.value, rel=0.1)


def _compiled(ctrl):
    return compile_linear(ctrl, n_meas=ctrl.n_meas, n_u=len(ctrl.input_names), n_log=len(ctrl.log_names))


def _flipped_damper(model):
    ctrl = build_controller(model, compiled=False)
    ctrl.k_fB = -ctrl.k_fB  # a flipped sign in the base force damper
    return _compiled(ctrl)


def _wrong_sign_mBr(model):
    ctrl = build_controller(model, compiled=False)
    right = ctrl.step
    i_mBr = ctrl.log_names.index("m_Br")

    def wrong(s, meas, ref, u, log=None):
        log = np.zeros(len(ctrl.log_names)) if log is None else log
        right(s, meas, ref, u, log)
        m_Br = log[i_mBr]
        u[1] -= 2.0 * m_Br  # the base applies -m_Br + k_mB e_m
        log[i_mBr] = -m_Br

    ctrl.step = wrong
    return _compiled(ctrl)


@pytest.mark.parametrize("name", ["system1_robust", "system2_robust"])
def test_flipped_base_damper_fails_at_the_base_port(name):
    model = vdcgraph.load_robot(name)
    r = audit(model, T, controller=_flipped_damper(model))
    assert r.exit_code == 1
    assert r.check("outer.base.T").verdict == "fail"
    assert r.check("outer.base.T").details["law_ratio"] > 0.5
    assert r.check("cut.base.T->link.B").verdict == "pass"  # the cut is consistent: the damper is the culprit
    # The tip cut may fail too once the run grows wild (the series' tip wrench passes the jet filter, the end
    # effector's does not), but the base port is where the argument breaks first and worst.
    tip_cut = r.check("cut.link.T->tip.B")
    assert tip_cut.verdict != "fail" or tip_cut.value < r.check("outer.base.T").value


def test_wrong_sign_of_m_Br_fails_at_the_base_cut():
    model = vdcgraph.load_robot("system1_robust")
    r = audit(model, T, controller=_wrong_sign_mBr(model))
    c = r.check("cut.base.T->link.B")
    assert r.exit_code == 1 and c.verdict == "fail"
    assert c.details["wrench_rel_m"] > 1.0 and "required m" in c.reason
    # The tip cut may fail too once the run grows wild (the series' tip wrench passes the jet filter, the end
    # effector's does not), but the base port is where the argument breaks first and worst.
    tip_cut = r.check("cut.link.T->tip.B")
    assert tip_cut.verdict != "fail" or tip_cut.value < r.check("outer.base.T").value
    assert r.check("budget.link").verdict != "fail"  # the link's own budget is fine: the port is wrong


def _cli(argv):
    from vdcgraph.cli import main

    return main(["audit", *argv])


@pytest.mark.slow
def test_cli_file_writes_json_md_and_self_contained_html(tmp_path, capsys):
    out = tmp_path / "a"
    code = _cli(["system2_robust", "--duration", "6", "--out", str(out), "--quiet", "--series"])
    assert code == 0
    data = json.loads((out / "audit.json").read_text())
    assert data["verdict"] in ("pass", "warn") and {c["kind"] for c in data["checks"]} >= {"cut", "budget", "outer", "global"}
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "<img" in html and "src='http" not in html
    assert "| budget.link |" in (out / "report.md").read_text()
    with np.load(out / "audit_series.npz") as series:
        assert {"t", "p.base.T", "nu.link"} <= set(series.files) and series["t"].size > 1000
    # without --series no time series is written
    assert _cli(["system2_robust", "--duration", "6", "--out", str(tmp_path / "b"), "--quiet", "--no-mesh-study"]) == 0
    assert not (tmp_path / "b" / "audit_series.npz").exists()


@pytest.mark.slow
def test_run_dir_is_rederived_and_checked(tmp_path):
    model = vdcgraph.load_robot("system1_robust").with_overrides(simulation={"duration": 2.0})
    run = tmp_path / "run"
    vdcgraph.simulate(model).save(run)
    r = audit_run_dir(run)
    direct = audit(model, 2.0)
    assert r.meta["run_dir"] == str(run)
    # saved by the default (lifted) engine and audited on it: the audited run is the saved one
    assert r.meta["saved_engine"] == "lifted" and r.meta["engine"] == "lifted" and r.meta["engine_gap"] == 0.0
    assert [(c.id, c.verdict, c.value) for c in r.checks] == [(c.id, c.verdict, c.value) for c in direct.checks]
    assert _cli([str(run), "--out", str(tmp_path / "o"), "--quiet"]) == r.exit_code
    assert (tmp_path / "o" / "report.html").is_file()
    # a tampered time series is refused with a clear message
    lines = (run / "timeseries.csv").read_text().splitlines()
    cells = lines[5].split(",")
    cells[1] = repr(float(cells[1]) + 1e-3)
    lines[5] = ",".join(cells)
    (run / "timeseries.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="differs from the re-run"):
        audit_run_dir(run)
    # a robot.yaml that is not the run's
    (run / "robot.yaml").write_text((run / "robot.yaml").read_text() + "\n# edited\n")
    with pytest.raises(ConfigError, match="sha256"):
        audit_run_dir(run)


def test_bad_input_is_a_located_error_with_exit_2(tmp_path, capsys):
    assert _cli([str(tmp_path / "missing.yaml")]) == 2
    capsys.readouterr()
    (tmp_path / "empty").mkdir()
    assert _cli([str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert "not a saved run" in err and "Traceback" not in err


def test_end_effector_budget_holds_the_integral_terms(robust1):
    """(49)-(50) with Table 1's gains: the end effector's nu = 1/2 k_fI (int e_f)^2 + 1/2 k_mI (int e_m)^2 is
    non-zero and its budget closes."""
    b = robust1.check("budget.tip")
    assert b.verdict == "pass", b.reason
    assert b.details["nu_max_J"] > 0.0
    assert b.value < 0.01


def test_integral_term_with_the_wrong_sign_fails_the_end_effector_budget(monkeypatch):
    """A law that subtracts its integral term (f_Tr = k_fv e - k_fI int e) while the accounting says
    +1/2 k_fI (int e)^2 is caught at the end effector's budget."""
    import vdcgraph.subsystems.end_effector as ctl  # the type owns its law (49)-(50)

    def wrong(p, e_f, e_m, int_f, int_m):
        return p.k_fv * e_f - p.k_fI * int_f, p.k_mv * e_m - p.k_mI * int_m

    monkeypatch.setattr(ctl, "required_tip_wrench", wrong)
    model = vdcgraph.load_robot("system1_robust")
    r = audit(model, T, controller=build_controller(model, compiled=False), mesh_study=False)
    assert r.check("budget.tip").verdict == "fail", r.check("budget.tip").reason
    assert r.check("budget.link").verdict == "pass"


MARCH = {**CONVERGED_MARCH, "controller": {**CONVERGED_MARCH["controller"], "propagation": "marching"}}


def test_mutated_base_laws_fail_at_the_base_port_with_the_march():
    """The graph audit on the march (system1_robust's robot with the paper's propagation on the converged damped
    plant): a flipped base damper fails the base port (its law puts energy in), a wrong sign of m_Br the base
    cut (the base's required moment is not the link's), each at the place responsible and worst there."""
    model = vdcgraph.load_robot("system1_robust").with_overrides(**MARCH)
    r = audit(model, T, controller=_flipped_damper(model), mesh_study=False)
    c = r.check("outer.base.T")
    assert c.verdict == "fail" and c.details["law_ratio"] > 0.5, c.reason
    assert r.check("cut.base.T->link.B").verdict != "fail"
    r = audit(model, T, controller=_wrong_sign_mBr(model), mesh_study=False)
    c = r.check("cut.base.T->link.B")
    assert c.verdict == "fail" and c.details["wrench_rel_m"] > 1.0 and "required m" in c.reason
    good = audit(model, T, mesh_study=False).check("cut.base.T->link.B")
    assert good.details["wrench_rel_m"] < 0.05  # the right law: the march's O(dx), not a sign


@pytest.mark.parametrize("T_run", [2.0, 6.0, 60.0])
def test_system2_robust_verdicts_do_not_flip_with_the_run_length(T_run):
    """2 s (part of the move), 6 s and 60 s runs of system2_robust: the same verdict for every check, and
    every warn names a cause from the list (none unexplained)."""
    from vdcgraph.analysis.audit import CAUSES

    r = audit(vdcgraph.load_robot("system2_robust"), T_run, mesh_study=False)
    assert r.verdict == "warn"
    got = {c.id: c.verdict for c in r.checks}
    assert got["cut.link.T->tip.B"] == "warn" and r.check("cut.link.T->tip.B").cause == "jet filter"
    assert got["outer.base.T"] == "warn" and r.check("outer.base.T").cause == "sampled damper not passive"
    assert got["global.nu"] == "warn"
    for c in r.checks:
        if c.id not in ("cut.link.T->tip.B", "outer.base.T", "global.nu"):
            assert c.verdict == "pass", (c.id, c.reason)
        if c.verdict != "pass":
            assert c.cause in CAUSES and c.cause != "unexplained", (c.id, c.reason)
    phases = r.check("outer.base.T").details["phases"]
    assert "move" in phases and ("settle" in phases) == (T_run > 5.0)


def test_system2_robust_warns_have_the_causes_they_name():
    """Each cause system2_robust's warns name, shown by changing what it names: the tip cut's mismatch
    shrinks as the jet filter's cutoff rises (jet filter); the base port's held-command staircase (ZOH) energy
    halves with dT, while its law's own flow stays the same share of its gross flow whatever dT (the low-passed
    damper's phase: sampled damper not passive), with the command its law's to round-off."""
    m = vdcgraph.load_robot("system2_robust")
    base = audit(m, T, mesh_study=False)
    jet = audit(m.with_overrides(controller={"jet_cutoff": 20.0}), T, mesh_study=False)
    assert jet.check("cut.link.T->tip.B").value < 0.35 * base.check("cut.link.T->tip.B").value
    fine = audit(m.with_overrides(simulation={"dt": 5e-4}), T, mesh_study=False)
    a, b = base.check("outer.base.T").details, fine.check("outer.base.T").details
    assert abs(b["zoh_J"]) < 0.6 * abs(a["zoh_J"])
    assert b["law_ratio"] == pytest.approx(a["law_ratio"], rel=0.1) and a["law_ratio"] > 0.02
    assert a["law_identity_error"] < 1e-6


def test_damping_paths_are_an_active_term_of_the_base_port():
    """system1_damped (two band-pass paths on the base's channels, docs/damping.md): the audit subtracts the paths'
    output d in the base law's identity (F_r - F = -(k e + d)) and books -int (V_r - V) . d dt as the paths' own
    energy; the cut and the budgets close as on system1_robust, and the work d does on the plant is the one the
    simulation's summary reports (damping_energy, summed from the log by the damping module, not by the audit)."""
    from vdcgraph.analysis.audit import evaluate_graph, record

    model = vdcgraph.load_robot("system1_damped")
    result, flows = record(model, 3.0)
    checks, _, _ = evaluate_graph(flows)
    by = {c.id: c for c in checks}
    assert by["outer.base.T"].details["law_identity_error"] < 1e-6
    for cid in ("cut.base.T->link.B", "cut.link.T->tip.B", "budget.link", "budget.tip"):
        assert by[cid].verdict == "pass", by[cid].reason
    path = by["damping.base.T"]
    assert path.kind == "path" and abs(path.details["net_J"]) > 1e-3 * path.details["gross_J"] > 0.0
    ref = result.summary["damping_energy"]
    assert path.details["work_on_plant_J"] == pytest.approx(ref, rel=1e-3, abs=1e-3 * path.details["gross_J"])
    # without the paths' booking the law's identity would be off by d, beyond its warn tolerance (1e-2): a fail
    d = np.abs(result.series["damping.f_B"]).max()
    assert d > 2 * TOLERANCES["base_law"]["warn"] * np.abs(result.series["f_B"] - result.series["f_Br"] - result.series["damping.f_B"]).max()


@pytest.mark.slow
def test_a_run_saved_as_npz_is_audited_like_a_csv_one(tmp_path):
    model = vdcgraph.load_robot("system1_robust").with_overrides(simulation={"duration": 0.3})
    run = tmp_path / "run"
    result = vdcgraph.simulate(model)
    result.save(run, format="npz")
    assert (run / "timeseries.npz").is_file() and not (run / "timeseries.csv").exists()
    r = audit_run_dir(run, mesh_study=False)
    assert r.meta["saved_engine"] == result.summary["engine"] and 0.0 <= r.meta["engine_gap"] < 1e-6
    with np.load(run / "timeseries.npz") as z:
        cols = {k: z[k].copy() for k in z.files}
    cols["tip_error"][7] += 1e-3
    np.savez(run / "timeseries.npz", **cols)
    with pytest.raises(ConfigError, match="differs from the re-run"):
        audit_run_dir(run, mesh_study=False)
    (run / "timeseries.npz").write_bytes(b"PK\x03\x04 not a zip")
    with pytest.raises(ConfigError, match="is not the archive simulate --format npz writes"):
        audit_run_dir(run, mesh_study=False)


def test_system2_damped_audits_as_system2_robust():
    """system2_damped (a band-pass pair around mode 1, a PPF pair around mode 2): its cuts and budgets get the
    verdicts of system2_robust (the base cut and the budgets pass; the tip cut warns for the jet filter, as
    without the paths, by the same amount), the law identity holds with the paths booked as theirs."""
    from vdcgraph.analysis.audit import evaluate_graph, record

    verdicts = []
    for name in ("system2_robust", "system2_damped"):
        _, flows = record(vdcgraph.load_robot(name), 3.0)
        checks, _, _ = evaluate_graph(flows)
        verdicts.append({c.id: c for c in checks})
    robust, damped = verdicts
    assert damped["outer.base.T"].details["law_identity_error"] < 1e-6
    for cid in ("cut.base.T->link.B", "budget.link", "budget.tip"):
        assert damped[cid].verdict == "pass", damped[cid].reason
    tip = "cut.link.T->tip.B"
    assert damped[tip].verdict == robust[tip].verdict
    assert damped[tip].value == pytest.approx(robust[tip].value, rel=0.05)
    assert damped["damping.base.T"].kind == "path"


ROBUST = ["system1_robust", "system2_robust", "system1_damped", "system2_damped", "welded_pair", "rotary_arm",
          "spacecraft", "two_link_arm"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBUST)
def test_robust_robots_warn_only_with_causes_shown_by_changing_them(name):
    """Every recommended robust robot (chain10: test_audit_graph's corner test) audits to pass or warn, and each
    warn's cause shows its own signature when what it names is changed (2 s runs, then at dT / 2 and at a 4 x
    jet_cutoff): a sampled damper not passive keeps its law's share of its gross flow at dT / 2 (the low-passes'
    phase, not the sampling) with the command its law's (a joint's: the flow across it is its law's term); the held-command staircase's energy falls about as
    dT^2 while the law's own view dissipates; the jet filter's mismatch shrinks with a higher cutoff; a
    released tip slope's mismatch does not (it is by design); the global rise is the ports' injections."""
    from vdcgraph.analysis.audit import CAUSES

    T_run = 2.0
    m = vdcgraph.load_robot(name)
    base = audit(m, T_run, mesh_study=False)
    fine = audit(m.with_overrides(simulation={"dt": m.simulation.dt / 2}), T_run, mesh_study=False)
    jet = None
    assert base.verdict in ("pass", "warn")
    for c in base.checks:
        if c.verdict == "pass":
            continue
        assert c.cause in CAUSES and c.cause != "unexplained", (c.id, c.reason)
        d, d2 = c.details, fine.check(c.id).details
        if c.cause == "sampled damper not passive" and c.kind == "outer":
            assert d["law_identity_error"] < 1e-6 and d["law_ratio"] > 0.0, c.id
            assert d2["law_ratio"] == pytest.approx(d["law_ratio"], rel=0.15), c.id
        elif c.cause == "sampled damper not passive" and c.kind == "joint":
            joint = next(x for x in base.checks if x.kind == "cut" and f"->{c.item}->" in x.id)
            assert joint.verdict == "pass"  # the flow across the joint is its law's term
            # not the sampling: the share does not shrink at dT / 2 (without the low-passes the arm diverges)
            assert fine.check(c.id).value > 0.85 * c.value > 0.0, c.id
        elif c.cause == "sampled damper not passive":
            assert c.id == "global.nu"
        elif c.cause == "held-command staircase":
            assert d["law_ratio"] < 0.0 and abs(d2["zoh_J"]) < 0.35 * abs(d["zoh_J"]), c.id
        elif c.cause in ("jet filter", "released tip values") and c.kind == "cut":
            if jet is None:
                jet = audit(m.with_overrides(controller={"jet_cutoff": 4.0 * m.controller.jet_cutoff}), T_run,
                            mesh_study=False)
            if c.cause == "jet filter":
                assert jet.check(c.id).value < 0.5 * c.value, c.id
            else:  # the released slope rate: the same whatever the filter
                assert d["velocity_rel"][1] > TOLERANCES["cut_velocity"]["pass"]
                assert jet.check(c.id).details["velocity_rel"][1] == pytest.approx(d["velocity_rel"][1], rel=0.05)
        elif c.cause == "released tip values":
            assert "free tip" in c.reason
        else:
            raise AssertionError(f"{name}: {c.id} warns with {c.cause}, a cause this test does not show")
        if c.id == "global.nu":
            assert d["unexplained_rise_rel"] < TOLERANCES["global"]["pass"]
            ports = [x for x in base.checks if x.kind in ("outer", "joint")]
            worst = max(ports, key=lambda x: x.details.get("max_transient_injection_rel", 0.0)
                        * x.details.get("gross_J", 0.0))
            assert c.cause == worst.details["mechanism"]


@pytest.mark.slow
def test_paper_march_cut_mismatch_is_first_order_in_the_mesh():
    """paper_system1 fails on its budget (truncated plant: the residual is the measured truncation term, and an
    all-mode plant closes it: test_converged_marching_budget_within_two_percent) and warns at its cuts with
    spatial discretization: its march at 2N diverges (N = 200, t = 0.92 s), so the mesh study runs it at N / 2,
    where the cuts' required-wrench mismatch doubles (O(dx)) while the budget keeps its cause."""
    r = audit(vdcgraph.load_robot("paper_system1"), T)
    assert r.verdict == "fail"
    b = r.check("budget.link")
    assert b.verdict == "fail" and b.cause == "truncated plant"
    assert b.details["explained_truncation"] == pytest.approx(b.value, rel=0.1)
    for cid in ("cut.base.T->link.B", "cut.link.T->tip.B"):
        c = r.check(cid)
        study = c.details["mesh_study"]
        assert c.verdict == "warn" and c.cause == "spatial discretization", c.reason
        assert "N = 50" in study["refined"] and "diverged" in study["refined"]
        assert 0.4 < study["wrench_ratio"] < 0.6  # finer / coarser: O(dx)
