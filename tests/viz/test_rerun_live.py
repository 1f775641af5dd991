"""Streaming a run into Rerun while it is computed: recordings read back with ``rerun.chunk.RrdReader``.

The sink of the ``--rerun-connect`` test is Rerun's own gRPC server (``rerun --save``, headless), bound to
127.0.0.1; nothing here asserts wall-clock timings (the benchmark does): arrival *before the end of the
run* is shown by reading the sink while the simulating process is still alive.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_rerun import _chunks, _static, _temporal  # the readers of the after-the-run tests

import vdcgraph
from vdcgraph.viz import rerun_log
from vdcgraph.viz.shapes import undo_display

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "robots"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}  # the subprocesses run this checkout's code


def _steps(path: Path, entity: str) -> np.ndarray:
    return _temporal(path, entity, "Scalars:scalars")[0]


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """(result, recording) of a 2 s paper_system1 run streamed from Python with ``simulate(rerun=stream)``."""
    import rerun as rr

    model = vdcgraph.load_robot(ROBOTS / "paper_system1.yaml")
    path = tmp_path_factory.mktemp("live") / "live.rrd"
    stream = rr.RecordingStream("vdcgraph", make_default=False, make_thread_default=False)
    stream.save(str(path))
    every = rerun_log.snapshot_every(model.simulation.dt)
    # The run keeps its own snapshots at the same steps, to check the streamed shapes against; blocks of
    # 0.25 s of simulated time at most (the default is 1 s): eight of them or more.
    from vdcgraph.viz.rerun_live import LiveLogger

    logger = LiveLogger(stream, block=0.25)
    # The step-by-step loop, as the audit runs it: the flows are compared with the audit's to 1e-9 below
    # (paper_system1's truncated loop amplifies one ulp of its matrices to 5.6e-5 in 3 s: another engine's
    # run is another run at that level; the lifted engine's stream is checked on two_link_arm).
    result = vdcgraph.simulate(model, duration=2.0, rerun=logger, snapshot_every=every, engine="reference")
    assert logger.blocks >= 8
    stream.disconnect()
    return result, path


def test_python_stream_holds_every_step_and_the_after_the_run_entities(live):
    result, path = live
    step, values = _temporal(path, "/series/tip_error", "Scalars:scalars")
    np.testing.assert_array_equal(step, np.arange(result.t.size))  # every step once, across the blocks
    np.testing.assert_array_equal([v[0] for v in values], result.series["tip_error"])
    chunks = [ch for ch in _chunks(path, "/series/tip_error") if not ch.is_static]
    assert len(chunks) >= 8  # sent block by block, not once at the end
    paths = {ch.entity_path for ch in _chunks(path)}
    for name in ("/robot/link/actual", "/robot/link/required", "/robot/link/frame", "/robot/tip/actual",
                 "/robot/tip/desired", "/robot/base/body", "/robot/base/force", "/robot/base/moment",
                 "/robot/scale_bar", "/series/f_B", "/model/source", "/model/parameters", "/model/notes"):
        assert name in paths, name
    # One static style per entity, not one per block.
    assert sum(1 for ch in _chunks(path, "/robot/link/actual") if ch.is_static) == 1
    notes = [ch.to_record_batch().column("TextDocument:text").to_pylist()[-1]
             for ch in _chunks(path, "/model/notes") if ch.is_static]
    assert any("## Summary" in str(n) for n in notes)  # the summary, added at the end of the run


@pytest.fixture(scope="module")
def live_fast(tmp_path_factory):
    """(result, recording, logger) of the same run streamed from the fast (lifted) engine: chunk by chunk,
    the samples the logger wants rebuilt all at once from the chunks' block starts."""
    import rerun as rr

    from vdcgraph.viz.rerun_live import LiveLogger

    model = vdcgraph.load_robot(ROBOTS / "paper_system1.yaml")
    path = tmp_path_factory.mktemp("live_fast") / "live.rrd"
    stream = rr.RecordingStream("vdcgraph", make_default=False, make_thread_default=False)
    stream.save(str(path))
    logger = LiveLogger(stream, block=0.25)
    result = vdcgraph.simulate(model, duration=2.0, rerun=logger,
                               snapshot_every=rerun_log.snapshot_every(model.simulation.dt))
    stream.disconnect()
    assert result.summary["engine"] == "lifted"
    return result, path, logger


