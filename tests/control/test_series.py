"""The truncated flatness series of the required field, against exact harmonic beam solutions."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vdcgraph.control.series import (
    BASE_OUTPUTS,
    jet_index,
    jet_length,
    jet_order,
    series_field_operator,
    series_operator,
)

RHO, EI, L = 0.95, 500.0, 1.5  # System I
OMEGA = 2 * np.pi * 5.0
BETA = (RHO * OMEGA**2 / EI) ** 0.25  # beta * l = 1.755

# d^k/dz^k of sin, cos, sinh, cosh
_D = {
    "sin": lambda z, k: (np.sin, np.cos, lambda q: -np.sin(q), lambda q: -np.cos(q))[k % 4](z),
    "cos": lambda z, k: (np.cos, lambda q: -np.sin(q), lambda q: -np.cos(q), np.sin)[k % 4](z),
    "sinh": lambda z, k: (np.sinh if k % 2 == 0 else np.cosh)(z),
    "cosh": lambda z, k: (np.cosh if k % 2 == 0 else np.sinh)(z),
}


class Harmonic:
    """Exact solution of rho y_tt + EI y'''' = 0: ``Y(x) cos(w t + phi)``, Y a mix of sin/cos/sinh/cosh.

    ``Y = sum c_f f(beta s)`` with ``s = x`` or, if ``from_tip``, ``s = l - x``; beta^4 = rho w^2 / EI.
    """

    def __init__(self, coefs: dict[str, float], from_tip: bool = False, phase: float = 0.4):
        self.coefs, self.from_tip, self.phase = coefs, from_tip, phase

    def Y(self, x: float | np.ndarray, k: int) -> float | np.ndarray:
        """k-th x-derivative of the mode shape."""
        if self.from_tip:
            s, sign = L - np.asarray(x), (-1.0) ** k
        else:
            s, sign = np.asarray(x), 1.0
        return sign * BETA**k * sum(c * _D[f](BETA * s, k) for f, c in self.coefs.items())

    def T(self, t: float, j: int) -> float:
        """j-th time derivative of cos(w t + phi)."""
        return OMEGA**j * math.cos(OMEGA * t + self.phase + j * math.pi / 2)

    def jet(self, K: int, t: float) -> np.ndarray:
        """Stacked tip jets [a..a^(2K+1), b.., c.., d..] at time t."""
        J = jet_length(K)
        return np.array([self.Y(L, s) * self.T(t, j) for s in range(4) for j in range(J)])

    def base(self, t: float) -> np.ndarray:
        """Exact [y, y', y'', y''', yd, yd'] at x = 0."""
        return np.array([self.Y(0.0, k) * self.T(t, 0) for k in range(4)]
                        + [self.Y(0.0, k) * self.T(t, 1) for k in range(2)])


def _errors(sol: Harmonic, K: int, t: float = 0.013) -> tuple[float, float]:
    """(relative base-wrench error, worst relative base-velocity error) of the K-term series."""
    out = series_operator(K, RHO, EI, L) @ sol.jet(K, t)
    ex = sol.base(t)
    # f_B = EI y'''(0), m_B = -EI y''(0) (docs/theory.md section 2); 2-norm of (f_B [N], m_B [N m]).
    w_err = np.hypot(EI * (out[3] - ex[3]), EI * (out[2] - ex[2]))
    wrench = np.hypot(EI * ex[3], EI * ex[2])
    v_err = max(abs(out[4] - ex[4]) / abs(ex[4]), abs(out[5] - ex[5]) / abs(ex[5]))
    return w_err / wrench, v_err


def test_shapes_and_layout():
    for K in range(4):
        assert jet_order(K) == 2 * K + 1
        assert jet_length(K) == 2 * K + 2
        assert series_operator(K, RHO, EI, L).shape == (len(BASE_OUTPUTS), 4 * (2 * K + 2))
        assert series_field_operator(K, RHO, EI, L, np.linspace(0, L, 7)).shape == (7, 4 * (2 * K + 2))
    assert jet_index(2, 3, 5) == 3 * 6 + 5
    with pytest.raises(ValueError):
        jet_index(2, 0, 6)
    with pytest.raises(ValueError):
        series_operator(-1, RHO, EI, L)
    with pytest.raises(ValueError):
        series_operator(2, RHO, -EI, L)


