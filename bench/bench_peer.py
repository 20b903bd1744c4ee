"""Benchmark: pedi_opt's whole kick against a peer solver, one fresh process per run, alternating.

Two comparisons, each printed as per-run rows, medians and the ratio of the medians:

* ``--compare peer`` (default): pedi_opt's cold solve of ``problems/talos_free_kick.yaml``
  (``pedi_opt.pipeline.solve.solve_kick``, the function ``pedi-opt solve`` calls) against the Crocoddyl
  FDDP peer (``kick_talos.py --solvers fddp`` of the Crocoddyl kick peer: Talos legs, given toe
  target and velocity, no ball). Ratio = pedi_opt cold solve / FDDP solve (each as timed inside its
  own process: pedi_opt from the validated problem to the re-checked plan, the peer its
  ``solver.solve`` call); the whole-process wall times (interpreter start, imports, model loading)
  are printed beside them.
* ``--compare sequential``: on ``problems/gr001_paper.yaml``, the whole-kick NLP (``method: nlp``)
  against the paper's sequential pipeline (``--method sequential``), both through ``solve_kick``.
  Ratio = sequential / NLP (how many times faster the NLP is).

Every run is its own Python process (neither side warms the other's caches), the two sides take
turns (A B A B ...) after ``--warmup`` uncounted runs of each, and the 1- and 5-minute load averages
are printed before and after, since the machine may be shared. With ``--compile auto`` (the
default) a first, uncounted run compiles the multibody sample functions into the user cache
(``pedi_opt.kick.compiled``: once per robot, as a user's first solve starts it) and every counted
run loads them; ``--compile never`` times CasADi's VM instead. The pedi_opt rows carry the IPOPT
iteration count, the objective IPOPT minimised and the unscaled motion cost (the integral of the
squared joint accelerations, eq. 36's motion term) so that a faster but worse plan shows; the peer
rows carry FDDP's iterations and cost.

The peer lives outside this repository: point ``--peer-dir`` at its folder and ``--peer-python`` at
the Python of a venv made by its ``run.sh`` (``CROC_VENV=DIR QUICK=1 bash run.sh`` makes one in DIR;
crocoddyl 3.2.1 needs pin 4.0.0).

Run::

    python bench/bench_peer.py --runs 5 --peer-dir PEER_DIR --peer-python VENV/bin/python
    python bench/bench_peer.py --compare sequential --runs 5
    python bench/bench_peer.py --compare peer sequential --runs 5 --json out/bench_peer.json ...
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PEER_DIR = ROOT.parent / "shared" / "peers" / "crocoddyl_kick"


def compile_first(problems, mode: str) -> None:
    """With ``mode`` ``auto``: build each problem's NLP derivatives with ``PEDI_OPT_COMPILE=wait``,
    so that its compiled sample and core libraries are in the user cache before any clock starts;
    then set ``PEDI_OPT_COMPILE`` to ``mode`` for what follows (and the processes it starts)."""
    if mode == "auto":
        from pedi_opt import build_kick_nlp

        os.environ["PEDI_OPT_COMPILE"] = "wait"
        for problem in problems:
            build_kick_nlp(problem)._derivative_options({})
    os.environ["PEDI_OPT_COMPILE"] = mode


# ------------------------------------------------------------------------------------------------
# child: one pedi_opt solve in this process
def _instrument_nlp_solves(record: list) -> None:
    """Record every whole-kick NLP solve that ``solve_kick`` makes.

    A refinement or a tightening re-solves; each solve records IPOPT's iterations and status, its
    wall time, the build and derivation times [s], the objective IPOPT minimised and the unscaled
    motion cost. The solve itself is unchanged.
    """
    from pedi_opt.kick.nlp import KickNLP, SampledDerivatives

    original = KickNLP.solve
    if not getattr(KickNLP, "_bench_instrumented", False):
        KickNLP.__init__ = _with_cpu_time(KickNLP.__init__, "_bench_build_cpu_s")
        SampledDerivatives.__init__ = _with_cpu_time(SampledDerivatives.__init__, "_bench_cpu_s")
        KickNLP._bench_instrumented = True

    def solve(self, *args, **kwargs):
        res = original(self, *args, **kwargs)
        value = self.opti.debug.value
        motion = getattr(self, "_motion_cost", None)
        record.append({
            "iterations": res.iterations, "return_status": res.return_status, "ipopt_s": res.solve_time_s,
            "build_s": getattr(self, "build_time_s", None), "derive_s": getattr(self, "derivative_time_s", None),
            "build_cpu_s": getattr(self, "_bench_build_cpu_s", None),
            "derive_cpu_s": getattr((getattr(self, "_sampled", None) or (None, None))[1], "_bench_cpu_s", None),
            "objective": float(value(self.opti.f)),
            "motion_cost": None if motion is None else float(value(motion)),
            "cost_scale": getattr(self, "cost_scale", None),
            "nx": int(self.opti.nx), "ng": int(self.opti.ng),
            "callbacks": _callback_times(self.opti.stats()), "structure": _structure(self),
            "sample_functions": getattr(self, "sample_library", None),
        })
        return res

    KickNLP.solve = solve


def _with_cpu_time(init, attribute: str):
    """``init`` that also stores the CPU time it took (every thread of the process) [s] on the instance."""

    def timed(self, *args, **kwargs):
        c0 = time.process_time()
        init(self, *args, **kwargs)
        setattr(self, attribute, time.process_time() - c0)

    return timed


def _callback_times(stats: dict) -> dict:
    """CasADi's per-callback figures of the last IPOPT run: calls, wall and CPU time [s]."""
    out = {}
    for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "callback_fun"):
        if f"n_call_{name}" in stats:
            out[name] = {"calls": int(stats[f"n_call_{name}"]), "wall_s": float(stats.get(f"t_wall_{name}", 0.0)),
                         "cpu_s": float(stats.get(f"t_proc_{name}", 0.0))}
    return out


