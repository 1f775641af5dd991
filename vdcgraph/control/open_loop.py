"""Open-loop "controller": applies given actuator signals (base force and moment, joint torques, body
forces and moments), no feedback.

It is how the plant is validated against other simulators: the signals are sampled at the control
instants t_k and held (zero-order hold), exactly as a digital controller would apply them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["OpenLoop", "build_open_loop", "sample_signal"]

LOG_NAMES = ("f_B", "m_B")  # the log of a free base; see OpenLoop.log_names


def sample_signal(sig: Any, t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Values of a signal spec at the times ``t`` [s].

    ``constant`` (value), ``sine`` (amplitude, frequency [Hz], phase [rad], offset; 0 after ``stop`` [s]
    if given), ``ramp`` (a septic blend from 0 to value over [start, start + duration]) or ``csv`` (file,
    column, time_column: the latest sample at or before each t, held; the first before it starts).
    ``None`` is zero.
    """
    t = np.asarray(t, dtype=float)
    if sig is None:
        return np.zeros_like(t)
    kind = sig.type
    if kind == "constant":
        return np.full_like(t, float(sig.value))
    if kind == "sine":
        out = sig.offset + sig.amplitude * np.sin(2.0 * np.pi * sig.frequency * t + sig.phase)
        stop = getattr(sig, "stop", None)
        return out if stop is None else np.where(t <= stop, out, 0.0)
    if kind == "ramp":
        from vdcgraph.control.trajectory import septic_jet

        return float(sig.value) * septic_jet(t, float(sig.start), float(sig.duration), 0)[0]
    if kind == "csv":
        times, values = _read_csv_columns(str(sig.file), sig.time_column, sig.column)
        idx = np.searchsorted(times, t + 1e-12 * max(1.0, float(np.abs(times).max())), side="right") - 1
        return values[np.clip(idx, 0, values.size - 1)]
    raise ValueError(f"unknown signal type {kind!r}")


def _read_csv_columns(path: str, time_col: str, col: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    # Checked when the robot was loaded; read again the same way, so that a file changed since is a
    # one-line error too.
    from pathlib import Path

    from vdcgraph.description.sections import read_csv_signal
    from vdcgraph.errors import ConfigError

    try:
        return read_csv_signal(Path(path), path, time_col, col, quote=False)
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class OpenLoop:
    """Replays precomputed samples of the actuator signals, one per plant input; stateless.

    Attributes
    ----------
    signals : tuple
        One signal spec per actuator input, in the plant's input order (``None``: zero).
    input_names : tuple of str
        The plant's inputs, e.g. ``("f_B", "m_B")`` for a free base, ``("m_B",)`` on a pivot.
    """

    signals: tuple[Any, ...]
    input_names: tuple[str, ...]
    n_state: int = 0

    @property
    def n_ref(self) -> int:
        return len(self.signals)

    def reference(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rows of the inputs' values at the sample times ``t`` [N, N m]."""
        return np.stack([sample_signal(sig, t) for sig in self.signals], axis=1).reshape(len(t), -1)

    @property
    def log_names(self) -> tuple[str, ...]:
        return self.input_names

    def initial_state(self, meas: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros(0)

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        u[:] = ref
        if log is not None:
            log[:] = ref


def build_open_loop(model: Any) -> OpenLoop:
    """The open-loop driver of ``model.controller`` (``type: open_loop``).

    Raises
    ------
    ConfigError
        When a signal is given for an input the robot does not have (a force on a pivot or a clamp, a torque
        of a locked joint).
    """
    from vdcgraph.errors import ConfigError, Location
    from vdcgraph.graph.signals import input_names, input_signals

    cfg = model.controller
    inputs = tuple(input_names(model))
    given = {"f_B": getattr(cfg, "force", None), "m_B": getattr(cfg, "moment", None)}
    torques = dict(getattr(cfg, "torques", {}) or {})
    bodies = dict(getattr(cfg, "bodies", {}) or {})
    for sig in input_signals(model):
        owner = model.subsystems[sig.subsystem].name
        if sig.quantity == "tau":
            given[sig.name] = torques.pop(owner, None)
        elif sig.quantity in ("f", "m") and owner in bodies:
            given[sig.name] = getattr(bodies[owner], "force" if sig.quantity == "f" else "moment")
            if sig.quantity == "m":
                bodies.pop(owner)
    for key, left in (("torques", torques), ("bodies", bodies)):
        if left:  # names the loader did not check (e.g. a model changed in Python)
            raise ConfigError(f"controller.{key} names {', '.join(left)}, which drive(s) no input of this robot "
                              f"(its inputs: {', '.join(inputs) or 'none'})",
                              Location(str(model.source_path)), f"controller.{key}")
    for name, key in (("f_B", "force"), ("m_B", "moment")):
        sig = given[name]
        silent = sig is None or (sig.type == "constant" and float(sig.value) == 0.0)  # the default
        if not silent and name not in inputs:
            base = model.subsystems[model.root].params.actuation
            raise ConfigError(f"controller.{key} drives {name}, which a base with actuation '{base}' does not "
                              f"have (its inputs: {', '.join(inputs) or 'none'})",
                              Location(str(model.source_path)), f"controller.{key}")
    return OpenLoop(signals=tuple(given.get(name) for name in inputs), input_names=inputs)
