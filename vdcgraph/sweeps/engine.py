"""Running a sweep: on a Dask cluster (local by default), writing rows as they arrive, resumable.

A Dask task computes a small batch of points (up to 16, fewer for a short sweep: see
:func:`_batch_size`): a light point costs about as much as the scheduler's and the driver's handling of a
task. A worker that dies loses its batch, which Dask runs again elsewhere
(``distributed.scheduler.allowed-failures`` times, then its points are rows with the error). Rows are
kept by point number, so a point finishing twice is stored once.

On disk (``out``)::

    sweep.json          what was swept (name, fingerprint, number of points, parameters, robots)
    points/part-*.parquet   the rows, written in batches as they arrive (a Parquet dataset)
    results.parquet     the whole table sorted by point, once every point is done

``resume=True`` reads ``points/`` and computes only the points not there. An interrupt (Ctrl-C) writes the
rows received so far before it propagates.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdcgraph.errors import ConfigError
from vdcgraph.files import atomic_open, write_atomic
from vdcgraph.sweeps.point import Job, output_columns, run_point, run_points
from vdcgraph.sweeps.spec import Point, SweepSpec, load_sweep, load_sweep_text

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = ["Progress", "local_client", "read_results", "sweep"]

Progress = Callable[[int, int, int], None]
"""``progress(done, failed, total)``: points in the table so far (from disk too), how many have an error."""

# A batch of rows is written when it is this many rows or this old: at most this much is recomputed after
# the driver itself is killed (an interrupt writes everything received).
_FLUSH_ROWS = 256
_FLUSH_SECONDS = 2.0


def sweep(spec: str | os.PathLike[str] | Mapping[str, Any] | SweepSpec, client: Any = None, *,
          workers: int | None = None, scheduler: str | None = None, out: str | os.PathLike[str] | None = None,
          resume: bool = False, progress: Progress | None = None) -> pa.Table:
    """Run a sweep and return its table, one row per point, sorted by point.

    Parameters
    ----------
    spec : path, mapping or SweepSpec
        A sweep file (or the name of a bundled one), its content as plain data, or a loaded spec.
    client : distributed.Client, optional
        Run on this client's cluster. Without one, a ``LocalCluster`` is started (and closed) with
        ``workers`` single-threaded worker processes, or the cluster at ``scheduler`` is used.
    workers : int, optional
        Worker processes of the local cluster (default: one per core). ``0`` computes in this process,
        without Dask (for debugging, and a baseline).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``).
    out : path, optional
        Directory for ``sweep.json``, ``points/`` and ``results.parquet`` (nothing is written without).
    resume : bool
        Keep the points already in ``out`` and compute only the others.
    progress : callable, optional
        ``progress(done, failed, total)`` after every point.

    Returns
    -------
    pyarrow.Table
        Columns: ``point``, ``robot``, ``sample`` and ``seed`` (Monte Carlo), one per varied parameter (its
        dotted path), the outputs of what was computed (``verdict``, ``spectral_radius``,
        ``growth_rate`` [1/s] = ln(rho)/dT, ... ), ``wall_time`` [s] and ``error`` (null for a point that
        went through). ``table.to_pandas()`` gives a DataFrame where pandas is installed.

    Raises
    ------
    ConfigError
        For a wrong sweep file (located), or an ``out`` holding another sweep's points on ``resume``.

    Examples
    --------
    >>> import vdcgraph
    >>> table = vdcgraph.sweep({"schema_version": 1, "name": "doc", "robot": "system1_robust",
    ...                         "grid": {"link.EI": {"values": [100, 500]}}}, workers=0)
    >>> table.column("verdict").to_pylist()            # EI [N m^2]: too soft, Table 1's
    ['unstable', 'stable']
    """
    if isinstance(spec, SweepSpec):
        sw = spec
    elif isinstance(spec, Mapping):
        sw = load_sweep_text(spec, "<sweep>")
    else:
        sw = load_sweep(spec)
    points = sw.points()
    store = _Store(Path(out), sw, resume) if out is not None else None
    rows: dict[int, dict[str, Any]] = dict(store.rows) if store else {}
    todo = [p for p in points if p.index not in rows]
    robots = {r.label: r for r in sw.robots}
    jobs = [Job(p.index, robots[p.robot].text, robots[p.robot].path, sw.overrides(p), sw.compute) for p in todo]
    by_index = {p.index: p for p in points}
    failed = sum(1 for r in rows.values() if r.get("error"))
    try:
        for result in _execute(jobs, client, workers, scheduler):
            idx = result["point"]
            if idx in rows:  # a point Dask ran twice (its first worker died after finishing): keep one
                continue
            row = {**_point_columns(sw, by_index[idx]), **result}
            rows[idx] = row
            failed += bool(row.get("error"))
            if store:
                store.add(row)
            if progress is not None:
                progress(len(rows), failed, len(points))
    finally:
        if store:
            store.flush()
    table = to_table(sw, [rows[i] for i in sorted(rows)])
    if store and len(rows) == len(points):
        store.finish(table)
    return table


def _point_columns(sw: SweepSpec, p: Point) -> dict[str, Any]:
    out: dict[str, Any] = {"point": p.index, "robot": p.robot}
    if sw.count:
        out["sample"] = p.sample
        out["seed"] = p.seed
    out.update(p.params)
    return out


_RUN_COLUMNS: dict[str, list[str]] = {}


def _run_columns(sw: SweepSpec) -> list[str]:
    """A run's per-actuator columns (``peak_f_B``, ``command_noise_rms_f_B``, ...) over the sweep's robots.

    Known before any point runs, so that every part of the dataset has the same columns.
    """
    if "simulate" not in sw.compute:
        return []
    if sw.fingerprint not in _RUN_COLUMNS:
        from vdcgraph.graph.load import load_robot
        from vdcgraph.graph.signals import input_names

        names: list[str] = []
        for r in sw.robots:
            names += [n for n in input_names(load_robot(r.path)) if n not in names]
        _RUN_COLUMNS[sw.fingerprint] = [f"peak_{n}" for n in names] + [f"command_noise_rms_{n}" for n in names]
    return _RUN_COLUMNS[sw.fingerprint]


def columns(sw: SweepSpec, rows: list[dict[str, Any]]) -> list[str]:
    """Table column order: point, robot, (sample, seed), parameters, outputs, wall_time, error.

    Outputs a point has beyond those known in advance (none, unless a parameter changes a robot's
    actuators) come last before ``wall_time``, sorted.
    """
    head = ["point", "robot"] + (["sample", "seed"] if sw.count else []) + list(sw.parameters)
    fixed = output_columns(sw.compute) + _run_columns(sw)
    extra = sorted({k for r in rows for k in r} - set(head) - set(fixed) - {"wall_time", "error"})
    return head + fixed + extra + ["wall_time", "error"]


_TEXT = {"robot", "verdict", "least_stable_where", "audit_verdict", "audit_worst_check", "error"}
_INTS = {"point", "sample", "seed"}


def _param_kind(sw: SweepSpec, path: str) -> str:
    """``"int"``, ``"float"`` or ``"str"``: the type of a parameter's column, from the sweep file alone."""
    if any(d.path == path for d in sw.distributions):
        return "float"
    values = next(a.values for a in sw.grid if a.path == path)
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return "int"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return "float"
    return "str"  # words, or words and numbers ("all", 3): as text


