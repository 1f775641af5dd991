"""Cooperative stop on SIGINT and SIGTERM: a long loop finishes its step, the results are kept.

The command line runs each command inside :func:`handle_signals`. A loop that can stop cleanly (the
simulation) runs inside :func:`polling` and checks :func:`requested` once per step: the first signal then
only sets the flag, the loop ends at the next step, and the caller saves what was computed. Outside such
a loop, or at a second signal, the handler raises :class:`Interrupted` (a KeyboardInterrupt), so that
``finally`` blocks run (a served viewer is stopped) where SIGTERM's default action would kill the process
and orphan its children. The exit status is 128 + the signal number (130 for SIGINT, 143 for SIGTERM).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

__all__ = ["Interrupted", "handle_signals", "polling", "requested"]


class Interrupted(KeyboardInterrupt):
    """Raised by the handler of :func:`handle_signals`; ``signum`` is the signal, ``exit_code`` 128 + it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.exit_code = 128 + signum


class _State:
    signum: int | None = None
    polling: int = 0


_STATE = _State()


def requested() -> int | None:
    """The signal received since :func:`handle_signals` started (None: none)."""
    return _STATE.signum


def _handler(signum: int, frame: FrameType | None) -> None:
    first = _STATE.signum is None
    _STATE.signum = signum
    if _STATE.polling and first:
        return  # the loop stops at its next step
    raise Interrupted(signum)


@contextlib.contextmanager
def handle_signals() -> Iterator[None]:
    """Handle SIGINT and SIGTERM as described in the module (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    _STATE.signum, _STATE.polling = None, 0
    for s in old:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _STATE.signum, _STATE.polling = None, 0


@contextlib.contextmanager
def polling() -> Iterator[None]:
    """Inside, the first signal only sets :func:`requested`; the caller checks it every step."""
    _STATE.polling += 1
    try:
        yield
    finally:
        _STATE.polling -= 1
