"""A controller compiled to one matrix: the fast path of the 1 kHz loop.

Every VDC law here is linear in (its state, the measurements, the reference). The readable controllers
(:mod:`vdcgraph.control.controller`) implement the paper's equations line by line; :func:`compile_linear`
probes such a step with unit vectors once and stores the result as

    [s+; u; log] = M [s; y; r]

so that a sample costs one matrix-vector product, whatever the propagation method. The readable step
stays the definition: a test checks that both agree to round-off on a whole run.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["LinearController", "compile_linear"]


@dataclass(frozen=True)
class LinearController:
    """State-space form of a controller step (see the module docstring).

    Attributes
    ----------
    M : ndarray, shape (n_state + n_u + n_log, n_state + n_meas + n_ref)
    source : object
        The readable controller it was compiled from (trajectory, layout, fields, labels).
    """

    M: NDArray[np.float64]
    n_state: int
    n_meas: int
    n_ref: int
    n_u: int
    n_log: int
    source: Any = field(repr=False)
    _z: NDArray[np.float64] = field(repr=False, compare=False, default=None)  # type: ignore[assignment]
    _out: NDArray[np.float64] = field(repr=False, compare=False, default=None)  # type: ignore[assignment]

    def step(self, s: NDArray[np.float64], meas: NDArray[np.float64], ref: NDArray[np.float64],
             u: NDArray[np.float64], log: NDArray[np.float64] | None = None) -> None:
        """Same contract as the source controller's ``step``."""
        z, out, ns, nm = self._z, self._out, self.n_state, self.n_meas
        z[:ns] = s
        z[ns : ns + nm] = meas
        z[ns + nm :] = ref
        np.dot(self.M, z, out=out)
        s[:] = out[:ns]
        u[:] = out[ns : ns + self.n_u]
        if log is not None:
            log[:] = out[ns + self.n_u :]

    def __getattr__(self, name: str) -> Any:
        # Everything that is not the step (reference, initial_state, labels, fields, gains) is the source's.
        if name.startswith("_") or name == "source":
            raise AttributeError(name)
        return getattr(self.source, name)


def compile_linear(ctrl: Any, n_meas: int, n_u: int, n_log: int) -> LinearController:
    """Probe ``ctrl.step`` with unit vectors into a :class:`LinearController`.

    Parameters
    ----------
    ctrl : controller
        Has ``n_state``, ``n_ref`` and a linear ``step(s, meas, ref, u, log)``.
    n_meas, n_u, n_log : int
        Sizes of the measurement, command and log vectors.
    """
    ns, nr = ctrl.n_state, ctrl.n_ref
    n_in = ns + n_meas + nr
    M = np.zeros((ns + n_u + n_log, n_in))
    # A probe that overflows is reported below as one error, not as a warning per operation.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for i in range(n_in):
            z = np.zeros(n_in)
            z[i] = 1.0
            s = z[:ns].copy()
            u = np.zeros(n_u)
            log = np.zeros(n_log)
            ctrl.step(s, z[ns : ns + n_meas], z[ns + n_meas :], u, log)
            M[:ns, i] = s
            M[ns : ns + n_u, i] = u
            M[ns + n_u :, i] = log
    if not np.isfinite(M).all():
        from vdcgraph.errors import ConfigError

        raise ConfigError("the controller overflows doubles for a unit input: its parameters (gains, "
                          "rho, EI, length / sections) are too extreme for the march or the series")
    return LinearController(M=M, n_state=ns, n_meas=n_meas, n_ref=nr, n_u=n_u, n_log=n_log, source=ctrl,
                            _z=np.zeros(n_in), _out=np.zeros(M.shape[0]))
