r"""The ball's impulsive contact model (paper Section IV, eqs 8-18).

The ball is a rigid sphere of radius r, mass m_B and inertia
:math:`I_B = \rho m_B r^2 I_3`. Its generalised coordinates are (eq 10)

.. math:: q_B = [P_{Bx}, P_{By}, P_{Bz}, \phi_B, \theta_B, \psi_B]^T

with ZYX Euler angles, :math:`{}^W_B R = R_z(\phi_B) R_y(\theta_B) R_x(\psi_B)`.
The ball frame is oriented so that the impact point is :math:`{}^B P_P = [-r, 0, 0]^T`
(eq 8), hence the impact coordinates are :math:`(\phi_0, \theta_0) = (\phi_B, \theta_B)`
at impact (eq 9).

Every function here builds CasADi expressions (SX), so the same model serves the
small goal-attain problem and the whole-kick NLP. ``M_B`` and ``J_BP`` are obtained by
symbolic differentiation of the kinetic energy (eq 11) and of the impact point (eq 15),
not written by hand.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

__all__ = [
    "ball_impact_functions",
    "euler_rate_map",
    "euler_zyx_rotation",
    "impact_normal",
    "impact_point_world",
    "kinetic_energy",
    "mass_matrix",
    "point_jacobian",
    "velocity_jump",
]


def euler_zyx_rotation(phi, theta, psi):
    r""":math:`{}^W_B R = R_z(\phi) R_y(\theta) R_x(\psi)` (Section IV-A). Shape (3, 3)."""
    cf, sf = ca.cos(phi), ca.sin(phi)
    ct, st = ca.cos(theta), ca.sin(theta)
    cp, sp = ca.cos(psi), ca.sin(psi)
    Rz = ca.vertcat(ca.horzcat(cf, -sf, 0), ca.horzcat(sf, cf, 0), ca.horzcat(0, 0, 1))
    Ry = ca.vertcat(ca.horzcat(ct, 0, st), ca.horzcat(0, 1, 0), ca.horzcat(-st, 0, ct))
    Rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, cp, -sp), ca.horzcat(0, sp, cp))
    return Rz @ Ry @ Rx


def _unskew(S):
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def euler_rate_map(q_B):
    r"""Matrix E with :math:`\omega_B = E\,[\dot\phi_B, \dot\theta_B, \dot\psi_B]^T`, world frame.

    Obtained from eq (12), :math:`\hat\omega_B = \dot R R^T`, by differentiating the
    rotation symbolically: column k is :math:`\mathrm{vee}((\partial R/\partial \alpha_k) R^T)`.
    Singular at :math:`\theta_B = \pm\pi/2` (top and bottom of the ball).

    Args:
        q_B: Generalised coordinates (eq 10), SX. Shape (6,).

    Returns:
        E, shape (3, 3).
    """
    R = euler_zyx_rotation(q_B[3], q_B[4], q_B[5])
    cols = [ca.simplify(_unskew(ca.jacobian(ca.vec(R), q_B[3 + k]).reshape((3, 3)) @ R.T)) for k in range(3)]
    return ca.horzcat(*cols)


def kinetic_energy(q_B, dq_B, mass, radius, rho):
    r"""Eq (11): :math:`E_{KB} = \frac12 m_B v_B^2 + \frac12 \omega_B^T I_B \omega_B` [J]."""
    omega = euler_rate_map(q_B) @ dq_B[3:6]
    return 0.5 * mass * ca.dot(dq_B[0:3], dq_B[0:3]) + 0.5 * rho * mass * radius**2 * ca.dot(omega, omega)


def mass_matrix(q_B, mass, radius, rho):
    r""":math:`M_B(q_B)` of eq (17): the Hessian of the kinetic energy in :math:`\dot q_B`. Shape (6, 6)."""
    dq = ca.SX.sym("dq_B", 6)
    T = kinetic_energy(q_B, dq, mass, radius, rho)
    H, _ = ca.hessian(T, dq)
    return ca.substitute(H, dq, ca.DM.zeros(6))


def impact_point_world(q_B, radius):
    r"""Eq (15): :math:`P_P = P_B + {}^W_B R\, {}^B P_P` with :math:`{}^B P_P = [-r,0,0]^T` [m]."""
    R = euler_zyx_rotation(q_B[3], q_B[4], q_B[5])
    return q_B[0:3] + R @ ca.vertcat(-radius, 0, 0)


def point_jacobian(q_B, radius):
    r""":math:`J_{BP} = \partial P_P / \partial q_B`, so that :math:`\dot P_P = J_{BP} \dot q_B`. Shape (3, 6)."""
    return ca.jacobian(impact_point_world(q_B, radius), q_B)


def impact_normal(phi, theta):
    r"""Eq (23): unit normal from :math:`P_P` to the ball's centre.

    :math:`[c_\phi c_\theta, s_\phi c_\theta, -s_\theta]`.
    """
    return ca.vertcat(ca.cos(phi) * ca.cos(theta), ca.sin(phi) * ca.cos(theta), -ca.sin(theta))


def velocity_jump(q_B, impulse, mass, radius, rho):
    r"""Eq (18): :math:`\Delta\dot q_B = M_B^{-1} J_{BP}^T \hat f_P`. Shape (6,)."""
    return ca.solve(mass_matrix(q_B, mass, radius, rho), point_jacobian(q_B, radius).T @ impulse)


@lru_cache(maxsize=None)
def ball_impact_functions() -> dict[str, ca.Function]:
    r"""Named CasADi Functions of the ball model, built once.

    Returns a dict with:

    - ``M_B``: (q_B, m, r, rho) -> M_B, shape (6, 6).
    - ``J_BP``: (q_B, r) -> J_BP, shape (3, 6).
    - ``E``: (q_B) -> Euler-rate map, shape (3, 3).
    - ``velocity_jump``: (q_B, f, m, r, rho) -> (dq_B (6), v_B (3) [m/s], omega_B (3) [rad/s]),
      the ball at rest before the impact.
    - ``N_B``: (q_B, m, r, rho) -> :math:`N_B = J_{BP} M_B^{-1} J_{BP}^T`, shape (3, 3),
      the ball's inverse inertia seen at the impact point (used by eqs 32-33).
    """
    q = ca.SX.sym("q_B", 6)
    f = ca.SX.sym("impulse", 3)
    m, r, rho = ca.SX.sym("m"), ca.SX.sym("r"), ca.SX.sym("rho")
    M = mass_matrix(q, m, r, rho)
    J = point_jacobian(q, r)
    E = euler_rate_map(q)
    dq = ca.solve(M, J.T @ f)
    N_B = J @ ca.solve(M, J.T)
    return {
        "M_B": ca.Function("M_B", [q, m, r, rho], [M], ["q_B", "m", "r", "rho"], ["M_B"]),
        "J_BP": ca.Function("J_BP", [q, r], [J], ["q_B", "r"], ["J_BP"]),
        "E": ca.Function("E", [q], [E], ["q_B"], ["E"]),
        "velocity_jump": ca.Function(
            "velocity_jump", [q, f, m, r, rho], [dq, dq[0:3], E @ dq[3:6]],
            ["q_B", "impulse", "m", "r", "rho"], ["dq_B", "v_B", "omega_B"],
        ),
        "N_B": ca.Function("N_B", [q, m, r, rho], [N_B], ["q_B", "m", "r", "rho"], ["N_B"]),
    }
