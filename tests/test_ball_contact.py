"""The Lagrangian impact model (eqs 8-18) against plain Newton-Euler for a sphere."""

import casadi as ca
import numpy as np
import pytest

from pedi_opt.ball.contact import ball_impact_functions, euler_zyx_rotation


def _rotation(phi, theta, psi):
    """Independent ZYX rotation from elementary numpy matrices."""
    cz, sz, cy, sy, cx, sx = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return Rz @ Ry @ Rx


@pytest.mark.parametrize("seed", range(25))
def test_velocity_jump_equals_newton_euler(seed):
    rng = np.random.default_rng(seed)
    m, r, rho = rng.uniform(0.005, 1.0), rng.uniform(0.01, 0.2), rng.uniform(0.2, 0.7)
    q = np.r_[rng.normal(size=3), rng.uniform(-np.pi, np.pi), rng.uniform(-1.4, 1.4), rng.uniform(-np.pi, np.pi)]
    f = rng.normal(size=3)
    F = ball_impact_functions()
    dq, v, w = (np.array(x).ravel() for x in F["velocity_jump"](q, f, m, r, rho))
    r_PB = _rotation(*q[3:]) @ np.array([-r, 0, 0])  # impact point relative to the centre
    v_ref = f / m
    w_ref = np.linalg.solve(rho * m * r**2 * np.eye(3), np.cross(r_PB, f))
    np.testing.assert_allclose(v, v_ref, rtol=1e-10, atol=1e-12 * np.linalg.norm(v_ref))
    np.testing.assert_allclose(w, w_ref, rtol=1e-9, atol=1e-10 * np.linalg.norm(w_ref))
    # N_B maps the impulse to the velocity jump of the material point P_P
    dv_P = np.array(F["N_B"](q, m, r, rho)) @ f
    np.testing.assert_allclose(dv_P, v_ref + np.cross(w_ref, r_PB), rtol=1e-9, atol=1e-10 * np.linalg.norm(dv_P))


def test_rotation_and_mass_matrix():
    q = np.array([0.0, 0.0, 0.0, 0.3, -0.4, 1.1])
    R = np.array(ca.DM(ca.Function("R", [], [euler_zyx_rotation(0.3, -0.4, 1.1)])()["o0"]))
    np.testing.assert_allclose(R, _rotation(0.3, -0.4, 1.1), atol=1e-15)
    M = np.array(ball_impact_functions()["M_B"](q, 2.0, 0.1, 0.4))
    np.testing.assert_allclose(M[:3, :3], 2.0 * np.eye(3))
    # rotational block: rho m r^2 E^T E, with E the Euler-rate map checked by finite differences of R
    E = np.array(ball_impact_functions()["E"](q))
    h, rates = 1e-7, np.array([0.2, -0.7, 0.5])
    dR = (_rotation(*(q[3:] + h * rates)) - _rotation(*(q[3:] - h * rates))) / (2 * h)
    W = dR @ _rotation(*q[3:]).T
    np.testing.assert_allclose(E @ rates, [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)
    np.testing.assert_allclose(M[3:, 3:], 0.4 * 2.0 * 0.01 * E.T @ E, atol=1e-14)
