r"""Numeric validation of a kick trajectory with Pinocchio (independent of any planner).

:func:`evaluate_trajectory` re-checks ANY kick trajectory - from the whole-kick NLP, the
sequential baseline or elsewhere - with plain Pinocchio numerics (``pin.rnea``,
``pin.framesForwardKinematics``, ``pin.computeFrameJacobian``, ``pin.crba``); it never uses
the planner's symbolic model, so it catches modelling errors as well as violated
constraints.  :func:`format_status` prints the worst value of every constraint in its own
unit with an OK / VIOLATED flag.

Trajectory convention (shared with the NLP), a dict of numpy arrays in the FULL model's
Pinocchio convention:

``t``            (N,) sample times [s], ``t[0] = 0``.
``q``            (N, nq) configurations; ``q[:, :7]`` free-flyer base ``[x y z qx qy qz qw]``
                 in the world frame, ``q[:, 7:]`` joints in ``joint_names`` order [rad].
``v``            (N, nv) velocities (base twist in the base LOCAL frame, as Pinocchio).
``a``            (N, nv) accelerations (``d v / dt``).
``joint_names``  names of the joints of ``q[:, 7:]``; must equal ``robot.joint_names``.
``impact_index`` (optional) sample of the impact: ``q[impact_index]`` is the impact
                 configuration and ``v[impact_index]``, ``a[impact_index]`` are the
                 PRE-impact velocity and acceleration (end of the kick phase).  The recovery
                 phase is ``impact_index + 1 ...``; its first point is ``q[impact_index]``.
``impact_time``  (optional) ``t[impact_index]`` [s].
``v_post_impact`` (optional, nv) velocity just after the impact (impact model), not a sample.

If ``v`` / ``a`` are missing they are computed by :func:`finite_differences` (second-order,
separately in each phase so the impact's velocity jump is not smeared).

Single-support model: the kicking foot carries no load during the whole trajectory.  The
support contact wrench follows from the RNEA base wrench (the 6 unactuated rows):
``J_c,b^T lambda = tau_rnea[:6]``, the joint torques are ``tau_j = tau_rnea[6:] -
J_c,j^T lambda`` (``J_c`` the LOCAL_WORLD_ALIGNED support-sole Jacobian, so ``lambda`` is
the force and the moment about the sole origin, world axes).  The ZMP is that of the RNEA
base wrench mapped to the world (``oMi[1].act``), on the plane at the support-sole height.

Units: m, s, rad, N, N m; relative errors are dimensionless.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from .ball_contact import ball_impact_functions
from .ballistics import ball_position, solve_launch
from .exceptions import PediOptError
from .impact_point import solve_impact_point
from .rbd import zmp_from_wrench
from .robot import RobotModel
from .robot_impact import inverse_inertia_fixed_support, inverse_inertia_floating_base, toe_velocity

__all__ = [
    "DEFAULT_TOLERANCES",
    "ball_launch_from_toe_velocity",
    "evaluate_trajectory",
    "finite_differences",
    "format_status",
    "impact_data",
    "landing_error",
    "rectangle_signed_distance",
    "required_toe_velocity",
    "zmp_trajectory",
]

#: Thresholds of the OK / VIOLATED flags (override with ``evaluate_trajectory(tolerances=)``).
DEFAULT_TOLERANCES: dict[str, float] = {
    "velocity_ratio": 1.0,  # |v| / limit <= 1
    "torque_ratio": 1.0,  # |tau| / limit <= 1
    "zmp_margin": 0.0,  # m, ZMP inside the support sole
    "normal_force": 0.0,  # N, support sole pushes (> 0)
    "ground_friction": 0.7,  # support friction coefficient (the problem's motion.ground_friction if set)
    "support_drift": 1e-6,  # m
    "support_drift_angle": 1e-6,  # rad
    "sole_height": -1e-6,  # m, lowest kicking-sole corner above the ground
    "position_limit": 1e-9,  # rad
    "toe_position": 1e-4,  # m, toe vs impact point
    "toe_velocity": 0.02,  # relative error of the pre-impact toe velocity
    "ball_clearance": -1e-6,  # m, kicking foot vs ball before the impact
    "ball_clearance_at_impact": -1e-6,  # m, no other part of the sole inside the ball at impact
    "landing": 0.005,  # fraction of the ball's horizontal travel, landing point vs goal (0.5 %)
}

_SOLE_FRAME_TOL = 1e-12


# --------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------


def rectangle_signed_distance(x: float, y: float, rect) -> float:
    """Signed distance of a point to the edge of a sole rectangle, positive inside [m].

    Inside it is the distance to the nearest edge; outside it is minus the Euclidean
    distance to the rectangle.

    Args:
        x, y: Point in the sole frame [m].
        rect: Object with ``x_min, x_max, y_min, y_max`` [m] (a SoleRectangle).
    """
    dx = max(rect.x_min - x, 0.0, x - rect.x_max)
    dy = max(rect.y_min - y, 0.0, y - rect.y_max)
    if dx > 0.0 or dy > 0.0:
        return -math.hypot(dx, dy)
    return min(x - rect.x_min, rect.x_max - x, y - rect.y_min, rect.y_max - y)


def _phases(n: int, impact_index: int | None) -> list[tuple[int, int]]:
    """Index ranges [start, stop) of the phases for the finite differences."""
    if impact_index is None or impact_index <= 0 or impact_index >= n - 1:
        return [(0, n)]
    return [(0, impact_index + 1), (impact_index, n)]


def finite_differences(model: pin.Model, t, q, impact_index: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations of sampled configurations by finite differences.

    Second order (``numpy.gradient``, central inside, one-sided second order at the ends) on
    the tangent coordinates ``pin.difference(q[0], q[k])`` of each phase.  With an
    ``impact_index`` the kick phase ``[0, impact_index]`` and the recovery phase
    ``[impact_index, N-1]`` are differentiated separately; the impact sample keeps the
    kick-phase (pre-impact) values.  Exact for a base of constant orientation; for a rotating
    base the tangent coordinates are a (second-order accurate) approximation.

    Args:
        model: Pinocchio model.
        t: Sample times [s], shape (N,), strictly increasing (need not be uniform).
        q: Configurations, shape (N, nq).
        impact_index: Impact sample, or ``None`` for a single phase.

    Returns:
        ``(v, a)``, each of shape (N, nv); ``v`` in rad/s (base: m/s, rad/s local frame).
    """
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    n = len(t)
    v = np.zeros((n, model.nv))
    a = np.zeros((n, model.nv))
    for k, (s, e) in enumerate(_phases(n, impact_index)):
        x = np.array([pin.difference(model, q[s], q[i]) for i in range(s, e)])
        ts = t[s:e]
        order = 2 if e - s >= 3 else 1
        vs = np.gradient(x, ts, axis=0, edge_order=order)
        as_ = np.gradient(vs, ts, axis=0, edge_order=order)
        first = s if k == 0 else s + 1  # the impact sample keeps the pre-impact values
        v[first:e] = vs[first - s :]
        a[first:e] = as_[first - s :]
    return v, a


