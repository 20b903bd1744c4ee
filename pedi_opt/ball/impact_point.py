r"""Required impact conditions: impulse and impact coordinates (paper Section V, eqs 19-25).

The impulse follows from the linear momentum (eq 19), :math:`\hat f_P = m_B v_0`.
The impact coordinates :math:`(\phi_0, \theta_0)` must satisfy the three angular-momentum
equations (20) under the friction cone (21)-(22). Three equations in two unknowns:
as in the paper this is a goal-attain problem (Gembicki), posed here as a small NLP
solved by IPOPT with exact derivatives:

.. math::
    \min_{\phi_0, \theta_0, \gamma} \gamma \quad \text{s.t.} \quad
    |\tilde r_i(\phi_0, \theta_0)| \le w_i \gamma, \quad
    \|\hat f_{Pt}\|^2 \le \mu_s^2 \hat f_{Pn}^2, \quad \hat f_{Pn} \ge 0, \quad \gamma \ge 0

where :math:`\tilde r_i` are the residuals of eq (20) divided by :math:`\|\hat f_P\|`
(the third one multiplied by :math:`\rho m_B r`), so all three are dimensionless.
The friction cone is a hard constraint; the spin equations are what the goal-attain
slack relaxes. A spin that no single point impulse can produce (a component of
:math:`\omega_0` along :math:`v_0`, or one that needs more friction than
:math:`\mu_s`) ends with :math:`\gamma > 0`, ``success = False`` and the best compromise.

The constraint builders (``spin_residuals``, ``friction_cone``) return CasADi
expressions so the whole-kick NLP reuses them unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from .contact import impact_normal

__all__ = [
    "ImpactSolution",
    "closed_form_zero_spin",
    "euler_rates_from_omega",
    "friction_cone",
    "solve_impact_point",
    "spin_residuals",
]

GAMMA_TOL = 1e-8
"""gamma at or below this counts as all spin goals attained (dimensionless)."""


def euler_rates_from_omega(phi, theta, omega):
    r"""ZYX Euler rates :math:`(\dot\phi, \dot\theta, \dot\psi)` of a world angular velocity [rad/s].

    With :math:`\omega = \dot\phi e_z + \dot\theta R_z e_y + \dot\psi R_z R_y e_x`
    (eq 12 for ZYX angles; independent of :math:`\psi`).
    """
    cf, sf, ct, st = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta)
    # closed-form inverse of E = [e_z, R_z e_y, R_z R_y e_x] (no linear solve: expandable to SX)
    psi_dot = (cf * omega[0] + sf * omega[1]) / ct
    theta_dot = -sf * omega[0] + cf * omega[1]
    phi_dot = omega[2] + st * psi_dot
    return ca.vertcat(phi_dot, theta_dot, psi_dot)


def spin_residuals(phi, theta, impulse, omega0, mass, radius, rho):
    r"""Residuals of eq (20), scaled to be dimensionless. Shape (3,).

    .. math::
        r_1 = \hat f_x s_\phi c_\theta - \hat f_y c_\phi c_\theta + \rho m r \dot\psi s_\theta - \rho m r \dot\phi \\
        r_2 = \hat f_x c_\phi s_\theta + \hat f_y s_\phi s_\theta + \hat f_z c_\theta - \rho m r \dot\theta \\
        r_3 = \rho m r (\dot\phi s_\theta - \dot\psi)

    each divided by :math:`\|\hat f_P\|`.

    Args:
        phi, theta: Impact coordinates [rad].
        impulse: :math:`\hat f_P` [N s], world frame. Shape (3,).
        omega0: Wanted launch angular velocity [rad/s], world frame. Shape (3,).
        mass, radius, rho: Ball mass [kg], radius [m], construction coefficient [-].
    """
    f = ca.vertcat(impulse[0], impulse[1], impulse[2])
    rates = euler_rates_from_omega(phi, theta, omega0)
    k = rho * mass * radius
    cf, sf, ct, st = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta)
    r1 = f[0] * sf * ct - f[1] * cf * ct + k * rates[2] * st - k * rates[0]
    r2 = f[0] * cf * st + f[1] * sf * st + f[2] * ct - k * rates[1]
    r3 = k * (rates[0] * st - rates[2])
    return ca.vertcat(r1, r2, r3) / ca.norm_2(f)


def friction_cone(phi, theta, impulse, mu):
    r"""Friction cone (21)-(22) as smooth inequalities ``g <= 0``. Shape (2,).

    ``g[0]`` = :math:`(\|\hat f_{Pt}\|^2 - \mu_s^2 \hat f_{Pn}^2)/\|\hat f_P\|^2`,
    ``g[1]`` = :math:`-\hat f_{Pn}/\|\hat f_P\|`; with
    :math:`\hat f_{Pn} = \hat f_P \cdot \hat n` and :math:`\hat f_{Pt} = \hat f_P - \hat f_{Pn}\hat n`.
    """
    f = ca.vertcat(impulse[0], impulse[1], impulse[2])
    n = impact_normal(phi, theta)
    fn = ca.dot(f, n)
    ft2 = ca.dot(f, f) - fn**2
    f2 = ca.dot(f, f)
    return ca.vertcat((ft2 - mu**2 * fn**2) / f2, -fn / ca.sqrt(f2))


def closed_form_zero_spin(v0) -> tuple[float, float]:
    """Eqs (24)-(25): impact coordinates for zero launch spin [rad]."""
    v0 = np.asarray(v0, float)
    return float(np.arctan2(v0[1], v0[0])), float(-np.arctan2(v0[2], np.hypot(v0[0], v0[1])))


@dataclass(frozen=True)
class ImpactSolution:
    """Impulse and impact point on the ball (paper Section V).

    Attributes:
        impulse: :math:`\\hat f_P = m_B v_0` [N s], world frame (eq 19). Shape (3,).
        phi0, theta0: Impact coordinates [rad] (eq 9).
        normal: Unit vector from the impact point to the ball's centre (eq 23). Shape (3,).
        point: Impact point :math:`P_P = P_B - r \\hat n` [m], world frame (eq 26). Shape (3,).
        normal_impulse: :math:`\\hat f_{Pn}` [N s].
        tangential_impulse: :math:`\\hat f_{Pt}` vector [N s]. Shape (3,).
        friction_ratio: :math:`\\|\\hat f_{Pt}\\| / \\hat f_{Pn}` [-], must be <= mu_s.
        gamma: Goal-attain slack [-]; 0 when every spin equation holds.
        residuals: Scaled eq (20) residuals [-]. Shape (3,).
        omega_achieved: Launch spin this impulse at this point actually gives [rad/s]. Shape (3,).
        success: True when gamma <= GAMMA_TOL and the friction cone holds.
        message: Why not, when not.
        iterations: IPOPT iterations.
    """

    impulse: np.ndarray
    phi0: float
    theta0: float
    normal: np.ndarray
    point: np.ndarray
    normal_impulse: float
    tangential_impulse: np.ndarray
    friction_ratio: float
    gamma: float
    residuals: np.ndarray
    omega_achieved: np.ndarray
    success: bool
    message: str
    iterations: int = 0
    ipopt_status: str = field(default="")

    def to_dict(self) -> dict:
        """Plain-JSON form, as written under ``impact`` in solution.json."""
        return {
            "impulse": self.impulse.tolist(),
            "normal": self.normal.tolist(),
            "point": self.point.tolist(),
            "phi0": self.phi0,
            "theta0": self.theta0,
            "normal_impulse": self.normal_impulse,
            "tangential_impulse": self.tangential_impulse.tolist(),
            "friction_ratio": self.friction_ratio,
            "gamma": self.gamma,
            "spin_residuals": self.residuals.tolist(),
            "omega_achieved": self.omega_achieved.tolist(),
        }


@lru_cache(maxsize=None)
def _goal_attain_solver(print_level: int = 0):
    """The goal-attain NLP with every problem datum as a parameter: built once."""
    x = ca.SX.sym("x", 3)  # phi0, theta0, gamma
    p = ca.SX.sym("p", 13)  # impulse(3), omega0(3), m, r, rho, mu, w(3)
    f, w0, m, r, rho, mu, wts = p[0:3], p[3:6], p[6], p[7], p[8], p[9], p[10:13]
    res = spin_residuals(x[0], x[1], f, w0, m, r, rho)
    g = ca.vertcat(res - wts * x[2], -res - wts * x[2], friction_cone(x[0], x[1], f, mu))
    opts = {
        "ipopt.print_level": print_level,
        "print_time": False,
        "ipopt.tol": 1e-12,
        "ipopt.acceptable_tol": 1e-10,
        "ipopt.max_iter": 200,
        "ipopt.sb": "yes",
    }
    solver = ca.nlpsol("impact_point", "ipopt", {"x": x, "p": p, "f": x[2], "g": g}, opts)
    residual_fn = ca.Function("residuals", [x[0:2], p], [res, ca.jacobian(res, x[0:2])])
    return solver, residual_fn


def _achieved_spin(normal, impulse, mass, radius, rho):
    # Newton-Euler for a sphere: I w = (P_P - P_B) x f = -r n x f.
    return np.cross(-radius * normal, impulse) / (rho * mass * radius**2)


def solve_impact_point(
    v0,
    omega0,
    ball_position,
    mass: float,
    radius: float,
    rho: float,
    mu: float,
    weights=(1.0, 1.0, 1.0),
    initial_guess: tuple[float, float] | None = None,
) -> ImpactSolution:
    """Impulse (eq 19) and impact coordinates (eqs 20-22) by goal attainment.

    Args:
        v0: Launch velocity [m/s], world frame. Shape (3,).
        omega0: Launch angular velocity [rad/s], world frame. Shape (3,).
        ball_position: Ball centre at impact [m], world frame. Shape (3,).
        mass: Ball mass m_B [kg].
        radius: Ball radius r [m].
        rho: Construction coefficient, I_B = rho m r^2 [-].
        mu: Static friction coefficient foot-ball mu_s [-].
        weights: Goal-attain weights w_i of the three eq (20) residuals [-]; a larger
            weight lets that equation be relaxed more.
        initial_guess: (phi0, theta0) [rad]; default the zero-spin closed form (24)-(25).

    Returns:
        ImpactSolution; ``success`` False (never an exception) when the spin is not
        attainable, with gamma, residuals and the best compromise.
    """
    v0 = np.asarray(v0, float).reshape(3)
    omega0 = np.asarray(omega0, float).reshape(3)
    impulse = mass * v0  # eq (19)
    solver, residual_fn = _goal_attain_solver()
    x0 = list(initial_guess or closed_form_zero_spin(v0))
    p = np.concatenate([impulse, omega0, [mass, radius, rho, mu], np.asarray(weights, float)])
    res0 = np.array(residual_fn(x0[0:2], p)[0]).ravel()
    x0.append(float(np.max(np.abs(res0) / np.asarray(weights))) + 1e-3)
    eps = 1e-6
    sol = solver(
        x0=x0, p=p,
        lbx=[-np.inf, -np.pi / 2 + eps, 0.0], ubx=[np.inf, np.pi / 2 - eps, np.inf],
        lbg=-np.inf, ubg=0.0,
    )
    stats = solver.stats()
    x = np.array(sol["x"]).ravel()
    # Gauss-Newton polish on (phi0, theta0) when the spin goals are attainable,
    # so the achieved spin matches to machine precision rather than IPOPT's tolerance.
    if x[2] < 1e-5:
        y = x[0:2].copy()
        for _ in range(20):
            r, J = residual_fn(y, p)
            r, J = np.array(r).ravel(), np.array(J)
            step = np.linalg.lstsq(J, -r, rcond=None)[0]
            y = y + step
            if np.linalg.norm(step) < 1e-15:
                break
        r_new = np.max(np.abs(np.array(residual_fn(y, p)[0]).ravel()))
        if r_new <= np.max(np.abs(np.array(residual_fn(x[0:2], p)[0]).ravel())):
            x[0:2] = y
    phi0, theta0 = float(np.arctan2(np.sin(x[0]), np.cos(x[0]))), float(x[1])
    residuals = np.array(residual_fn([phi0, theta0], p)[0]).ravel()
    gamma = float(np.max(np.abs(residuals) / np.asarray(weights, float)))
    n = np.array(impact_normal(phi0, theta0), float).ravel()
    fn = float(impulse @ n)
    ft = impulse - fn * n
    ratio = float(np.linalg.norm(ft) / fn) if fn > 0 else float("inf")
    omega_achieved = _achieved_spin(n, impulse, mass, radius, rho)
    friction_ok = fn > 0 and ratio <= mu * (1 + 1e-9) + 1e-12
    success = gamma <= GAMMA_TOL and friction_ok
    if success:
        message = "impact point found: all spin goals attained inside the friction cone"
    else:
        along = float(omega0 @ v0 / np.linalg.norm(v0))
        if abs(along) > 1e-9 * max(1.0, np.linalg.norm(omega0)):
            why = f"the spin has a component {along:.4g} rad/s along v0, which no single point impulse produces"
        elif not friction_ok:
            why = f"friction ratio {ratio:.4g} exceeds mu_s = {mu:.4g}"
        else:
            why = f"the spin needs more tangential impulse than mu_s = {mu:.4g} allows"
        message = f"spin goal not attainable: {why}; best compromise has gamma = {gamma:.4g}"
    return ImpactSolution(
        impulse=impulse,
        phi0=phi0,
        theta0=theta0,
        normal=n,
        point=np.asarray(ball_position, float).reshape(3) - radius * n,  # eq (26)
        normal_impulse=fn,
        tangential_impulse=ft,
        friction_ratio=ratio,
        gamma=gamma,
        residuals=residuals,
        omega_achieved=omega_achieved,
        success=bool(success),
        message=message,
        iterations=int(stats.get("iter_count", 0)),
        ipopt_status=str(stats.get("return_status", "")),
    )
