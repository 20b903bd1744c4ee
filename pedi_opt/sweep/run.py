"""Feasibility maps: solve many kick problems that differ in a few fields, and store every case.

A sweep file (YAML) names a base problem and the axes to vary::

    name: gr001_goal_map
    base_problem: ../gr001_paper.yaml      # relative to the sweep file
    axes:
      - {field: goal.approach_angle, values: [-0.5236, -0.2618, -0.0873]}
      - {field: goal.ahead, range: {start: 0.05, stop: 0.5, num: 10}}
      - {field: goal.side, range: {start: -0.2, stop: 0.2, num: 7}}
    combine: grid            # grid: every combination; zip: the i-th value of every axis
    set: {}                  # fixed overrides of the base problem, by dotted path
    metrics: [...]           # record fields to keep (default: all of METRICS)
    warm_start: true         # warm-start every case from its nearest solved neighbour
    retry_cold: false        # re-solve cold a warm-started case that did not succeed

Axis fields are dotted paths into the problem (``ball.mass``, ``motion.zmp_margin``,
``robot.name``, ``goal.position[2]``) or goal shorthands relative to the ball:
``goal.ahead`` / ``goal.side`` (offset along world x / y [m]), ``goal.distance`` (horizontal
distance [m]) and ``goal.direction`` (heading [rad]); ``goal.x/y/z`` are ``goal.position[i]``.

Determinism: every case's warm start comes from a fixed *parent* chosen from the case
grid alone (:func:`warm_start_parents`), and a case is only started once its parent has
finished, so a case's result does not depend on the number of workers, on the order in
which cases finish, or on a kill and ``--resume``.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .exceptions import PediOptError, ProblemFileError, UnreachableTarget
from .problem import (KickProblem, check_plain_data, format_validation_error, load_problem, problem_from_dict,
                      read_yaml)
from .sweep_store import SweepStore

__all__ = ["SweepSpec", "Case", "load_sweep", "expand_cases", "warm_start_parents", "solve_case", "run_sweep",
           "SweepResult", "format_summary", "atlas_lookup", "atlas_solve", "METRICS", "field_value", "apply_inputs"]

METRICS = (
    "gamma", "landing_error", "landing_error_ratio", "peak_joint_speed", "peak_speed_ratio", "peak_speed_joint",
    "min_zmp_margin", "max_torque_ratio", "toe_speed", "toe_velocity", "effective_mass", "impact_time",
    "kick_duration", "recovery_duration", "iterations", "samples_per_phase", "refinements", "violated", "at_limit",
    "limiting_constraint",
    "sim_landing_error", "sim_landing_error_ratio", "sim_apex_ratio", "sim_upright",
)
"""Per-case figures a sweep can keep (``metrics:`` in the sweep file). Units: m, rad/s, s, kg;
``*_ratio`` are dimensionless (peak/limit, error/planned distance)."""

CORE_FIELDS = ("index", "inputs", "goal", "ball", "approach_angle", "status", "code", "reason", "warm_start_from",
               "warm_started", "retried_cold", "limiting_constraint", "at_limit", "sim_error")
GOAL_SHORTHANDS = ("goal.ahead", "goal.side", "goal.distance", "goal.direction", "goal.x", "goal.y", "goal.z")
INFEASIBLE_CODES = ("infeasible", "goal_unreachable", "spin_unattainable", "impact_unreachable")
"""Codes of a kick that does not exist within the limits. ``recheck_failed`` (the NLP converged
and attained its goals, but the dense re-check found a violation), ``max_iter`` and ``failed``
are solver failures: the goal may still be reachable."""
NEIGHBOUR_WARM_IPOPT = {"mu_init": 0.1, "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
                        "warm_start_slack_bound_push": 1e-3, "warm_start_bound_frac": 1e-3,
                        "warm_start_slack_bound_frac": 1e-3}
"""IPOPT options for a warm start from a *neighbouring* case (another goal). The NLP's own warm
start (a re-solve of the same problem) starts at mu = 1e-9 barely off the bounds; for a moved goal
that took 73 iterations against 33-39 cold on GR-001, and these options (the usual barrier start,
the primal and dual point of the neighbour) took 20 (2 cm move)."""
AT_LIMIT = 0.99
"""A constraint counts as at its limit when it uses this fraction of its allowance."""
MAX_CASES = 100_000
"""Most cases a sweep file may expand to."""


# -- the sweep file ---------------------------------------------------------------------------------
class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RangeSpec(_Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` inclusive (or every ``step``)."""

    start: float = Field(allow_inf_nan=False)
    stop: float = Field(allow_inf_nan=False)
    num: Optional[int] = Field(None, ge=1, le=MAX_CASES, strict=True)
    step: Optional[float] = Field(None, gt=0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _one_of(self):
        if (self.num is None) == (self.step is None):
            raise ValueError("give exactly one of num and step")
        if self.step is not None and abs(self.stop - self.start) / self.step >= MAX_CASES:
            raise ValueError(f"step {self.step:g} gives more than {MAX_CASES} values")
        return self

    def values(self) -> list[float]:
        if self.num is not None:
            return [float(v) for v in np.linspace(self.start, self.stop, self.num)]
        n = int(math.floor(abs(self.stop - self.start) / self.step + 1e-9)) + 1
        sign = 1.0 if self.stop >= self.start else -1.0
        return [float(self.start + sign * i * self.step) for i in range(n)]


class AxisSpec(_Strict):
    """One axis: a field path and its values (a list, or a range)."""

    field: str = Field(description="dotted path into the problem, or a goal shorthand (see module docstring)")
    values: Optional[list[Union[float, str]]] = Field(None, min_length=1)
    range: Optional[RangeSpec] = None

    @model_validator(mode="after")
    def _one_of(self):
        if (self.values is None) == (self.range is None):
            raise ValueError(f"axis {self.field}: give exactly one of values and range")
        return self

    def points(self) -> list:
        return list(self.values) if self.values is not None else self.range.values()


class SweepSpec(_Strict):
    """A sweep file (see the module docstring)."""

    name: str = "sweep"
    description: str = ""
    base_problem: str = Field(description="problem file, relative to the sweep file")
    axes: list[AxisSpec] = Field(min_length=1)
    combine: Literal["grid", "zip"] = "grid"
    set: dict[str, Any] = Field(default_factory=dict, description="fixed overrides of the base problem")
    metrics: Optional[list[str]] = None
    warm_start: bool = True
    retry_cold: bool = False
    simulate: bool = False

    @model_validator(mode="after")
    def _check(self):
        names = [a.field for a in self.axes]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"axes: field {sorted(dup)[0]} given twice")
        if self.combine == "zip":
            lens = {len(a.points()) for a in self.axes}
            if len(lens) > 1:
                raise ValueError(f"axes: combine zip needs axes of equal length (got {sorted(lens)})")
        bad = [m for m in (self.metrics or []) if m not in METRICS]
        if bad:
            raise ValueError(f"metrics: unknown metric {bad[0]} (known: {', '.join(METRICS)})")
        n = math.prod(len(a.points()) for a in self.axes) if self.combine == "grid" else len(self.axes[0].points())
        if n > MAX_CASES:
            raise ValueError(f"axes: {n} cases; a sweep has at most {MAX_CASES}")
        return self


