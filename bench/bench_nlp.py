"""Benchmark: whole-kick NLP vs the paper's sequential pipeline.

Prints, per problem, the median over ``--runs`` runs of: the cold solve (build + IPOPT),
the warm re-solve after moving the goal 1 cm (same built solver, previous primal-dual
point), and the sequential pipeline; with ratios against the cold NLP, all measured in
this process. "deriv" is the part of the cold time spent deriving the NLP's Jacobian and
Hessian (``KickNLP.derivative_time_s``). ``--derivatives casadi`` measures CasADi's own AD
(the behaviour before ``SampledDerivatives``).
Run: ``python bench/bench_nlp.py [--runs 5] [--problems gr001_paper ...] [--derivatives casadi]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from pedi_opt.problem import load_problem
from pedi_opt.robot import load_robot
from pedi_opt.robot_side import rest_configuration
from pedi_opt.sequential import solve_sequential
from pedi_opt.solve import solve_ball_side
from pedi_opt.nlp import KickNLP

ROOT = Path(__file__).resolve().parents[1]


def _cold_and_warm(problem, robot, derivatives="sampled"):
    sol = solve_ball_side(problem)
    t0 = time.perf_counter()
    nlp = KickNLP(problem, robot, sol.ball, sol.impact, None, q_rest_guess=rest_configuration(robot, problem),
                  derivatives=derivatives)
    res = nlp.solve(problem.solver.ipopt)
    cold = time.perf_counter() - t0
    goal = np.array(problem.goal.position) + np.array([0.01, 0.0, 0.0])
    nlp.set_goal(goal, problem.goal.approach_angle, problem.goal.angular_velocity)
    nlp.warm_start_from_last()
    t1 = time.perf_counter()
    res2 = nlp.solve(problem.solver.ipopt)
    warm = time.perf_counter() - t1
    return cold, warm, res.iterations, res2.iterations, res.success and res2.success, nlp.derivative_time_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="runs per measurement (median reported)")
    ap.add_argument("--problems", nargs="+", default=["gr001_paper"], help="problem names under problems/")
    ap.add_argument("--no-sequential", action="store_true", help="skip the sequential baseline")
    ap.add_argument("--derivatives", choices=("sampled", "casadi"), default="sampled",
                    help="NLP derivatives: SampledDerivatives (default) or CasADi's MX AD")
    args = ap.parse_args()
    rows = []
    for name in args.problems:
        problem = load_problem(ROOT / "problems" / f"{name}.yaml")
        robot = load_robot(problem.robot.name)
        cw = [_cold_and_warm(problem, robot, args.derivatives) for _ in range(args.runs)]
        deriv = statistics.median(c[5] for c in cw)
        cold = statistics.median(c[0] for c in cw)
        warm = statistics.median(c[1] for c in cw)
        ok = all(c[4] for c in cw)
        it_c, it_w = statistics.median(c[2] for c in cw), statistics.median(c[3] for c in cw)
        seq = None
        if not args.no_sequential:
            times = []
            for _ in range(args.runs):
                sol = solve_ball_side(problem)
                t0 = time.perf_counter()
                solve_sequential(problem, robot, sol.ball, sol.impact)
                times.append(time.perf_counter() - t0)
            seq = statistics.median(times)
        rows.append((name, cold, deriv, it_c, warm, it_w, seq, ok))
    print(f"derivatives: {args.derivatives}")
    print(f"{'problem':<18} {'nlp cold [s]':>12} {'deriv [s]':>9} {'iters':>6} {'warm 1cm [s]':>13} {'iters':>6} "
          f"{'warm/cold':>9} {'sequential [s]':>15} {'seq/cold':>9} {'all ok':>7}")
    for name, cold, deriv, it_c, warm, it_w, seq, ok in rows:
        s = f"{seq:15.2f} {seq / cold:9.2f}" if seq is not None else f"{'-':>15} {'-':>9}"
        print(f"{name:<18} {cold:12.2f} {deriv:9.2f} {it_c:6.0f} {warm:13.2f} {it_w:6.0f} {warm / cold:9.3f} {s} "
              f"{str(ok):>7}")
    print(f"(medians of {args.runs} runs; targets for GR-001 on 2 cores: cold <= 1 s, warm <= 0.1 s)")


if __name__ == "__main__":
    main()