def test_fast_engine_stream_holds_every_step_shape_and_flow(live_fast):
    result, path, logger = live_fast
    step, values = _temporal(path, "/series/tip_error", "Scalars:scalars")
    np.testing.assert_array_equal(step, np.arange(result.t.size))
    np.testing.assert_array_equal([v[0] for v in values], result.series["tip_error"])
    shapes = _temporal(path, "/robot/link/actual", "LineStrips2D:strips")[0]
    np.testing.assert_array_equal(shapes, result.snapshots["k"])  # every shape step once
    flows = _temporal(path, "/series/power/tip/B", "Scalars:scalars")[0]
    assert flows.size >= 0.9 * 2.0 * 10 and np.all(np.diff(flows) > 0)  # at 10 Hz, each once
    assert logger.blocks >= 8 and logger.frames == shapes.size
    assert set(logger.cost) == {"start", "take", "blocks", "flows", "finish"}
    assert logger.cost["blocks"] > 0 and logger.cost["flows"] > 0


def test_fast_engine_stream_shapes_equal_its_snapshots(live_fast):
    _check_shapes(*live_fast[:2])


def test_python_stream_shapes_equal_the_plant_and_the_controller(live):
    _check_shapes(*live)


def _check_shapes(result, path):
    """The streamed actual and required shapes of a quarter and the end of the run are the plant's field
    of the run's snapshot and the controller's required field of its state (to the float32 points)."""
    scale = _static(path, "/robot", "deflection_scale")
    assert scale > 1
    step, strips = _temporal(path, "/robot/link/actual", "LineStrips2D:strips")
    _, req = _temporal(path, "/robot/link/required", "LineStrips2D:strips")
    snaps, P, C = result.snapshots, result.plant, result.controller
    assert step.size >= 2.0 * 60 * 0.9 and np.all(np.isin(step, snaps["k"]))
    for j in (step.size // 4, step.size - 1):
        k = int(step[j])
        i = int(np.flatnonzero(snaps["k"] == k)[0])
        pts = np.asarray(strips[j][0], dtype=np.float64)
        X = pts[:, 0]
        ref = result.series["y0"][k] + result.series["yp0"][k] * X
        got = undo_display(rerun_log.from_screen(pts[:, 1]), ref, scale)
        want = P.field_operator(0, X) @ snaps["x"][i][: P.n_modes]
        # The points are float32 (a few roundings of the display transform, then divided back by the scale).
        tol = 8 * np.finfo(np.float32).eps * max(1.0, np.abs(pts[:, 1]).max(), np.abs(req[j][0]).max()) / scale + 1e-12
        np.testing.assert_allclose(got, want, rtol=0, atol=tol)
        assert np.abs(want - ref).max() > 100 * tol  # the beam bends: not vacuous
        rp = np.asarray(req[j][0], dtype=np.float64)
        yr = undo_display(rerun_log.from_screen(rp[:, 1]), ref, scale)
        np.testing.assert_allclose(yr, C.required_fields(snaps["s"][i])["link"][1], rtol=0, atol=tol)


def test_python_stream_has_the_blueprint(live):
    from rerun.chunk import RrdReader

    bps = RrdReader(live[1]).blueprints()
    assert len(bps) == 1


def _flows_against_the_audit(path: Path, model, duration: float) -> dict[str, float]:
    """{audit series name: largest |streamed - audit| at the streamed steps} of every p.* and nu.*
    that the recording holds; ``"scale"``: the largest |p| of the audit's flows, ``"nu_scale"``: the
    largest nu."""
    from vdcgraph.analysis.audit import audit

    rep = audit(model, duration, mesh_study=False)
    out: dict[str, float] = {}
    for name, full in rep.series.items():
        kind, _, key = name.partition(".")
        if kind not in ("p", "nu") or np.ndim(full) != 1:
            continue
        path_ = ("/series/power/" if kind == "p" else "/series/nu/") + key.replace(".", "/")
        if path_ not in {c.entity_path for c in _chunks(path, path_)}:
            continue
        step, values = _temporal(path, path_, "Scalars:scalars")
        got = np.array([v[0] for v in values])
        want = np.asarray(full)[step - 1]  # the audit's samples start at step 1
        ok = np.isfinite(want)
        assert ok.sum() >= 0.9 * step.size and step.size >= 0.9 * duration * 10, name  # at 10 Hz
        out[name] = float(np.abs(got[ok] - want[ok]).max())
        which = "scale" if kind == "p" else "nu_scale"
        out[which] = max(out.get(which, 0.0), float(np.nanmax(np.abs(full))))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("engine", "rel"), [("reference", 1e-9), ("auto", 1e-6)])