def _structure(nlp) -> dict:
    """Sizes of the NLP's multibody samples (from its SampledDerivatives, when it has one)."""
    sampled = getattr(nlp, "_sampled", None)
    if not sampled:
        return {}
    sd = sampled[1]

    def instructions(fn):  # a compiled (external) function has no VM instructions to count
        try:
            return int(fn.n_instructions())
        except RuntimeError:
            return "compiled"

    return {"samples": int(sd.ns), "sample_inputs": int(sd.nz), "sample_outputs": int(sd.ny),
            "sample_instructions": instructions(sd.sample),
            "sample_jac_instructions": instructions(sd.sample_jac),
            "sample_hess_instructions": instructions(sd.sample_hess),
            "sample_hess_nnz": int(sd.hess_sp.nnz()), "sample_jac_nnz": int(sd.jac_sp.nnz()),
            "jac_g_nnz": int(sd.jac_g.sparsity_out(1).nnz()), "hess_nnz": int(sd.hess_lag.sparsity_out(0).nnz())}


def child_pedi(problem_path: str, method: str | None) -> dict:
    """One cold ``solve_kick`` of ``problem_path``; returns its figures (times in s)."""
    t_start = time.perf_counter()
    from pedi_opt.problem import load_problem
    from pedi_opt.pipeline.solve import solve_kick

    import pedi_opt.pipeline.robot_side  # noqa: F401  (Pinocchio and CasADi imports, outside the clock)

    t_import = time.perf_counter() - t_start
    nlp_solves: list = []
    _instrument_nlp_solves(nlp_solves)
    problem = load_problem(problem_path)
    if method:
        problem = problem.with_updates({"solver.method": method})
    t0, c0 = time.perf_counter(), time.process_time()
    sol = solve_kick(problem)
    solve_s, solve_cpu = time.perf_counter() - t0, time.process_time() - c0
    st, ex = sol.status, sol.status.extra
    return {
        "side": "pedi_opt", "method": problem.solver.method, "solve_s": solve_s, "solve_cpu_s": solve_cpu,
        "import_s": t_import,
        "success": bool(st.success), "code": st.code.value, "iterations_total": int(st.iterations),
        "nlp_solves": nlp_solves, "optimal": ex.get("optimal"),
        "samples_per_phase": ex.get("samples_per_phase"), "refinements": len(ex.get("refinements") or []),
        "tightenings": len(ex.get("tightenings") or []),
        "waist_iterations": ex.get("waist_iterations"),
        "max_velocity_ratio": ex.get("max_velocity_ratio"), "min_zmp_margin": ex.get("min_zmp_margin"),
        "landing_error": ex.get("landing_error"), "violated": ex.get("violated_constraints"),
    }


