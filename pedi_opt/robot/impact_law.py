r"""The planner's numeric impact law at a configuration (paper eqs 28-33), with Pinocchio.

What the impact must look like at a robot configuration: the toe velocity :math:`v_{RP}`
the planned impulse needs (eqs 29-33), and the inverse, the impulse and launch a given toe
velocity gives. These are the planner's own formulas evaluated numerically (the NLP holds
the same equations symbolically); :mod:`pedi_opt.check.validation` does *not* use them: it
resolves the collision forward on its own.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..ball.ballistics import solve_launch
from ..ball.contact import ball_impact_functions
from ..ball.impact_point import solve_impact_point
from ..exceptions import PediOptError
from .impact import inverse_inertia_fixed_support, inverse_inertia_floating_base, toe_velocity
from .model import RobotModel

__all__ = ["ball_inverse_inertia", "ball_launch_from_toe_velocity", "impact_data", "required_toe_velocity"]


def _get(obj, key, default=None):
    if obj is None:
        return default
    if isinstance(obj, Mapping):
        return obj.get(key, default)
    return getattr(obj, key, default)


def impact_data(problem, impact=None) -> dict:
    """Impact point, normal, impulse and impact coordinates as plain arrays.

    Args:
        problem: The KickProblem.
        impact: An ImpactSolution, its ``to_dict()``, or any mapping with ``point``,
            ``normal``, ``impulse``, ``phi0``, ``theta0`` (optionally ``v0``); ``None``
            recomputes them from the problem (ballistics + goal-attain impact point).

    Returns:
        dict with ``point`` (3,) [m], ``normal`` (3,), ``impulse`` (3,) [N s], ``phi0``,
        ``theta0`` [rad], ``v0`` (3,) [m/s] or ``None``.
    """
    b = problem.ball
    v0 = _get(impact, "v0")
    if impact is None:
        launch = solve_launch(b.position, problem.goal.position, problem.goal.approach_angle,
                              problem.goal.angular_velocity, problem.gravity)
        impact = solve_impact_point(launch.v0, launch.omega0, b.position, b.mass, b.radius, b.rho,
                                    b.friction, problem.impact.weights)
        v0 = launch.v0
    out = {
        "point": np.asarray(_get(impact, "point"), float).reshape(3),
        "normal": np.asarray(_get(impact, "normal"), float).reshape(3),
        "impulse": np.asarray(_get(impact, "impulse"), float).reshape(3),
        "phi0": float(_get(impact, "phi0")),
        "theta0": float(_get(impact, "theta0")),
        "v0": None if v0 is None else np.asarray(v0, float).reshape(3),
    }
    return out


def _impact_matrices(robot: RobotModel, q: np.ndarray):
    """M (symmetrised, with armature), J_toe (3, nv) and J_c (6, nv), LOCAL_WORLD_ALIGNED."""
    return robot.impact_matrices(q)


def ball_inverse_inertia(problem, phi0: float, theta0: float) -> np.ndarray:
    """N_B, the ball's inverse inertia at the contact point (paper eq 15), shape (3, 3) [1/kg].

    Args:
        problem: The problem (its ``ball``: position, mass, radius, rho).
        phi0, theta0: Spherical angles of the impact point on the ball [rad].
    """
    b = problem.ball
    q_B = [*b.position, phi0, theta0, 0.0]
    return np.array(ball_impact_functions()["N_B"](q_B, b.mass, b.radius, b.rho), float)


def required_toe_velocity(robot: RobotModel, q_impact, problem, impact, *, model: str | None = None,
                          form: str = "sticking") -> dict:
    """The toe velocity v_RP the impact needs at ``q_impact``, recomputed numerically (eqs 28-33).

    Args:
        robot: The robot.
        q_impact: Impact configuration, shape (nq,).
        problem: The KickProblem (ball mass, radius, rho, restitution e).
        impact: Output of :func:`impact_data` (or anything it accepts).
        model: ``"fixed_support"`` or ``"floating_base"``; default the problem's
            ``robot.impact_model`` (they are mathematically equal).
        form: ``"sticking"`` (default) or ``"paper"``, see :func:`robot_impact.toe_velocity`.

    Returns:
        dict with ``v_RP`` (3,) [m/s], ``N_R``, ``N_B`` (3, 3) [1/kg], ``M`` (nv, nv),
        ``J_toe`` (3, nv), ``J_c`` (6, nv).
    """
    imp = impact_data(problem, impact)
    q_impact = np.asarray(q_impact, float)
    M, J_toe, J_c = _impact_matrices(robot, q_impact)
    which = model or (problem.robot.impact_model if problem.robot is not None else "fixed_support")
    if which == "fixed_support":
        N_R = inverse_inertia_fixed_support(M, J_toe, J_c)
    elif which == "floating_base":
        N_R = inverse_inertia_floating_base(M, J_toe, J_c)
    else:
        raise PediOptError(f"impact model must be 'fixed_support' or 'floating_base', got {which!r}")
    N_R = np.asarray(N_R, float)
    N_B = ball_inverse_inertia(problem, imp["phi0"], imp["theta0"])
    v_rp = np.asarray(toe_velocity(imp["impulse"], imp["normal"], N_R, N_B, problem.ball.restitution, form=form), float)
    return {"v_RP": v_rp.reshape(3), "N_R": N_R, "N_B": N_B, "M": M, "J_toe": J_toe, "J_c": J_c}


def ball_launch_from_toe_velocity(toe_vel, normal, N_R, N_B, problem, phi0: float, theta0: float,
                                  form: str = "sticking") -> tuple[np.ndarray, np.ndarray]:
    """Impulse and ball launch velocity produced by a given pre-impact toe velocity.

    Inverts the (linear) impact law of :func:`robot_impact.toe_velocity`:
    ``v_toe = A f`` with ``A = n n^T N / (1 + e) + (I - n n^T) N`` (sticking form), then the
    ball's velocity jump (eq 18).

    Returns:
        ``(impulse (3,) [N s], v0 (3,) [m/s])``.
    """
    n = np.asarray(normal, float)
    e = problem.ball.restitution
    N = N_R + N_B
    P = np.eye(3) - np.outer(n, n)
    if form == "sticking":
        A = np.outer(n, n) @ N / (1.0 + e) + P @ N
    elif form == "paper":
        A = np.outer(n, n) @ N / (1.0 + e) + P @ N_B
    else:
        raise PediOptError(f"form must be 'sticking' or 'paper', got {form!r}")
    f = np.linalg.solve(A, np.asarray(toe_vel, float))
    b = problem.ball
    q_B = [*b.position, phi0, theta0, 0.0]
    _, v_ball, _ = ball_impact_functions()["velocity_jump"](q_B, f, b.mass, b.radius, b.rho)
    return f, np.asarray(v_ball, float).reshape(3)


