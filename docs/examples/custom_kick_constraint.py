"""Add your own constraints to pedi_opt's whole-kick NLP before solving it.

The kick of ``problems/gr001_paper.yaml`` (GR-001, paper Section X) with two extra
requirements: a faster wind-up, ``T_kick <= 0.35 s`` (the default plan takes 0.6 s), and a
via point, the toe at least 4 cm above the floor halfway through the kick phase (the default
plan passes at about 1.5 cm). ``pedi_opt.build_kick_nlp`` builds the same NLP as
``pedi-opt solve`` (launch, impact point and impact pose first); the constraints below are
added to its ``casadi.Opti`` on its named variables. (``pedi_opt.solve`` also re-checks a plan
densely with Pinocchio; here ``tests/test_examples.py`` does that for this plan.)

Run from the repository root::

    python docs/examples/custom_kick_constraint.py
"""

from __future__ import annotations

import casadi as ca
import numpy as np

import pedi_opt
from pedi_opt.kick.splines import BSplineBasis

PROBLEM = "problems/gr001_paper.yaml"
T_KICK_MAX = 0.35  # [s]
VIA_HEIGHT = 0.04  # toe height at the middle of the kick phase [m]


def toe_at(nlp, s: float):
    """The toe position [m] at the kick phase's parameter ``s`` in [0, 1], as a CasADi expression.

    The joints are the B-spline of the kick's control points ``C_kick`` (linear in them); the
    floating base follows from the support foot held still (``nlp.base``).
    """
    n = nlp.problem.motion.control_points
    B = BSplineBasis.make_on(n, (s,)).B0  # (1, n) basis values at s
    qj = (ca.DM(B) @ nlp.var["C_kick"]).T
    zero = ca.DM.zeros(nlp.nj)
    q, _, _ = nlp.base.function(qj, zero, zero)
    return nlp.crobot.frame_position(nlp.robot.description.toe_frame)(q)


def main(t_kick_max: float = T_KICK_MAX, via_height: float = VIA_HEIGHT) -> dict:
    """Build, constrain and solve; return the plan's numbers and dense trajectory."""
    problem = pedi_opt.load_problem(PROBLEM)
    nlp = pedi_opt.build_kick_nlp(problem)
    nlp.opti.subject_to(nlp.var["T_kick"] <= t_kick_max)
    nlp.opti.subject_to(toe_at(nlp, 0.5)[2] >= via_height)
    nlp.opti.set_initial(nlp.var["T_kick"], min(t_kick_max, problem.motion.kick_duration.guess))
    result = nlp.solve(problem.solver.ipopt)
    v = result.values
    return {
        "success": result.success, "ipopt_status": result.return_status, "gamma": result.gamma,
        "T_kick": float(v["T_kick"]), "T_rec": float(v["T_rec"]), "v0": np.asarray(v["v0"]).ravel(),
        "phi0": float(v["phi0"]), "theta0": float(v["theta0"]),
        "toe_mid_kick": np.asarray(nlp.opti.value(toe_at(nlp, 0.5))).ravel(),
        "violations": nlp.violations(), "trajectory": nlp.trajectory(v),
        "splines": pedi_opt.MotionSplines.from_nlp(nlp, v), "problem": problem,
    }


if __name__ == "__main__":
    out = main()
    print(f"IPOPT: {out['ipopt_status']}  (gamma = {out['gamma']:.2e})")
    print(f"T_kick = {out['T_kick']:.4f} s (<= {T_KICK_MAX}), T_rec = {out['T_rec']:.4f} s")
    print(f"toe at mid-kick: {np.array2string(out['toe_mid_kick'], precision=4)} m (z >= {VIA_HEIGHT})")
    print(f"launch velocity v0 = {np.array2string(out['v0'], precision=4)} m/s")
    print(f"worst constraint violation: {max(out['violations'].values()):.2e}")
