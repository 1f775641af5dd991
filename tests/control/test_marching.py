"""The corrected Section-4 march: its operator form, its first-order accuracy on exact beam data."""

from __future__ import annotations

import numpy as np

from vdcgraph.control.marching import march, march_known_motion

RHO, EI, L = 0.95, 500.0, 1.5


def _harmonic(omega: float):
    """An exact solution of rho y_tt + EI y'''' = 0: (sin bx + cosh bx) cos wt, and its x-derivatives."""
    beta = (RHO * omega**2 / EI) ** 0.25

    def y(x, t, d=0):
        trig = [np.sin, np.cos, lambda z: -np.sin(z), lambda z: -np.cos(z)][d % 4](beta * x)
        hyp = (np.cosh if d % 2 == 0 else np.sinh)(beta * x)
        return beta**d * (trig + hyp) * np.cos(omega * t)

    return y


def test_base_wrench_error_is_first_order_in_dx():
    omega = 2 * np.pi * 5.0
    y = _harmonic(omega)
    t = 0.013
    errs = []
    for N in (50, 100, 200, 400):
        x = np.linspace(0.0, L, N + 1)
        tip = np.array([y(L, t, d) for d in range(4)])
        _, _, ypp0, yppp0 = march_known_motion(tip, -(omega**2) * y(x, t), EI, RHO, L)
        f_err = abs(EI * yppp0 - EI * y(0.0, t, 3)) / abs(EI * y(0.0, t, 3))
        m_err = abs(ypp0 - y(0.0, t, 2)) / abs(y(0.0, t, 2))
        errs.append((f_err, m_err))
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all(np.abs(ratios - 2.0) < 0.4), ratios  # halves when N doubles, within 20 %
    assert errs[1, 0] < 0.05  # about 3 % at N = 100 (docs/theory.md section 2)


def test_rigid_motion_needs_no_wrench():
    """A beam translating at constant velocity: the march returns a straight field and zero base wrench."""
    N, dT, v = 50, 1e-3, 0.2
    x = np.linspace(0.0, L, N + 1)
    Y2 = np.zeros(N + 1)
    Y1 = np.full(N + 1, v * dT)
    Y, yp, ypp, yppp = march(np.array([2 * v * dT, 0.0, 0.0, 0.0]), Y1, Y2, np.zeros(N + 1), RHO, EI, 0.0, L, dT)
    np.testing.assert_allclose(Y, 2 * v * dT + 0 * x, atol=1e-15)
    assert abs(yp) < 1e-12 and abs(ypp) < 1e-12 and abs(yppp) < 1e-12