def to_table(sw: SweepSpec, rows: list[dict[str, Any]]) -> pa.Table:
    """The rows as a ``pyarrow.Table`` in :func:`columns` order (missing values are null).

    Column types depend on the sweep file only (never on which rows a batch holds), so that every part of
    the dataset has the same schema.
    """
    import pyarrow as pa

    kinds = {p: _param_kind(sw, p) for p in sw.parameters}
    data = {}
    for c in columns(sw, rows):
        values = [r.get(c) for r in rows]
        kind = kinds.get(c) or ("str" if c in _TEXT else "int" if c in _INTS else "bool" if c == "diverged"
                                else "float")
        if kind == "str":
            data[c] = pa.array([None if v is None else str(v) for v in values], pa.string())
        elif kind == "int":
            data[c] = pa.array(values, pa.int64())
        elif kind == "bool":
            data[c] = pa.array(values, pa.bool_())
        else:
            data[c] = pa.array([None if v is None else float(v) for v in values], pa.float64())
    return pa.table(data)


def read_results(out: str | os.PathLike[str]) -> pa.Table:
    """The rows stored in a sweep's ``out`` directory so far (sorted by point), as a ``pyarrow.Table``."""
    out = Path(out)
    meta = json.loads((out / "sweep.json").read_text())
    rows = _read_parts(out / "points")
    import pyarrow as pa

    table = pa.Table.from_pylist([rows[i] for i in sorted(rows)])
    order = [c for c in meta.get("columns", []) if c in table.column_names]
    return table.select(order + [c for c in table.column_names if c not in order])