def _get(obj, key, default=None):
    if obj is None:
        return default
    if isinstance(obj, Mapping):
        return obj.get(key, default)
    return getattr(obj, key, default)


def impact_data(problem, impact=None) -> dict:
    """Impact point, normal, impulse and impact coordinates as plain arrays.

    Args:
        problem: The KickProblem.
        impact: An ImpactSolution, its ``to_dict()``, or any mapping with ``point``,
            ``normal``, ``impulse``, ``phi0``, ``theta0`` (optionally ``v0``); ``None``
            recomputes them from the problem (ballistics + goal-attain impact point).

    Returns:
        dict with ``point`` (3,) [m], ``normal`` (3,), ``impulse`` (3,) [N s], ``phi0``,
        ``theta0`` [rad], ``v0`` (3,) [m/s] or ``None``.
    """
    b = problem.ball
    v0 = _get(impact, "v0")
    if impact is None:
        launch = solve_launch(b.position, problem.goal.position, problem.goal.approach_angle,
                              problem.goal.angular_velocity, problem.gravity)
        impact = solve_impact_point(launch.v0, launch.omega0, b.position, b.mass, b.radius, b.rho,
                                    b.friction, problem.impact.weights)
        v0 = launch.v0
    out = {
        "point": np.asarray(_get(impact, "point"), float).reshape(3),
        "normal": np.asarray(_get(impact, "normal"), float).reshape(3),
        "impulse": np.asarray(_get(impact, "impulse"), float).reshape(3),
        "phi0": float(_get(impact, "phi0")),
        "theta0": float(_get(impact, "theta0")),
        "v0": None if v0 is None else np.asarray(v0, float).reshape(3),
    }
    return out