@dataclass
class Case:
    """One problem of a sweep.

    Attributes:
        index: Position in the expanded sweep (stable: the table's key).
        inputs: Axis field -> value of this case.
        coords: Position of the case: lattice index per numeric axis (grid), or values scaled by the axis span (zip).
        group: The values of the non-numeric axes (warm starts never cross groups).
        parent: Index of the case this one is warm-started from (None: cold start).
    """

    index: int
    inputs: dict[str, Any]
    coords: tuple[float, ...]
    group: tuple = ()
    parent: Optional[int] = None
    order: int = 0


@dataclass
class LoadedSweep:
    spec: SweepSpec
    base: KickProblem
    source: Path
    cases: list[Case] = field(default_factory=list)


def load_sweep(path: str | Path) -> LoadedSweep:
    """Read and check a sweep file, its base problem and every axis path; expand the cases.

    Raises:
        ProblemFileError: one line naming the file and the field that is wrong.
    """
    path = Path(path)
    data = read_yaml(path, "sweep")
    if not isinstance(data, dict):
        raise ProblemFileError(f"{path}: the file must hold a mapping of fields")
    check_plain_data(data, str(path))
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as err:
        raise ProblemFileError(format_validation_error(err, str(path))) from None
    base_path = (path.parent / spec.base_problem) if not Path(spec.base_problem).is_absolute() else Path(
        spec.base_problem)
    if not base_path.is_file():
        raise ProblemFileError(f"{path}: base_problem: no such problem file {base_path}")
    base = load_problem(base_path)
    if spec.set:
        try:
            base = problem_from_dict(apply_inputs(base.model_dump(), spec.set), source=f"{path}: set")
        except KeyError as err:
            raise ProblemFileError(f"{path}: set: {err.args[0]}") from None
    if base.robot is None or base.solver.method != "nlp":
        raise ProblemFileError(f"{path}: base_problem: a sweep solves every case with the whole-kick NLP: the "
                               f"problem needs a robot and solver.method nlp (got {base.solver.method})")
    fields = {_alias(a.field) for a in spec.axes}
    if "solver.method" in fields:
        raise ProblemFileError(f"{path}: axes: solver.method cannot vary: a sweep uses the whole-kick NLP")
    cart = fields & {"goal.ahead", "goal.side", "goal.position[0]", "goal.position[1]"}
    polar = fields & {"goal.distance", "goal.direction"}
    if cart and polar:
        raise ProblemFileError(f"{path}: axes: {sorted(cart)[0]} and {sorted(polar)[0]} both move the goal in the "
                               "ground plane; use offsets (ahead/side) or polar (distance/direction), not both")
    base_dict = base.model_dump()
    spec = _numeric_strings(spec, base_dict)
    for a in spec.axes:
        try:
            current = field_value(base_dict, a.field)
        except KeyError as err:
            raise ProblemFileError(f"{path}: axes: {err.args[0]}") from None
        for v in a.points():
            if isinstance(v, float) and not math.isfinite(v):
                raise ProblemFileError(f"{path}: axes: {a.field}: values must be finite (got {v})")
            if isinstance(current, (int, float)) and not isinstance(current, bool) and isinstance(v, str):
                raise ProblemFileError(f"{path}: axes: {a.field}: numeric field, got the string {v!r}")
            if isinstance(current, str) and not isinstance(v, str):
                raise ProblemFileError(f"{path}: axes: {a.field}: text field, got the number {v!r}")
    loaded = LoadedSweep(spec, base, path)
    loaded.cases = expand_cases(spec)
    for c in loaded.cases:  # every case is a valid problem before any is solved
        try:
            problem_from_dict(_case_problem(loaded, c), source=f"{path}: case {c.index} ({_inputs_str(c.__dict__)})")
        except KeyError as err:
            raise ProblemFileError(f"{path}: axes: {err.args[0]}") from None
    return loaded


