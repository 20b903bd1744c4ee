"""Benchmark: whole-kick NLP vs the paper's sequential pipeline, through the solve users get.

Every measurement calls ``pedi_opt.pipeline.solve.solve_kick`` (what ``pedi-opt solve`` and
``pedi_opt.solve`` call), so the figures are those of the command line:

* cold: ``solve_kick(problem)`` from the validated problem to the re-checked plan (ball side,
  impact IK, NLP build and derivatives, IPOPT, the Pinocchio re-check and any tightening or
  mesh-refinement re-solve it triggers);
* re-plan 1 cm: the goal moved 1 cm along x and planned again by the same
  :class:`pedi_opt.KickPlanner` that made the cold plan: the built NLP re-solved warm from the
  cold plan (no build, no new derivatives), re-checked like any plan;
* sequential: ``solve_kick`` with ``solver.method: sequential`` (``--method sequential``).

Prints, per problem, wall-clock and CPU (every thread of the process) medians over
``--runs`` runs (all in this process, after one uncounted warm-up solve that loads the
robot), the IPOPT iterations of every NLP solve (``a+b`` when a tightening or refinement
re-solved), the wall time spent building the NLP and deriving its derivatives
(``KickNLP.build_time_s``, ``KickNLP.derivative_time_s``), the plan's motion cost, and the
ratios against the cold solve. On a shared machine the CPU row is the steadier one.
``bench/bench_peer.py`` measures each solve in a fresh process instead.

Run: ``python bench/bench_nlp.py [--runs 5] [--problems gr001_paper talos_free_kick] [--no-sequential]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_peer import _instrument_nlp_solves, compile_first  # noqa: E402

from pedi_opt.api import KickPlanner  # noqa: E402
from pedi_opt.problem import load_problem  # noqa: E402
from pedi_opt.pipeline.solve import solve_kick  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _timed(record: list, problem, planner=None, **kwargs) -> dict:
    """One ``solve_kick`` (or ``planner.solve(**kwargs)``) with its wall time [s] and the NLP solves it made."""
    start = len(record)
    t0, c0 = time.perf_counter(), time.process_time()
    sol = planner.solve(**kwargs) if planner is not None else solve_kick(problem, **kwargs)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    nlp = record[start:]
    return {"sol": sol, "wall": wall, "cpu": cpu, "iters": "+".join(str(s["iterations"]) for s in nlp) or "-",
            # a tightening re-solve reuses the built NLP and its derivatives: count each NLP once
            "build": sum({(s["nx"], s["ng"], s["build_s"]): s["build_s"] or 0.0 for s in nlp}.values()),
            "derive": sum({(s["nx"], s["ng"], s["derive_s"]): s["derive_s"] or 0.0 for s in nlp}.values()),
            "motion_cost": nlp[-1]["motion_cost"] if nlp else None, "ok": bool(sol.status.success)}


def moved_goal(problem, dx: float = 0.01):
    """The problem with its goal moved ``dx`` [m] along +x."""
    goal = (np.asarray(problem.goal.position, float) + np.array([dx, 0.0, 0.0])).tolist()
    return problem.with_updates({"goal.position": goal})


def _median_iters(runs: list) -> str:
    its = sorted({r["iters"] for r in runs})
    return its[0] if len(its) == 1 else "/".join(its)


def main() -> None:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5, help="runs per measurement (median reported)")
    ap.add_argument("--problems", nargs="+", default=["gr001_paper"], help="problem names under problems/")
    ap.add_argument("--no-sequential", action="store_true", help="skip the sequential baseline")
    ap.add_argument("--no-warm", action="store_true", help="skip the re-plan after moving the goal 1 cm")
    ap.add_argument("--compile", choices=("auto", "never"), default="auto",
                    help="the multibody sample functions: auto = compiled, from the user cache (compiled first, "
                         "outside the clock, if not there); never = CasADi's VM (pedi_opt.kick.compiled)")
    args = ap.parse_args()
    compile_first([ROOT / "problems" / f"{name}.yaml" for name in args.problems], args.compile)
    record: list = []
    _instrument_nlp_solves(record)
    rows = []
    for name in args.problems:
        problem = load_problem(ROOT / "problems" / f"{name}.yaml")
        solve_kick(problem)  # warm-up: robot loading and module imports, outside the clock
        cold, warm, seq = [], [], []
        near = moved_goal(problem)
        seq_problem = problem.with_updates({"solver.method": "sequential"})
        for _ in range(args.runs):
            planner = KickPlanner(problem)
            cold.append(_timed(record, problem, planner))
            if not args.no_warm:
                warm.append(_timed(record, near, planner, goal=near.goal.position))
            if not args.no_sequential:
                seq.append(_timed(record, seq_problem))
        rows.append((name, cold, warm, seq))
    print(f"{'problem':<18} {'clock':<5} {'cold [s]':>9} {'build [s]':>9} {'deriv [s]':>9} {'iters':>7} "
          f"{'motion cost':>11} {'replan 1cm [s]':>14} {'iters':>6} {'replan/cold':>11} {'sequential [s]':>14} "
          f"{'seq/cold':>8}  re-check ok (cold warm seq)")
    for name, cold, warm, seq in rows:
        for clock in ("wall", "cpu"):
            c = statistics.median(r[clock] for r in cold)
            line = (f"{name:<18} {clock:<5} {c:9.2f} {statistics.median(r['build'] for r in cold):9.2f} "
                    f"{statistics.median(r['derive'] for r in cold):9.2f} {_median_iters(cold):>7} "
                    f"{statistics.median(r['motion_cost'] for r in cold):11.5g} ")
            if warm:
                w = statistics.median(r[clock] for r in warm)
                line += f"{w:14.2f} {_median_iters(warm):>6} {w / c:11.3f} "
            else:
                line += f"{'-':>14} {'-':>6} {'-':>11} "
            if seq:
                s = statistics.median(r[clock] for r in seq)
                line += f"{s:14.2f} {s / c:8.2f} "
            else:
                line += f"{'-':>14} {'-':>8} "
            line += "  " + " ".join(f"{sum(r['ok'] for r in rs)}/{len(rs)}" if rs else "-" for rs in (cold, warm, seq))
            print(line)
    print(f"(medians of {args.runs} runs in one process; re-check ok = plans that passed the dense re-check; "
          "targets from issue 13: GR-001 sequential/cold >= 20 with <= 25 IPOPT iterations, replan/cold <= 0.02)")


if __name__ == "__main__":
    main()
