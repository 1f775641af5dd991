"""The compiled-model cache: a robot file's model, plant and controller, kept on disk by content hash.

Compiling a robot is quick (system1_robust: ~10 ms), but what it imports is not: networkx (the graph checks)
and scipy.linalg (the plant's eigenproblem and exponentials, the filters' exponentials) are most of the start-up
of a ``vdcgraph simulate`` (~0.25 s of a ~0.4 s start). A cache hit unpickles what was compiled before, with
neither imported, and skips the plant's eigenproblem, which is the expensive part for long chains.

The key is the SHA-256 of everything the compiled objects depend on: the robot file's bytes and its path as
given and resolved, the command line's overrides, the versions of Python and numpy, the ``__init__`` files of
scipy, networkx and PyYAML (their stat: an upgrade rewrites them), the CPU model and ``OPENBLAS_CORETYPE`` (the
BLAS kernels' round-off), and vdcgraph's own source (the path, size and modification time of every module, so
an edited checkout never reuses a stale entry). An entry also lists every
file the compilation read (the robot file and the CSV signals it names, by
:func:`vdcgraph.description.loader.recording_reads`) with the SHA-256 of its bytes; a changed one is a miss.

Where: ``$VDCGRAPH_CACHE_DIR``, else ``$XDG_CACHE_HOME/vdcgraph``, else ``~/.cache/vdcgraph``; set
``VDCGRAPH_CACHE=0`` (or ``off``, ``no``, ``false``) to use none. Entries are pickles (the cache directory is
the user's own, as trusted as their robot files), written to a temporary file and renamed (a reader never sees
half an entry), at most :data:`MAX_ENTRIES` of them (the oldest go first). Nothing about the cache ever fails a
run: an unreadable, truncated, corrupted or foreign entry is ignored and rebuilt, an unwritable directory means
no caching.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["ENV_DIR", "ENV_SWITCH", "MAX_ENTRIES", "cache_dir", "entry_key", "load", "save"]

ENV_DIR = "VDCGRAPH_CACHE_DIR"
"""Environment variable naming the cache directory."""
ENV_SWITCH = "VDCGRAPH_CACHE"
"""Environment variable that turns the cache off when set to ``0``, ``off``, ``no`` or ``false``."""
MAX_ENTRIES = 64
"""Entries kept (system1_robust's is ~140 KB, chain10's a few MB); the least recently written go first."""
_FORMAT = 1
_PKG = Path(__file__).resolve().parents[1]  # vdcgraph/


def cache_dir() -> Path | None:
    """The cache directory the environment names (not created here), or None when caching is off."""
    if os.environ.get(ENV_SWITCH, "").strip().lower() in ("0", "off", "no", "false"):
        return None
    if os.environ.get(ENV_DIR):
        return Path(os.environ[ENV_DIR]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "vdcgraph"


@functools.cache
def _environment() -> bytes:
    """What a compiled model depends on besides its files: versions, libraries, vdcgraph's own source."""
    import importlib.util

    import numpy as np

    parts = [f"format {_FORMAT}", sys.version, f"numpy {np.__version__}", _processor(),
             f"OPENBLAS_CORETYPE {os.environ.get('OPENBLAS_CORETYPE', '')}"]
    for name in ("scipy", "networkx", "yaml"):
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        st = os.stat(origin) if origin else None
        parts.append(f"{name} {origin} {st.st_size if st else ''} {st.st_mtime_ns if st else ''}")
    for path in sorted(_PKG.rglob("*.py")):
        st = path.stat()
        parts.append(f"{path.relative_to(_PKG)} {st.st_size} {st.st_mtime_ns}")
    return "\n".join(parts).encode()


def _processor() -> str:
    """The machine and CPU model: OpenBLAS picks its kernels by CPU, and their round-off is in the plant (a
    cache folder shared by machines of different CPUs keeps an entry for each)."""
    model = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            model = next((line.strip() for line in fh if line.startswith("model name")), "")
    except OSError:
        pass
    return f"{os.uname().machine if hasattr(os, 'uname') else sys.platform} {model}"