def _numeric_strings(spec: SweepSpec, base: dict) -> SweepSpec:
    """YAML 1.1 reads ``1e-3`` as text: turn such values of numeric fields into numbers."""
    axes = []
    for a in spec.axes:
        try:
            current = field_value(base, a.field)
        except KeyError:
            axes.append(a)
            continue
        if a.values is not None and isinstance(current, (int, float)) and not isinstance(current, bool):
            vals = []
            for v in a.values:
                try:
                    vals.append(float(v) if isinstance(v, str) else v)
                except ValueError:
                    vals.append(v)  # reported as a string for a numeric field below
            a = a.model_copy(update={"values": vals})
        axes.append(a)
    return spec.model_copy(update={"axes": axes})


# -- field paths --------------------------------------------------------------------------------------
_PATH = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def _split(path: str) -> list:
    keys: list = []
    for part in path.split("."):
        m = _PATH.match(part)
        if m is None:
            if part.isdigit():
                keys.append(int(part))
                continue
            raise KeyError(f"{path}: not a field path")
        keys.append(m.group(1))
        if m.group(2) is not None:
            keys.append(int(m.group(2)))
    return keys


def _alias(path: str) -> str:
    return {"goal.x": "goal.position[0]", "goal.y": "goal.position[1]", "goal.z": "goal.position[2]"}.get(path, path)


def field_value(problem: dict, path: str):
    """The value of ``path`` in a problem dict (goal shorthands included).

    Raises:
        KeyError: with a one-line message when the path does not exist.
    """
    path = _alias(path)
    if path in GOAL_SHORTHANDS:
        pb, pg = np.asarray(problem["ball"]["position"], float), np.asarray(problem["goal"]["position"], float)
        d = pg - pb
        return float({"goal.ahead": d[0], "goal.side": d[1], "goal.distance": np.hypot(d[0], d[1]),
                      "goal.direction": np.arctan2(d[1], d[0])}[path])
    node: Any = problem
    for k in _split(path):
        if isinstance(k, int):
            if not isinstance(node, list) or k >= len(node):
                raise KeyError(f"{path}: no element {k}")
        elif not isinstance(node, dict) or k not in node:
            raise KeyError(f"{path}: no such field")
        node = node[k]
    if isinstance(node, (dict, list)):
        raise KeyError(f"{path}: not a single value (give an element, e.g. {path}[0])")
    return node


