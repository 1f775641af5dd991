"""Shared fixtures: paths of the bundled robots and a way to make variants of them in tmp_path."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "robots"
DATA = Path(__file__).resolve().parent / "data"


def pytest_configure(config: pytest.Config) -> None:
    """The compiled-model cache of every command run by the tests (in this process and in subprocesses) is a
    fresh folder of this session's, never the user's (vdcgraph/simulation/cache.py)."""
    import os
    import tempfile

    os.environ["VDCGRAPH_CACHE_DIR"] = config._vdcgraph_cache = tempfile.mkdtemp(prefix="vdcgraph-test-cache-")
    # The tests of Ctrl-C (in this process, and in the subprocesses they signal) need SIGINT delivered. A
    # background job of a non-interactive shell inherits it ignored, its children too, and then a test
    # waits for an interruption that never comes: the session takes Python's own handler back.
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_unconfigure(config: pytest.Config) -> None:
    import shutil

    shutil.rmtree(getattr(config, "_vdcgraph_cache", ""), ignore_errors=True)


@pytest.fixture
def robot_variant(tmp_path: Path):
    """Write a copy of a bundled robot with text replacements applied; returns the loaded model."""
    import vdcgraph

    def make(name: str, replacements: dict[str, str] | None = None, extra: str = ""):
        text = (ROBOTS / name).read_text()
        for old, new in (replacements or {}).items():
            assert old in text, f"{old!r} not in {name}"
            text = text.replace(old, new)
        path = tmp_path / name
        path.write_text(text + extra)
        return vdcgraph.load_robot(path)

    return make
