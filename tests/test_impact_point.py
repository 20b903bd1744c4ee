"""The goal-attain impact-coordinate NLP (eqs 19-25) against closed forms and Newton-Euler."""

import numpy as np
import pytest

from pedi_opt.ball.ballistics import solve_launch
from pedi_opt.ball.impact_point import solve_impact_point

M, R, RHO, MU = 0.010, 0.0243, 0.4, 0.5
P_B = np.array([0.09, -0.02, 0.0243])


def _paper_closed_form(v0):
    """Eqs (24)-(25), written out independently of the package."""
    return np.arctan2(v0[1], v0[0]), -np.arctan2(v0[2], np.sqrt(v0[0] ** 2 + v0[1] ** 2))


def test_paper_example_impact_coordinates():
    b = solve_launch(P_B, [0.29, 0, 0.0243], -0.2618)
    s = solve_impact_point(b.v0, b.omega0, P_B, M, R, RHO, MU)
    assert s.success and s.gamma <= 1e-8
    assert f"{s.phi0:.4g}" == "0.09967" and round(s.phi0, 4) == 0.0997
    assert round(s.theta0, 4) == -0.2618
    np.testing.assert_allclose(s.impulse, [0.019087, 0.0019087, 0.0051397], rtol=5e-5)  # eq (40)


@pytest.mark.parametrize("seed", range(15))
def test_zero_spin_matches_closed_form(seed):
    rng = np.random.default_rng(seed)
    v0 = np.r_[rng.uniform(0.2, 5) * np.array([np.cos(a := rng.uniform(-3, 3)), np.sin(a)]), rng.uniform(-0.5, 3)]
    s = solve_impact_point(v0, np.zeros(3), P_B, M, R, RHO, MU)
    phi, theta = _paper_closed_form(v0)
    assert s.success
    assert s.phi0 == pytest.approx(phi, abs=1e-9) and s.theta0 == pytest.approx(theta, abs=1e-9)
    np.testing.assert_allclose(s.normal, v0 / np.linalg.norm(v0), atol=1e-9)
    assert s.friction_ratio < 1e-7


def _reachable_spin(rng, v0, ratio):
    """A spin perpendicular to v0 that needs friction ratio `ratio` (independent construction)."""
    f = M * v0
    u = np.cross(v0, rng.normal(size=3))
    u /= np.linalg.norm(u)
    # n = cos(a) f_hat + sin(a) u  =>  rho m r w = f x n  (Newton-Euler for a sphere)
    a = np.arctan(ratio)
    n = np.cos(a) * f / np.linalg.norm(f) + np.sin(a) * u
    return np.cross(f, n) / (RHO * M * R), n


@pytest.mark.parametrize("seed", range(15))
def test_reachable_spin_is_produced(seed):
    rng = np.random.default_rng(100 + seed)
    v0 = np.array([rng.uniform(0.5, 3), rng.uniform(-1, 1), rng.uniform(0.1, 1.5)])
    w0, n_ref = _reachable_spin(rng, v0, rng.uniform(0.0, 0.45))
    s = solve_impact_point(v0, w0, P_B, M, R, RHO, MU)
    assert s.success, s.message
    np.testing.assert_allclose(s.normal, n_ref, atol=1e-9)
    # apply the computed impulse at the computed point: Newton-Euler gives back w0
    r_PB = s.point - P_B
    w = np.cross(r_PB, s.impulse) / (RHO * M * R**2)
    np.testing.assert_allclose(w, w0, atol=1e-9 * max(1, np.linalg.norm(w0)))
    np.testing.assert_allclose(s.impulse / M, v0, rtol=1e-14)
    assert s.friction_ratio <= MU


def test_spin_along_v0_is_reported_not_raised():
    v0 = np.array([2.0, 0.0, 0.5])
    s = solve_impact_point(v0, 20 * v0 / np.linalg.norm(v0), P_B, M, R, RHO, MU)
    assert not s.success and s.gamma > 1e-3
    assert "along v0" in s.message
    assert s.friction_ratio <= MU + 1e-6  # best compromise stays inside the cone


def test_spin_needing_too_much_friction():
    rng = np.random.default_rng(7)
    v0 = np.array([2.0, 0.3, 0.6])
    w0, _ = _reachable_spin(rng, v0, 0.9)  # needs |f_t|/f_n = 0.9 > mu_s = 0.5
    s = solve_impact_point(v0, w0, P_B, M, R, RHO, MU)
    assert not s.success and s.gamma > 1e-3
    assert s.friction_ratio == pytest.approx(MU, rel=1e-5)  # pressed against the cone
    assert "friction" in s.message or "tangential" in s.message
    # with enough friction the same spin becomes reachable
    assert solve_impact_point(v0, w0, P_B, M, R, RHO, 1.0).success


def test_frictionless_ball_cannot_spin():
    v0 = np.array([2.0, 0.3, 0.6])
    rng = np.random.default_rng(3)
    w0, _ = _reachable_spin(rng, v0, 0.2)
    s = solve_impact_point(v0, w0, P_B, M, R, RHO, 0.0)
    assert not s.success and s.gamma > 1e-3
    assert solve_impact_point(v0, np.zeros(3), P_B, M, R, RHO, 0.0).success
