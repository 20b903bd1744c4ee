"""Run a sweep: every case solved by an executor, stored as it finishes, with progress and a summary.

:func:`run_sweep` starts each case once its warm-start parent has finished
(:mod:`pedi_opt.sweep.cases`), appends its record to the store (:mod:`pedi_opt.sweep.store`)
and resumes a killed run with ``resume``; :func:`format_summary` prints the cases per status
and the slowest ones. The sweep file is described in :mod:`pedi_opt.sweep.spec`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from ..exceptions import ProblemFileError
from .cases import CORE_FIELDS, one_line
from .executors import make_executor
from .spec import Case, LoadedSweep, case_problem, inputs_str, manifest
from .store import SweepStore, check_records_for_plot

__all__ = [
    "format_summary",
    "run_sweep",
    "SweepResult",
]

# -- the run ----------------------------------------------------------------------------------------------
@dataclass
class SweepResult:
    """What a sweep run produced: every record (old and new), and what this run added."""

    outdir: Path
    records: list[dict]
    new: int
    wall_time_s: float
    executor: str = ""

    def counts(self) -> dict[str, int]:
        """Cases per status."""
        out: dict[str, int] = {}
        for r in self.records:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out



def _keep(rec: dict, metrics: Optional[list[str]]) -> dict:
    if metrics is None:
        return rec
    keep = set(CORE_FIELDS) | set(metrics) | {"solve_time_s", "worker"}
    return {k: v for k, v in rec.items() if k in keep}


def run_sweep(sweep: LoadedSweep, outdir: str | Path, executor=None, resume: bool = False, progress: bool = True,
              simulate: Optional[bool] = None, limit: Optional[int] = None,
              case_timeout: Optional[float] = None) -> SweepResult:
    """Solve every case of a sweep (or the unfinished ones, ``resume``) and store each as it ends.

    Args:
        sweep: From :func:`load_sweep`.
        outdir: Folder of the table (see :mod:`pedi_opt.sweep.store`).
        executor: From :func:`make_executor` (default: a local pool on every core); closed by the caller.
        resume: Keep the finished cases of OUTDIR and solve the rest.
        progress: A progress bar with rate and ETA on stderr.
        simulate: Also simulate every successful plan in MuJoCo (default: the sweep file's ``simulate``).
        limit: Stop after this many new cases (tests, trial runs); the rest stays for ``--resume``.
        case_timeout: Wall-clock limit of each case's solve [s] (its ``solver.time_limit``): a case that
            runs over is recorded ``failed`` with code ``time_limit`` and the sweep goes on.

    On an interrupt (KeyboardInterrupt, also raised by the CLI on SIGTERM) the executor is
    stopped at once, its running cases killed, and the exception re-raised; finished cases are kept.
    """
    t_start = time.perf_counter()
    store = SweepStore(outdir)
    done = {r["index"]: r for r in store.create(manifest(sweep), resume)}
    try:  # the finished cases must be records the summary and the plots can read, before any solve
        check_records_for_plot(list(done.values()), store.results_path)
    except ProblemFileError:
        store.undo_create()
        raise
    simulate = sweep.spec.simulate if simulate is None else simulate
    by_index = {c.index: c for c in sweep.cases}
    todo = sorted((c for c in sweep.cases if c.index not in done), key=lambda c: c.order)
    if limit is not None:
        todo = todo[:limit]
    own = executor is None
    executor = executor or make_executor("local")
    store.open_for_append()
    bar = _progress_bar(len(sweep.cases), list(done.values()), progress)
    in_flight: dict[Any, int] = {}
    waiting = list(todo)
    crashes: dict[int, int] = {}
    new = 0
    try:
        while waiting or in_flight:
            capacity = max(1, getattr(executor, "workers", 1)) + 1 - len(in_flight)
            for c in [c for c in waiting if c.parent is None or c.parent in done][:max(capacity, 0)]:
                waiting.remove(c)
                in_flight[executor.submit(_payload(sweep, c, done, by_index, store, simulate, case_timeout))] = c.index
            if not in_flight:  # parents outside ``limit``: nothing more can start
                break
            for fut in sorted(executor.wait_any(in_flight), key=lambda f: in_flight[f]):
                idx = in_flight.pop(fut)
                getattr(executor, "_futures", set()).discard(fut)
                try:
                    rec, state = fut.result()
                except Exception as err:  # - a dead worker (segfault, OOM) must not end the sweep
                    executor.restart_if_broken()
                    crashes[idx] = crashes.get(idx, 0) + 1
                    if crashes[idx] < 2:  # a pool breaks for every case in flight: give each a second try
                        waiting.insert(0, by_index[idx])
                        continue
                    rec, state = {"index": idx, "status": "failed", "code": "worker_died",
                                  "reason": f"worker died twice: {type(err).__name__}: {one_line(err)}"}, None
                rec = _annotate(rec, by_index[idx], sweep)
                store.append(_keep(rec, sweep.spec.metrics), state if rec["status"] == "success" else None)
                done[idx] = rec
                new += 1
                _tick(bar, rec)
        desc = executor.describe()
    except BaseException:  # interrupted (Ctrl-C, SIGTERM): stop the running cases, keep the table
        executor.close(kill=True)
        raise
    finally:
        store.close()
        store.release()
        if bar is not None:
            bar.close()
    if own:
        executor.close()
    return SweepResult(Path(outdir), store.records(), new, time.perf_counter() - t_start, desc)


def _annotate(rec: dict, case: Case, sweep: LoadedSweep) -> dict:
    prob = case_problem(sweep, case)
    rec = dict(rec)
    rec.update(inputs=case.inputs, goal=list(prob["goal"]["position"]), ball=list(prob["ball"]["position"]),
               approach_angle=prob["goal"]["approach_angle"])
    rec.setdefault("warm_start_from", None)
    return rec


def _payload(sweep: LoadedSweep, case: Case, done: dict, by_index: dict, store: SweepStore, simulate: bool,
             case_timeout: Optional[float] = None) -> dict:
    warm, source = None, None
    problem = case_problem(sweep, case)
    if case_timeout is not None:
        problem["solver"]["time_limit"] = float(case_timeout)
    mesh = (problem["motion"]["samples_per_phase"], problem["motion"]["control_points"])
    p = case.parent
    while p is not None:  # the nearest successful ancestor solved on this case's mesh
        if done.get(p, {}).get("status") == "success":
            st = store.read_state(p)
            lay = (st or {}).get("layout", {})
            if st is not None and (lay.get("samples_per_phase"), lay.get("control_points")) == mesh:
                warm, source = st, p
                break
        p = by_index[p].parent
    return {"index": case.index, "problem": problem, "warm": warm, "warm_start_from": source,
            "retry_cold": sweep.spec.retry_cold, "simulate": simulate}


class _LineProgress:
    """Progress for logs (stderr not a terminal): one line every ``every`` cases or 60 s."""

    def __init__(self, total: int, initial: int, every: int):
        self.total, self.n, self.every = total, initial, every
        self.t0, self.start, self.last = time.perf_counter(), initial, time.perf_counter()
        self.postfix = ""

    def set_postfix_str(self, text: str, refresh: bool = False) -> None:
        self.postfix = text

    def update(self, k: int) -> None:
        import sys

        self.n += k
        now = time.perf_counter()
        if (self.n - self.start) % self.every and self.n < self.total and now - self.last < 60:
            return
        self.last = now
        rate = (self.n - self.start) / max(now - self.t0, 1e-9)
        eta = (self.total - self.n) / rate if rate > 0 else float("nan")
        print(f"sweep: {self.n}/{self.total} cases, {rate:.3g} case/s, ETA {eta / 60:.1f} min, {self.postfix}",
              file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def _progress_bar(total: int, done: list[dict], enabled: bool):
    import sys

    if not enabled:
        return None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=total, initial=len(done), unit="case", dynamic_ncols=True, desc="sweep",
                   bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {rate_fmt} ETA {remaining} {postfix}")
    else:
        bar = _LineProgress(total, len(done), every=max(1, total // 50))
    bar.counts = {}
    for r in done:  # the counts include the cases finished before a --resume
        bar.counts[r["status"]] = bar.counts.get(r["status"], 0) + 1
    return bar


def _tick(bar, rec: dict) -> None:
    if bar is None:
        return
    bar.counts[rec["status"]] = bar.counts.get(rec["status"], 0) + 1
    bar.set_postfix_str(" ".join(f"{k} {v}" for k, v in sorted(bar.counts.items())), refresh=False)
    bar.update(1)


def format_summary(records: list[dict], n_cases: int, wall_time_s: Optional[float] = None, slowest: int = 5,
                   failures: int = 10) -> str:
    """Counts per status, the limiting constraints, the slowest cases and the failures with their reason."""
    counts: dict[str, int] = {}
    limits: dict[str, int] = {}
    for r in records:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
        if r["status"] == "infeasible":
            k = r.get("limiting_constraint") or "?"
            limits[k] = limits.get(k, 0) + 1
    lines = [f"cases: {len(records)} of {n_cases} finished"
             + ("" if wall_time_s is None else f" ({wall_time_s:.1f} s this run)")]
    lines.append("status: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    if limits:
        lines.append("infeasible, limited by: " + ", ".join(f"{k} {v}" for k, v in
                                                            sorted(limits.items(), key=lambda kv: -kv[1])))
    timed = sorted((r for r in records if r.get("solve_time_s") is not None), key=lambda r: -r["solve_time_s"])
    if timed:
        lines.append("slowest cases:")
        for r in timed[:slowest]:
            lines.append(f"  #{r['index']:<5d} {r['solve_time_s']:7.2f} s  {r['status']:<10} {inputs_str(r)}")
    bad = [r for r in records if r["status"] == "failed"]
    if bad:
        lines.append(f"failures ({len(bad)}):")
        for r in bad[:failures]:
            lines.append(f"  #{r['index']:<5d} {inputs_str(r)}: {r.get('reason', '')}")
        if len(bad) > failures:
            lines.append(f"  ... and {len(bad) - failures} more (see results.jsonl)")
    return "\n".join(lines)