def _set(problem: dict, path: str, value) -> None:
    keys = _split(path)
    node: Any = problem
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value


def apply_inputs(problem: dict, inputs: dict[str, Any]) -> dict:
    """A copy of a problem dict with the inputs applied: plain paths, then goal offsets, then polar."""
    out = copy.deepcopy(problem)
    plain = {k: v for k, v in inputs.items() if _alias(k) not in GOAL_SHORTHANDS or k in ("goal.x", "goal.y", "goal.z")}
    for k, v in plain.items():
        field_value(out, k)  # raises KeyError on a bad path
        _set(out, _alias(k), v)
    pb = np.asarray(out["ball"]["position"], float)
    g = list(out["goal"]["position"])
    if "goal.ahead" in inputs:
        g[0] = float(pb[0] + inputs["goal.ahead"])
    if "goal.side" in inputs:
        g[1] = float(pb[1] + inputs["goal.side"])
    if "goal.distance" in inputs or "goal.direction" in inputs:
        d0 = np.asarray(g[:2]) - pb[:2]
        dist = float(inputs.get("goal.distance", np.hypot(*d0)))
        head = float(inputs.get("goal.direction", np.arctan2(d0[1], d0[0])))
        g[0], g[1] = float(pb[0] + dist * np.cos(head)), float(pb[1] + dist * np.sin(head))
    out["goal"]["position"] = g
    return out


# -- cases and their warm-start tree --------------------------------------------------------------------
def expand_cases(spec: SweepSpec) -> list[Case]:
    """The cases of a sweep, in a fixed order, with their warm-start parents."""
    pts = [a.points() for a in spec.axes]
    fields = [a.field for a in spec.axes]
    numeric = [all(not isinstance(v, str) for v in p) for p in pts]
    if spec.combine == "grid":
        idx = list(itertools.product(*[range(len(p)) for p in pts]))
    else:
        idx = [tuple([i] * len(pts)) for i in range(len(pts[0]))]
    cases = []
    for n, ii in enumerate(idx):
        inputs = {f: pts[a][i] for a, (f, i) in enumerate(zip(fields, ii, strict=True))}
        if spec.combine == "grid":  # lattice position
            coords = tuple(float(i) for a, i in enumerate(ii) if numeric[a])
        else:  # values scaled by their axis's span
            coords = tuple((float(pts[a][i]) - min(pts[a])) / ((max(pts[a]) - min(pts[a])) or 1.0)
                           for a, i in enumerate(ii) if numeric[a])
        group = tuple(pts[a][i] for a, i in enumerate(ii) if not numeric[a])
        cases.append(Case(n, inputs, coords, group))
    if spec.warm_start:
        warm_start_parents(cases)
    return cases


def warm_start_parents(cases: list[Case]) -> None:
    """Give every case a parent: its nearest neighbour that is closer to the group's centre.

    Per group (equal non-numeric inputs): the root is the case nearest the lattice centre;
    cases are ordered by their distance from the root (ties by index), and each case's parent
    is the nearest case before it in that order (ties: earliest). Depends on the grid only.
    """
    groups: dict[tuple, list[Case]] = {}
    for c in cases:
        groups.setdefault(c.group, []).append(c)
    order = 0
    for members in groups.values():
        X = np.array([c.coords for c in members], float).reshape(len(members), -1)
        centre = X.mean(axis=0) if X.size else np.zeros(0)
        d_centre = np.linalg.norm(X - centre, axis=1) if X.size else np.zeros(len(members))
        root = int(np.lexsort((np.arange(len(members)), d_centre))[0])
        d_root = np.linalg.norm(X - X[root], axis=1) if X.size else np.zeros(len(members))
        seq = np.lexsort((np.array([c.index for c in members]), d_root))
        for pos, k in enumerate(seq):
            c = members[k]
            c.order = order
            order += 1
            if pos == 0:
                c.parent = None
                continue
            prev = seq[:pos]
            d = np.linalg.norm(X[prev] - X[k], axis=1) if X.size else np.zeros(len(prev))
            c.parent = members[prev[int(np.argmin(d))]].index  # argmin: the earliest among ties


