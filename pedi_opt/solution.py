"""Kick solutions: status codes, the result dataclass and its JSON form.

``solution.json`` is a stable interface: fields are added over time, never renamed.
"""

from __future__ import annotations

import enum
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .ballistics import BallLaunch
from .exceptions import ProblemFileError
from .impact_point import ImpactSolution

__all__ = ["KickSolution", "KickStatus", "SolveStatus", "read_solution_json", "write_json_atomic"]


class KickStatus(str, enum.Enum):
    """Why a kick plan succeeded or not; feasibility maps colour by it."""

    OK = "ok"
    GOAL_UNREACHABLE = "goal_unreachable"      # no parabola (ballistics)
    SPIN_UNATTAINABLE = "spin_unattainable"    # eq (20) not solvable inside the friction cone
    IMPACT_UNREACHABLE = "impact_unreachable"  # IK at impact fails
    NLP_INFEASIBLE = "infeasible"              # whole-kick NLP: constraints cannot hold
    MAX_ITER = "max_iter"
    RECHECK_FAILED = "recheck_failed"          # converged, goals attained, but the dense re-check found a violation
    SOLVER_FAILED = "failed"                   # IPOPT stopped on an error (restoration failure, bad numbers ...)


@dataclass
class SolveStatus:
    """Outcome of a solve, as written under ``status`` in solution.json.

    Attributes:
        success: True only when every constraint holds and every goal is attained.
        code: A :class:`KickStatus`.
        message: One human sentence saying what happened.
        method: "ball_only", "nlp" or "sequential".
        iterations: Solver iterations (IPOPT), summed over stages.
        solve_time_s: Wall time of the solve [s].
        extra: Further figures (max joint velocity, ZMP margin, landing error ...).
    """

    success: bool
    code: KickStatus
    message: str
    method: str = "ball_only"
    iterations: int = 0
    solve_time_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {
            "success": self.success,
            "code": self.code.value,
            "message": self.message,
            "method": self.method,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
        }
        d.update(self.extra)
        return d


@dataclass
class KickSolution:
    """Everything a solve produced.

    Attributes:
        problem_name: The problem's ``name``.
        ball: Launch state (paper eqs 1-7).
        impact: Impulse and impact point (eqs 19-25).
        status: Outcome.
        robot: Robot-side results (dict of plain values), or None for a ball-only solve.
        impact_robot: Robot-side impact fields merged into ``impact`` (toe velocity ...).
        trajectory: Whole-kick trajectory (dict of arrays), or None.
        problem: The validated problem as a plain dict, for reproducibility.
    """

    problem_name: str
    ball: BallLaunch
    impact: ImpactSolution
    status: SolveStatus
    robot: Optional[dict] = None
    impact_robot: dict = field(default_factory=dict)
    trajectory: Optional[dict] = None
    problem: Optional[dict] = None
    nlp_state: Optional[dict] = None

    def to_dict(self) -> dict:
        """The nested plain-JSON form of solution.json."""
        impact = self.impact.to_dict()
        impact.update(self.impact_robot)
        out = {
            "pedi_opt_version": _version(),
            "problem_name": self.problem_name,
            "status": self.status.to_dict(),
            "ball": self.ball.to_dict(),
            "impact": impact,
        }
        if self.robot is not None:
            out["robot"] = self.robot
        if self.trajectory is not None:
            out["trajectory"] = {k: _plain(v) for k, v in self.trajectory.items()}
        if self.problem is not None:
            out["problem"] = self.problem
        if self.nlp_state is not None:
            out["nlp_state"] = self.nlp_state
        return _plain(out)


def _version() -> str:
    from . import __version__

    return __version__


def _plain(x):
    """numpy -> JSON-able Python values, recursively."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, enum.Enum):
        return x.value
    return x


def write_json_atomic(path: str | Path, data: dict) -> None:
    """Write JSON so that a crash never leaves a half-written file under ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(data, fh, indent=2, allow_nan=True)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_solution_json(path: str | Path) -> dict:
    """Read a solution.json written by pedi_opt (raises a one-line ProblemFileError otherwise)."""
    path = Path(path)
    if not path.is_file():
        raise ProblemFileError(f"{path}: no such solution file")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ProblemFileError(f"{path}: not a valid solution file (JSON error: {err})") from None
    if not isinstance(data, dict) or "status" not in data or "ball" not in data:
        raise ProblemFileError(f"{path}: not a pedi_opt solution file (no 'status'/'ball' fields)")
    return data
