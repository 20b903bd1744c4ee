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

__all__ = ["GoalUnreachable", "check_problem", "impact_configuration", "load_problem_robot", "solve_ball_side",
           "solve_kick"]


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
               progress: bool = False, cache=None) -> KickSolution:
    """Solve a kick problem through every stage the problem asks for.

    Args:
        problem: A validated problem (see :func:`pedi_opt.problem.load_problem`).
        warm_start: A previous solution.json as a dict, to start the NLP from.
        ball_only: Stop after the ball side even if the problem names a robot.
        progress: Show the NLP's iterations on stderr.
        cache: A :class:`pedi_opt.robot_side.NLPCache`: re-solve an NLP built for a problem that
            differs only in its goal instead of building one (see :class:`pedi_opt.KickPlanner`).

    Returns:
        A KickSolution; ``status.success`` False with a reason when a goal or a
        constraint cannot be met (never an exception for an infeasible kick).
    """
    sol = solve_ball_side(problem)
    if ball_only or problem.robot is None:
        return sol
    from .robot_side import solve_robot_side  # noqa: PLC0415 (robot stack loads Pinocchio)

    return solve_robot_side(problem, sol, warm_start=warm_start, progress=progress, cache=cache)



def load_problem_robot(problem: KickProblem):
    """The problem's robot: ``models/robots/NAME.yaml`` or its ``robot.description_file``.

    Raises:
        RobotModelError: the description or its model cannot be loaded (one line naming the file and field).
    """
    from .robot import load_robot  # noqa: PLC0415

    rs = problem.robot
    return load_robot(rs.description_file or rs.name)


def impact_configuration(problem: KickProblem, robot, impact_point):
    """The robot's configuration at the impact (eq 26): support foot, waist and kicking toe targets.

    Args:
        problem: The problem (its ``robot`` stance: support foot and yaw, waist pose, kicking foot rpy).
        robot: From :func:`load_problem_robot`.
        impact_point: P_P, the toe's point of contact with the ball [m], world frame.

    Raises:
        UnreachableTarget: the toe cannot reach the impact point within the joint limits (a
            well-formed problem without a solution, not bad input).
    """
    import numpy as np  # noqa: PLC0415

    from .impact_pose import solve_impact_configuration  # noqa: PLC0415
    from .nlp import rpy_matrix  # noqa: PLC0415

    rs = problem.robot
    R_s = rpy_matrix([0.0, 0.0, rs.support_foot_yaw])
    waist = None if rs.waist_at_impact is None else (rpy_matrix(rs.waist_rpy), np.asarray(rs.waist_at_impact))
    return solve_impact_configuration(robot, (R_s, np.asarray(rs.support_foot)), waist, impact_point,
                                      rpy_matrix(rs.kicking_foot_rpy))


def check_problem(problem: KickProblem) -> list[str]:
    """Every check :func:`solve_kick` makes before its main solve, for ``pedi-opt validate``.

    Runs the ball side (launch, impulse, impact point), loads the robot (description, URDF,
    frames, posture) and solves the impact configuration's inverse kinematics.

    Returns:
        Why the problem has no solution although it is well-formed (an unattainable spin, an
        impact point the toe cannot reach); empty when nothing stands in the way.

    Raises:
        PediOptError: bad input found on the way (a robot that cannot be loaded ...).
    """
    from .exceptions import UnreachableTarget  # noqa: PLC0415

    findings = []
    sol = solve_ball_side(problem)
    if not sol.status.success:
        findings.append(f"{sol.status.code.value}: {sol.status.message}")
    if problem.robot is not None:
        robot = load_problem_robot(problem)
        try:
            impact_configuration(problem, robot, sol.impact.point)
        except UnreachableTarget as err:
            findings.append(f"{KickStatus.IMPACT_UNREACHABLE.value}: {' '.join(str(err).split())}")
    return findings
