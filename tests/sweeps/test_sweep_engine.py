"""Sweeps on Dask: the table equals serial certificates, survives a killed worker, resumes after Ctrl-C."""

from __future__ import annotations

import math
import os
import signal

import pytest

import vdcgraph
from vdcgraph.errors import ConfigError
from vdcgraph.sweeps import apply_overrides, load_sweep_text, read_results
from vdcgraph.sweeps.engine import local_client

distributed = pytest.importorskip("distributed")

MAP = """\
schema_version: 1
name: small_map
robot: system1_robust
grid:
  link.EI: {logspace: [100, 10000, 4]}
  plant.zeta: [0.001, 0.002, 0.005]
"""

# slower points (the marching law's larger state) so that a kill lands while points are being computed;
# 12 points are one a task (engine._batch_size) as 24 were: at the kill (3 done) 9 are queued or running
SLOW = """\
schema_version: 1
name: slow
robot: paper_system1
grid:
  link.EI: {logspace: [200, 2000, 12]}
"""


@pytest.fixture(scope="module")
def client():
    c, cluster = local_client(2)
    yield c
    c.close()
    cluster.close()


def _same(a, b):
    """Two tables equal but for the wall times (and floats to round-off: BLAS differs across processes)."""
    assert a.column_names == b.column_names
    ra, rb = a.to_pylist(), b.to_pylist()
    assert len(ra) == len(rb)
    for x, y in zip(ra, rb):
        for k in x:
            if k == "wall_time":
                continue
            if isinstance(x[k], float) and isinstance(y[k], float):
                assert math.isclose(x[k], y[k], rel_tol=1e-9, abs_tol=1e-12), (k, x[k], y[k])
            else:
                assert x[k] == y[k], (k, x[k], y[k])


@pytest.mark.slow
def test_workers_run_this_vdcgraph(client):
    # the workers are separate processes: they must import the code under test, with one BLAS thread
    files = client.run(lambda: (vdcgraph.__file__, os.environ.get("OPENBLAS_NUM_THREADS")))
    assert len(files) == 2
    assert all(f == (vdcgraph.__file__, "1") for f in files.values())


@pytest.mark.slow
def test_two_workers_give_the_serial_certificates(client):
    sw = load_sweep_text(MAP, "map.yaml")
    table = vdcgraph.sweep(sw, client=client)
    rows = table.to_pylist()
    assert [r["point"] for r in rows] == list(range(12))
    base = vdcgraph.load_robot("system1_robust")
    for r, p in zip(rows, sw.points()):
        assert r["link.EI"] == p.params["link.EI"] and r["plant.zeta"] == p.params["plant.zeta"]
        rep = vdcgraph.stability(apply_overrides(base, p.params))
        assert r["error"] is None and r["verdict"] == rep.verdict
        assert math.isclose(r["spectral_radius"], rep.spectral_radius, rel_tol=1e-12)
        assert math.isclose(r["growth_rate"], math.log(rep.spectral_radius) / rep.dt, rel_tol=1e-9, abs_tol=1e-12)
        assert r["least_stable_where"] == rep.least_stable[0].where
        assert math.isclose(r["mode1_zeta"], rep.flexible_modes[0]["closed_loop_zeta"], rel_tol=1e-9)
    # the map crosses the boundary: the assertions above compare both verdicts
    assert {r["verdict"] for r in rows} == {"stable", "unstable"}
    # and the same table whatever the number of workers (here: none)
    _same(table, vdcgraph.sweep(sw, workers=0))


@pytest.mark.slow
def test_a_killed_worker_loses_no_point_and_duplicates_none():
    sw = load_sweep_text(SLOW, "slow.yaml")
    c, cluster = local_client(2)
    try:
        reference = vdcgraph.sweep(sw, client=c)  # uninterrupted, on the same single-threaded workers
        pids = c.run(os.getpid)
        victim = sorted(pids.values())[0]
        seen = []

        def progress(done, failed, total):
            seen.append(done)
            if done == 3:  # mid-sweep: the other points are queued or running on both workers
                os.kill(victim, signal.SIGKILL)

        table = vdcgraph.sweep(sw, client=c, progress=progress)
        c.wait_for_workers(1, timeout=60)
        assert victim not in c.run(os.getpid).values()

        def lost(dask_scheduler):  # tasks the dead worker was computing, sent back to be run again
            return [str(key) for key, start, _, _, stimulus, *_ in dask_scheduler.transition_log
                    if start == "processing" and str(stimulus).startswith("handle-worker-cleanup")]

        retried = c.run_on_scheduler(lost)
        assert retried and all(k.startswith("vdcgraph-points-") for k in retried)
    finally:
        c.close()
        cluster.close()
    assert seen == list(range(1, 13))  # every point reported once
    assert table.column("point").to_pylist() == list(range(12))
    assert table.column("error").null_count == 12
    _same(table, reference)