# -- one case -------------------------------------------------------------------------------------------
def solve_case(payload: dict) -> tuple[dict, Optional[dict]]:
    """Solve one case in a worker. Never raises: an error becomes a ``failed`` record.

    Args:
        payload: ``index``, ``problem`` (dict), ``warm`` (an ``nlp_state`` or None),
            ``warm_start_from``, ``retry_cold``, ``simulate``.

    Returns:
        (record, nlp_state or None). See :data:`METRICS` for the record's figures.
    """
    import os  # noqa: PLC0415

    t0 = time.perf_counter()
    rec: dict[str, Any] = {"index": payload["index"], "warm_start_from": payload.get("warm_start_from"),
                           "warm_started": False, "retried_cold": False, "worker": os.getpid()}
    state = None
    try:
        problem = problem_from_dict(payload["problem"], source=f"case {payload['index']}")
        sol, warm_used = _solve(problem, payload.get("warm"))
        rec["warm_started"] = warm_used
        its = 0
        if warm_used and not sol.status.success and payload.get("retry_cold"):
            cold, _ = _solve(problem, None)
            rec["retried_cold"] = True
            if _rank(_status_of(cold)) > _rank(_status_of(sol)):
                sol, its = cold, sol.status.iterations
            else:
                its = cold.status.iterations
        rec.update(_figures(problem, sol))
        rec["iterations"] += its  # every solve of the case
        state = sol.nlp_state
        if payload.get("simulate") and sol.status.success and sol.trajectory is not None:
            rec.update(_simulate(sol))
    except UnreachableTarget as err:
        rec.update(status="infeasible", code="impact_unreachable", reason=_one_line(err),
                   limiting_constraint="impact reach (IK)")
    except PediOptError as err:
        from .ballistics import GoalUnreachable  # noqa: PLC0415

        if isinstance(err, GoalUnreachable):
            rec.update(status="infeasible", code="goal_unreachable", reason=_one_line(err),
                       limiting_constraint="ballistics")
        else:
            rec.update(status="failed", code="error", reason=f"{type(err).__name__}: {_one_line(err)}")
    except Exception as err:  # noqa: BLE001 - a sweep records every error and goes on
        tb = traceback.extract_tb(err.__traceback__)
        where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
        rec.update(status="failed", code="error", reason=f"{type(err).__name__}: {_one_line(err)}{where}")
    rec["solve_time_s"] = time.perf_counter() - t0
    return rec, state


def _rank(status: str) -> int:
    return {"success": 2, "infeasible": 1}.get(status, 0)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__


def _solve(problem: KickProblem, warm: Optional[dict], progress: bool = False):
    from .solve import solve_kick  # noqa: PLC0415

    if warm:  # the problem's own IPOPT options win
        problem = problem.with_updates({"solver.ipopt": {**NEIGHBOUR_WARM_IPOPT, **problem.solver.ipopt}})
    sol = solve_kick(problem, warm_start={"nlp_state": warm} if warm else None, progress=progress)
    return sol, bool(warm) and bool(sol.status.extra.get("warm_start_fit"))


def _status_of(sol) -> str:
    """success / infeasible / failed of a solve (see :data:`INFEASIBLE_CODES`)."""
    if sol.status.success:
        return "success"
    return "infeasible" if sol.status.code.value in INFEASIBLE_CODES else "failed"


def _figures(problem: KickProblem, sol) -> dict:
    st = sol.status
    ex = st.extra
    code = st.code.value
    status = _status_of(sol)
    travel = float(np.hypot(*(np.asarray(problem.goal.position[:2]) - np.asarray(problem.ball.position[:2]))))
    toe = sol.impact_robot.get("toe_velocity")
    landing = ex.get("landing_error")
    out = {
        "status": status, "code": code, "reason": st.message, "iterations": int(st.iterations),
        "gamma": ex.get("gamma", float(sol.impact.gamma)), "landing_error": landing,
        "landing_error_ratio": None if landing is None else float(landing) / max(travel, 1e-9),
        "peak_joint_speed": ex.get("max_joint_velocity"), "peak_speed_ratio": ex.get("max_velocity_ratio"),
        "peak_speed_joint": ex.get("max_joint_velocity_joint"), "min_zmp_margin": ex.get("min_zmp_margin"),
        "max_torque_ratio": ex.get("max_joint_torque_ratio"),
        "toe_velocity": None if toe is None else [float(v) for v in np.ravel(toe)],
        "toe_speed": None if toe is None else float(np.linalg.norm(toe)),
        "effective_mass": (sol.robot or {}).get("effective_mass"), "impact_time": sol.impact_robot.get("time"),
        "kick_duration": ex.get("kick_duration"), "recovery_duration": ex.get("recovery_duration"),
        "violated": list(ex.get("violated_constraints", [])),
        "samples_per_phase": ex.get("samples_per_phase"), "refinements": len(ex.get("refinements", [])),
    }
    at = _at_limit(problem, out)
    out["at_limit"] = at
    if status == "success":
        out["limiting_constraint"] = None
    elif code == "spin_unattainable":
        out["limiting_constraint"] = "friction cone (spin)"
    elif code == "impact_unreachable":
        out["limiting_constraint"] = "impact reach (IK)"
    elif out["violated"]:
        out["limiting_constraint"] = out["violated"][0]
    elif at:
        out["limiting_constraint"] = at[0]
    else:
        out["limiting_constraint"] = "kinematics (joint and waist limits)" if status == "infeasible" else None
    return out