def _impact_matrices(robot: RobotModel, q: np.ndarray):
    """M (symmetrised, with armature), J_toe (3, nv) and J_c (6, nv), LOCAL_WORLD_ALIGNED."""
    return robot.impact_matrices(q)


def _ball_inverse_inertia(problem, phi0: float, theta0: float) -> np.ndarray:
    b = problem.ball
    q_B = [*b.position, phi0, theta0, 0.0]
    return np.array(ball_impact_functions()["N_B"](q_B, b.mass, b.radius, b.rho), float)


def required_toe_velocity(robot: RobotModel, q_impact, problem, impact, *, model: str | None = None,
                          form: str = "sticking") -> dict:
    """The toe velocity v_RP the impact needs at ``q_impact``, recomputed numerically (eqs 28-33).

    Args:
        robot: The robot.
        q_impact: Impact configuration, shape (nq,).
        problem: The KickProblem (ball mass, radius, rho, restitution e).
        impact: Output of :func:`impact_data` (or anything it accepts).
        model: ``"fixed_support"`` or ``"floating_base"``; default the problem's
            ``robot.impact_model`` (they are mathematically equal).
        form: ``"sticking"`` (default) or ``"paper"``, see :func:`robot_impact.toe_velocity`.

    Returns:
        dict with ``v_RP`` (3,) [m/s], ``N_R``, ``N_B`` (3, 3) [1/kg], ``M`` (nv, nv),
        ``J_toe`` (3, nv), ``J_c`` (6, nv).
    """
    imp = impact_data(problem, impact)
    q_impact = np.asarray(q_impact, float)
    M, J_toe, J_c = _impact_matrices(robot, q_impact)
    which = model or (problem.robot.impact_model if problem.robot is not None else "fixed_support")
    if which == "fixed_support":
        N_R = inverse_inertia_fixed_support(M, J_toe, J_c)
    elif which == "floating_base":
        N_R = inverse_inertia_floating_base(M, J_toe, J_c)
    else:
        raise PediOptError(f"impact model must be 'fixed_support' or 'floating_base', got {which!r}")
    N_R = np.asarray(N_R, float)
    N_B = _ball_inverse_inertia(problem, imp["phi0"], imp["theta0"])
    v_rp = np.asarray(toe_velocity(imp["impulse"], imp["normal"], N_R, N_B, problem.ball.restitution, form=form), float)
    return {"v_RP": v_rp.reshape(3), "N_R": N_R, "N_B": N_B, "M": M, "J_toe": J_toe, "J_c": J_c}


def ball_launch_from_toe_velocity(toe_vel, normal, N_R, N_B, problem, phi0: float, theta0: float,
                                  form: str = "sticking") -> tuple[np.ndarray, np.ndarray]:
    """Impulse and ball launch velocity produced by a given pre-impact toe velocity.

    Inverts the (linear) impact law of :func:`robot_impact.toe_velocity`:
    ``v_toe = A f`` with ``A = n n^T N / (1 + e) + (I - n n^T) N`` (sticking form), then the
    ball's velocity jump (eq 18).

    Returns:
        ``(impulse (3,) [N s], v0 (3,) [m/s])``.
    """
    n = np.asarray(normal, float)
    e = problem.ball.restitution
    N = N_R + N_B
    P = np.eye(3) - np.outer(n, n)
    if form == "sticking":
        A = np.outer(n, n) @ N / (1.0 + e) + P @ N
    elif form == "paper":
        A = np.outer(n, n) @ N / (1.0 + e) + P @ N_B
    else:
        raise PediOptError(f"form must be 'sticking' or 'paper', got {form!r}")
    f = np.linalg.solve(A, np.asarray(toe_vel, float))
    b = problem.ball
    q_B = [*b.position, phi0, theta0, 0.0]
    _, v_ball, _ = ball_impact_functions()["velocity_jump"](q_B, f, b.mass, b.radius, b.rho)
    return f, np.asarray(v_ball, float).reshape(3)