@pytest.mark.slow
def test_interrupted_sweep_resumes_to_the_uninterrupted_table(client, tmp_path):
    sw = load_sweep_text(MAP, "map.yaml")
    full = vdcgraph.sweep(sw, client=client, out=tmp_path / "full")

    def interrupt(done, failed, total):
        if done == 5:
            raise KeyboardInterrupt

    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        vdcgraph.sweep(sw, client=client, out=out, progress=interrupt)
    kept = read_results(out)
    assert kept.num_rows == 5 and not (out / "results.parquet").exists()  # what was received is on disk
    computed = []
    resumed = vdcgraph.sweep(sw, client=client, out=out, resume=True,
                             progress=lambda d, f, t: computed.append(d))
    assert computed == list(range(6, 13))  # only the 7 missing points were computed
    _same(resumed, full)
    import pyarrow.parquet as pq

    _same(pq.read_table(out / "results.parquet"), full)
    # a resume into a folder of another sweep is refused, located on the folder
    other = load_sweep_text(MAP.replace("0.005", "0.006"), "map.yaml")
    with pytest.raises(ConfigError, match="holds the points of another sweep"):
        vdcgraph.sweep(other, workers=0, out=out, resume=True)


def test_a_failing_point_is_a_row_with_its_error():
    sw = load_sweep_text("""\
schema_version: 1
name: bad_draws
robot: system1_robust
samples:
  count: 6
  seed: 3
  parameters:
    plant.zeta: {normal: [0.001, 0.01]}
""", "bad.yaml")
    rows = vdcgraph.sweep(sw, workers=0).to_pylist()
    bad = [r for r in rows if r["plant.zeta"] < 0]
    good = [r for r in rows if r["plant.zeta"] >= 0]
    assert bad and good  # this seed draws both
    assert all(r["error"].startswith("plant.zeta must be >= 0 (got -") and r["verdict"] is None for r in bad)
    assert all(r["error"] is None and r["verdict"] in ("stable", "unstable", "marginal") for r in good)


def test_simulate_and_audit_columns_are_the_runs_numbers():
    sw = load_sweep_text({"schema_version": 1, "name": "runs", "robot": "system1_robust",
                          "grid": {"link.EI": [300.0]},
                          "compute": {"simulate": {"duration": 0.3}, "audit": {"duration": 0.3}}}, "runs")
    table = vdcgraph.sweep(sw, workers=0)
    assert "verdict" not in table.column_names  # only what was asked for
    base = vdcgraph.load_robot("system1_robust")
    for r, p in zip(table.to_pylist(), sw.points()):
        model = apply_overrides(base, p.params)
        s = vdcgraph.simulate(model, 0.3).summary
        for key in ("max_tip_error", "final_tip_error", "max_tip_angle", "peak_f_B", "peak_m_B"):
            assert r[key] == pytest.approx(s[key], rel=1e-12), key
        assert r["diverged"] is False and r["command_noise_rms_f_B"] is None  # ideal sensors
        from vdcgraph.analysis.audit import audit

        assert r["audit_verdict"] == audit(model, 0.3, mesh_study=False).verdict
        assert r["audit_worst_check"] and r["error"] is None


@pytest.mark.slow
def test_cli_runs_on_an_existing_cluster_by_its_address(client, tmp_path, capsys):
    import pyarrow.parquet as pq

    from vdcgraph.cli import main

    (tmp_path / "map.yaml").write_text(MAP)
    out = tmp_path / "o"
    assert main(["sweep", str(tmp_path / "map.yaml"), "--scheduler", client.scheduler.address, "--out", str(out),
                 "--no-report"]) == 0
    assert "small_map: 12 points, 0 failed" in capsys.readouterr().out
    assert len(client.scheduler_info()["workers"]) == 2  # the cluster is still there: it was not ours to close
    _same(pq.read_table(out / "results.parquet"), vdcgraph.sweep(load_sweep_text(MAP, "map.yaml"), client=client))