def _at_limit(problem: KickProblem, fig: dict) -> list[str]:
    """Constraints at their limit, most used first (dense Pinocchio re-check figures)."""
    use = []
    if fig.get("peak_speed_ratio") is not None:
        use.append((float(fig["peak_speed_ratio"]), "joint speed"))
    if fig.get("max_torque_ratio") is not None:
        use.append((float(fig["max_torque_ratio"]), "joint torque"))
    m = fig.get("min_zmp_margin")
    if m is not None:
        need = problem.motion.zmp_margin
        use.append((1.0 if m <= need + 2e-4 else 0.0, "ZMP (balance)"))
    use.sort(key=lambda u: -u[0])
    return [name for u, name in use if u >= AT_LIMIT]


def _simulate(sol) -> dict:
    from .simulate_solution import simulate_solution  # noqa: PLC0415

    try:
        rep = simulate_solution(sol, None, plots=False)
    except Exception as err:  # noqa: BLE001 - the plan stands; the simulation's failure is recorded
        return {"sim_error": f"{type(err).__name__}: {_one_line(err)}"}
    def num(key, scale=1.0):
        v = rep.get(key)
        return None if v is None or not np.isfinite(v) else float(v) * scale

    return {"sim_landing_error": num("landing_error"), "sim_landing_error_ratio": num("landing_error_pct", 0.01),
            "sim_apex_ratio": num("apex_ratio"),
            "sim_upright": None if rep.get("upright") is None else bool(rep["upright"])}


# -- executors ------------------------------------------------------------------------------------------
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PEDI_OPT_THREADS": "1"}
"""One thread per worker process, as Dask's nanny sets by default: besides avoiding
oversubscription, multithreaded BLAS sums in another order and changes the last digits of
a solve, and a sweep's table must not depend on the executor."""


class LocalExecutor:
    """A process pool on this machine (``spawn``: workers start clean, one case at a time each)."""

    def __init__(self, workers: int):
        import concurrent.futures as cf  # noqa: PLC0415
        import multiprocessing as mp  # noqa: PLC0415
        import os  # noqa: PLC0415

        # workers are spawned on demand and inherit the environment then: keep it set while the pool lives
        self._saved_env = {k: os.environ.get(k) for k in WORKER_ENV}
        os.environ.update(WORKER_ENV)
        self.workers = workers
        self._cf = cf
        self._pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))

    def submit(self, payload):
        return self._pool.submit(solve_case, payload)

    def wait_any(self, futures):
        done, _ = self._cf.wait(list(futures), return_when=self._cf.FIRST_COMPLETED)
        return done

    def restart_if_broken(self) -> None:
        """A worker that died (segfault, OOM killer) breaks the whole pool: start a new one."""
        import multiprocessing as mp  # noqa: PLC0415

        if getattr(self._pool, "_broken", False):
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"))

    def describe(self) -> str:
        return f"local process pool, {self.workers} worker(s)"

    def close(self, kill: bool = False):
        """Shut the pool down; ``kill``: terminate the workers now (an interrupted sweep)."""
        import os  # noqa: PLC0415

        if kill:
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=not kill, cancel_futures=True)
        for k, v in self._saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class DaskExecutor:
    """A Dask distributed cluster: ``scheduler`` address, or a LocalCluster of ``workers`` processes."""

    def __init__(self, scheduler: Optional[str], workers: int):
        try:
            from distributed import Client, LocalCluster  # noqa: PLC0415
        except ImportError:  # pragma: no cover - dask is a dependency
            raise PediOptError("--executor dask needs the 'distributed' package (pip install "
                               "'dask[distributed]')") from None
        self.cluster = None
        try:
            if scheduler:
                self.client = Client(scheduler, timeout="10s")
            else:
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            host="127.0.0.1", dashboard_address=None, env=dict(WORKER_ENV))
                self.client = Client(self.cluster)
        except (OSError, TimeoutError, ValueError) as err:
            raise PediOptError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({err})") from None
        self.scheduler = scheduler or self.client.scheduler.address
        self.workers = len(self.client.scheduler_info().get("workers", {})) or workers
        self._futures: set = set()

    def submit(self, payload):
        fut = self.client.submit(solve_case, payload, pure=False,
                                 key=f"pedi-opt-case-{payload['index']}-{time.monotonic_ns()}")
        self._futures.add(fut)
        return fut

    def wait_any(self, futures):
        from distributed import wait  # noqa: PLC0415

        return wait(list(futures), return_when="FIRST_COMPLETED").done

    def restart_if_broken(self) -> None:
        """Dask reschedules the cases of a lost worker itself."""

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {}))
        return f"Dask cluster at {self.scheduler}, {n} worker(s)"

    def close(self, kill: bool = False):
        """Disconnect (and stop the LocalCluster); ``kill``: cancel this sweep's running cases first."""
        if kill and self._futures:
            self.client.cancel(list(self._futures))
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(kind: str, workers: Optional[int] = None, scheduler: Optional[str] = None):
    """``"local"`` (process pool) or ``"dask"``; ``workers`` defaults to every core."""
    import os  # noqa: PLC0415

    n = workers or os.cpu_count() or 1
    if kind == "local":
        if scheduler:
            raise PediOptError("--scheduler needs --executor dask")
        return LocalExecutor(n)
    if kind == "dask":
        return DaskExecutor(scheduler, n)
    raise PediOptError(f"--executor: unknown executor {kind!r} (local or dask)")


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


