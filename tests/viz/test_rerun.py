"""Rerun recordings read back with ``rerun.chunk.RrdReader`` (no viewer); serving uses 127.0.0.1 only."""

from __future__ import annotations

import _thread
import signal
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import vdcgraph
from vdcgraph.viz import rerun_log
from vdcgraph.viz.shapes import undo_display

ROBOTS = Path(__file__).resolve().parents[2] / "robots"
DURATION = 2.0


@pytest.fixture(scope="module")
def run():
    model = vdcgraph.load_robot(ROBOTS / "paper_system1.yaml")
    every = rerun_log.snapshot_every(model.simulation.dt, 60.0)
    return vdcgraph.simulate(model, duration=DURATION, snapshot_every=every)


@pytest.fixture(scope="module")
def recording(run, tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name=run.model.name)
    rerun_log.log_run(run, stream, rate_hz=60.0)
    finish()
    return path


def _chunks(path, entity=None):
    from rerun.chunk import RrdReader

    out = []
    for ch in RrdReader(path).store().stream():
        if entity is None or ch.entity_path == entity:
            out.append(ch)
    return out


def _temporal(path, entity, component):
    """(step, values) of one component of one entity, sorted by step (all temporal chunks joined)."""
    steps, values = [], []
    for ch in _chunks(path, entity):
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        if component not in names:
            continue
        steps.append(rb.column(names.index("step")).to_numpy())
        values += rb.column(names.index(component)).to_pylist()
    step = np.concatenate(steps)
    order = np.argsort(step, kind="stable")
    return step[order], [values[i] for i in order]


def _static(path, entity, component):
    for ch in _chunks(path, entity):
        if ch.is_static:
            rb = ch.to_record_batch()
            if component in rb.schema.names:
                v = rb.column(rb.schema.names.index(component)).to_pylist()[-1]
                return v[0] if isinstance(v, list) and len(v) == 1 else v
    raise KeyError(f"{entity} {component}")


def test_import_is_light():
    code = ("import sys, vdcgraph, vdcgraph.viz, vdcgraph.viz.rerun_log as r, vdcgraph.cli as c; "
            "c.main(['simulate', '--help']); "
            "assert 'rerun' not in sys.modules, 'rerun imported'; assert 'argparse' not in r.__dict__")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_expected_entities_and_timelines(recording):
    from rerun.chunk import RrdReader

    paths = {ch.entity_path for ch in _chunks(recording)}
    expected = {
        "/robot/link/actual", "/robot/link/required", "/robot/link/frame", "/robot/tip/actual",
        "/robot/tip/desired", "/robot/base/body", "/robot/base/force", "/robot/base/moment",
        "/robot/scale_bar", "/series/tip_error", "/series/ypl", "/series/f_B", "/series/m_B",
        "/model/source", "/model/parameters", "/model/notes",
    }
    assert expected <= paths, expected - paths
    for ch in _chunks(recording, "/robot/link/actual"):
        if not ch.is_static:
            assert set(ch.timeline_names) == {"sim_time", "step"}
    summary = RrdReader(recording).store().summary()
    assert "sim_time" in summary and "step" in summary


def test_static_model_data(recording, run):
    assert _static(recording, "/model/source", "TextDocument:text").count(run.model.source_text.strip()) == 1
    assert "EI" in _static(recording, "/model/parameters", "TextDocument:text")
    assert _static(recording, "/robot", "robot") == run.model.name
    assert _static(recording, "/robot/link", "EI") == pytest.approx(500.0)


