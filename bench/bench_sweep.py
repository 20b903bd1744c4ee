"""Benchmark: sweep throughput and atlas warm starts.

Measures, on a small GR-001 sweep (default ``tests/data/sweep_small.yaml``, 6 goals around the
paper's), the median over ``--runs`` runs of:

- cases per second, cold (no warm starts) with 1 worker: the baseline;
- cases per second, warm-started from the neighbour tree, with 1 and with 2 workers;
- the re-solve of a moved goal from the sweep's atlas (``pedi_opt.sweep.atlas.atlas_solve``) against a
  cold solve of the same goal (``solve_kick``), over ``--goals`` random goals inside the swept area.

Ratios are against the baselines measured in the same process. With ``--compile auto`` (the
default) the compiled sample and core libraries of the sweep's structure (``pedi_opt.kick.compiled``)
are built first, outside the clock, as a user's first solve starts them; ``never`` times CasADi's VM.
Run: ``python bench/bench_sweep.py [--runs 3] [--goals 4] [--sweep tests/data/sweep_small.yaml]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_peer import compile_first  # noqa: E402

from pedi_opt.problem import problem_from_dict
from pedi_opt.pipeline.solve import solve_kick
from pedi_opt.sweep.atlas import atlas_solve
from pedi_opt.sweep.executors import make_executor
from pedi_opt.sweep.run import run_sweep
from pedi_opt.sweep.spec import apply_inputs, expand_cases, load_sweep

ROOT = Path(__file__).resolve().parents[1]


def _throughput(sweep, workers: int, warm: bool) -> tuple[float, dict]:
    spec = sweep.spec.model_copy(update={"warm_start": warm})
    sw = dataclasses.replace(sweep, spec=spec, cases=expand_cases(spec))
    ex = make_executor("local", workers)
    try:
        # start the workers (spawn + imports) before the clock: an invalid case fails at once
        for fut in [ex.submit({"index": -1, "problem": {}}) for _ in range(workers)]:
            fut.result()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = run_sweep(sw, tmp, ex, progress=False)
            dt = time.perf_counter() - t0
    finally:
        ex.close()
    counts = res.counts()
    its = statistics.median(r.get("iterations") or 0 for r in res.records)
    return len(res.records) / dt, {"counts": counts, "median_iterations": its}


def _atlas(sweep, outdir: Path, n_goals: int, seed: int) -> dict:
    """Cold solve and atlas re-solve of random goals inside the swept area, in alternating order."""
    rng = np.random.default_rng(seed)
    axes = {a.field: a.points() for a in sweep.spec.axes}
    out = {"atlas": [], "cold": [], "atlas_its": [], "cold_its": [], "fitted": 0}
    solve_kick(sweep.base)  # warm-up: robot loading and function caches, outside the clock
    for k in range(n_goals):
        inputs = {f: float(rng.uniform(min(p), max(p))) for f, p in axes.items()}
        prob = problem_from_dict(apply_inputs(sweep.base.model_dump(), inputs))
        for kind in (("cold", "atlas") if k % 2 == 0 else ("atlas", "cold")):
            t0 = time.perf_counter()
            if kind == "cold":
                sol = solve_kick(prob)
            else:
                sol, _ = atlas_solve(prob, outdir)
                out["fitted"] += bool(sol.status.extra["atlas_warm_started"])
            out[kind].append(time.perf_counter() - t0)
            out[f"{kind}_its"].append(sol.status.iterations)
    return out


def main() -> None:
    """Run the benchmark and print its tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", default=str(ROOT / "tests" / "data" / "sweep_small.yaml"), help="sweep file")
    ap.add_argument("--runs", type=int, default=3, help="runs of each sweep configuration (median reported)")
    ap.add_argument("--goals", type=int, default=4, help="random goals for the atlas vs cold comparison")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random atlas goals")
    ap.add_argument("--compile", choices=("auto", "never"), default="auto",
                    help="the derivative functions: auto = compiled, from the user cache (compiled first, outside "
                         "the clock, if not there); never = CasADi's VM (pedi_opt.kick.compiled)")
    args = ap.parse_args()
    sweep = load_sweep(args.sweep)
    compile_first([sweep.base], args.compile)  # the workers inherit PEDI_OPT_COMPILE
    n = len(sweep.cases)
    rows = []
    for label, workers, warm in (("cold, 1 worker (baseline)", 1, False), ("warm tree, 1 worker", 1, True),
                                 ("warm tree, 2 workers", 2, True)):
        rates, info = [], None
        for _ in range(args.runs):
            r, info = _throughput(sweep, workers, warm)
            rates.append(r)
        rows.append((label, statistics.median(rates), info))
    base = rows[0][1]
    print(f"sweep {sweep.spec.name}: {n} cases, {args.runs} run(s) each, medians")
    print(f"{'configuration':<28} {'cases/s':>9} {'s/case':>8} {'x baseline':>11} {'median its':>11}  statuses")
    for label, rate, info in rows:
        print(f"{label:<28} {rate:9.4f} {1 / rate:8.2f} {rate / base:11.2f} {info['median_iterations']:11.0f}  "
              f"{info['counts']}")
    with tempfile.TemporaryDirectory() as tmp:
        ex = make_executor("local", 2)
        try:
            run_sweep(sweep, tmp, ex, progress=False)
        finally:
            ex.close()
        at = _atlas(sweep, Path(tmp), args.goals, args.seed)
    ma, mc = statistics.median(at["atlas"]), statistics.median(at["cold"])
    print(f"\natlas re-solve vs cold solve, {args.goals} random goals inside the swept area, medians "
          f"({at['fitted']} of {args.goals} atlas states fitted the NLP)")
    print(f"{'solve':<28} {'time [s]':>9} {'x cold':>8} {'median its':>11}")
    print(f"{'cold (solve_kick)':<28} {mc:9.2f} {1.0:8.2f} {statistics.median(at['cold_its']):11.0f}")
    print(f"{'atlas (atlas_solve)':<28} {ma:9.2f} {ma / mc:8.2f} {statistics.median(at['atlas_its']):11.0f}")


if __name__ == "__main__":
    main()
