"""The jet filter's Bessel coefficients, computed without scipy.signal, against scipy.signal.bessel."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.signal

from vdcgraph.control.jet import bessel_closed_form, bessel_denominator


@pytest.mark.parametrize("m", range(1, 23))
def test_bessel_coefficients_are_scipys(m):
    for fc in (0.3, 5.0, 10.0, 123.0):
        wn = 2.0 * math.pi * fc
        den = scipy.signal.bessel(m, wn, btype="low", analog=True, norm="mag")[1]
        den = den / den[0]
        np.testing.assert_array_equal(bessel_denominator(m, wn), den)  # the tabulated orders: to the bit
        np.testing.assert_allclose(bessel_closed_form(m, wn), den, rtol=1e-12, atol=0)


def test_closed_form_beyond_the_table_is_a_bessel_filter():
    """Order 25: -3 dB at the cutoff and unit DC gain, as scipy's."""
    wn = 2.0 * math.pi * 5.0
    den = bessel_closed_form(25, wn)
    ref = scipy.signal.bessel(25, wn, analog=True, norm="mag")[1]
    np.testing.assert_allclose(den, ref / ref[0], rtol=1e-10)
    assert abs(den[-1] / np.polyval(den, 1j * wn)) == pytest.approx(2**-0.5, rel=1e-12)


def test_simulate_imports_no_scipy_signal(tmp_path):
    code = ("import sys, vdcgraph; m = vdcgraph.load_robot('system1_robust');"
            "vdcgraph.simulate(m, duration=0.01); print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=tmp_path)
    assert out.stdout.strip() == "False"


if __name__ == "__main__":  # regenerate vdcgraph/control/_bessel_poles.py's table
    for m in range(1, 23):
        p = scipy.signal.besselap(m, norm="mag")[1]
        print(f"    {m}: ({', '.join(f'complex({float(z.real)!r}, {float(z.imag)!r})' for z in p)},),")