# -------------------------------------------------------------------------------------- execution


def _batch_size(n: int, workers: int) -> int:
    """Points per Dask task: a few tasks per worker at the least, at most 16 points.

    The scheduler and the driver spend a few milliseconds of CPU on every task, as much as a light point
    costs; batching divides that, while a batch stays short enough (16 points) for the progress bar, for
    balancing the last tasks, and for what a killed worker makes Dask recompute.
    """
    return max(1, min(16, n // (8 * max(workers, 1))))


_QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,             # a thread sampling stacks every 10 ms; never read
    "distributed.admin.tick.interval": "1s",                 # the event loop's liveness check (20 ms)
    "distributed.worker.memory.monitor-interval": "1s",      # the memory check (100 ms); points use little
    "distributed.admin.system-monitor.interval": "2s",       # CPU/network statistics (500 ms) for the dashboard
}


def _cores() -> int:
    """The cores this process may run on (its CPU affinity, which a container or taskset may restrict)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def local_client(workers: int | None = None) -> tuple[Any, Any]:
    """A ``(Client, LocalCluster)`` as :func:`sweep` starts one: ``workers`` single-threaded processes.

    One process per core (the default): the eigen-solvers hold the GIL between BLAS calls, and Dask's
    nanny sets OMP/MKL/OPENBLAS_NUM_THREADS=1 in the workers it spawns. The workers' own periodic work is
    made rarer (:data:`_QUIET_WORKERS`): it competes with the points for the GIL and the core (about 5 %
    of a point's CPU measured on 13 ms points). Close both when done (client first).
    """
    import signal
    import threading

    import dask
    from distributed import Client, LocalCluster

    # Ctrl-C reaches every process of the terminal's group: the driver handles it (writes the rows, closes
    # the cluster); workers spawned while SIGINT is ignored keep ignoring it (an exec keeps an ignored
    # signal ignored, and Python then installs no handler), instead of each printing a traceback.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with dask.config.set(_QUIET_WORKERS):
            cluster = LocalCluster(n_workers=workers or _cores(), threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=logging.ERROR)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
    return Client(cluster), cluster


def _execute(jobs: list[Job], client: Any, workers: int | None, scheduler: str | None) -> Iterator[dict[str, Any]]:
    if not jobs:
        return
    if client is None and scheduler is None and workers == 0:
        for job in jobs:
            yield run_point(job)
        return
    from concurrent.futures import CancelledError  # what a cancelled Dask future raises, in every version

    from distributed import Client, as_completed

    own: list[Any] = []
    try:
        if client is None:
            if scheduler is not None:
                client = Client(scheduler)
            else:
                client, cluster = local_client(workers)
                own.append(cluster)
            own.insert(0, client)
        n_workers = max(1, len(client.nthreads()))
        size = _batch_size(len(jobs), n_workers)
        batches = [jobs[i:i + size] for i in range(0, len(jobs), size)]
        token = uuid.uuid4().hex[:8]  # keys unique per run, so a second run on one client recomputes
        futures = {client.submit(run_points, b, key=f"vdcgraph-points-{b[0].index}-{token}", pure=False): b
                   for b in batches}
        pending = set(futures)
        try:
            for fut in as_completed(futures):
                pending.discard(fut)
                batch = futures[fut]
                try:
                    rows = fut.result()
                except CancelledError:
                    continue
                except Exception as exc:  # KilledWorker: the batch took its worker down every time
                    rows = [{"point": job.index, "error": f"{type(exc).__name__}: {exc}", "wall_time": None}
                            for job in batch]
                fut.release()
                yield from rows
        finally:
            if pending:
                client.cancel(list(pending))
    finally:
        for obj in own:
            with contextlib.suppress(Exception):  # closing after an interrupt may find workers already gone
                obj.close()


# -------------------------------------------------------------------------------------- storage


def _read_parts(folder: Path) -> dict[int, dict[str, Any]]:
    import pyarrow.parquet as pq

    rows: dict[int, dict[str, Any]] = {}
    for part in sorted(folder.glob("part-*.parquet")):
        for r in pq.read_table(part).to_pylist():
            rows.setdefault(int(r["point"]), r)
    return rows


class _Store:
    """``sweep.json`` and ``points/part-NNNNNN.parquet``, each written under a temporary name then renamed."""

    def __init__(self, out: Path, sw: SweepSpec, resume: bool) -> None:
        self.out, self.sw = out, sw
        self.parts = out / "points"
        meta_path = out / "sweep.json"
        self.rows: dict[int, dict[str, Any]] = {}
        if resume and meta_path.is_file():
            old = json.loads(meta_path.read_text())
            if old.get("fingerprint") != sw.fingerprint:
                raise ConfigError(f"{out}: holds the points of another sweep ('{old.get('name')}', or the sweep "
                                  "file, a robot file or what is computed has changed since); use another --out, "
                                  "or run without --resume to start over")
            self.rows = _read_parts(self.parts)
        elif resume and any(self.parts.glob("part-*.parquet")):
            raise ConfigError(f"{out}: holds points but no sweep.json, so they cannot be matched to this sweep; "
                              "use another --out, or run without --resume to start over")
        elif not resume:
            for stale in [*self.parts.glob("part-*.parquet"), out / "results.parquet"]:
                stale.unlink(missing_ok=True)  # a fresh run: the old rows would be mixed with the new
        self.parts.mkdir(parents=True, exist_ok=True)
        numbers = [int(p.stem.split("-")[1]) for p in self.parts.glob("part-*.parquet")]
        self.next = max(numbers, default=-1) + 1
        self.buffer: list[dict[str, Any]] = []
        self.last = time.monotonic()
        meta = {"name": sw.name, "description": sw.description, "file": sw.file, "fingerprint": sw.fingerprint,
                "points": sw.n_points, "parameters": list(sw.parameters),
                "robots": {r.label: r.path for r in sw.robots}, "compute": sw.compute,
                "samples": {"count": sw.count, "seed": sw.seed} if sw.count else None,
                "columns": columns(sw, [])}
        _atomic_write(meta_path, (json.dumps(meta, indent=2) + "\n").encode())

    def add(self, row: dict[str, Any]) -> None:
        self.buffer.append(row)
        if len(self.buffer) >= _FLUSH_ROWS or time.monotonic() - self.last > _FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        self.last = time.monotonic()
        if not self.buffer:
            return
        import pyarrow.parquet as pq

        table = to_table(self.sw, self.buffer)
        with atomic_open(self.parts / f"part-{self.next:06d}.parquet", "wb") as fh:
            pq.write_table(table, fh)
        self.next += 1
        self.buffer = []

    def finish(self, table: Any) -> None:
        import pyarrow.parquet as pq

        with atomic_open(self.out / "results.parquet", "wb") as fh:
            pq.write_table(table, fh)


def _atomic_write(path: Path, data: bytes) -> None:
    # a unique temporary name (vdcgraph.files): two sweeps on one folder do not collide on it
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, data)