def test_K0_is_the_cubic_taylor_polynomial():
    """K = 0: y_r = a - b xi + c xi^2/2 - d xi^3/6, written out by hand at xi = l."""
    rng = np.random.default_rng(0)
    a, ad, b, bd, c, cd, d, dd = rng.normal(size=8)
    J = np.array([a, ad, b, bd, c, cd, d, dd])
    out = series_operator(0, RHO, EI, L) @ J
    l = L
    expected = [
        a - b * l + c * l**2 / 2 - d * l**3 / 6,
        b - c * l + d * l**2 / 2,
        c - d * l,
        d,
        ad - bd * l + cd * l**2 / 2 - dd * l**3 / 6,
        bd - cd * l + dd * l**2 / 2,
    ]
    np.testing.assert_allclose(out, expected, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("K", [0, 1, 3])
def test_field_at_the_tip_is_a(K):
    """At x = l the field row selects a exactly, and its x-derivatives select b, c, d."""
    for space in range(4):
        row = series_field_operator(K, RHO, EI, L, [L], space=space)[0]
        e = np.zeros_like(row)
        e[jet_index(K, space, 0)] = 1.0
        np.testing.assert_array_equal(row, e)
    row = series_field_operator(K, RHO, EI, L, [L], time=1)[0]
    assert row[jet_index(K, 0, 1)] == 1.0 and np.count_nonzero(row) == 1


def test_field_operator_agrees_with_base_operator():
    M = series_operator(3, RHO, EI, L)
    for space in range(4):
        np.testing.assert_allclose(series_field_operator(3, RHO, EI, L, [0.0], space=space)[0], M[space],
                                   rtol=1e-15)
    for space in range(2):
        np.testing.assert_allclose(series_field_operator(3, RHO, EI, L, [0.0], space=space, time=1)[0],
                                   M[4 + space], rtol=1e-15)


# Measured on these shapes (System I, 5 Hz, beta l = 1.755): wrench error, velocity error.
#   sin(beta (l-x)):           K=1 4.6e-2 / 1.2e-2,  K=2 8.8e-5 / 9.6e-6,  K=3 3.5e-8 / 2.1e-9
#   sin(beta x)+cosh(beta x):  K=1 3.6e-1 / 3.5e-2,  K=2 1.2e-3 / 4.4e-5,  K=3 6.7e-7 / 1.3e-8
#   the 4-function mix below:  K=1 1.5e-1 / 6.4e-2,  K=2 4.6e-4 / 7.8e-5,  K=3 2.6e-7 / 2.3e-8
# The first reproduces docs/theory.md section 3b's "5e-2, 1e-4, 4e-8"; the second (base values small against the
# tip values: sin(beta x) vanishes at the base) is about 10x harder.
_THEORY = (5e-2, 1e-4, 4e-8)
_CASES = {
    "sin_from_tip": (Harmonic({"sin": 1.0}, from_tip=True), _THEORY, (2.5e-2, 2e-5, 5e-9)),
    "sin_cosh": (Harmonic({"sin": 1.0, "cosh": 1.0}), (0.5, 2e-3, 1e-6), (5e-2, 7e-5, 2e-8)),
    "mix": (Harmonic({"sin": 1.0, "cos": 0.3, "sinh": -0.7, "cosh": 1.0}), (0.3, 1e-3, 5e-7),
            (0.1, 1.5e-4, 5e-8)),
}


@pytest.mark.parametrize("case", list(_CASES))
def test_base_error_against_exact_harmonic_solution(case):
    """Base wrench and base velocities: below the stated levels and falling monotonically with K."""
    sol, wrench_tol, vel_tol = _CASES[case]
    we, ve = zip(*(_errors(sol, K) for K in (1, 2, 3, 4)))
    for K, (w, v, wt, vt) in enumerate(zip(we, ve, wrench_tol, vel_tol), start=1):
        limit = 2 * wt if case == "sin_from_tip" else wt
        assert w < limit, f"K={K}: wrench error {w:.2e} >= {limit:.1e}"
        assert v < vt, f"K={K}: velocity error {v:.2e} >= {vt:.1e}"
    assert all(e1 > 50 * e2 for e1, e2 in itertools.pairwise(we)), we
    assert all(e1 > 50 * e2 for e1, e2 in itertools.pairwise(ve)), ve


def test_theory_figures_are_reproduced_to_a_factor_two():
    """docs/theory.md section 3b: base error about 5e-2, 1e-4, 4e-8 for K = 1, 2, 3 (on sin(beta (l - x)) cos wt)."""
    sol = _CASES["sin_from_tip"][0]
    for K, level in zip((1, 2, 3), _THEORY):
        w, _ = _errors(sol, K)
        assert level / 2 < w < 2 * level, (K, w)


def test_error_is_independent_of_time_and_phase():
    """A single harmonic: every output shares cos(w t + phi), so the relative error is a constant."""
    sol = _CASES["mix"][0]
    errs = [_errors(sol, 2, t)[0] for t in (0.0, 0.011, 0.037, 0.081)]
    np.testing.assert_allclose(errs, errs[0], rtol=1e-6)


def test_field_along_the_link_and_pde_residual():
    """The field at interior points matches the exact solution (K = 4); the series satisfies the PDE
    through the truncation: EI y'''' + rho y_tt is carried by the omitted n = K + 1 terms only."""
    sol = _CASES["sin_cosh"][0]
    t = 0.021
    x = np.linspace(0.0, L, 11)
    K = 4
    yr = series_field_operator(K, RHO, EI, L, x) @ sol.jet(K, t)
    ex = sol.Y(x, 0) * sol.T(t, 0)
    assert np.max(np.abs(yr - ex)) < 1e-9 * np.max(np.abs(ex))
    # Polynomial-in-time tip signals of degree <= 2K make the series exact: check the PDE directly.
    rng = np.random.default_rng(1)
    K = 2
    J = jet_length(K)
    jet = rng.normal(size=4 * J)
    for s in range(4):
        jet[s * J + 2 * K + 1:] = 0.0  # no derivatives above 2K: the series terminates at n = K
    # rho * y_tt = rho * (field with the jet shifted by two derivatives)
    shifted = np.zeros_like(jet)
    for s in range(4):
        shifted[s * J:(s + 1) * J - 2] = jet[s * J + 2:(s + 1) * J]
    xs = np.linspace(0.0, L, 9)
    y4 = series_field_operator(K, RHO, EI, L, xs, space=4) @ jet
    ytt = series_field_operator(K, RHO, EI, L, xs) @ shifted
    np.testing.assert_allclose(EI * y4 + RHO * ytt, 0.0, atol=1e-12 * np.max(np.abs(EI * y4)))