# ------------------------------------------------------------------------------------------------
# parent: run the children
def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def code_root() -> Path:
    """The checkout whose ``pedi_opt`` this Python imports (``PYTHONPATH`` may point at another one)."""
    import pedi_opt

    return Path(pedi_opt.__file__).resolve().parents[1]


def code_state() -> str:
    """The checkout measured: its path, commit, and the files of ``pedi_opt/`` changed since it."""
    root = code_root()
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        changed = subprocess.run(["git", "status", "--porcelain", "--", "pedi_opt"], cwd=root, capture_output=True,
                                 text=True, check=True).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        return "not a git checkout"
    files = [ln[3:] for ln in changed if ln.strip()]
    return f"{root} at commit {head}" + (f", uncommitted changes in {', '.join(files)}" if files else "")


def _load() -> str:
    a1, a5, _ = os.getloadavg()
    return f"{a1:.2f} / {a5:.2f}"


def run_pedi(problem: Path, method: str | None) -> dict:
    """One cold pedi_opt solve in a fresh process (times in s)."""
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as fh:
        out = Path(fh.name)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child-pedi", str(problem), "--child-out", str(out)]
    if method:
        cmd += ["--child-method", method]
    proc, wall, cpu = _child_cpu(lambda: subprocess.run(cmd, capture_output=True, text=True))
    try:
        if proc.returncode != 0:
            raise RuntimeError(f"pedi_opt child exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
        rec = json.loads(out.read_text())
    finally:
        out.unlink(missing_ok=True)
    rec["process_s"], rec["process_cpu_s"] = wall, cpu
    return rec


PEER_SHIM = r"""
import json, sys, time
peer_dir, cpu_out = sys.argv[1], sys.argv[2]
sys.path.insert(0, peer_dir)
import kick_common as kc
import kick_talos
cpu = []
_solve_once = kc.solve_once
def solve_once(*a, **k):
    c0 = time.process_time()
    out = _solve_once(*a, **k)
    cpu.append(time.process_time() - c0)
    return out
kc.solve_once = solve_once
kick_talos.main(sys.argv[3:])
open(cpu_out, "w").write(json.dumps(cpu))
"""
"""Runs the peer's own ``kick_talos.main`` and records the CPU time of its solve (``solve_once``)."""


def _child_cpu(run) -> tuple:
    """``run()`` and the CPU time (user + sys, every thread) of the children it waited for [s]."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = run()
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return out, wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def run_peer(peer_python: str, peer_dir: Path, extra: list[str]) -> dict:
    """One cold FDDP solve of the Crocoddyl peer in a fresh process (times in s)."""
    with tempfile.TemporaryDirectory() as tmp:
        out, cpu_out = Path(tmp) / "peer.json", Path(tmp) / "cpu.json"
        cmd = [peer_python, "-c", PEER_SHIM, str(peer_dir), str(cpu_out), "--solvers", "fddp", "--trials", "1",
               "--no-warm", "--json", str(out), *extra]
        proc, wall, cpu = _child_cpu(lambda: subprocess.run(cmd, capture_output=True, text=True, cwd=peer_dir))
        if proc.returncode != 0:
            raise RuntimeError(f"peer exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
        data = json.loads(out.read_text())
        solve_cpu = json.loads(cpu_out.read_text())[0]
    r = data["runs"][0]
    return {"side": "crocoddyl_fddp", "solve_s": r["solve_ms"] / 1e3, "solve_cpu_s": solve_cpu, "process_s": wall,
            "process_cpu_s": cpu, "iterations": int(r["iters"]), "converged": bool(r["converged"]),
            "cost": float(r["cost"]), "pos_err_mm": r.get("pos_err_mm"), "vel_err_pct": r.get("vel_err_pct"),
            "nthreads": r.get("nthreads"), "versions": data.get("versions", {})}


def _nlp_summary(rec: dict) -> tuple[str, str, str]:
    ns = rec["nlp_solves"]
    if not ns:
        return "-", "-", "-"
    its = "+".join(str(s["iterations"]) for s in ns)
    return its, f"{ns[-1]['objective']:.6g}", "-" if ns[-1]["motion_cost"] is None else f"{ns[-1]['motion_cost']:.6g}"


def _pedi_row(i: int, rec: dict) -> str:
    its, obj, motion = _nlp_summary(rec)
    if rec["method"] == "sequential":
        its = f"waist {rec.get('waist_iterations')}"
    return (f"{i:>3} {'pedi_opt ' + rec['method']:<22} {rec['solve_s']:9.3f} {rec['solve_cpu_s']:9.3f} "
            f"{rec['process_s']:9.2f} {rec['process_cpu_s']:9.2f} {its:>10} "
            f"{obj:>12} {motion:>12}  {rec['code']} (spp {rec['samples_per_phase']}, refine {rec['refinements']}, "
            f"tighten {rec['tightenings']})")


def _peer_row(i: int, rec: dict) -> str:
    return (f"{i:>3} {'crocoddyl fddp':<22} {rec['solve_s']:9.3f} {rec['solve_cpu_s']:9.3f} "
            f"{rec['process_s']:9.2f} {rec['process_cpu_s']:9.2f} {rec['iterations']:>10} "
            f"{rec['cost']:12.6g} {'-':>12}  converged={rec['converged']} (pos err {rec['pos_err_mm']:.3g} mm, "
            f"vel err {rec['vel_err_pct']:.3g} %, {rec['nthreads']} threads)")


HEADER = (f"{'run':>3} {'side':<22} {'solve [s]':>9} {'cpu [s]':>9} {'proc [s]':>9} {'proc cpu':>9} "
          f"{'iters':>10} {'objective':>12} "
          f"{'motion cost':>12}  status")


def alternate(run_a, run_b, runs: int, warmup: int, row_a, row_b) -> tuple[list, list]:
    """``warmup`` uncounted runs of each, then ``runs`` counted runs of each, A B A B ..."""
    for _ in range(warmup):
        run_a()
        run_b()
    a, b = [], []
    print(HEADER, flush=True)
    for i in range(runs):
        a.append(run_a())
        print(row_a(i + 1, a[-1]), flush=True)
        b.append(run_b())
        print(row_b(i + 1, b[-1]), flush=True)
    return a, b


def _median(rows: list, key: str) -> float:
    return statistics.median(r[key] for r in rows)


def _spread(rows: list, key: str) -> str:
    v = [r[key] for r in rows]
    return f"{statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f})"


def compare_peer(args) -> dict:
    """Talos: pedi_opt cold vs Crocoddyl FDDP, alternating; prints the table and the ratios."""
    problem = Path(args.problem)
    print(f"\n== {problem.name}: pedi_opt cold solve_kick vs Crocoddyl FDDP ({args.runs} runs each, alternating) ==")
    print(f"load average (1 / 5 min) before: {_load()}")
    a, b = alternate(lambda: run_pedi(problem, None), lambda: run_peer(args.peer_python, Path(args.peer_dir),
                                                                         args.peer_args),
                     args.runs, args.warmup, _pedi_row, _peer_row)
    print(f"load average (1 / 5 min) after:  {_load()}")
    ma, mb = _median(a, "solve_s"), _median(b, "solve_s")
    ca_, cb = _median(a, "solve_cpu_s"), _median(b, "solve_cpu_s")
    pa, pb = _median(a, "process_s"), _median(b, "process_s")
    pair = statistics.median(x["solve_s"] / y["solve_s"] for x, y in zip(a, b, strict=True))
    print(f"median solve wall  pedi_opt {_spread(a, 'solve_s')} s   crocoddyl fddp {_spread(b, 'solve_s')} s")
    print(f"median solve CPU   pedi_opt {_spread(a, 'solve_cpu_s')} s   crocoddyl fddp {_spread(b, 'solve_cpu_s')} s")
    print(f"median process     pedi_opt {pa:.2f} s   crocoddyl fddp {pb:.2f} s")
    print(f"ratio of medians (pedi_opt cold / crocoddyl fddp): solve wall {ma / mb:.1f}   solve CPU {ca_ / cb:.1f}   "
          f"process wall {pa / pb:.2f}   (median of pairwise solve-wall ratios {pair:.1f}; target <= 1.0)")
    last = [r["nlp_solves"][-1] for r in a if r["nlp_solves"]]
    if last:
        its = sorted({"+".join(str(s["iterations"]) for s in r["nlp_solves"]) for r in a})
        print(f"pedi_opt: IPOPT iterations {its}, "
              f"objective {sorted({round(s['objective'], 6) for s in last})}, "
              f"motion cost {sorted({round(s['motion_cost'], 4) for s in last if s['motion_cost'] is not None})}, "
              f"status {sorted({r['code'] for r in a})}")
        print(f"          median IPOPT time {statistics.median(s['ipopt_s'] for s in last):.2f} s, NLP build "
              f"{statistics.median(s['build_s'] for s in last):.2f} s, derivatives "
              f"{statistics.median(s['derive_s'] for s in last):.2f} s (last NLP solve of each run); sample "
              f"functions {sorted({str(s.get('sample_functions')) for s in last})}")
    print(f"crocoddyl: iterations {sorted({r['iterations'] for r in b})}, "
          f"cost {sorted({round(r['cost'], 5) for r in b})}")
    return {"pedi_opt": a, "peer": b, "ratio_of_medians": ma / mb, "ratio_process": pa / pb, "pairwise_median": pair}


def compare_sequential(args) -> dict:
    """GR-001: the whole-kick NLP vs the sequential pipeline, alternating; prints the ratios."""
    problem = Path(args.gr001_problem)
    print(f"\n== {problem.name}: whole-kick NLP vs sequential pipeline, both cold solve_kick ({args.runs} runs each, "
          "alternating) ==")
    print(f"load average (1 / 5 min) before: {_load()}")
    a, b = alternate(lambda: run_pedi(problem, "nlp"), lambda: run_pedi(problem, "sequential"),
                     args.runs, args.warmup, _pedi_row, _pedi_row)
    print(f"load average (1 / 5 min) after:  {_load()}")
    ma, mb = _median(a, "solve_s"), _median(b, "solve_s")
    ca_, cb = _median(a, "solve_cpu_s"), _median(b, "solve_cpu_s")
    pair = statistics.median(y["solve_s"] / x["solve_s"] for x, y in zip(a, b, strict=True))
    its = sorted({"+".join(str(s["iterations"]) for s in r["nlp_solves"]) for r in a})
    print(f"median solve   nlp {_spread(a, 'solve_s')} s   sequential {_spread(b, 'solve_s')} s")
    print(f"median solve CPU   nlp {_spread(a, 'solve_cpu_s')} s   sequential {_spread(b, 'solve_cpu_s')} s")
    print(f"sequential / nlp (ratio of medians): wall {mb / ma:.2f}   CPU {cb / ca_:.2f}   (median of pairwise wall "
          f"ratios {pair:.2f}; "
          f"target >= 20 with <= 25 IPOPT iterations; nlp iterations {its})")
    print(f"status nlp {sorted({r['code'] for r in a})}, sequential {sorted({r['code'] for r in b})}")
    return {"nlp": a, "sequential": b, "ratio_of_medians": mb / ma, "pairwise_median": pair}


def main() -> int:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--compare", nargs="+", choices=("peer", "sequential"), default=["peer"],
                    help="peer: Talos whole kick vs Crocoddyl FDDP; sequential: GR-001 NLP vs --method sequential")
    ap.add_argument("--runs", type=int, default=5, help="counted runs of each side (medians reported)")
    ap.add_argument("--warmup", type=int, default=0,
                    help="uncounted runs of each side first (file caches; each run is a fresh process anyway)")
    ap.add_argument("--problem", default=None,
                    help="pedi_opt problem for --compare peer (default: problems/talos_free_kick.yaml of the "
                         "checkout whose pedi_opt is imported)")
    ap.add_argument("--gr001-problem", default=None,
                    help="problem for --compare sequential (default: problems/gr001_paper.yaml, as --problem)")
    ap.add_argument("--peer-dir", default=os.environ.get("CROCODDYL_KICK_DIR", str(DEFAULT_PEER_DIR)),
                    help="folder of the Crocoddyl kick peer (kick_talos.py; env CROCODDYL_KICK_DIR)")
    ap.add_argument("--peer-python", default=os.environ.get("CROC_PYTHON"),
                    help="Python of the peer's venv (crocoddyl 3.2.1, pin 4.0.0; env CROC_PYTHON)")
    ap.add_argument("--peer-args", nargs=argparse.REMAINDER, default=[],
                    help="the rest of the command line goes to kick_talos.py (e.g. --nthreads 1)")
    ap.add_argument("--compile", choices=("auto", "never"), default="auto",
                    help="pedi_opt's multibody sample functions (PEDI_OPT_COMPILE of the children): auto = the "
                         "compiled library from the user cache, compiled first (outside the timed runs) if it is not "
                         "there, as every solve after a robot's first one runs; never = CasADi's VM")
    ap.add_argument("--json", default=None, help="write every run's figures to this file")
    ap.add_argument("--child-pedi", help=argparse.SUPPRESS)
    ap.add_argument("--child-method", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--child-out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_pedi:
        rec = child_pedi(args.child_pedi, args.child_method)
        Path(args.child_out).write_text(json.dumps(rec, default=float))
        return 0
    if args.runs < 1 or args.warmup < 0:
        ap.error("--runs must be >= 1 and --warmup >= 0")
    if "peer" in args.compare:
        if not args.peer_python:
            ap.error("--compare peer needs --peer-python (or env CROC_PYTHON): the Python of the peer's venv")
        if not (Path(args.peer_dir) / "kick_talos.py").is_file():
            ap.error(f"--peer-dir {args.peer_dir}: no kick_talos.py there")
    import casadi
    import pinocchio

    args.problem = args.problem or str(code_root() / "problems" / "talos_free_kick.yaml")
    args.gr001_problem = args.gr001_problem or str(code_root() / "problems" / "gr001_paper.yaml")
    if args.compile == "auto":  # the compiled sample functions into the cache, outside the clock
        os.environ["PEDI_OPT_COMPILE"] = "wait"
        for path in ([args.problem] if "peer" in args.compare else []) + \
                ([args.gr001_problem] if "sequential" in args.compare else []):
            print(f"compiled sample functions for {Path(path).name}: ", end="", flush=True)
            print(sorted({s["sample_functions"] for s in run_pedi(Path(path), None)["nlp_solves"]}), flush=True)
    os.environ["PEDI_OPT_COMPILE"] = args.compile

    import pedi_opt

    print(f"machine: {_cpu_model()}, {os.cpu_count()} CPUs, {platform.platform()}; "
          f"python {platform.python_version()}, pedi_opt {getattr(pedi_opt, '__version__', '?')}, casadi "
          f"{casadi.__version__}, pinocchio {pinocchio.__version__}; PEDI_OPT_THREADS="
          f"{os.environ.get('PEDI_OPT_THREADS', 'default')}, PEDI_OPT_COMPILE={args.compile}")
    print(f"code: {code_state()}")
    out = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform()}, "code": code_state()}
    if "peer" in args.compare:
        out["peer"] = compare_peer(args)
        v = out["peer"]["peer"][0]["versions"]
        print(f"peer versions: crocoddyl {v.get('dist:crocoddyl')}, pin {v.get('dist:pin')}, "
              f"example-robot-data {v.get('dist:example-robot-data')}")
    if "sequential" in args.compare:
        out["sequential"] = compare_sequential(args)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
