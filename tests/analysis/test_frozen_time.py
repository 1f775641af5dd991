"""The frozen-time spectral-radius curve of a large-motion VDC loop (vdcgraph/analysis/frozen_time.py)."""

from __future__ import annotations

import numpy as np
import pytest

import vdcgraph
from vdcgraph.analysis.frozen_time import frozen_time_radius
from vdcgraph.analysis.stability import stability


def test_frozen_at_rest_equals_the_small_motion_certificate():
    """Undamped, where the two plants' damping models cannot differ: the central-difference linearization of
    the large-motion loop at rest has the small-motion certificate's spectral radius (both from the 25 Hz
    mode, which this law makes very slightly unstable without plant damping: growth 0.02 /s)."""
    model = vdcgraph.load_robot("rotary_large").with_overrides(plant={"zeta": 0.0})
    curve = frozen_time_radius(model, [0.0])
    cert = stability(model.with_overrides(plant={"model": "small_motion"}))
    assert abs(curve.radius[0] - cert.spectral_radius) < 2e-7, (curve.radius[0], cert.spectral_radius)


@pytest.mark.slow
def test_frozen_curve_along_the_quarter_turn_is_stable():
    model = vdcgraph.load_robot("rotary_large")
    curve = frozen_time_radius(model, [0.0, 0.5, 1.0, 1.5, 2.0])
    assert (curve.radius < 1.0).all(), curve.text()
    # The spin changes the frozen loop a little: (omega / omega_1)^2 ~ 2e-3 on the modes, less on the radius.
    assert np.ptp(curve.radius) < 1e-5
    assert "NOT a certificate" in curve.text()