def test_graph_robot_cut_flows_and_nu_equal_the_audit(tmp_path, engine, rel):
    """The same samples give the audit's flows to round-off (1e-9 of the power scale). The audit runs the
    step-by-step loop; streamed with the default (lifted) engine, the run itself differs from it by the
    closed loop's amplified round-off (about 1e-9 of the signals), which the flows, differences of nearly
    equal products, show about a thousand times larger."""
    import rerun as rr

    model = vdcgraph.load_robot(ROBOTS / "two_link_arm.yaml")
    path = tmp_path / "arm.rrd"
    stream = rr.RecordingStream("vdcgraph", make_default=False, make_thread_default=False)
    stream.save(str(path))
    from vdcgraph.viz.rerun_live import LiveLogger

    vdcgraph.simulate(model, duration=1.0, rerun=LiveLogger(stream, flows=True), engine=engine)
    stream.disconnect()
    err = _flows_against_the_audit(path, model, 1.0)
    scale, nu_scale = err.pop("scale"), err.pop("nu_scale")
    assert scale > 0 and nu_scale > 0
    cuts = [n for n in err if n.startswith("p.")]
    assert {"p.base.T", "p.link1.B", "p.link1.T", "p.joint.B", "p.joint.T", "p.link2.B", "p.tip.B"} <= set(cuts)
    assert {"nu.link1", "nu.link2"} <= set(err)
    for name in cuts:  # the same products of the same samples: to round-off of the cuts' power scale
        assert err[name] <= rel * scale, (name, err[name], scale)
    for name in ("nu.link1", "nu.link2"):  # stored energies, to round-off of their own size
        assert err[name] <= rel * nu_scale, (name, err[name], nu_scale)


def test_single_link_flows_equal_the_audit(live):
    """The single-link audit's flow of step k is its exact integral over [t_k, t_k+1]; its interior
    terms take second differences of the required field against the mesh's omega^2 (up to 1e12 s^-2),
    which make one ulp of the projected field 1e-7 of a flow: the live flows project their few rows inside
    a product as large as the audit's blocks (the same BLAS kernel), and agree to 1e-10."""
    result, path = live
    err = _flows_against_the_audit(path, result.model, 2.0)
    scale, nu_scale = err.pop("scale"), err.pop("nu_scale")
    assert {"p.base.T", "p.link.B", "p.link.T", "p.tip.B", "nu.link"} <= set(err)
    for name in ("p.base.T", "p.tip.B", "p.link.B", "p.link.T"):
        assert err[name] <= 1e-9 * scale, (name, err[name], scale)
    assert err["nu.link"] <= 1e-9 * nu_scale


def test_large_motion_run_is_streamed(tmp_path):
    import rerun as rr

    model = vdcgraph.load_robot(ROBOTS / "pivot_large_openloop.yaml")
    path = tmp_path / "large.rrd"
    stream = rr.RecordingStream("vdcgraph", make_default=False, make_thread_default=False)
    stream.save(str(path))
    result = vdcgraph.simulate(model, duration=0.3, rerun=stream)
    stream.disconnect()
    link = model.of_type("flexible_link")[0].name
    step, _ = _temporal(path, f"/robot/{link}/shape", "LineStrips2D:strips")
    assert step[0] == 0 and step[-1] >= result.t.size - 1 - rerun_log.snapshot_every(model.simulation.dt)
    assert _static(path, "/robot", "plant_model") == "large_motion"


@pytest.mark.slow
def test_plain_simulate_imports_no_rerun():
    code = ("import sys, vdcgraph; m = vdcgraph.load_robot('paper_system1'); "
            "vdcgraph.simulate(m, duration=0.05); vdcgraph.simulate(m, duration=0.05, realtime=50.0); "
            "assert 'rerun' not in sys.modules, 'rerun imported'")
    subprocess.run([sys.executable, "-c", code], check=True, env=ENV, cwd=ROOT)