def test_tip_error_every_step_equals_result_and_csv(recording, run, tmp_path):
    step, values = _temporal(recording, "/series/tip_error", "Scalars:scalars")
    n = run.t.size
    np.testing.assert_array_equal(step, np.arange(n))
    got = np.array([v[0] for v in values])
    np.testing.assert_array_equal(got, run.series["tip_error"])
    csv = run.save(tmp_path)
    data = np.genfromtxt(csv / "timeseries.csv", delimiter=",", names=True)
    np.testing.assert_allclose(got, data["tip_error"], rtol=1e-11, atol=1e-18)
    # sim_time is the duration t_k
    for ch in _chunks(recording, "/series/tip_error"):
        if not ch.is_static:
            rb = ch.to_record_batch()
            ns = rb.column(rb.schema.names.index("sim_time")).cast("int64").to_numpy()
            k = rb.column(rb.schema.names.index("step")).to_numpy()
            np.testing.assert_allclose(ns * 1e-9, run.t[k], atol=1e-9)


def test_beam_shapes_equal_plant_and_controller_fields(recording, run):
    scale = _static(recording, "/robot", "deflection_scale")
    assert scale > 1  # millimetre bending is magnified
    snaps = run.snapshots
    P, C = run.plant, run.controller
    step, strips = _temporal(recording, "/robot/link/actual", "LineStrips2D:strips")
    _, req = _temporal(recording, "/robot/link/required", "LineStrips2D:strips")
    assert step.size >= DURATION * 60 * 0.9
    for j in (step.size // 3, step.size - 1):
        k = int(step[j])
        i = int(np.flatnonzero(snaps["k"] == k)[0])
        x_state, s_state = snaps["x"][i], snaps["s"][i]
        pts = np.asarray(strips[j][0], dtype=np.float64)
        X, Y = pts[:, 0], rerun_log.from_screen(pts[:, 1])
        ref = run.series["y0"][k] + run.series["yp0"][k] * X
        y_true = undo_display(Y, ref, scale)
        y_plant = P.field_operator(0, X) @ x_state[: P.n_modes]
        tol = 4 * np.finfo(np.float32).eps * max(1.0, np.abs(Y).max())
        np.testing.assert_allclose(y_true, y_plant, rtol=0, atol=tol / scale + 1e-12)
        assert np.abs(y_plant - ref).max() > 100 * tol / scale  # the beam bends: the check is not vacuous
        rpts = np.asarray(req[j][0], dtype=np.float64)
        yr_true = undo_display(rerun_log.from_screen(rpts[:, 1]), ref, scale)
        np.testing.assert_allclose(yr_true, C.required_fields(s_state)["link"][1], rtol=0, atol=tol / scale + 1e-12)


def test_series_controller_required_shape_uses_the_reference_row(tmp_path):
    model = vdcgraph.load_robot(ROBOTS / "system1_robust.yaml")
    res = vdcgraph.simulate(model, duration=1.0, snapshot_every=rerun_log.snapshot_every(model.simulation.dt))
    path = tmp_path / "series.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name=model.name)
    rerun_log.log_run(res, stream)
    finish()
    scale = _static(path, "/robot", "deflection_scale")
    step, req = _temporal(path, "/robot/link/required", "LineStrips2D:strips")
    j = step.size - 1
    k = int(step[j])
    i = int(np.flatnonzero(res.snapshots["k"] == k)[0])
    C = res.controller
    x_want, want = C.required_fields(res.snapshots["s"][i], C.reference(res.t[k : k + 1])[0])["link"]
    pts = np.asarray(req[j][0], dtype=np.float64)
    ref = res.series["y0"][k] + res.series["yp0"][k] * pts[:, 0]
    got = undo_display(rerun_log.from_screen(pts[:, 1]), ref, scale)
    tol = 4 * np.finfo(np.float32).eps * max(1.0, np.abs(pts[:, 1]).max())
    np.testing.assert_allclose(pts[:, 0], x_want, rtol=0, atol=1e-6)
    np.testing.assert_allclose(got, want, rtol=0, atol=tol / scale + 1e-12)


def test_blueprint_in_file(recording):
    from rerun.chunk import RrdReader

    reader = RrdReader(recording)
    bps = reader.blueprints()
    assert len(bps) == 1 and bps[0].application_id == reader.recordings()[0].application_id
    views, containers = {}, []
    for ch in reader.store(store=bps[0]).stream():
        rb = ch.to_record_batch()
        cols = {n: rb.column(i).to_pylist()[-1] for i, n in enumerate(rb.schema.names) if "Blueprint:" in n}
        if "ViewBlueprint:class_identifier" in cols:
            views[cols["ViewBlueprint:display_name"][0]] = cols["ViewBlueprint:class_identifier"][0]
        if "ContainerBlueprint:container_kind" in cols:
            containers.append(cols["ContainerBlueprint:container_kind"])
    kinds = sorted(views.values())
    assert kinds.count("2D") == 1 and kinds.count("TimeSeries") >= 5, views
    assert any(name.startswith("paper_system1: shapes (deflection ×") for name in views), views
    assert "Tip error y_d - y(l) [m]" in views and "Base force [N]" in views
    assert "TextDocument" in kinds
    assert containers  # a layout, not an automatic one-plot-per-scalar grid


def test_a_run_without_snapshots_is_drawn_whole_by_default(tmp_path):
    """log_run used to draw no required shape unless simulate(..., snapshot_every=K) had been used."""
    import warnings

    bare = vdcgraph.simulate(vdcgraph.load_robot("paper_system1"), duration=0.5)
    assert not bare.snapshots
    path = tmp_path / "default.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name="default")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rerun_log.log_run(bare, stream)
    finish()
    assert "/robot/link/required" in {ch.entity_path for ch in _chunks(path)}


def test_without_snapshots_says_so(run, tmp_path):
    import dataclasses

    bare = dataclasses.replace(run, snapshots={})
    path = tmp_path / "bare.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name="bare")
    with pytest.warns(UserWarning, match="no snapshots"):
        rerun_log.log_run(bare, stream, rederive=False)
    finish()
    paths = {ch.entity_path for ch in _chunks(path)}
    assert "/robot/link/actual" in paths and "/robot/link/required" not in paths
    assert "no snapshots" in _static(path, "/model/notes", "TextDocument:text")


def test_log_finished_saves(run, tmp_path, capsys):
    from vdcgraph.cli import main

    out = tmp_path / "cli.rrd"
    assert rerun_log.snapshot_every(run.model.simulation.dt, 30) == 33
    rerun_log.log_finished(run, save=str(out), rate_hz=30)
    step, _ = _temporal(out, "/robot/link/actual", "LineStrips2D:strips")
    assert 0 < np.median(np.diff(step)) <= 34  # 60 Hz snapshots decimated to about 30 Hz
    assert main(["simulate", "paper_system1", "--rerun-rate", "0"]) == 2  # the flags live in the cli
    assert "argument --rerun-rate: expected a number in (0, 10000] Hz (got 0)" in capsys.readouterr().err


def _listening(port):
    """Local addresses (hex ip) of the listening TCP sockets on ``port`` (Linux /proc)."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            addr, state = fields[1], fields[3]
            ip, p = addr.split(":")
            if state == "0A" and int(p, 16) == port:
                found.append(ip)
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(),
                    reason="needs Linux /proc/net/tcp to see the bind addresses")
def test_serve_binds_localhost_only_and_answers(run, capsys):
    stream, finish = rerun_log.open_stream(serve=True, name=run.model.name, serve_ports=(None, None))
    try:
        proc = finish.process
        assert proc is not None and proc.poll() is None
        grpc_port = int(finish.grpc_url.rsplit(":", 1)[1].split("/")[0])
        web_port = int(finish.web_url.split(":")[2].split("/")[0])
        assert finish.web_url.startswith("http://127.0.0.1:")
        for port in (grpc_port, web_port):
            addrs = _listening(port)
            assert addrs, f"nothing listens on {port}"
            assert all(a == "0100007F" for a in addrs), f"port {port} bound to {addrs}, not 127.0.0.1 only"
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=5) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
        assert "Rerun web viewer: http://127.0.0.1:" in capsys.readouterr().out
        rerun_log.log_run(run, stream, rate_hz=10.0)
        # finish() serves until Ctrl-C: deliver one to the main thread shortly. A background job of a
        # non-interactive shell inherits SIGINT ignored, and then interrupt_main does nothing and finish()
        # would serve forever: Python's own Ctrl-C handler is installed for the test.
        previous = signal.signal(signal.SIGINT, signal.default_int_handler)
        try:
            timer = threading.Timer(1.0, _thread.interrupt_main)
            timer.start()
            finish()
            timer.join()
        finally:
            signal.signal(signal.SIGINT, previous)
        assert proc.poll() is not None  # the server is stopped
        assert "until Ctrl-C" in capsys.readouterr().out
    finally:
        finish.close()


# ------------------------------------------------------------------------------------ multi-link robots

MULTI = ("two_link_arm", "spacecraft")
MULTI_DURATION = 1.0


@pytest.fixture(scope="module", params=MULTI)
def multi(request, tmp_path_factory):
    """(run, recording path) of a multi-link robot."""
    model = vdcgraph.load_robot(request.param)
    res = vdcgraph.simulate(model, duration=MULTI_DURATION,
                            snapshot_every=rerun_log.snapshot_every(model.simulation.dt))
    path = tmp_path_factory.mktemp("multi") / f"{request.param}.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name=model.name)
    rerun_log.log_run(res, stream)
    finish()
    return res, path


def _snapshot(res, k):
    i = int(np.flatnonzero(res.snapshots["k"] == k)[0])
    return res.snapshots["x"][i][: res.plant.n_modes], res.snapshots["s"][i]


def _base_frame(res, q):
    """(w_B, theta_B) of the base's port, independently of the viewer code."""
    base = next(s for s in res.model.subsystems if s.type == "base")
    return res.plant.port_operator(base.index, base.tip_ports[0]) @ q


def test_multilink_entities(multi):
    res, path = multi
    model = res.model
    paths = {ch.entity_path for ch in _chunks(path)}
    want = {"/robot/base/body", "/robot/base/force", "/robot/base/moment", "/robot/tip/actual",
            "/robot/tip/desired", "/robot/scale_bar", "/series/tip_error"}
    for s in model.subsystems:
        if s.type == "flexible_link":
            want |= {f"/robot/{s.name}/{w}" for w in ("actual", "required", "frame")}
            want |= {f"/series/{s.name}/{w}" for w in ("y0", "yp0", "yl", "ypl")}
        elif s.type == "revolute_joint":
            want |= {f"/robot/{s.name}/marker", f"/robot/{s.name}/angle", f"/series/{s.name}/q",
                     f"/series/{s.name}/tau"}
        elif s.type == "rigid_body":
            want |= {f"/robot/{s.name}/body", f"/robot/{s.name}/axis", f"/series/{s.name}/w",
                     f"/series/{s.name}/theta"}
    assert want <= paths, want - paths
    kinds = {"two_link_arm": "/robot/joint/marker", "spacecraft": "/robot/hub/body"}
    assert kinds[model.name] in paths
    assert "/robot/hub/body" not in paths or model.name == "spacecraft"


def test_multilink_shapes_equal_plant_and_controller_fields(multi):
    res, path = multi
    model, P, C = res.model, res.plant, res.controller
    scale = _static(path, "/robot", "deflection_scale")
    assert scale > 1
    for li, mesh in enumerate(P.assembly.links):
        sub = model.subsystems[mesh.subsystem]
        o = mesh.orientation
        # The undeformed layout: where the link's base port is along x.
        x0 = {("two_link_arm", "link1"): 0.0, ("two_link_arm", "link2"): 0.75,
              ("spacecraft", "left"): -0.5, ("spacecraft", "right"): 0.5}[(model.name, sub.name)]
        step, strips = _temporal(path, f"/robot/{sub.name}/actual", "LineStrips2D:strips")
        rstep, req = _temporal(path, f"/robot/{sub.name}/required", "LineStrips2D:strips")
        np.testing.assert_array_equal(step, rstep)
        assert step.size >= MULTI_DURATION * 60 * 0.9
        for j in (step.size // 2, step.size - 1):
            k = int(step[j])
            q, s_state = _snapshot(res, k)
            wB, thB = _base_frame(res, q)
            pts = np.asarray(strips[j][0], dtype=np.float64)
            X, Y = pts[:, 0], rerun_log.from_screen(pts[:, 1])
            x_local = o * (X - x0)  # the layout offset removed
            assert x_local.min() > -1e-6 and abs(x_local.max() - mesh.length) < 1e-6
            ref = wB + thB * X
            y_true = undo_display(Y, ref, scale)
            y_plant = P.field_operator(li, x_local) @ q
            tol = 4 * np.finfo(np.float32).eps * max(1.0, np.abs(Y).max())
            np.testing.assert_allclose(y_true, y_plant, rtol=0, atol=tol / scale + 1e-12)
            assert np.abs(y_plant - ref).max() > 100 * tol / scale  # not vacuous: the link moves off the frame
            # The required shape: the solver's field of this link at this step (its reference row).
            x_r, y_r = C.required_fields(s_state, C.reference(res.t[k : k + 1])[0])[sub.name]
            rpts = np.asarray(req[j][0], dtype=np.float64)
            np.testing.assert_allclose(o * (rpts[:, 0] - x0), x_r, rtol=0, atol=1e-6)
            yr_true = undo_display(rerun_log.from_screen(rpts[:, 1]), wB + thB * rpts[:, 0], scale)
            np.testing.assert_allclose(yr_true, y_r, rtol=0, atol=tol / scale + 1e-12)


def test_joint_marker_and_body_box_follow_the_plant(multi):
    res, path = multi
    model, P = res.model, res.plant
    scale = _static(path, "/robot", "deflection_scale")
    for s in model.subsystems:
        if s.type == "revolute_joint":
            entity, comp, x_at = f"/robot/{s.name}/marker", "Points2D:positions", 0.75
            want = P.port_operator(s.index, "B")
        elif s.type == "rigid_body":
            entity, comp, x_at = f"/robot/{s.name}/body", "Boxes2D:centers", 0.0
            want = P.port_operator(s.index, "B")
        else:
            continue
        step, pos = _temporal(path, entity, comp)
        j = step.size - 1
        k = int(step[j])
        q, _ = _snapshot(res, k)
        wB, thB = _base_frame(res, q)
        p = np.asarray(pos[j][0], dtype=np.float64)
        assert abs(p[0] - x_at) < 1e-6
        got = undo_display(rerun_log.from_screen(p[1]), wB + thB * p[0], scale)
        w = (want @ q)[0]
        tol = 4 * np.finfo(np.float32).eps * max(1.0, abs(p[1]))
        np.testing.assert_allclose(got, w, rtol=0, atol=tol / scale + 1e-12)
        series = f"{s.name}.w" if s.type == "rigid_body" else None
        if series:
            np.testing.assert_allclose(got, res.series[series][k], rtol=0, atol=tol / scale + 1e-12)
        if s.type == "revolute_joint":
            _, labels = _temporal(path, entity, "Points2D:labels")
            assert labels[j][0] == f"{s.name}: q = {res.series[s.name + '.q'][k]:.4g} rad"


def test_multilink_blueprint_has_joint_plots(multi):
    from rerun.chunk import RrdReader

    res, path = multi
    reader = RrdReader(path)
    names = set()
    for ch in reader.store(store=reader.blueprints()[0]).stream():
        rb = ch.to_record_batch()
        if "ViewBlueprint:display_name" in rb.schema.names:
            names.add(rb.column(rb.schema.names.index("ViewBlueprint:display_name")).to_pylist()[-1][0])
    assert "Tip error y_d - y(l) [m]" in names
    assert ("Joint angles q [rad]" in names) == (res.model.name == "two_link_arm"), names
    assert ("Rigid bodies" in names) == (res.model.name == "spacecraft"), names


def test_multilink_without_snapshots(multi, tmp_path):
    import dataclasses

    res, _ = multi
    bare = dataclasses.replace(res, snapshots={})
    path = tmp_path / "bare.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name="bare")
    with pytest.warns(UserWarning, match="no snapshots"):
        rerun_log.log_run(bare, stream, rederive=False)
    finish()
    paths = {ch.entity_path for ch in _chunks(path)}
    links = [s.name for s in res.model.subsystems if s.type == "flexible_link"]
    assert {f"/robot/{n}/actual" for n in links} <= paths
    assert not any(p.endswith("/required") for p in paths)
    assert ("/robot/joint/marker" in paths) == (res.model.name == "two_link_arm")
    assert ("/robot/hub/body" in paths) == (res.model.name == "spacecraft")


def test_layout_and_series_walk_agree_with_the_plant(multi):
    """Without snapshots the joints, bodies and the base frame come from the sensors; they are the plant's."""
    import dataclasses
    import warnings

    from vdcgraph.viz.shapes import layout, robot_frames

    res, _ = multi
    full = robot_frames(res)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bare = robot_frames(dataclasses.replace(res, snapshots={}))
    k = np.intersect1d(full.k, bare.k)
    a, b = np.searchsorted(full.k, k), np.searchsorted(bare.k, k)
    np.testing.assert_allclose(bare.base_y[b], full.base_y[a], rtol=0, atol=1e-12)
    np.testing.assert_allclose(bare.base_slope[b], full.base_slope[a], rtol=0, atol=1e-12)
    for jf, jb in zip(full.joints, bare.joints, strict=True):
        np.testing.assert_allclose(jb.q[b], jf.q[a], rtol=0, atol=1e-12)
    for bf, bb in zip(full.bodies, bare.bodies, strict=True):
        np.testing.assert_allclose(bb.w[b], bf.w[a], rtol=0, atol=1e-12)
        np.testing.assert_allclose(bb.theta[b], bf.theta[a], rtol=0, atol=1e-12)
    px = layout(res.model)
    tip = res.model.subsystem("tip")
    assert px[(tip.index, "B")] == pytest.approx(1.5 if res.model.name == "two_link_arm" else 3.5)
    assert full.x_range == pytest.approx((0.0, 1.5) if res.model.name == "two_link_arm" else (-3.5, 3.5))


def test_tip_wrench_law_series_are_recorded(recording, run):
    """(49)-(50): the required tip wrench and the integrals behind it are in the recording, step by step."""
    for name in ("f_Tr", "m_Tr", "int_ef", "int_em"):
        step, values = _temporal(recording, f"/series/{name}", "Scalars:scalars")
        np.testing.assert_array_equal(step, np.arange(run.t.size))
        np.testing.assert_array_equal(np.array([v[0] for v in values]), run.series[name])
    assert np.abs(run.series["m_Tr"]).max() > 0.0  # Table 1's gains are not zero


# ------------------------------------------------------------------------------------- large motion


@pytest.fixture(scope="module")
def large(tmp_path_factory):
    """Two links on a pin and an elbow, turned through large angles (open loop), recorded."""
    from tests.plant.test_large_motion import TWO_LINK

    d = tmp_path_factory.mktemp("large")
    (d / "two.yaml").write_text(TWO_LINK.replace("EI_scale: 1.0e6, ", "").replace("duration: 1.5", "duration: 1.0"))
    model = vdcgraph.load_robot(d / "two.yaml")
    run = vdcgraph.simulate(model, snapshot_every=rerun_log.snapshot_every(model.simulation.dt, 30.0))
    path = d / "large.rrd"
    stream, finish = rerun_log.open_stream(save=str(path), name=model.name)
    rerun_log.log_run(run, stream, rate_hz=30.0, deflection_scale=500.0)
    finish()
    return run, path


def test_large_motion_view_draws_the_true_geometry(large):
    """Link ends, joint and tip where the plant puts them (true scale); the bending magnified about the chord."""
    run, path = large
    assert _static(path, "/robot", "deflection_scale") == 500.0
    assert "×500" in _static(path, "/model/notes", "TextDocument:text")
    step, strips = _temporal(path, "/robot/link2/shape", "LineStrips2D:strips")
    k = np.asarray(step)
    assert np.ptp(run["shoulder.phi"][k]) > 0.3  # a large motion is drawn
    last = np.array([np.asarray(s[0][-1], dtype=float) for s in strips])  # the tip of link2, screen coords
    tip = np.stack([run["tip.x"][k], -run["tip.y"][k]], axis=1)  # up is +y: the screen flips y
    np.testing.assert_allclose(last, tip, atol=1e-5)
    _jstep, jpos = _temporal(path, "/robot/elbow/marker", "Points2D:positions")
    first2 = np.array([np.asarray(s[0][0], dtype=float) for s in strips])  # link2's base is at the elbow
    np.testing.assert_allclose(np.array([np.asarray(p[0], dtype=float) for p in jpos]), first2, atol=1e-5)
    # Along the link: the deviation from the chord is 500 x the plant's.
    plant, snaps = run.plant, run.snapshots
    i = int(np.argmax(np.abs(run["link2.yl"][k])))
    x = snaps["x"][list(snaps["k"]).index(k[i])]
    L = plant.link_lengths[1]
    pts = np.linspace(0.0, L, 41)
    true = plant.link_shape(x, 1, pts, 1.0, about="chord")
    drawn = np.array(strips[i][0], dtype=float) * np.array([1.0, -1.0])
    chord = true[0] + np.outer(pts / L, true[-1] - true[0])
    assert 500.0 * np.abs(true - chord).max() > 2e-3  # the bending shows: the check is not vacuous
    np.testing.assert_allclose(drawn - chord, 500.0 * (true - chord), atol=1e-5)


def test_large_motion_run_streams_while_computed(large, tmp_path):
    """Streamed live (several blocks), a large-motion run gives the same robot drawing as the finished run's
    log at the same steps, and the same scalars."""
    import rerun as rr

    from vdcgraph.viz.rerun_live import LiveLogger

    run, path = large
    model = run.model
    live_path = tmp_path / "live.rrd"
    stream = rr.RecordingStream("vdcgraph-test")
    stream.save(str(live_path))
    logger = LiveLogger(stream, rate_hz=30.0, block=0.2, deflection_scale=500.0)
    vdcgraph.simulate(model, rerun=logger)
    stream.flush()
    stream.disconnect()
    assert logger.blocks >= 4  # streamed in blocks, not at the end
    s_after, strips_after = _temporal(path, "/robot/link2/shape", "LineStrips2D:strips")
    s_live, strips_live = _temporal(live_path, "/robot/link2/shape", "LineStrips2D:strips")
    common = sorted(set(np.asarray(s_after).tolist()) & set(np.asarray(s_live).tolist()))
    assert len(common) >= 0.9 * len(s_after)
    ia = [list(s_after).index(k) for k in common]
    il = [list(s_live).index(k) for k in common]
    np.testing.assert_allclose([np.asarray(strips_live[i][0], dtype=float) for i in il],
                               [np.asarray(strips_after[i][0], dtype=float) for i in ia], atol=1e-6)
    step, values = _temporal(live_path, "/series/tip/x", "Scalars:scalars")
    np.testing.assert_array_equal(step, np.arange(run.t.size))
    np.testing.assert_allclose(np.array([v[0] for v in values]), run["tip.x"], rtol=0, atol=1e-12)
    assert _static(live_path, "/robot", "deflection_scale") == 500.0