def manifest(sweep: LoadedSweep) -> dict:
    """The sweep.json content: the spec, the base problem and the cases with their parents."""
    return {"spec": sweep.spec.model_dump(), "source": str(sweep.source), "base_problem": sweep.base.model_dump(),
            "cases": [{"index": c.index, "inputs": c.inputs, "parent": c.parent} for c in sweep.cases]}


def _case_problem(sweep: LoadedSweep, case: Case) -> dict:
    return apply_inputs(sweep.base.model_dump(), case.inputs)


def _keep(rec: dict, metrics: Optional[list[str]]) -> dict:
    if metrics is None:
        return rec
    keep = set(CORE_FIELDS) | set(metrics) | {"solve_time_s", "worker"}
    return {k: v for k, v in rec.items() if k in keep}


def run_sweep(sweep: LoadedSweep, outdir: str | Path, executor=None, resume: bool = False, progress: bool = True,
              simulate: Optional[bool] = None, limit: Optional[int] = None) -> SweepResult:
    """Solve every case of a sweep (or the unfinished ones, ``resume``) and store each as it ends.

    Args:
        sweep: From :func:`load_sweep`.
        outdir: Folder of the table (see :mod:`pedi_opt.sweep_store`).
        executor: From :func:`make_executor` (default: a local pool on every core); closed by the caller.
        resume: Keep the finished cases of OUTDIR and solve the rest.
        progress: A progress bar with rate and ETA on stderr.
        simulate: Also simulate every successful plan in MuJoCo (default: the sweep file's ``simulate``).
        limit: Stop after this many new cases (tests, trial runs); the rest stays for ``--resume``.

    On an interrupt (KeyboardInterrupt, also raised by the CLI on SIGTERM) the executor is
    stopped at once, its running cases killed, and the exception re-raised; finished cases are kept.
    """
    t_start = time.perf_counter()
    store = SweepStore(outdir)
    done = {r["index"]: r for r in store.create(manifest(sweep), resume)}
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
                in_flight[executor.submit(_payload(sweep, c, done, by_index, store, simulate))] = c.index
            if not in_flight:  # parents outside ``limit``: nothing more can start
                break
            for fut in sorted(executor.wait_any(in_flight), key=lambda f: in_flight[f]):
                idx = in_flight.pop(fut)
                getattr(executor, "_futures", set()).discard(fut)
                try:
                    rec, state = fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker (segfault, OOM) must not end the sweep
                    executor.restart_if_broken()
                    crashes[idx] = crashes.get(idx, 0) + 1
                    if crashes[idx] < 2:  # a pool breaks for every case in flight: give each a second try
                        waiting.insert(0, by_index[idx])
                        continue
                    rec, state = {"index": idx, "status": "failed", "code": "worker_died",
                                  "reason": f"worker died twice: {type(err).__name__}: {_one_line(err)}"}, None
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
    prob = _case_problem(sweep, case)
    rec = dict(rec)
    rec.update(inputs=case.inputs, goal=list(prob["goal"]["position"]), ball=list(prob["ball"]["position"]),
               approach_angle=prob["goal"]["approach_angle"])
    rec.setdefault("warm_start_from", None)
    return rec