def landing_error(problem, v0, start=None) -> dict:
    """Fly the ball from its rest position with launch velocity ``v0`` to the goal's height.

    Args:
        problem: The KickProblem (ball position, goal, gravity).
        v0: Launch velocity [m/s], shape (3,).
        start: Launch point [m]; default the ball's rest position.

    Returns:
        dict with ``landing_point`` (3,) [m] (where the ball comes down through the goal's
        height, descending; ``None`` if it never reaches it), ``landing_error`` [m]
        (distance to the goal, ``inf`` if it never gets there), ``flight_time`` [s].
    """
    p0 = np.asarray(problem.ball.position if start is None else start, float)
    goal = np.asarray(problem.goal.position, float)
    v0 = np.asarray(v0, float)
    g = problem.gravity
    dz = p0[2] - goal[2]
    disc = v0[2] ** 2 + 2.0 * g * dz
    if disc < 0.0:
        return {"landing_point": None, "landing_error": math.inf, "flight_time": None}
    T = (v0[2] + math.sqrt(disc)) / g
    if T <= 0.0:
        return {"landing_point": None, "landing_error": math.inf, "flight_time": None}
    p = ball_position(p0, v0, T, g)
    return {"landing_point": p.tolist(), "landing_error": float(np.linalg.norm(p - goal)), "flight_time": float(T)}


def zmp_trajectory(robot: RobotModel, q, v, a) -> tuple[np.ndarray, np.ndarray]:
    """Multibody ZMP of sampled motion, from the RNEA base wrench (single support).

    The RNEA base wrench (``tau[:6]``, base LOCAL frame) is mapped to the world with
    ``oMi[1].act`` and cut with the horizontal plane at the support-sole height
    (:func:`pedi_opt.rbd.zmp_from_wrench`).

    Args:
        robot: The robot.
        q, v, a: Samples, shapes (N, nq), (N, nv), (N, nv).

    Returns:
        ``(zmp (N, 2) [m] world, ground_height (N,) [m])``.
    """
    model = robot.model
    data = model.createData()
    fid_s = robot.support_foot_frame_id
    q, v, a = (np.atleast_2d(np.asarray(x, float)) for x in (q, v, a))
    out = np.zeros((len(q), 2))
    heights = np.zeros(len(q))
    for k in range(len(q)):
        tau = pin.rnea(model, data, q[k], v[k], a[k])
        pin.framesForwardKinematics(model, data, q[k])  # rnea does not update data.oMi
        w = data.oMi[1].act(pin.Force(tau[:6]))
        heights[k] = data.oMf[fid_s].translation[2]
        out[k] = zmp_from_wrench(np.r_[w.linear, w.angular], heights[k])
    return out, heights


def _point_rectangle_distance(point_local: np.ndarray, rect) -> float:
    """Distance of a point (sole frame) to the sole rectangle (in the plane z = 0) [m]."""
    cx = min(max(point_local[0], rect.x_min), rect.x_max)
    cy = min(max(point_local[1], rect.y_min), rect.y_max)
    return float(np.linalg.norm(point_local - np.array([cx, cy, 0.0])))


# --------------------------------------------------------------------------------------
# Evaluation
# --------------------------------------------------------------------------------------


