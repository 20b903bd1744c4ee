"""Use pedi_opt's ball-side and impact expressions inside your own ``casadi.Opti`` problem.

The question: the gentlest kick (smallest impulse) that sends the ball of
``problems/gr001_paper.yaml`` onto its goal with a given backspin, the approach angle left
free. pedi_opt supplies the physics as CasADi expressions:

* ``pedi_opt.ball.ballistics.launch_velocity``: the launch velocity that reaches the goal at an
  approach angle (paper eqs 2-6);
* ``pedi_opt.ball.contact.ball_impact_functions()["velocity_jump"]``: the ball's velocity and
  spin after an impulse at the impact point (eq 18), and ``["N_B"]``, the ball's inverse
  inertia seen at that point (used by eqs 32-33);
* ``pedi_opt.ball.impact_point.spin_residuals`` and ``friction_cone``: the spin equations (20)
  and the friction cone (21)-(22) at the impact coordinates.

Your own problem decides the variables, the cost and which of these to enforce.

Run from the repository root::

    python docs/examples/embed_ball_side.py
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import pedi_opt
from pedi_opt.ball.contact import ball_impact_functions, impact_normal
from pedi_opt.ball.ballistics import launch_velocity
from pedi_opt.ball.impact_point import friction_cone, spin_residuals

PROBLEM = "problems/gr001_paper.yaml"
BACKSPIN = 30.0  # [rad/s]


def gentlest_kick(backspin: float = BACKSPIN, problem=PROBLEM) -> dict:
    """Smallest impulse [N s] that lands the ball on the goal with ``backspin`` [rad/s].

    The spin axis is horizontal, perpendicular to the flight: backspin for a positive value.
    Decision variables: the approach angle [rad], the impulse [N s] and the impact
    coordinates (phi0, theta0) [rad].
    """
    p = pedi_opt.load_problem(problem)
    b, g = p.ball, p.gravity
    p_ball, p_goal = np.asarray(b.position), np.asarray(p.goal.position)
    heading = np.arctan2(*(p_goal - p_ball)[[1, 0]])
    omega = backspin * np.array([np.sin(heading), -np.cos(heading), 0.0])  # -(z x heading): backspin

    opti = ca.Opti()
    approach, f = opti.variable(), opti.variable(3)
    phi, theta = opti.variable(), opti.variable()
    v0 = launch_velocity(p_ball, p_goal, approach, g)[0]  # eqs (2)-(6)
    fns = ball_impact_functions()
    q_ball = ca.vertcat(ca.DM(p_ball), phi, theta, 0)
    _, v_ball, omega_ball = fns["velocity_jump"](q_ball, f, b.mass, b.radius, b.rho)  # eq (18)
    opti.subject_to(v_ball == v0)  # the impulse launches the ball on the parabola to the goal
    opti.subject_to(spin_residuals(phi, theta, f, omega, b.mass, b.radius, b.rho) == 0)  # eq (20)
    opti.subject_to(friction_cone(phi, theta, f, b.friction) <= 0)  # eqs (21)-(22)
    opti.subject_to(opti.bounded(-1.5, approach, -0.05))
    opti.subject_to(opti.bounded(-1.4, theta, 1.4))
    opti.minimize(ca.sumsqr(f / b.mass))  # the launch speed squared [m^2/s^2]: O(1), well scaled for IPOPT
    # start from the zero-spin impact point of a 45-degree launch (eqs 24-25)
    opti.set_initial(approach, -np.pi / 4)
    v_guess = np.asarray(launch_velocity(p_ball, p_goal, -np.pi / 4, g)[0]).ravel()
    opti.set_initial(f, b.mass * v_guess)
    opti.set_initial(phi, heading)
    opti.set_initial(theta, -np.pi / 4)  # the zero-spin impact point of that launch (eq 25)
    opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10})
    sol = opti.solve()
    phi0, theta0 = float(sol.value(phi)), float(sol.value(theta))
    f_val = np.asarray(sol.value(f)).ravel()
    N_B = np.asarray(fns["N_B"](np.r_[p_ball, phi0, theta0, 0.0], b.mass, b.radius, b.rho))
    n_hat = np.asarray(impact_normal(phi0, theta0)).ravel()
    return {
        "approach_angle": float(sol.value(approach)), "impulse": f_val,
        "v0": np.asarray(sol.value(v0)).ravel(), "omega_wanted": omega,
        "omega_launch": np.asarray(sol.value(omega_ball)).ravel(),
        "phi0": phi0, "theta0": theta0, "impact_point": p_ball - b.radius * n_hat,
        "contact_velocity_jump": N_B @ f_val,  # velocity change of the ball's material point at P_P [m/s]
        "friction_ratio": float(np.linalg.norm(f_val - (f_val @ n_hat) * n_hat) / (f_val @ n_hat)),
        "problem": p,
    }


if __name__ == "__main__":
    for spin in (BACKSPIN, 80.0):
        out = gentlest_kick(spin)
        print(f"backspin {spin:5.1f} rad/s: |v0| = {np.linalg.norm(out['v0']):.4f} m/s, approach angle "
              f"{np.degrees(out['approach_angle']):.2f} deg, impact point "
              f"{np.array2string(out['impact_point'], precision=4)} m, |f_t|/f_n = {out['friction_ratio']:.3f}")