def _payload(sweep: LoadedSweep, case: Case, done: dict, by_index: dict, store: SweepStore, simulate: bool) -> dict:
    warm, source = None, None
    problem = _case_problem(sweep, case)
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
        import sys  # noqa: PLC0415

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
    import sys  # noqa: PLC0415

    if not enabled:
        return None
    if sys.stderr.isatty():
        from tqdm import tqdm  # noqa: PLC0415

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
            lines.append(f"  #{r['index']:<5d} {r['solve_time_s']:7.2f} s  {r['status']:<10} {_inputs_str(r)}")
    bad = [r for r in records if r["status"] == "failed"]
    if bad:
        lines.append(f"failures ({len(bad)}):")
        for r in bad[:failures]:
            lines.append(f"  #{r['index']:<5d} {_inputs_str(r)}: {r.get('reason', '')}")
        if len(bad) > failures:
            lines.append(f"  ... and {len(bad) - failures} more (see results.jsonl)")
    return "\n".join(lines)


def _inputs_str(r: dict) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.get("inputs", {}).items())


# -- atlas: warm starts from a stored sweep ------------------------------------------------------------------
def atlas_lookup(outdir: str | Path, problem: KickProblem) -> tuple[Optional[dict], Optional[dict]]:
    """The stored NLP state of the solved sweep case nearest to ``problem``, and that case's record.

    Distance: over the sweep's numeric axes, each scaled by its span (non-numeric axes must
    match). Cases whose state does not fit the problem's NLP are skipped by the NLP itself.

    Returns:
        (nlp_state, record), or (None, None) when the sweep has no solved case.

    Raises:
        ProblemFileError: OUTDIR is not a sweep folder.
    """
    store = SweepStore(outdir)
    man = store.load_manifest()
    axes = man["spec"]["axes"]
    pd = problem.model_dump()
    recs = [r for r in store.records() if r["status"] == "success"]
    states = {r["index"]: store.read_state(r["index"]) for r in recs}
    recs = [r for r in recs if states[r["index"]] is not None]  # a deleted or corrupt state: the next nearest
    best, best_d = None, math.inf
    spans = {}
    for a in axes:
        pts = AxisSpec.model_validate(a).points()
        spans[a["field"]] = (max(pts) - min(pts)) if all(not isinstance(v, str) for v in pts) else None
    for r in recs:
        d2 = 0.0
        for f, span in spans.items():
            mine = field_value(pd, f)
            theirs = r["inputs"][f]
            if span is None:
                if mine != theirs:
                    d2 = math.inf
                    break
            else:
                d2 += ((mine - theirs) / (span or 1.0)) ** 2
        if d2 < best_d:
            best, best_d = r, d2
    if best is None:
        return None, None
    return states[best["index"]], dict(best, atlas_distance=math.sqrt(best_d))


def atlas_solve(problem: KickProblem, outdir: str | Path, progress: bool = False):
    """Solve ``problem`` warm-started from the nearest solved case of the sweep in ``outdir``.

    The problem is solved on the stored case's mesh (``control_points``, ``samples_per_phase``)
    when it differs, so that the case's state fits; ``status.extra["atlas_mesh_adopted"]`` says so.

    Returns:
        (KickSolution, the sweep record used, with ``atlas_distance``). The solution's
        ``status.extra["atlas_case"]`` names the case and ``atlas_warm_started`` says whether
        its state fitted the NLP (another robot falls back to a cold start).

    Raises:
        ProblemFileError: OUTDIR is not a sweep folder, or it has no solved case.
    """
    state, case = atlas_lookup(outdir, problem)
    if state is None:
        raise ProblemFileError(f"{outdir}: the sweep has no solved case to start from")
    lay = state.get("layout", {})
    mesh = {"motion.samples_per_phase": lay.get("samples_per_phase"),
            "motion.control_points": lay.get("control_points")}
    adopted = {k: v for k, v in mesh.items() if v is not None and v != field_value(problem.model_dump(), k)}
    if adopted:  # solve on the stored case's mesh, so that its state fits
        problem = problem.with_updates(adopted)
    sol, used = _solve(problem, state, progress=progress)
    sol.status.extra.update({"atlas_case": case["index"], "atlas_distance": case["atlas_distance"],
                             "atlas_warm_started": used, "atlas_mesh_adopted": adopted})
    return sol, case
