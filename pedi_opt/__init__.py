"""pedi_opt: plan a humanoid's impulsive kick of a ball to a 3D goal.

After Cisneros, Yokoi and Yoshida, "Impulsive pedipulation of a spherical object
for reaching a 3D goal position". Units are SI throughout (m, kg, s, N, rad).

Public API (see :mod:`pedi_opt.api`)::

    import pedi_opt
    sol = pedi_opt.solve("problems/gr001_paper.yaml")   # a YAML path, a dict or a KickProblem
    sol.status.success, sol.to_dict()["impact"]["toe_velocity"]
    s = sol.sample(0.1)                                  # q, v, a, toe, ZMP, ball at t = 0.1 s
    sol.to_json("solution.json"); pedi_opt.KickSolution.from_json("solution.json")
    nlp = pedi_opt.build_kick_nlp("problems/gr001_paper.yaml")   # the KickNLP, to extend and solve

The subpackages follow the data flow (docs/architecture.md), each stage importable on its
own: :mod:`pedi_opt.ball` (launch, contact model, impact point), :mod:`pedi_opt.robot`
(descriptions, models, rigid-body algorithms, impact pose and impact law), :mod:`pedi_opt.kick`
(splines, :class:`~pedi_opt.kick.nlp.KickNLP`: the whole kick as a CasADi Opti to extend),
:mod:`pedi_opt.check` (the dense re-check), :mod:`pedi_opt.pipeline` (the stages in order),
:mod:`pedi_opt.plots`, :mod:`pedi_opt.sim` (MuJoCo) and :mod:`pedi_opt.sweep`.
``pedi_opt.KickNLP`` and ``pedi_opt.NLPResult`` are loaded on first use (CasADi, Pinocchio).
"""

from ._version import __version__
from .api import KickPlanner, build_kick_nlp, load_problem, solve
from .exceptions import PediOptError, ProblemFileError, RobotModelError
from .pipeline.solve import solve_ball_side, solve_kick
from .problem import KickProblem, problem_from_dict
from .solution import KickSolution, KickStatus, MotionSplines, SolveStatus

__all__ = [
    "KickNLP",
    "KickPlanner",
    "KickProblem",
    "KickSolution",
    "KickStatus",
    "MotionSplines",
    "NLPResult",
    "PediOptError",
    "ProblemFileError",
    "RobotModelError",
    "SolveStatus",
    "__version__",
    "build_kick_nlp",
    "load_problem",
    "problem_from_dict",
    "solve",
    "solve_ball_side",
    "solve_kick",
]


def __getattr__(name: str):
    """``pedi_opt.KickNLP`` and ``pedi_opt.NLPResult``, imported on first use (they load CasADi and Pinocchio)."""
    if name in ("KickNLP", "NLPResult"):
        from .kick import nlp

        return getattr(nlp, name)
    raise AttributeError(f"module 'pedi_opt' has no attribute {name!r}")
