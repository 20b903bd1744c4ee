"""B-spline basis against scipy.interpolate.BSpline, and the convex-hull velocity bound."""

import numpy as np
import pytest
from scipy.interpolate import BSpline

from pedi_opt.kick.splines import BSplineBasis


@pytest.mark.parametrize("n_ctrl", [4, 5, 8, 13])
def test_against_scipy(n_ctrl):
    rng = np.random.default_rng(n_ctrl)
    b = BSplineBasis.make(n_ctrl, 37)
    c = rng.normal(size=(n_ctrl, 3))
    ref = BSpline(b.knots, c, 3)
    np.testing.assert_allclose(b.B0 @ c, ref(b.s), atol=1e-12)
    np.testing.assert_allclose(b.B1 @ c, ref.derivative(1)(b.s), atol=1e-10)
    np.testing.assert_allclose(b.B2 @ c, ref.derivative(2)(b.s), atol=1e-8)
    s = rng.uniform(0, 1, 50)
    np.testing.assert_allclose(b.evaluate(c, s, 1), ref.derivative(1)(s), atol=1e-10)
    # clamped ends: value and slope at s = 0 from the first control points
    np.testing.assert_allclose(b.B0[0] @ c, c[0], atol=1e-14)
    assert b.s[0] == 0.0 and np.all(b.knots[:4] == 0.0)
    np.testing.assert_allclose(b.B1[0] @ c, 3.0 * (c[1] - c[0]) / b.knots[4], atol=1e-12)  # cubic, clamped


def test_convex_hull_bounds_velocity_everywhere():
    rng = np.random.default_rng(0)
    b = BSplineBasis.make(9, 5)
    c = rng.normal(size=(9, 1))
    bound = np.abs(b.D1 @ c).max()
    dense = BSpline(b.knots, c, 3).derivative(1)(np.linspace(0, 1, 20001))
    assert np.abs(dense).max() <= bound + 1e-12
