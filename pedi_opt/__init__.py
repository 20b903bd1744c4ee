"""pedi_opt: plan a humanoid's impulsive kick of a ball to a 3D goal.

After Cisneros, Yokoi and Yoshida, "Impulsive pedipulation of a spherical object
for reaching a 3D goal position". Units are SI throughout (m, kg, s, N, rad).

Public API::

    from pedi_opt import load_problem, solve_kick
    sol = solve_kick(load_problem("problems/gr001_paper.yaml"))
    sol.status.success, sol.to_dict()["impact"]["toe_velocity"]

Each stage is also importable on its own: ``pedi_opt.ballistics``, ``ball_contact``,
``impact_point``, ``robot``, ``rbd``, ``impact_pose``, ``robot_impact``, ``nlp`` (``KickNLP``,
the whole kick as a CasADi Opti to extend), ``sequential``, ``validation``, ``simulation``.
"""

__version__ = "0.1.0"

from .exceptions import PediOptError, ProblemFileError, RobotModelError  # noqa: E402
from .problem import KickProblem, load_problem, problem_from_dict  # noqa: E402
from .solution import KickSolution, KickStatus, SolveStatus  # noqa: E402
from .solve import solve_ball_side, solve_kick  # noqa: E402

__all__ = [
    "KickProblem",
    "KickSolution",
    "KickStatus",
    "PediOptError",
    "ProblemFileError",
    "RobotModelError",
    "SolveStatus",
    "__version__",
    "load_problem",
    "problem_from_dict",
    "solve_ball_side",
    "solve_kick",
]
