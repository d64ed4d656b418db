"""Strip-theory cross-flow integrals against brute-force quadrature."""

from __future__ import annotations

import numpy as np
import pytest

from asvsim.physics.hydrodynamics import crossflow


@pytest.mark.parametrize("v,r", [(0.3, 0.0), (-0.4, 0.1), (0.05, 0.5), (-0.1, -0.8), (0.0, 0.3), (0.0, 0.0)])
def test_crossflow_matches_quadrature(v, r):
    a, b = -1.1, 0.9
    x = np.linspace(a, b, 200001)
    s = v + x * r
    f = s * np.abs(s)
    i_ref = np.trapezoid(f, x)
    j_ref = np.trapezoid(x * f, x)
    i, j = crossflow(v, r, a, b)
    assert i == pytest.approx(i_ref, abs=1e-8)
    assert j == pytest.approx(j_ref, abs=1e-8)


def test_crossflow_opposes_motion():
    i, j = crossflow(0.0, 0.4, -1.0, 1.0)      # pure yaw, symmetric hull: no net force, moment with r
    assert i == pytest.approx(0.0, abs=1e-12) and j > 0
