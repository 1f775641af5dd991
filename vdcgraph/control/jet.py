"""State-variable low-pass ("jet") filter: a signal's filtered value and its time derivatives.

docs/theory.md section 3b (jet filter paragraph). The all-pole low-pass

    H(s) = alpha_0 / (s^m + alpha_(m-1) s^(m-1) + ... + alpha_1 s + alpha_0)                    (J1)

(unity DC gain) is realized in controllable canonical form with the states

    x = [z, z', ..., z^(m-1)],   x' = A x + B u,   z^(m) = -[alpha_0, ..., alpha_(m-1)] . x + alpha_0 u  (J2)

so the states *are* the filtered signal z = H u and its first m-1 derivatives, and the m-th follows
from the state equation. The coefficients are Bessel's (``scipy.signal.bessel(m, 2 pi f_c,
analog=True, norm='mag')``: -3 dB at f_c, nearly constant group delay; :func:`bessel_denominator`
computes them without scipy.signal), and (J2) is discretized
exactly for a zero-order-hold input at the control period dT (matrix exponential of the augmented
matrix): ``x_(k+1) = Ad x_k + Bd u_k``.

Causality convention (one for all entry points): at sample k the controller has the input u_k.
:meth:`JetFilter.step` advances the state to ``x_(k+1) = Ad x_k + Bd u_k`` (u held over
[t_k, t_(k+1)]) and returns the derivatives *at the new state*, ``out @ x_(k+1) + out_u * u_k``:
the exact left limit, at t_(k+1), of the continuous filter driven by the held input. This uses only
u_0 .. u_k, so it is causal, and it saves one sample of lag over evaluating at x_k. Against the
smooth signal u(t) the returned jet is delayed by ``group_delay - dT / 2`` (the hold adds dT/2 and
reporting the end of the hold interval removes dT).

Caveat (measured, see tests): the held input is a staircase, not smooth at the scale dT, and the two
highest derivatives see its steps. The sampled z^(m-1) carries an error of about
``-alpha_0 dT^2 / 12 * u'`` (the sawtooth ``staircase - u(t - dT/2)`` integrated once, sampled at
the end of the hold) and z^(m) one of about ``-alpha_0 dT / 2 * u'`` (the sawtooth itself through
the direct term). ``alpha_0`` is large (2.6e10 s^-6 for m = 6, f_c = 5 Hz), so at dT = 1 ms these
two are dominated by the hold (z^(5) off by ~2e3 * u'); they shrink like dT^2 and dT. Derivatives
0 .. m - 2 are accurate (to the filter's pass-band droop). The series of
:mod:`vdcgraph.control.series` uses z^(m-1) = z^(2K+1) only in its velocity rows, weighted by
``(rho/EI)^K l^(4K+s) / (4K+s)!``: for System I, f_c = 5 Hz, dT = 1 ms this adds about
``5e-6 a'`` to yd_r(0) and ``3e-5 a'`` [1/m] to yd_r'(0) at K = 2 (2e-4 and 5e-4 at K = 1), a' the
filtered tip velocity. z^(m) is never used there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["JetFilter", "bessel_closed_form", "bessel_denominator", "jet_filter"]


def bessel_denominator(m: int, cutoff_rad: float) -> NDArray[np.float64]:
    """Monic denominator ``[1, alpha_(m-1), ..., alpha_0]`` (descending powers of s) of the order-m Bessel
    low-pass with its -3 dB point at ``cutoff_rad`` [rad/s]: ``scipy.signal.bessel(m, cutoff_rad,
    analog=True, norm="mag")[1]``, without importing scipy.signal (0.46 s).

    For the tabulated orders (:mod:`vdcgraph.control._bessel_poles`, m <= 22) it repeats scipy's arithmetic
    on scipy's prototype poles (scale them by the cutoff, multiply out ``prod (s - p_i)``), so the
    coefficients are scipy's to the bit; other orders use :func:`bessel_closed_form` (equal to ~1e-14).
    """
    from vdcgraph.control._bessel_poles import BESSEL_POLES

    poles = BESSEL_POLES.get(int(m))
    if poles is None:
        return bessel_closed_form(m, cutoff_rad)
    p = float(cutoff_rad) * np.array(poles, dtype=np.complex128)  # scipy's lp2lp_zpk
    a = np.ones((1,), dtype=np.complex128)
    for z in p:  # scipy's zpk2tf: the product of (s - p_i), in the poles' order
        a = np.convolve(a, np.stack((np.ones_like(z), -z)), mode="full")
    return np.array(a.real, copy=True) / a.real[0]


def bessel_closed_form(m: int, cutoff_rad: float) -> NDArray[np.float64]:
    """:func:`bessel_denominator` from the closed form of the reverse Bessel polynomial.

    ``theta_m(s) = sum_k a_k s^k`` with ``a_k = (2m - k)! / (2^(m-k) k! (m-k)!)`` (exact integers) gives
    ``H(s) = a_0 / theta_m(s)`` with unit delay; its -3 dB frequency ``w_c`` (``|theta_m(j w_c)| = sqrt(2)
    a_0``, found by bisection: ``|theta_m(j w)|`` rises monotonically) is moved to ``cutoff_rad`` by
    ``s -> s w_c / cutoff_rad``.
    """
    f = math.factorial
    a = [f(2 * m - k) // (2 ** (m - k) * f(k) * f(m - k)) for k in range(m + 1)]  # ascending, exact
    desc = np.array(a[::-1], dtype=float)
    target = 2.0 * float(a[0]) ** 2

    def excess(w: float) -> float:
        return float(abs(np.polyval(desc, 1j * w)) ** 2 - target)

    lo, hi = 0.0, 1.0
    while excess(hi) < 0.0:
        hi *= 2.0
    while hi - lo > 4e-16 * hi:
        mid = 0.5 * (lo + hi)
        if excess(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    scale = 0.5 * (lo + hi) / cutoff_rad  # s -> s w_c / cutoff
    c = np.array(a, dtype=float) * scale ** np.arange(m + 1)
    return (c / c[-1])[::-1]


@dataclass(frozen=True, eq=False)
class JetFilter:
    """An order-m state-variable low-pass, discretized exactly (zero-order hold) at period dT.

    Build with :func:`jet_filter`. The filter object is immutable; the state lives in an array that
    the caller owns (shape ``(m,)`` for one channel, ``(n_channels, m)`` for several) and that
    :meth:`step` / :meth:`step_many` update in place.

    Attributes
    ----------
    order : int
        m, the filter order; the jet holds derivatives 0 .. m.
    cutoff : float
        -3 dB frequency f_c [Hz].
    dT : float
        Sample period [s].
    alpha : ndarray, shape (m,)
        ``[alpha_0, ..., alpha_(m-1)]`` of (J1), ascending powers of s [s^-(m-k)].
    Ad : ndarray, shape (m, m)
        ``expm(A dT)``.
    Bd : ndarray, shape (m,)
        ``int_0^dT expm(A s) ds B``.
    out : ndarray, shape (m + 1, m)
        ``[I_m; -alpha]``: the jet from the state, (J2).
    out_u : ndarray, shape (m + 1,)
        ``[0, ..., 0, alpha_0]``: the jet's direct dependence on the input (only z^(m)).
    group_delay : float
        DC group delay of (J1), ``alpha_1 / alpha_0`` [s] (continuous filter; Bessel keeps it nearly
        constant over the pass band). The jet returned by :meth:`step` lags the smooth input by
        ``group_delay - dT / 2``.
    step_matrix : ndarray, shape (m + 1, 2m + 1)
        ``[x_k, u_k] @ step_matrix = [x_(k+1), jet_(k+1)]``: the update and the output fused into one
        product, ``[[Ad^T, Ad^T out^T], [Bd^T, Bd^T out^T + out_u^T]]`` (what :meth:`step_many` uses).
    """

    order: int
    cutoff: float
    dT: float
    alpha: NDArray[np.float64]
    Ad: NDArray[np.float64]
    Bd: NDArray[np.float64]
    out: NDArray[np.float64]
    out_u: NDArray[np.float64]
    group_delay: float
    step_matrix: NDArray[np.float64] = field(repr=False)

    @property
    def delay(self) -> float:
        """Lag of the jet returned by :meth:`step` behind the smooth input, ``group_delay - dT/2`` [s]."""
        return self.group_delay - 0.5 * self.dT

    def rest_state(self, u0: float | NDArray[np.float64] = 0.0) -> NDArray[np.float64]:
        """State of the filter at rest on a constant input ``u0`` (z = u0, all derivatives 0).

        A scalar gives shape ``(m,)``; an array of shape ``(n,)`` gives ``(n, m)`` for :meth:`step_many`.
        """
        u0 = np.asarray(u0, dtype=float)
        x = np.zeros(u0.shape + (self.order,))
        x[..., 0] = u0
        return x

    def derivatives(self, x: NDArray[np.float64], u: float | NDArray[np.float64]) -> NDArray[np.float64]:
        """The jet ``[z, z', ..., z^(m)]`` of state(s) x with input u, (J2); no update.

        Parameters
        ----------
        x : ndarray, shape (m,) or (n, m)
        u : float or ndarray, shape () or (n,)

        Returns
        -------
        ndarray, shape (m + 1,) or (n, m + 1)
        """
        return x @ self.out.T + np.multiply.outer(u, self.out_u)

    def step(self, x: NDArray[np.float64], u: float) -> NDArray[np.float64]:
        """Advance one channel one sample, in place, and return its jet (convention in module doc).

        Parameters
        ----------
        x : ndarray, shape (m,)
            State x_k on entry, overwritten with ``x_(k+1) = Ad x_k + Bd u_k``.
        u : float
            Input u_k, held over [t_k, t_(k+1)].

        Returns
        -------
        ndarray, shape (m + 1,)
            ``[z, z', ..., z^(m)]`` at t_(k+1) (left limit): ``out @ x_(k+1) + out_u * u_k``.
        """
        m = self.order
        y = np.append(x, u) @ self.step_matrix  # same arithmetic as step_many
        x[:] = y[:m]
        return y[m:]

    def step_many(self, X: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Advance n identical channels one sample, in place; vectorized :meth:`step`.

        Parameters
        ----------
        X : ndarray, shape (n_channels, m)
            States on entry (C-contiguous float64), overwritten with the next states.
        u : ndarray, shape (n_channels,)
            Inputs u_k.

        Returns
        -------
        ndarray, shape (n_channels, m + 1)
            Row i is channel i's jet ``[z, ..., z^(m)]`` at t_(k+1), as in :meth:`step`.
        """
        m = self.order
        Y = np.concatenate((X, np.reshape(u, (-1, 1))), axis=1) @ self.step_matrix
        X[...] = Y[:, :m]
        return Y[:, m:]


def jet_filter(order: int, cutoff: float, dT: float) -> JetFilter:
    """Bessel jet filter of order m, -3 dB at ``cutoff``, exactly discretized (ZOH) at period ``dT``.

    Parameters
    ----------
    order : int
        m >= 1. To feed the K-term series use ``m = 2K + 2`` (its states are derivatives 0 .. 2K+1).
    cutoff : float
        -3 dB frequency f_c [Hz] of the continuous filter (``norm='mag'``); must lie below Nyquist.
    dT : float
        Sample period [s].

    Returns
    -------
    JetFilter
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise ValueError(f"jet filter order must be an integer >= 1, got {order!r}")
    if not (math.isfinite(dT) and dT > 0):
        raise ValueError(f"dT must be finite and > 0, got {dT!r}")
    if not (math.isfinite(cutoff) and 0 < cutoff < 0.5 / dT):
        raise ValueError(f"cutoff must be in (0, Nyquist = {0.5 / dT:g}) Hz, got {cutoff!r}")
    m = int(order)
    # (J1): only the denominator is used; the numerator is alpha_0 by construction (unity DC gain),
    # which is also what scipy returns for a Bessel low-pass.
    den = bessel_denominator(m, 2.0 * math.pi * cutoff)  # monic: [1, alpha_(m-1), ..., alpha_0]
    alpha = den[::-1][:m].copy()  # [alpha_0, ..., alpha_(m-1)]
    A = np.zeros((m, m))
    A[:-1, 1:] = np.eye(m - 1)
    A[-1, :] = -alpha
    B = np.zeros(m)
    B[-1] = alpha[0]
    # Exact ZOH: expm([[A, B], [0, 0]] dT) = [[Ad, Bd], [0, 1]].
    aug = np.zeros((m + 1, m + 1))
    aug[:m, :m] = A
    aug[:m, m] = B
    import scipy.linalg  # here, not at import: a cached model (vdcgraph.simulation.cache) never needs scipy

    E = scipy.linalg.expm(aug * dT)
    Ad = np.ascontiguousarray(E[:m, :m])
    Bd = np.ascontiguousarray(E[:m, m])
    out = np.vstack([np.eye(m), -alpha[None, :]])
    out_u = np.zeros(m + 1)
    out_u[-1] = alpha[0]
    group_delay = float(alpha[1] / alpha[0]) if m >= 2 else float(1.0 / alpha[0])
    step_matrix = np.empty((m + 1, 2 * m + 1))
    step_matrix[:m, :m] = Ad.T
    step_matrix[m, :m] = Bd
    step_matrix[:m, m:] = Ad.T @ out.T
    step_matrix[m, m:] = Bd @ out.T + out_u
    for arr in (alpha, Ad, Bd, out, out_u, step_matrix):
        arr.setflags(write=False)
    return JetFilter(order=m, cutoff=float(cutoff), dT=float(dT), alpha=alpha, Ad=Ad, Bd=Bd,
                     out=out, out_u=out_u, group_delay=group_delay, step_matrix=step_matrix)
