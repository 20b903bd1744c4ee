"""The data flow of a kick, stage by stage: problem -> launch -> impact -> robot -> motion.

``solve_kick`` is the one entry point the CLI and other programs call; each stage is
also callable on its own (``pedi_opt.ballistics``, ``pedi_opt.impact_point`` ...).
"""

from __future__ import annotations

import time

from .ballistics import GoalUnreachable, solve_launch
from .impact_point import solve_impact_point
from .problem import KickProblem
from .solution import KickSolution, KickStatus, SolveStatus

__all__ = ["GoalUnreachable", "solve_ball_side", "solve_kick"]


def solve_ball_side(problem: KickProblem) -> KickSolution:
    """Ball side only (paper Sections III-V): launch state, impulse and impact point.

    Raises:
        GoalUnreachable: no projectile path reaches the goal at the approach angle.
    """
    t0 = time.perf_counter()
    b = problem.ball
    launch = solve_launch(b.position, problem.goal.position, problem.goal.approach_angle,
                          problem.goal.angular_velocity, problem.gravity)
    impact = solve_impact_point(launch.v0, launch.omega0, b.position, b.mass, b.radius, b.rho,
                                b.friction, problem.impact.weights)
    status = SolveStatus(
        success=impact.success,
        code=KickStatus.OK if impact.success else KickStatus.SPIN_UNATTAINABLE,
        message=impact.message,
        method="ball_only",
        iterations=impact.iterations,
        solve_time_s=time.perf_counter() - t0,
    )
    return KickSolution(problem.name, launch, impact, status, problem=problem.model_dump())


def solve_kick(problem: KickProblem, warm_start: dict | None = None, ball_only: bool = False,
               progress: bool = False) -> KickSolution:
    """Solve a kick problem through every stage the problem asks for.

    Args:
        problem: A validated problem (see :func:`pedi_opt.problem.load_problem`).
        warm_start: A previous solution.json as a dict, to start the NLP from.
        ball_only: Stop after the ball side even if the problem names a robot.
        progress: Show the NLP's iterations on stderr.

    Returns:
        A KickSolution; ``status.success`` False with a reason when a goal or a
        constraint cannot be met (never an exception for an infeasible kick).
    """
    sol = solve_ball_side(problem)
    if ball_only or problem.robot is None:
        return sol
    from .robot_side import solve_robot_side  # noqa: PLC0415 (robot stack loads Pinocchio)

    return solve_robot_side(problem, sol, warm_start=warm_start, progress=progress)