def evaluate_trajectory(
    robot: RobotModel,
    traj: Mapping[str, Any],
    problem,
    impact=None,
    *,
    v0=None,
    tolerances: Mapping[str, float] | None = None,
    toe_velocity_form: str = "sticking",
) -> dict:
    """Re-check a kick trajectory with Pinocchio numerics.

    Args:
        robot: The robot (full model; ``traj`` must use its q / v layout).
        traj: Trajectory dict (module docstring).  Without ``impact_index`` the impact
            checks (toe position / velocity, ball clearance, landing) are skipped (``None``).
        problem: The KickProblem (ball, goal, gravity).
        impact: Impact point data (ImpactSolution, its dict, or a mapping with ``point``,
            ``normal``, ``impulse``, ``phi0``, ``theta0``); ``None`` recomputes it from the
            problem.
        v0: A launch velocity [m/s] to fly as well (``landing_error_given_v0``); default the
            impact's ``v0`` if it has one.
        tolerances: Overrides of :data:`DEFAULT_TOLERANCES` (``ground_friction`` defaults to
            the problem's ``motion.ground_friction``).
        toe_velocity_form: Impact law of the required toe velocity (``"sticking"`` / ``"paper"``).

    Returns:
        A dict of plain floats / ints / lists / strings / None (JSON-ready):

        - ``n_samples``, ``duration`` [s], ``impact_index``, ``impact_time`` [s]
        - ``max_joint_velocity`` [rad/s], ``max_joint_velocity_joint``, ``max_joint_velocity_time`` [s]
        - ``max_velocity_ratio`` [-], ``max_velocity_ratio_joint``
        - ``joint_peak_velocities`` {joint: rad/s}, ``joints_over_velocity_limit`` [names]
        - ``post_impact_max_joint_velocity``, ``post_impact_max_velocity_ratio``,
          ``post_impact_max_velocity_ratio_joint`` (from ``v_post_impact``; ``None`` without it)
        - ``max_joint_torque`` [N m], ``max_joint_torque_ratio`` [-], ``max_joint_torque_joint``
        - ``zmp`` (N, 2) world [m], ``zmp_margin`` (N,) [m], ``min_zmp_margin`` [m], ``min_zmp_margin_time`` [s]
        - ``min_normal_force`` [N], ``max_support_friction_ratio`` [-]
        - ``support_foot_drift`` [m], ``support_foot_drift_angle`` [rad]
        - ``min_kicking_sole_height`` [m] (lowest kicking-sole corner, all samples),
          ``min_kicking_sole_height_swing`` [m] (excluding the first and last sample)
        - ``position_limit_violation`` [rad], ``position_limit_violation_joint``
        - ``toe_position_error_at_impact`` [m], ``toe_velocity_at_impact`` (3,) [m/s],
          ``required_toe_velocity`` (3,) [m/s], ``toe_velocity_error_at_impact`` [-] (relative),
          ``toe_velocity_abs_error_at_impact`` [m/s]
        - ``min_ball_clearance_before_impact`` [m] (kicking sole rectangle and toe vs ball
          surface, samples before the impact), ``ball_clearance_at_impact`` [m] (the same at
          the impact sample: 0 when the toe is the first point touching, < 0 when another
          point of the sole, e.g. the front edge, is already inside the ball)
        - ``ball_v0_from_toe`` (3,) [m/s] (launch the pre-impact toe velocity gives through the
          impact law), ``landing_point`` (3,), ``landing_error`` [m] (of that launch),
          ``landing_error_given_v0`` [m] (of ``v0``, or ``None``)
        - ``constraints``: list of {name, value, unit, limit, sense, ok, detail}
        - ``all_ok`` (bool): every applicable constraint holds.
    """
    tol = dict(DEFAULT_TOLERANCES)
    motion = getattr(problem, "motion", None)
    if getattr(motion, "ground_friction", None) is not None:  # the problem's floor friction
        tol["ground_friction"] = float(motion.ground_friction)
    if tolerances:
        unknown = set(tolerances) - set(tol)
        if unknown:
            raise PediOptError(f"unknown tolerance keys: {sorted(unknown)} (known: {sorted(tol)})")
        tol.update(tolerances)
    model = robot.model
    data = model.createData()
    d = robot.description

    t = np.asarray(traj["t"], float).reshape(-1)
    q = np.asarray(traj["q"], float)
    n = len(t)
    if q.shape != (n, model.nq):
        raise PediOptError(f"traj['q'] has shape {q.shape}, expected ({n}, {model.nq})")
    names = list(traj.get("joint_names", robot.joint_names))
    if names != list(robot.joint_names):
        raise PediOptError("traj['joint_names'] differ from the robot's joint order")
    imp_idx = traj.get("impact_index")
    imp_idx = None if imp_idx is None else int(imp_idx)
    if imp_idx is not None and not 0 <= imp_idx < n:
        raise PediOptError(f"impact_index {imp_idx} outside [0, {n - 1}]")
    if "v" in traj and "a" in traj and traj["v"] is not None and traj["a"] is not None:
        v = np.asarray(traj["v"], float)
        a = np.asarray(traj["a"], float)
    else:
        v, a = finite_differences(model, t, q, imp_idx)
    if v.shape != (n, model.nv) or a.shape != (n, model.nv):
        raise PediOptError(f"traj['v'] / traj['a'] must have shape ({n}, {model.nv})")

    vlim = np.array(model.velocityLimit[6:])
    tlim = np.array(model.effortLimit[6:])
    lo, hi = np.array(model.lowerPositionLimit[7:]), np.array(model.upperPositionLimit[7:])
    fid_s, fid_k, fid_toe = robot.support_foot_frame_id, robot.kicking_foot_frame_id, robot.toe_frame_id
    corners_k = d.kicking_sole.corners()
    ball_c = np.asarray(problem.ball.position, float)
    radius = problem.ball.radius

    zmp = np.zeros((n, 2))
    margin = np.zeros(n)
    tau_j = np.zeros((n, model.nv - 6))
    fn = np.zeros(n)
    fric = np.zeros(n)
    sole_h = np.zeros(n)
    drift = np.zeros(n)
    drift_ang = np.zeros(n)
    clearance = np.full(n, np.inf)
    oMs0 = None
    ground = None
    for k in range(n):
        qk = q[k]
        tau = pin.rnea(model, data, qk, v[k], a[k])
        pin.framesForwardKinematics(model, data, qk)  # oMi, oMf (rnea does not update data.oMi)
        oMs = data.oMf[fid_s].copy()
        if oMs0 is None:
            oMs0 = oMs
            ground = float(oMs0.translation[2])
        J_c = pin.computeFrameJacobian(model, data, qk, fid_s, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        lam = np.linalg.solve(J_c[:, :6].T, tau[:6])  # [force; moment about the sole origin], world axes
        tau_j[k] = tau[6:] - J_c[:, 6:].T @ lam
        f_local = oMs.rotation.T @ lam[:3]
        fn[k] = f_local[2]
        fric[k] = np.hypot(f_local[0], f_local[1]) / f_local[2] if f_local[2] > 0 else np.inf
        # ZMP from the RNEA base wrench mapped to the world (moment about the world origin)
        w = data.oMi[1].act(pin.Force(tau[:6]))
        h = float(oMs.translation[2])
        px, py = zmp_from_wrench(np.r_[w.linear, w.angular], h)
        zmp[k] = (px, py)
        local = oMs.rotation.T @ (np.array([px, py, h]) - oMs.translation)
        margin[k] = rectangle_signed_distance(local[0], local[1], d.sole)
        drift[k] = np.linalg.norm(oMs.translation - oMs0.translation)
        drift_ang[k] = np.linalg.norm(pin.log3(oMs0.rotation.T @ oMs.rotation))
        oMk = data.oMf[fid_k]
        world_corners = (oMk.rotation @ corners_k.T).T + oMk.translation
        sole_h[k] = min(world_corners[:, 2].min(), data.oMf[fid_toe].translation[2]) - ground
        if imp_idx is not None and k <= imp_idx:
            local_ball = oMk.rotation.T @ (ball_c - oMk.translation)
            dist = min(_point_rectangle_distance(local_ball, d.kicking_sole),
                       float(np.linalg.norm(ball_c - data.oMf[fid_toe].translation)))
            clearance[k] = dist - radius

    speeds = np.abs(v[:, 6:])
    peak = speeds.max(axis=0)
    kv = np.unravel_index(np.argmax(speeds), speeds.shape)
    ratios = speeds / vlim
    kr = np.unravel_index(np.argmax(ratios), ratios.shape)
    tratio = np.abs(tau_j) / tlim
    kt = np.unravel_index(np.argmax(tratio), tratio.shape)
    viol = np.maximum(np.maximum(lo - q[:, 7:], q[:, 7:] - hi), 0.0)
    kp = np.unravel_index(np.argmax(viol), viol.shape)
    kz = int(np.argmin(margin))

    rep: dict[str, Any] = {
        "n_samples": n,
        "duration": float(t[-1] - t[0]),
        "impact_index": imp_idx,
        "impact_time": None if imp_idx is None else float(t[imp_idx]),
        "max_joint_velocity": float(speeds[kv]),
        "max_joint_velocity_joint": names[kv[1]],
        "max_joint_velocity_time": float(t[kv[0]]),
        "max_velocity_ratio": float(ratios[kr]),
        "max_velocity_ratio_joint": names[kr[1]],
        "joint_peak_velocities": {jn: float(p) for jn, p in zip(names, peak)},
        "joints_over_velocity_limit": [jn for jn, p, lim in zip(names, peak, vlim) if p > lim],
        "post_impact_max_joint_velocity": None,
        "post_impact_max_joint_velocity_joint": None,
        "post_impact_max_velocity_ratio": None,
        "post_impact_max_velocity_ratio_joint": None,
        "max_joint_torque": float(np.abs(tau_j).max()),
        "max_joint_torque_ratio": float(tratio[kt]),
        "max_joint_torque_joint": names[kt[1]],
        "max_joint_torque_time": float(t[kt[0]]),
        "zmp": zmp.tolist(),
        "zmp_margin": margin.tolist(),
        "min_zmp_margin": float(margin[kz]),
        "min_zmp_margin_time": float(t[kz]),
        "min_normal_force": float(fn.min()),
        "max_support_friction_ratio": float(fric.max()),
        "support_foot_drift": float(drift.max()),
        "support_foot_drift_angle": float(drift_ang.max()),
        "min_kicking_sole_height": float(sole_h.min()),
        "min_kicking_sole_height_swing": float(sole_h[1:-1].min()) if n > 2 else float(sole_h.min()),
        "position_limit_violation": float(viol[kp]),
        "position_limit_violation_joint": names[kp[1]] if viol[kp] > 0 else None,
        "toe_position_error_at_impact": None,
        "toe_velocity_at_impact": None,
        "required_toe_velocity": None,
        "toe_velocity_error_at_impact": None,
        "toe_velocity_abs_error_at_impact": None,
        "min_ball_clearance_before_impact": None,
        "ball_clearance_at_impact": None,
        "ball_v0_from_toe": None,
        "landing_point": None,
        "landing_error": None,
        "landing_error_given_v0": None,
    }
    vpost = traj.get("v_post_impact")
    if vpost is not None:
        sp = np.abs(np.asarray(vpost, float)[6:])
        rp = sp / vlim
        rep["post_impact_max_joint_velocity"] = float(sp.max())
        rep["post_impact_max_joint_velocity_joint"] = names[int(np.argmax(sp))]
        rep["post_impact_max_velocity_ratio"] = float(rp.max())
        rep["post_impact_max_velocity_ratio_joint"] = names[int(np.argmax(rp))]

    if imp_idx is not None:
        imp = impact_data(problem, impact)
        q_imp = q[imp_idx]
        req = required_toe_velocity(robot, q_imp, problem, imp, form=toe_velocity_form)
        pin.framesForwardKinematics(model, data, q_imp)
        toe = data.oMf[fid_toe].translation.copy()
        toe_vel = req["J_toe"] @ v[imp_idx]
        v_rp = req["v_RP"]
        rep["toe_position_error_at_impact"] = float(np.linalg.norm(toe - imp["point"]))
        rep["toe_velocity_at_impact"] = toe_vel.tolist()
        rep["required_toe_velocity"] = v_rp.tolist()
        rep["toe_velocity_abs_error_at_impact"] = float(np.linalg.norm(toe_vel - v_rp))
        rep["toe_velocity_error_at_impact"] = float(np.linalg.norm(toe_vel - v_rp) / np.linalg.norm(v_rp))
        rep["min_ball_clearance_before_impact"] = float(clearance[:imp_idx].min()) if imp_idx > 0 else None
        rep["ball_clearance_at_impact"] = float(clearance[imp_idx])
        _, v0_toe = ball_launch_from_toe_velocity(toe_vel, imp["normal"], req["N_R"], req["N_B"], problem,
                                                  imp["phi0"], imp["theta0"], form=toe_velocity_form)
        land = landing_error(problem, v0_toe)
        rep["ball_v0_from_toe"] = v0_toe.tolist()
        rep["landing_point"] = land["landing_point"]
        rep["landing_error"] = land["landing_error"]
        rep["goal"] = list(problem.goal.position)
        rep["ball_start"] = list(problem.ball.position)
        given = v0 if v0 is not None else imp["v0"]
        if given is not None:
            rep["landing_error_given_v0"] = landing_error(problem, given)["landing_error"]

    rep["constraints"] = _constraints(rep, vlim, tlim, names, tol, v, tau_j, traj)
    rep["all_ok"] = all(c["ok"] for c in rep["constraints"] if c["ok"] is not None)
    return rep


def _row(name, value, unit, limit, sense, detail=""):
    if value is None:
        ok = None
    elif sense == "<=":
        ok = bool(value <= limit)
    elif sense == ">=":
        ok = bool(value >= limit)
    else:  # ">"
        ok = bool(value > limit)
    return {"name": name, "value": None if value is None else float(value), "unit": unit,
            "limit": float(limit), "sense": sense, "ok": ok, "detail": detail}


def _constraints(rep, vlim, tlim, names, tol, v, tau_j, traj) -> list[dict]:
    rows = []
    # joint speed: the worst joint by ratio, over the samples and the post-impact velocity
    j = names.index(rep["max_velocity_ratio_joint"])
    speed, where = rep["joint_peak_velocities"][rep["max_velocity_ratio_joint"]], "samples"
    ratio = rep["max_velocity_ratio"]
    if rep["post_impact_max_velocity_ratio"] is not None and rep["post_impact_max_velocity_ratio"] > ratio:
        j = names.index(rep["post_impact_max_velocity_ratio_joint"])
        speed, where = abs(float(np.asarray(traj["v_post_impact"])[6 + j])), "post-impact"
        ratio = rep["post_impact_max_velocity_ratio"]
    over = f"joints over the limit: {len(rep['joints_over_velocity_limit'])} in the samples"
    if rep["post_impact_max_velocity_ratio"] is not None:
        vp = np.abs(np.asarray(traj["v_post_impact"], float)[6:])
        over += f", {int(np.sum(vp > vlim * tol['velocity_ratio']))} just after the impact"
    rows.append(_row("joint speed", speed, "rad/s", vlim[j] * tol["velocity_ratio"], "<=",
                     f"{names[j]} ({where}), ratio {ratio:.3g}; {over}"))
    jt = names.index(rep["max_joint_torque_joint"])
    rows.append(_row("joint torque", abs(tau_j[:, jt]).max(), "N m", tlim[jt] * tol["torque_ratio"], "<=",
                     f"{names[jt]}, ratio {rep['max_joint_torque_ratio']:.3g}"))
    rows.append(_row("ZMP margin", rep["min_zmp_margin"], "m", tol["zmp_margin"], ">=",
                     f"at t = {rep['min_zmp_margin_time']:.3f} s"))
    rows.append(_row("support normal force", rep["min_normal_force"], "N", tol["normal_force"], ">"))
    rows.append(_row("support friction ratio", rep["max_support_friction_ratio"], "-", tol["ground_friction"], "<="))
    rows.append(_row("support foot drift", rep["support_foot_drift"], "m", tol["support_drift"], "<="))
    rows.append(_row("support foot rotation drift", rep["support_foot_drift_angle"], "rad",
                     tol["support_drift_angle"], "<="))
    rows.append(_row("kicking sole height", rep["min_kicking_sole_height"], "m", tol["sole_height"], ">="))
    rows.append(_row("position limits", rep["position_limit_violation"], "rad", tol["position_limit"], "<=",
                     rep["position_limit_violation_joint"] or ""))
    rows.append(_row("toe position at impact", rep["toe_position_error_at_impact"], "m", tol["toe_position"], "<="))
    rows.append(_row("toe velocity at impact", rep["toe_velocity_error_at_impact"], "rel", tol["toe_velocity"], "<=",
                     "" if rep["toe_velocity_abs_error_at_impact"] is None
                     else f"|error| {rep['toe_velocity_abs_error_at_impact']:.3g} m/s"))
    rows.append(_row("ball clearance before impact", rep["min_ball_clearance_before_impact"], "m",
                     tol["ball_clearance"], ">="))
    rows.append(_row("ball clearance at impact", rep["ball_clearance_at_impact"], "m",
                     tol["ball_clearance_at_impact"], ">=",
                     "" if rep["ball_clearance_at_impact"] is None
                     else "< 0: another point of the sole is inside the ball when the toe touches it"))
    travel = float(np.hypot(*(np.asarray(rep.get("goal", [0, 0, 0]), float)[:2]
                              - np.asarray(rep.get("ball_start", [0, 0, 0]), float)[:2])))
    rows.append(_row("landing error", rep["landing_error"], "m", tol["landing"] * max(travel, 1e-3), "<=",
                     "" if rep["landing_error"] is None else "ball launched by the pre-impact toe velocity"))
    return rows


def format_status(report: Mapping[str, Any]) -> str:
    """A table of every constraint's worst value, in its own unit, with OK / VIOLATED flags.

    Args:
        report: Output of :func:`evaluate_trajectory`.

    Returns:
        Multi-line string (no trailing newline).
    """
    rows = report["constraints"]
    w = max(len(r["name"]) for r in rows)
    lines = [f"{'constraint':<{w}}  {'worst':>12}  {'':2}  {'limit':>10}  {'unit':<5}  {'status':<8}  detail",
             "-" * (w + 60)]
    for r in rows:
        val = "n/a" if r["value"] is None else f"{r['value']:.5g}"
        status = "n/a" if r["ok"] is None else ("OK" if r["ok"] else "VIOLATED")
        lines.append(f"{r['name']:<{w}}  {val:>12}  {r['sense']:2}  {r['limit']:>10.4g}  {r['unit']:<5}  "
                     f"{status:<8}  {r['detail']}")
    n_bad = sum(1 for r in rows if r["ok"] is False)
    lines.append("-" * (w + 60))
    lines.append("all constraints OK" if n_bad == 0 else f"{n_bad} constraint(s) VIOLATED")
    return "\n".join(lines)