def test_realtime_is_refused_when_not_positive(tmp_path):
    for bad in ("0", "-1", "nan", "fast"):
        p = subprocess.run([sys.executable, "-m", "vdcgraph", "simulate", "paper_system1", "--duration", "0.01",
                            "--out", str(tmp_path), "--realtime", bad], env=ENV, cwd=ROOT,
                           capture_output=True, text=True)
        assert p.returncode == 2 and "--realtime" in p.stderr and "Traceback" not in p.stderr, p.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_for(cond, proc: subprocess.Popen, timeout: float) -> bool:
    """Poll ``cond()`` until it is true (True), ``proc`` ends or ``timeout`` passes (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        if proc.poll() is not None:
            return bool(cond())
        time.sleep(0.1)
    return False


def _growing(path: Path) -> list:
    """Chunks of a recording that may still be being written (no footer yet: read as a stream)."""
    import warnings

    from rerun.chunk import RrdReader

    if not path.exists() or path.stat().st_size == 0:
        return []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer/manifest": expected while the sink writes
        try:
            return list(RrdReader(path).stream())
        except Exception:  # a message half-written by the sink, or no recording yet
            return []


def _max_step(path: Path, entity: str) -> int:
    """Largest step of ``entity`` in a recording that may still be being written (-1: none yet)."""
    best = -1
    for ch in _growing(path):
        if ch.entity_path == entity and not ch.is_static:
            best = max(best, int(ch.to_record_batch().column("step").to_numpy().max()))
    return best


@pytest.mark.slow
def test_connect_streams_to_a_grpc_sink_while_the_run_goes(tmp_path):
    from vdcgraph.viz.rerun_log import _rerun_cli

    port = _free_port()
    sink_file = tmp_path / "sink.rrd"
    sink = subprocess.Popen([_rerun_cli(), "--bind", "127.0.0.1", "--port", str(port), "--save", str(sink_file)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while True:  # the sink listens
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                assert sink.poll() is None and time.monotonic() < deadline, "the rerun sink did not start"
                time.sleep(0.1)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        # Paced at real time, the 5 s run lasts at least 5 s whatever the load: its first blocks (0.25 s of
        # wall time each) must reach the sink while the process is still running.
        run = subprocess.Popen([sys.executable, "-m", "vdcgraph", "simulate", "paper_system1", "--duration", "5",
                                "--realtime", "--quiet", "--out", str(tmp_path / "out"), "--rerun-connect", url],
                               env=ENV, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            arrived = _wait_for(lambda: _max_step(sink_file, "/robot/link/actual") >= 0, run, timeout=120)
            alive = run.poll() is None
            seen = _max_step(sink_file, "/robot/link/actual")
        finally:
            _, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        assert arrived and alive, "no /robot data reached the sink before the run ended"
        assert 0 <= seen < 5000  # part of the run, while it was going
        # After the run, the sink has all of it.
        assert _wait_for(lambda: _max_step(sink_file, "/series/tip_error") == 5000, sink, timeout=30)
    finally:
        sink.terminate()
        sink.wait(timeout=10)


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory):
    """(return code, stderr, recording, --out folder) of a 6 s run paced at real time, stopped by SIGINT
    once its recording holds 2.5 s."""
    tmp = tmp_path_factory.mktemp("sigint")
    rrd, out = tmp / "run.rrd", tmp / "out"
    run = subprocess.Popen([sys.executable, "-m", "vdcgraph", "simulate", "paper_system1", "--duration", "6",
                            "--realtime", "--quiet", "--out", str(out), "--rerun", str(rrd)],
                           env=ENV, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # Half-way: once the file holds 2.5 s of the 6 s run (paced at real time, a block each 0.25 s).
        reached = _wait_for(lambda: _max_step(rrd, "/series/tip_error") >= 2499, run, timeout=120)
        assert reached and run.poll() is None, "the run ended before it could be interrupted"
        run.send_signal(signal.SIGINT)
        _, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    return run.returncode, err, rrd, out


@pytest.mark.slow
def test_sigint_half_way_leaves_a_valid_recording(interrupted):
    from rerun.chunk import RrdReader

    code, err, rrd, _ = interrupted
    assert code == 130, err
    assert "Traceback" not in err
    assert len(RrdReader(rrd).blueprints()) == 1
    step = _steps(rrd, "/series/tip_error")
    last = int(step.max())
    assert 2499 <= last < 6000  # the first part, not the whole run
    np.testing.assert_array_equal(np.sort(step), np.arange(last + 1))  # contiguous from the start
    assert "/robot/link/actual" in {c.entity_path for c in _chunks(rrd)}


@pytest.mark.skipif(importlib.util.find_spec("vdcgraph.interrupts") is None,
                    reason="needs the runner's SIGINT handling (stop at the next step, keep what was computed)")
def test_sigint_half_way_keeps_the_run_so_far_in_out(interrupted):
    _, err, rrd, out = interrupted
    last = int(_steps(rrd, "/series/tip_error").max())
    data = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    assert last + 1 <= data.size < 6001, err  # at least what the recording holds, not the whole run


def test_diverged_run_leaves_its_recording_up_to_the_blow_up(tmp_path, capsys):
    import json

    from rerun.chunk import RrdReader

    from vdcgraph.cli import main

    rrd, out = tmp_path / "run.rrd", tmp_path / "out"
    # The printed law on the converged plant diverges (tests/test_cli_simulate.py).
    status = main(["simulate", "paper_system1", "--plant-modes", "all", "--quiet", "--out", str(out),
                   "--rerun", str(rrd)])
    assert status == 3, capsys.readouterr().err
    steps = json.loads((out / "summary.json").read_text())["steps"]
    step = _steps(rrd, "/series/tip_error")
    np.testing.assert_array_equal(np.sort(step), np.arange(steps))  # every step kept, none after
    assert len(RrdReader(rrd).blueprints()) == 1
    shapes = _temporal(rrd, "/robot/link/actual", "LineStrips2D:strips")[0]
    assert shapes.size and shapes.max() < steps
