"""The required field of a flexible link as a truncated flatness (power) series in the tip jets.

docs/theory.md section 3b, "Band-limited series instead of marching". With ``xi = l - x`` the required field
of the Euler-Bernoulli link ``rho y_tt + EI y'''' = 0`` (section 2, law (12) with ``k_v = 0``) is the
exact power series

    y_r = sum_n (-rho/EI)^n [ a^(2n) xi^(4n)/(4n)!   - b^(2n) xi^(4n+1)/(4n+1)!
                            + c^(2n) xi^(4n+2)/(4n+2)! - d^(2n) xi^(4n+3)/(4n+3)! ]            (S)

with the tip values ``a = y_r(l)``, ``b = y_r'(l)``, ``c = y_r''(l) = -m_Tr/EI``,
``d = y_r'''(l) = f_Tr/EI``; ``^(2n)`` is the (2n)-th *time* derivative and ``' = d/dx = -d/dxi``.
(Substitution check: d^4/dxi^4 of the n-th term is (-rho/EI) times the second time derivative of the
(n-1)-th, so ``EI y'''' = -rho y_tt``; at ``xi = 0`` the series returns a, b, c, d.)

Truncated at ``n <= K`` the series needs each tip signal's time derivatives ``0 .. 2K`` for the field
and ``0 .. 2K+1`` for its velocity: :func:`jet_order` ``= 2K + 1`` derivatives per signal, i.e. a jet
filter (:mod:`vdcgraph.control.jet`) of order ``2K + 2`` whose *states* are exactly these derivatives.

Everything here is a constant matrix built once; the 1 kHz loop is one matrix-vector product.

Jet layout (the columns of every operator), ``J = jet_length(K) = 2K + 2`` entries per signal::

    [a, a', ..., a^(2K+1),  b, ..., b^(2K+1),  c, ..., c^(2K+1),  d, ..., d^(2K+1)]

so column ``s * J + j`` is the j-th time derivative of signal s (s = 0, 1, 2, 3 for a, b, c, d).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BASE_OUTPUTS",
    "jet_index",
    "jet_length",
    "jet_order",
    "series_field_operator",
    "series_operator",
]

#: Rows of :func:`series_operator`: the field at the base (x = 0), its x-derivatives, and the
#: time derivative of the field and of its slope (units m, 1, 1/m, 1/m^2, m/s, 1/s).
BASE_OUTPUTS: tuple[str, ...] = ("y_r", "y_r'", "y_r''", "y_r'''", "yd_r", "yd_r'")

# Sign of signal s in (S): + a, - b, + c, - d.
_SIGN = (1.0, -1.0, 1.0, -1.0)


def jet_order(K: int) -> int:
    """Highest time derivative of each tip signal that the K-term series uses: ``2K + 1``.

    The field needs ``0 .. 2K``; its time derivative (``yd_r``) needs ``1 .. 2K + 1``.
    A jet filter of order ``jet_order(K) + 1 = 2K + 2`` has exactly these as its states.
    """
    _check_K(K)
    return 2 * K + 1


def jet_length(K: int) -> int:
    """Number of jet entries per tip signal, ``jet_order(K) + 1 = 2K + 2`` (derivatives 0 .. 2K+1)."""
    return jet_order(K) + 1


def jet_index(K: int, signal: int, derivative: int) -> int:
    """Column of the stacked jet that holds time derivative ``derivative`` of tip signal ``signal``.

    Parameters
    ----------
    K : int
        Truncation order of the series.
    signal : int
        0, 1, 2, 3 for a = y_r(l) [m], b = y_r'(l) [1], c = y_r''(l) [1/m], d = y_r'''(l) [1/m^2].
    derivative : int
        Time derivative, 0 .. ``jet_order(K)``.
    """
    J = jet_length(K)
    if not 0 <= signal < 4:
        raise ValueError(f"signal must be 0..3 (a, b, c, d), got {signal}")
    if not 0 <= derivative < J:
        raise ValueError(f"derivative must be 0..{J - 1} for K = {K}, got {derivative}")
    return signal * J + derivative


def _check_K(K: int) -> None:
    if isinstance(K, bool) or not isinstance(K, (int, np.integer)) or K < 0:
        raise ValueError(f"series order K must be an integer >= 0, got {K!r}")


def _check_beam(rho: float, EI: float, length: float) -> None:
    for name, v in (("rho", rho), ("EI", EI), ("length", length)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")


def _rows(K: int, rho: float, EI: float, xi: NDArray[np.float64], space: int,
          time: int) -> NDArray[np.float64]:
    """Rows mapping the jet to ``d^time/dt^time d^space/dx^space y_r`` at the points ``xi = l - x``.

    Term (n, s) of (S) is ``sign_s (-rho/EI)^n S_s^(2n) xi^p / p!`` with ``p = 4n + s``. Since
    ``d/dx = -d/dxi``, its ``space``-th x-derivative is ``(-1)^space sign_s (-rho/EI)^n S_s^(2n)
    xi^(p-space) / (p-space)!`` (zero for ``p < space``); the time derivative shifts the jet column
    from ``2n`` to ``2n + time``.
    """
    J = 2 * K + 2
    R = np.zeros((xi.size, 4 * J))
    lam = -rho / EI  # (S): the factor per step n [s^2/m^4]
    for n in range(K + 1):
        for s in range(4):
            p = 4 * n + s - space
            if p < 0:
                continue
            coef = (-1.0) ** space * _SIGN[s] * lam**n / math.factorial(p)
            R[:, s * J + 2 * n + time] += coef * xi**p
    return R


def series_operator(K: int, rho: float, EI: float, length: float) -> NDArray[np.float64]:
    """Matrix from the stacked tip jets to the base values of the required field, series (S), n <= K.

    Parameters
    ----------
    K : int
        Truncation order (K >= 0). The truncation error at base is of order
        ``(beta l)^(4K+4) / (4K+4)!`` relative, ``beta = (rho omega^2 / EI)^(1/4)``.
    rho : float
        Mass per unit length [kg/m].
    EI : float
        Bending stiffness [N m^2].
    length : float
        Link length l [m].

    Returns
    -------
    ndarray, shape (6, 4 * (2K + 2))
        ``out = M @ J`` gives, at x = 0 (xi = l), the rows of :data:`BASE_OUTPUTS`:
        ``[y_r(0) [m], y_r'(0) [1], y_r''(0) [1/m], y_r'''(0) [1/m^2], yd_r(0) [m/s], yd_r'(0) [1/s]]``.
        The required base wrench is ``f_Br = EI * out[3]``, ``m_Br = -EI * out[2]`` (docs/theory.md section 2).
        The jet ``J`` is laid out as in the module docstring (:func:`jet_index`). The velocity rows use
        the odd derivatives ``1 .. 2K + 1``; the position rows the even ones ``0 .. 2K``.
    """
    _check_K(K)
    _check_beam(rho, EI, length)
    xi = np.array([float(length)])
    rows = [_rows(K, rho, EI, xi, space, 0) for space in range(4)]
    rows += [_rows(K, rho, EI, xi, space, 1) for space in range(2)]
    return np.vstack(rows)


def series_field_operator(K: int, rho: float, EI: float, length: float, x: ArrayLike,
                          space: int = 0, time: int = 0) -> NDArray[np.float64]:
    """Matrix from the stacked tip jets to the required field at the points x (for plots and audits).

    Parameters
    ----------
    K, rho, EI, length
        As in :func:`series_operator` ([-], [kg/m], [N m^2], [m]).
    x : array_like
        Points along the link [m], measured from the base (0 <= x <= l expected; not enforced).
    space : int, optional
        x-derivative order of the field (0 .. 3 for y_r, y_r', y_r'', y_r''' [m, 1, 1/m, 1/m^2]).
        Orders >= 4 are returned too but lose accuracy (they are the truncated series' own).
    time : int, optional
        0 for the field, 1 for its time derivative (uses the odd jet entries).

    Returns
    -------
    ndarray, shape (len(x), 4 * (2K + 2))
        Row i maps the jet to ``d^time/dt^time d^space/dx^space y_r(x_i)``. At ``x = l`` with
        ``space = time = 0`` this selects ``a`` exactly.
    """
    _check_K(K)
    _check_beam(rho, EI, length)
    if space < 0 or time not in (0, 1):
        raise ValueError(f"need space >= 0 and time in (0, 1), got space={space}, time={time}")
    xi = float(length) - np.atleast_1d(np.asarray(x, dtype=float)).ravel()
    return _rows(K, rho, EI, xi, space, time)


def series_jet_transfer(K: int, rho: float, EI: float, length: float) -> NDArray[np.float64]:
    """Matrix from a link's tip jets to its base jets: the series applied to every time derivative.

    Row ``s * J + t`` (J = 2K + 2) gives the t-th time derivative of the base value ``s``
    (y_r, y_r', y_r'', y_r''' at x = 0). Derivative t of term n needs the tip's derivative ``2n + t``;
    terms beyond the available ``2K + 1`` are dropped. That is the truncation of *splitting* the series
    at a cut between two links (the parent's series starts from these jets): for t = 0 it is the full
    K-term series, for the highest t only the cubic Taylor part remains.

    Returns
    -------
    ndarray, shape (4 * (2K + 2), 4 * (2K + 2))
        In the jet layout of the module docstring on both sides.
    """
    _check_K(K)
    _check_beam(rho, EI, length)
    J = 2 * K + 2
    T = np.zeros((4 * J, 4 * J))
    lam = -rho / EI
    for space in range(4):
        for t in range(J):
            for n in range(K + 1):
                if 2 * n + t >= J:
                    break
                for s in range(4):
                    p = 4 * n + s - space
                    if p < 0:
                        continue
                    coef = (-1.0) ** space * _SIGN[s] * lam**n / math.factorial(p)
                    T[space * J + t, s * J + 2 * n + t] += coef * float(length) ** p
    return T
