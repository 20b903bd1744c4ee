"""Kick problems: the YAML schema, its validation, and the typed problem object.

A problem file says *what* to kick where (ball, goal, robot stance) and, separately,
*how* (motion transcription) and *with what* (solver options). Units are SI and
radians everywhere: metres, kilograms, seconds, newtons, rad, rad/s.

Validation is strict: unknown keys, missing fields, wrong types and physically
impossible values are each reported as a one-line :class:`ProblemFileError` that
names the file and the field (``problems/x.yaml: ball.mass: must be > 0 (got -1)``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .exceptions import ProblemFileError

__all__ = ["KickProblem", "load_problem", "problem_from_dict", "format_validation_error"]

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class BallSpec(_Strict):
    """The ball (paper Section X). All SI."""

    radius: PositiveFloat = Field(description="ball radius r [m]")
    mass: PositiveFloat = Field(description="ball mass m_B [kg]")
    rho: Annotated[float, Field(gt=0, le=1)] = Field(0.4, description="construction coefficient, I_B = rho m r^2 [-]")
    friction: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(description="static friction foot-ball mu_s [-]")
    restitution: Annotated[float, Field(ge=0, le=1)] = Field(description="coefficient of restitution e [-]")
    position: Vec3 = Field(description="ball centre at rest P_B0 [m], world frame")

    @field_validator("position")
    @classmethod
    def _finite(cls, v):
        if not all(math.isfinite(x) for x in v):
            raise ValueError("must be finite")
        return v


class GoalSpec(_Strict):
    """Where and how the ball must arrive (paper Section III)."""

    position: Vec3 = Field(description="goal P_G [m], world frame")
    approach_angle: Annotated[float, Field(gt=-math.pi / 2, lt=math.pi / 2)] = Field(
        description="theta_mf: angle of the ball's velocity at the goal above the horizontal [rad]; "
        "must be below the line of sight from ball to goal"
    )
    angular_velocity: Vec3 = Field([0.0, 0.0, 0.0], description="omega_f, spin at the goal [rad/s], world frame")


class ImpactSpec(_Strict):
    """Goal-attain weights of the impact-coordinate problem (eq 20)."""

    weights: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)] = [1.0, 1.0, 1.0]


class RobotSpec(_Strict):
    """The robot and its stance (paper Sections VI and X)."""

    name: str = Field(description="robot name (models/robots/NAME.yaml) or path to a robot description yaml")
    support_foot: Vec3 = Field(description="support sole centre P_S [m], world frame")
    support_foot_yaw: FiniteFloat = Field(0.0, description="support foot yaw [rad]")
    waist_at_impact: Optional[Vec3] = Field(None, description="waist position at impact P_C [m]; null = free (nlp)")
    waist_rpy: Vec3 = Field([0.0, 0.0, 0.0], description="waist roll, pitch, yaw at impact [rad]")
    kicking_toe_start: Vec3 = Field(description="kicking toe at rest before the kick P_RP0 [m], world frame")
    kicking_foot_rpy: Vec3 = Field([0.0, 0.0, 0.0], description="kicking foot roll, pitch, yaw at impact [rad]")
    impact_model: Literal["fixed_support", "floating_base"] = Field(
        "fixed_support", description="support foot rigidly fixed (paper) or floating base with a bilateral contact"
    )


class Interval(_Strict):
    """A duration free between ``min`` and ``max`` [s], with an initial guess."""

    min: PositiveFloat
    max: PositiveFloat
    initial: Optional[PositiveFloat] = None

    @model_validator(mode="after")
    def _ordered(self):
        if self.min > self.max:
            raise ValueError(f"min ({self.min}) must not exceed max ({self.max})")
        if self.initial is not None and not (self.min <= self.initial <= self.max):
            raise ValueError(f"initial ({self.initial}) must lie in [min, max] = [{self.min}, {self.max}]")
        return self

    @property
    def guess(self) -> float:
        """Initial guess [s]: ``initial`` or the middle of the interval."""
        return self.initial if self.initial is not None else 0.5 * (self.min + self.max)


class GoalWeights(_Strict):
    """Goal-attain weights of the ball goals in the whole-kick NLP: error allowed per unit gamma."""

    landing: PositiveFloat = Field(0.01, description="landing error allowed per unit gamma [m]")
    approach_angle: PositiveFloat = Field(0.01, description="approach-angle error allowed per unit gamma [rad]")


class MotionSpec(_Strict):
    """Whole-kick motion: phases, transcription and robot-side constraints."""

    kick_duration: Interval = Interval(min=0.1, max=0.6, initial=0.3)
    recovery_duration: Interval = Interval(min=0.1, max=0.8, initial=0.4)
    control_points: Annotated[int, Field(ge=4, le=200)] = Field(10, description="B-spline control points per phase")
    samples_per_phase: Annotated[int, Field(ge=4, le=1000)] = Field(12, description="constraint samples per phase")
    zmp_margin: Annotated[float, Field(ge=0)] = Field(0.002, description="ZMP margin inside the support sole [m]")
    velocity_limit_scale: Annotated[float, Field(gt=0, le=1)] = Field(1.0, description="fraction of joint speed limits")
    ball_clearance: Annotated[float, Field(ge=0)] = Field(0.0, description="toe clearance from the ball before impact [m]")
    ground_clearance: Annotated[float, Field(ge=0)] = Field(
        0.002, description="kicking sole height above the floor mid-phase, ramping to 0 as s^3 at the phase ends [m]")
    ground_friction: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        0.7, description="friction coefficient support foot - floor [-]")
    goal_weights: GoalWeights = GoalWeights()
    max_waist_tilt: Annotated[float, Field(gt=0, lt=1.5)] = Field(
        0.2, description="largest tilt of the waist from the vertical over the motion [rad]")
    max_waist_yaw: Annotated[float, Field(gt=0, lt=1.5)] = Field(
        0.35, description="largest waist yaw relative to the support foot over the motion [rad]")


class SolverSpec(_Strict):
    """How to solve: method and IPOPT options."""

    method: Literal["nlp", "sequential", "impact"] = Field(
        "nlp", description="nlp: whole kick as one NLP; sequential: the paper's pipeline; "
        "impact: robot configuration and toe velocity at the impact only (no motion)")
    ipopt: dict[str, Any] = Field(default_factory=dict, description="IPOPT options, e.g. {max_iter: 500, tol: 1e-8}")
    sequential_tolerance: PositiveFloat = Field(1e-4, description="waist convergence of the sequential loop [m]")
    sequential_max_iterations: Annotated[int, Field(ge=1, le=100)] = 10


class KickProblem(_Strict):
    """A whole kick problem, as read from a problem file."""

    name: str = "kick"
    description: str = ""
    gravity: PositiveFloat = Field(9.81, description="gravity's acceleration g [m/s^2], acting along -Z")
    ball: BallSpec
    goal: GoalSpec
    impact: ImpactSpec = ImpactSpec()
    robot: Optional[RobotSpec] = None
    motion: MotionSpec = MotionSpec()
    solver: SolverSpec = SolverSpec()

    @model_validator(mode="after")
    def _physically_possible(self):
        pb = np.array(self.ball.position)
        pg = np.array(self.goal.position)
        d = pg - pb
        if np.linalg.norm(d) < 1e-9:
            raise ValueError("goal.position: equals ball.position; the goal must differ from the ball")
        horizontal = float(np.hypot(d[0], d[1]))
        if horizontal < 1e-9:
            raise ValueError("goal.position: directly above or below the ball (horizontal distance 0); no kick reaches it")
        sight = math.atan2(d[2], horizontal)
        if not self.goal.approach_angle < sight:
            raise ValueError(
                f"goal.approach_angle: {self.goal.approach_angle:.6g} rad is not below the line of sight "
                f"{sight:.6g} rad from ball to goal"
            )
        return self

    def with_updates(self, updates: dict[str, Any]) -> "KickProblem":
        """A copy with dotted-path fields replaced, e.g. ``{"goal.position": [0.3, 0, 0.02]}``, re-validated."""
        data = self.model_dump()
        for path, value in updates.items():
            node = data
            keys = path.split(".")
            for k in keys[:-1]:
                if not isinstance(node, dict) or k not in node:
                    raise ProblemFileError(f"{path}: no such field")
                node = node[k]
            if keys[-1] not in node:
                raise ProblemFileError(f"{path}: no such field")
            node[keys[-1]] = value
        return problem_from_dict(data, source="<updated problem>")


def format_validation_error(err: ValidationError, source: str) -> str:
    """One line: ``SOURCE: FIELD: what is wrong (got VALUE)``, first error first."""
    errors = err.errors()
    e = errors[0]
    loc = ".".join(str(p) for p in e["loc"])
    kind = e["type"]
    if kind == "extra_forbidden":
        what = "unknown field"
    elif kind == "missing":
        what = "required field missing"
    elif kind == "value_error":
        msg = str(e["msg"]).removeprefix("Value error, ")
        if not loc and ":" in msg:  # model-level check that already names its field
            loc, msg = msg.split(":", 1)
            msg = msg.strip()
        what = msg
    else:
        what = str(e["msg"])
        if "input" in e and not isinstance(e["input"], dict):
            what += f" (got {e['input']!r})"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    field = f"{loc}: " if loc else ""
    return f"{source}: {field}{what}{more}"


def problem_from_dict(data: Any, source: str = "<dict>") -> KickProblem:
    """Validate a plain dict as a :class:`KickProblem` (raises :class:`ProblemFileError`)."""
    if not isinstance(data, dict):
        raise ProblemFileError(f"{source}: the file must hold a mapping of fields, got {type(data).__name__}")
    try:
        return KickProblem.model_validate(data)
    except ValidationError as err:
        raise ProblemFileError(format_validation_error(err, source)) from None


def load_problem(path: str | Path) -> KickProblem:
    """Read and validate a problem YAML file.

    Raises:
        ProblemFileError: missing or unreadable file, YAML syntax error, or invalid field.
    """
    path = Path(path)
    return problem_from_dict(read_yaml(path, "problem"), source=str(path))


def read_yaml(path: str | Path, kind: str = "problem") -> Any:
    """The parsed YAML of a ``kind`` file (problem, sweep ...).

    Raises:
        ProblemFileError: one line: missing or unreadable file, or a YAML syntax error with its line.
    """
    path = Path(path)
    if not path.is_file():
        raise ProblemFileError(f"{path}: no such {kind} file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ProblemFileError(f"{path}: not valid YAML{where}: {getattr(err, 'problem', err)}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ProblemFileError(f"{path}: cannot be read: {err}") from None