def entry_key(path: str | os.PathLike[str], overrides: Mapping[str, Any] | None = None) -> str | None:
    """The key of a robot file's entry under ``overrides`` (section -> changes), or None for a name that is
    not a readable regular file (a bundled robot's name is resolved first; a bad one is the loader's to
    report)."""
    from vdcgraph.description.loader import read_bytes_limited, resolve_robot_path

    try:  # as the loader reads it: a FIFO or a device is refused at once, not read (it would block)
        p = resolve_robot_path(path)
        data = read_bytes_limited(p, str(path))
        resolved = str(p.resolve())
    except Exception:  # the loader says what is wrong with it
        return None
    h = hashlib.sha256()
    for part in (_environment(), os.fsencode(os.fspath(path)), os.fsencode(resolved),
                 repr(sorted((k, sorted(v.items())) for k, v in (overrides or {}).items())).encode(), data):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()


def _file_digest(path: str) -> str | None:
    from vdcgraph.description.loader import read_bytes_limited
    from vdcgraph.description.sections import MAX_CSV_BYTES

    try:  # a file replaced by a FIFO since is refused, not read
        return hashlib.sha256(read_bytes_limited(Path(path), path, MAX_CSV_BYTES)).hexdigest()
    except Exception:
        return None


def load(path: str | os.PathLike[str], overrides: Mapping[str, Any] | None = None) -> tuple[Any, Any, Any] | None:
    """``(model, plant, controller)`` compiled before from this robot file with these overrides, or None.

    None too for an entry that cannot be read or unpickled, is another key's or another format's, or lists a
    file whose bytes have changed since (the caller compiles again and :func:`save` replaces it).
    """
    d = cache_dir()
    key = entry_key(path, overrides) if d is not None else None
    if key is None:
        return None
    try:
        entry = pickle.loads((d / f"{key}.pkl").read_bytes())  # type: ignore[operator]
        if not (isinstance(entry, dict) and entry.get("format") == _FORMAT and entry.get("key") == key):
            return None
        if any(_file_digest(f) != digest for f, digest in entry["reads"].items()):
            return None
        return entry["model"], entry["plant"], entry["controller"]
    except Exception:  # a bad entry of any kind is a miss, never a failed run
        return None


def save(path: str | os.PathLike[str], overrides: Mapping[str, Any] | None, model: Any, plant: Any,
         controller: Any, reads: Mapping[str, str]) -> Path | None:
    """Keep ``(model, plant, controller)`` for :func:`load`; returns the entry's file, or None when not kept.

    Parameters
    ----------
    reads : mapping of str to str
        Every file the compilation read (resolved path -> SHA-256 of its bytes), from
        :func:`vdcgraph.description.loader.recording_reads`.
    """
    d = cache_dir()
    key = entry_key(path, overrides) if d is not None else None
    if key is None:
        return None
    try:
        blob = pickle.dumps({"format": _FORMAT, "key": key, "reads": dict(reads), "model": model, "plant": plant,
                             "controller": controller}, protocol=pickle.HIGHEST_PROTOCOL)
        d.mkdir(parents=True, exist_ok=True, mode=0o700)  # type: ignore[union-attr]
        from vdcgraph.files import write_atomic

        target = d / f"{key}.pkl"  # type: ignore[operator]
        write_atomic(target, blob)
        _prune(d)  # type: ignore[arg-type]
        return target
    except Exception:  # an unpicklable model, a full or read-only disk: no caching, same run
        return None


def _prune(d: Path) -> None:
    entries = sorted(d.glob("*.pkl"), key=lambda p: p.stat().st_mtime_ns)
    for old in entries[: max(0, len(entries) - MAX_ENTRIES)]:
        old.unlink(missing_ok=True)
