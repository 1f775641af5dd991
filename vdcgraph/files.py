"""Writing results safely: an output folder checked before a run, files replaced atomically.

A run may take minutes; an unusable ``--out`` (an existing file, a path under a file, a read-only or
missing folder, a name too long) must be refused before it starts, not found after it, when the results
would be lost. Every result file is written to a uniquely named temporary file beside it and renamed over
the old one, so that a reader never sees half a file and two runs writing to one folder never collide on
a temporary name (the later rename wins, each file whole).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from vdcgraph.errors import ConfigError

__all__ = ["atomic_open", "prepare_out_dir", "write_atomic"]


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


def prepare_out_dir(path: str | os.PathLike[str], flag: str = "--out") -> Path:
    """Create the output folder if needed and check that files can be written in it.

    Parameters
    ----------
    path : str or path-like
        The folder.
    flag : str
        How the user named it, for messages (``--out``, or ``the default output folder``).

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        One line naming ``flag`` and the path: it holds a NUL byte, is an existing file or device, lies
        under a file, cannot be created, or is not writable.
    """
    text = os.fspath(path)
    shown = text if len(text) <= 80 else text[:80] + f"... ({len(text)} characters)"
    if "\0" in text:
        raise ConfigError(f"{flag} {shown!r}: a folder name cannot hold a NUL byte")
    out = Path(text)
    try:
        if out.exists() and not out.is_dir():
            raise ConfigError(f"{flag} {shown}: exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{flag} {shown}: cannot be created ({_why(exc)})") from None
    try:
        fd, probe = tempfile.mkstemp(dir=out, prefix=".vdcgraph-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"{flag} {shown}: files cannot be written in it ({_why(exc)})") from None
    return out


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: object) -> Iterator[IO]:
    """Open a uniquely named temporary file beside ``path``; on success rename it to ``path``.

    On any exception (including KeyboardInterrupt) the temporary file is removed and ``path`` is left as
    it was.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:  # type: ignore[call-overload]
            yield fh
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` atomically (see :func:`atomic_open`)."""
    if isinstance(data, bytes):
        with atomic_open(path, "wb") as fh:
            fh.write(data)
    else:
        with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
            fh.write(data)


def _umask() -> int:
    # mkstemp creates files 0600; results should get the usual permissions of a new file.
    mask = os.umask(0)
    os.umask(mask)
    return mask
