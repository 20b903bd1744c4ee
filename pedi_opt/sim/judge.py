"""Simulate a planned kick (``solution.json``) in MuJoCo: ``pedi-opt simulate``.

:func:`simulate_solution` reads a solution written by ``pedi-opt solve`` (whole-kick NLP or
sequential method), builds the MuJoCo model of the robot it names (URDF, soles from the
robot description, the ball of the problem with a contact calibrated to the problem's
``e``), tracks the planned whole-body trajectory with PD servos plus feed-forward
torques from inverse dynamics, and measures the kick as the paper's OpenHRP3 validation
does (Section X): landing point, apex, launch velocity, toe velocity at the first contact.
It writes ``OUTDIR/simulation.json`` and two comparison plots. See ``docs/simulation.md``.

Feed-forward torques. For each plan sample, :math:`\\tau = \\mathrm{RNEA}(q, v, a)` (the
Pinocchio model, with the robot's armature) is the generalised force of the whole
motion, base rows included. Only the support sole touches the floor, so the base rows
are produced by the support contact wrench alone, :math:`\\tau_b = J_{c,b}^T\\lambda`
(:math:`J_c` the 6D ``LOCAL_WORLD_ALIGNED`` Jacobian of the support sole frame); solving
for :math:`\\lambda` and removing it gives the joint torques
:math:`\\tau_j = \\tau_{j,\\mathrm{RNEA}} - J_{c,j}^T \\lambda`.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass, is_dataclass
from pathlib import Path

import numpy as np

from .exceptions import PediOptError, ProblemFileError

__all__ = [
    "DEFAULT_GAINS",
    "Perturbation",
    "TrialSpread",
    "format_simulation_report",
    "run_trials",
    "simulate_solution",
    "solution_feedforward",
    "verdict",
]

#: Default servo gains per robot name: (kp [N m/rad], kd [N m s/rad], coarse timestep [s]).
#: GR-001's servos give at most 0.637 N m, so the paper's 8000/500 would only switch
#: the torque between its limits; kp = 30 N m/rad (0.637 N m for a 1.2 degree error) and
#: kd = 0.1 N m s/rad with the feed-forward torques track the joints within 0.4 mrad
#: (docs/simulation.md).
DEFAULT_GAINS = {
    "gr001": (30.0, 0.1, 2e-4),
    "talos": (8000.0, 500.0, 5e-4),
    "talos_legs": (8000.0, 500.0, 5e-4),
}
#: Robots simulated with digital servos by default (PD computed at each control tick and held):
#: GR-001's RS303MR. Talos keeps the analogue PD: its 8000/500 gains held over a 0.5 ms coarse
#: step chatter at the torque limits (43 % of the time saturated).
DIGITAL_SERVO_ROBOTS = ("gr001",)
#: Gains for robots not in DEFAULT_GAINS: the paper's (Section X).
PAPER_GAINS = (8000.0, 500.0, 5e-4)

#: Tangential slip decay rate of the toe-ball contact, in 1/contact_time: the slip of the
#: soft contact dies within a tenth of the contact, so the toe sticks to the ball as the
#: plan's impact law assumes (docs/simulation.md, "toe-ball friction").
STICK_RATE = 10.0

#: The paper's OpenHRP3 figures (Section X), for the report.
PAPER_FIGURES = {"landing_error_pct": 0.52, "apex_ratio": 0.888, "toe_velocity_error_pct": 1.17}


def _say(progress, msg):
    if progress:
        print(f"[simulate] {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- loading
def _load_solution(solution) -> tuple[dict, str]:
    from .solution import read_solution_json  # noqa: PLC0415

    if isinstance(solution, dict):
        return solution, "<solution dict>"
    if hasattr(solution, "to_dict") and not isinstance(solution, (str, Path)):
        return solution.to_dict(), "<KickSolution>"
    path = Path(solution)
    if path.is_dir():
        path = path / "solution.json"
    return read_solution_json(path), str(path)


def _arr(traj, key, src, ndim):
    if key not in traj or traj[key] is None:
        raise ProblemFileError(f"{src}: trajectory has no '{key}'")
    try:
        a = np.asarray(traj[key], dtype=float)
    except (TypeError, ValueError):
        raise ProblemFileError(f"{src}: trajectory '{key}' is not a numeric array") from None
    if a.ndim != ndim or not np.all(np.isfinite(a)):
        raise ProblemFileError(f"{src}: trajectory '{key}' must be a finite {ndim}-D array (got shape {a.shape})")
    return a


def _check(sol: dict, src: str):
    """The robot and the arrays of a solution, checked (one-line errors)."""
    from .exceptions import RobotModelError  # noqa: PLC0415
    from .robot import load_robot  # noqa: PLC0415

    traj = sol.get("trajectory")
    if not isinstance(traj, dict) or not traj:
        raise ProblemFileError(
            f"{src}: the solution has no trajectory (a ball-only or impact-only solve); "
            "solve it with method 'nlp' or 'sequential' first"
        )
    problem = sol.get("problem")
    if (
        not isinstance(problem, dict)
        or not isinstance(problem.get("ball"), dict)
        or not isinstance(problem.get("goal"), dict)
    ):
        raise ProblemFileError(f"{src}: the solution has no 'problem' with 'ball' and 'goal'")
    names = []
    for where in (sol.get("robot"), problem.get("robot")):
        if isinstance(where, dict) and where.get("name"):
            names.append(str(where["name"]))
    if not names:
        raise ProblemFileError(f"{src}: the solution names no robot (robot.name)")
    if len(set(names)) > 1:
        raise ProblemFileError(f"{src}: robot.name '{names[0]}' differs from problem.robot.name '{names[1]}'")
    try:
        robot = load_robot(names[0])
    except RobotModelError as err:
        raise ProblemFileError(f"{src}: cannot load robot '{names[0]}': {err}") from None
    joint_names = [str(n) for n in traj.get("joint_names", [])]
    model_names = list(robot.joint_names)
    if sorted(joint_names) != sorted(model_names):
        unknown = [n for n in joint_names if n not in model_names]
        missing = [n for n in model_names if n not in joint_names]
        detail = []
        if unknown:
            detail.append(f"not in the model: {', '.join(unknown[:4])}" + (" ..." if len(unknown) > 4 else ""))
        if missing:
            detail.append(f"missing: {', '.join(missing[:4])}" + (" ..." if len(missing) > 4 else ""))
        raise ProblemFileError(
            f"{src}: trajectory joint_names do not match robot '{robot.name}' "
            f"({len(joint_names)} vs {len(model_names)} joints; {'; '.join(detail) or 'duplicates'})"
        )
    t = _arr(traj, "t", src, 1)
    q = _arr(traj, "q", src, 2)
    v = _arr(traj, "v", src, 2)
    a = _arr(traj, "a", src, 2) if traj.get("a") is not None else None
    n = t.size
    nj = len(joint_names)
    if n < 2 or np.any(np.diff(t) <= 0):
        raise ProblemFileError(f"{src}: trajectory 't' must be strictly increasing with at least 2 samples")
    for key, arr, width in (("q", q, 7 + nj), ("v", v, 6 + nj), ("a", a, 6 + nj)):
        if arr is not None and arr.shape != (n, width):
            raise ProblemFileError(f"{src}: trajectory '{key}' has shape {arr.shape}, expected ({n}, {width})")
    # reorder columns into the model's joint order
    perm = [joint_names.index(nm) for nm in model_names]
    q = np.hstack([q[:, :7], q[:, 7:][:, perm]])
    v = np.hstack([v[:, :6], v[:, 6:][:, perm]])
    if a is not None:
        a = np.hstack([a[:, :6], a[:, 6:][:, perm]])
    k_imp = traj.get("impact_index")
    t_imp = traj.get("impact_time", sol.get("impact", {}).get("time"))
    v_post = traj.get("v_post_impact")
    if v_post is not None:
        v_post = np.asarray(v_post, float).reshape(-1)
        if v_post.shape != (6 + nj,):
            raise ProblemFileError(f"{src}: trajectory 'v_post_impact' must have {6 + nj} entries")
        v_post = np.concatenate([v_post[:6], v_post[6:][perm]])
    plan = {
        "t": t,
        "q": q,
        "v": v,
        "a": a,
        "joint_names": model_names,
        "impact_index": None if k_imp is None else int(k_imp),
        "impact_time": None if t_imp is None else float(t_imp),
        "v_post_impact": v_post,
    }
    return robot, plan, problem


# --------------------------------------------------------------------------- plan processing
def _hermite(t, y, dy, s):
    """Cubic Hermite of rows y(t) with slopes dy at the times s (inside [t0, tN])."""
    i = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 2)
    h = (t[i + 1] - t[i])[:, None]
    u = ((s - t[i])[:, None]) / h
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
    val = h00 * y[i] + h10 * h * dy[i] + h01 * y[i + 1] + h11 * h * dy[i + 1]
    der = (d00 * y[i] + d10 * h * dy[i] + d01 * y[i + 1] + d11 * h * dy[i + 1]) / h
    return val, der


def _resample(plan, dt):
    """The plan on a grid of step ``dt``, split at the impact (pre/post-impact velocities).

    Joint angles and velocities: cubic Hermite per phase; accelerations: linear; the base
    pose: linear in position, normalised linear blend of the quaternion (only the joint
    columns are tracked, the base only sets the initial state and the plots).
    """
    t, q, v, a = plan["t"], plan["q"], plan["v"], plan["a"]
    k = plan["impact_index"]
    segs = [(0, len(t) - 1)]
    if k is not None and 0 < k < len(t) - 1:
        segs = [(0, k), (k, len(t) - 1)]
    out_t, out_q, out_v, out_a = [], [], [], []
    for si, (i0, i1) in enumerate(segs):
        ts, qs, vs = t[i0 : i1 + 1], q[i0 : i1 + 1].copy(), v[i0 : i1 + 1].copy()
        as_ = a[i0 : i1 + 1] if a is not None else np.zeros_like(vs)
        if si == 1 and plan["v_post_impact"] is not None:
            vs[0] = plan["v_post_impact"]
        n = max(int(math.ceil((ts[-1] - ts[0]) / dt)), 1)
        s = np.linspace(ts[0], ts[-1], n + 1)
        if si == 1:  # the post-impact state just after the impact (t strictly increasing)
            s = np.concatenate([[ts[0] + 1e-7], s[1:]])
        jq, jv = _hermite(ts, qs[:, 7:], vs[:, 6:], s)
        base = np.array([np.interp(s, ts, qs[:, c]) for c in range(7)]).T
        base[:, 3:7] /= np.linalg.norm(base[:, 3:7], axis=1, keepdims=True)
        vb = np.array([np.interp(s, ts, vs[:, c]) for c in range(6)]).T
        acc = np.array([np.interp(s, ts, as_[:, c]) for c in range(as_.shape[1])]).T
        out_t.append(s)
        out_q.append(np.hstack([base, jq]))
        out_v.append(np.hstack([vb, jv]))
        out_a.append(acc)
    return np.concatenate(out_t), np.vstack(out_q), np.vstack(out_v), np.vstack(out_a)


def solution_feedforward(robot, q, v, a) -> np.ndarray:
    """Joint feed-forward torques of a planned motion on the support foot [N m]. Shape (N, nj).

    :math:`\\tau = \\mathrm{RNEA}(q, v, a)`; the support sole wrench :math:`\\lambda`
    solves the base rows :math:`J_{c,b}^T \\lambda = \\tau_b` and is removed from the joint
    rows, :math:`\\tau_j - J_{c,j}^T \\lambda` (``LOCAL_WORLD_ALIGNED`` Jacobian).

    Args:
        robot: :class:`pedi_opt.robot.RobotModel`.
        q: Configurations (Pinocchio order). Shape (N, nq).
        v: Velocities. Shape (N, nv).
        a: Accelerations. Shape (N, nv).
    """
    import pinocchio as pin  # noqa: PLC0415

    model = robot.model
    data = model.createData()
    fid = robot.support_foot_frame_id
    out = np.zeros((len(q), model.nv - 6))
    for i in range(len(q)):
        tau = pin.rnea(model, data, q[i], v[i], a[i])
        jc = pin.computeFrameJacobian(model, data, q[i], fid, pin.LOCAL_WORLD_ALIGNED)
        lam = np.linalg.solve(jc[:, :6].T, tau[:6])
        out[i] = tau[6:] - jc[:, 6:].T @ lam
    return out


def _body_and_offset(robot, frame_name, body_names):
    """The URDF link a Pinocchio frame sits on, and the frame's placement in that link's frame.

    Pinocchio gives every frame's placement relative to its parent *joint*; the link found by
    walking up the parent frames is on the same joint (only fixed frames lie between), so the
    placement in the link is ``link.placement^-1 * frame.placement``.
    """
    model = robot.model
    target = model.frames[robot.frame_id(frame_name)]
    fid = robot.frame_id(frame_name)
    while True:
        fr = model.frames[fid]
        if fr.name in body_names:
            if fr.parentJoint != target.parentJoint:
                raise ProblemFileError(f"robot '{robot.name}': frame '{frame_name}' is not fixed to link '{fr.name}'")
            return fr.name, fr.placement.inverse() * target.placement
        if fr.parentFrame == fid or fid == 0:
            raise ProblemFileError(f"robot '{robot.name}': frame '{frame_name}' is not on a URDF link")
        fid = fr.parentFrame


def _urdf_links_and_collisions(urdf_path):
    import xml.etree.ElementTree as ET  # noqa: PLC0415

    root = ET.parse(str(urdf_path)).getroot()
    links = {ln.get("name") for ln in root.findall("link")}
    n_col = sum(len(ln.findall("collision")) for ln in root.findall("link"))
    return links, n_col


def _sole_spec(robot, frame, rect, links, thickness):
    from .simulation import SoleSpec  # noqa: PLC0415

    body, pl = _body_and_offset(robot, frame, links)
    if not np.allclose(pl.rotation, np.eye(3), atol=1e-9):
        raise ProblemFileError(
            f"robot '{robot.name}': sole frame '{frame}' must be a URDF link or a translation of one"
        )
    cx = 0.5 * (rect.x_min + rect.x_max) + pl.translation[0]
    cy = 0.5 * (rect.y_min + rect.y_max) + pl.translation[1]
    return SoleSpec(body=body, length=rect.length, width=rect.width, offset=(cx, cy), thickness=thickness,
                    height=float(pl.translation[2]))


# --------------------------------------------------------------------------- perturbations
@dataclass(frozen=True)
class Perturbation:
    """One trial's departures from the nominal physics (the plan and controller unchanged).

    Attributes:
        restitution: Ball CoR e (foot-ball and floor-ball) [-]; None: the problem's.
        ball_friction: Ball friction mu_s; None: the problem's.
        floor_friction: Floor friction; None: the problem's ``motion.ground_friction``.
        ball_mass: Ball mass [kg]; None: the problem's.
        body_mass_scale: Factor on each robot body's mass and inertia (MuJoCo body order);
            None: 1.
        gain_scale: Factor on each joint's kp and kd (model joint order); None: 1.
        servo_delay_ticks: Control ticks between a servo command and its application.
    """

    restitution: float | None = None
    ball_friction: float | None = None
    floor_friction: float | None = None
    ball_mass: float | None = None
    body_mass_scale: tuple | None = None
    gain_scale: tuple | None = None
    servo_delay_ticks: int = 0


@dataclass(frozen=True)
class TrialSpread:
    """How much the robustness trials perturb (``pedi-opt simulate --trials N``).

    Each trial draws, independently: e + N(0, sigma_e) (clipped to [0.05, 0.98]); mu_s and
    the floor friction times exp(N(0, sigma_mu)); the ball mass and every robot body's mass
    and inertia times exp(N(0, sigma_mass)); every joint's kp and kd times
    exp(N(0, sigma_gain)) (one factor per joint); a servo delay of 0 .. delay_ticks
    control ticks (uniform).

    Attributes:
        sigma_e: Standard deviation of the restitution [-].
        sigma_mu: Log-standard deviation of the friction coefficients [-].
        sigma_mass: Log-standard deviation of the masses [-].
        sigma_gain: Log-standard deviation of the servo gains [-].
        delay_ticks: Largest servo delay [control ticks].
    """

    sigma_e: float = 0.02
    sigma_mu: float = 0.1
    sigma_mass: float = 0.05
    sigma_gain: float = 0.1
    delay_ticks: int = 1

    def draw(self, rng, e, mu_s, mu_floor, ball_mass, n_bodies, n_joints) -> Perturbation:
        """One random :class:`Perturbation` around the nominal values."""
        lognormal = lambda sigma, n=None: np.exp(rng.normal(0.0, sigma, n))  # noqa: E731
        return Perturbation(
            restitution=float(np.clip(e + rng.normal(0.0, self.sigma_e), 0.05, 0.98)),
            ball_friction=float(mu_s * lognormal(self.sigma_mu)),
            floor_friction=float(mu_floor * lognormal(self.sigma_mu)),
            ball_mass=float(ball_mass * lognormal(self.sigma_mass)),
            body_mass_scale=tuple(lognormal(self.sigma_mass, n_bodies)),
            gain_scale=tuple(lognormal(self.sigma_gain, n_joints)),
            servo_delay_ticks=int(rng.integers(0, self.delay_ticks + 1)),
        )


# --------------------------------------------------------------------------- main entry
def _settle_and_resample(plan, robot, control_dt, settle, feedforward):
    """The plan on the control grid, the feed-forward torques [N m] and the planned toe path [m].

    ``settle`` seconds of the plan's first (resting) state are prepended.
    """
    import pinocchio as pin  # noqa: PLC0415

    t_r, q_r, v_r, a_r = _resample(plan, control_dt)
    tau_ff = solution_feedforward(robot, q_r, v_r, a_r) if feedforward else None
    if settle > 0:
        # hold the (resting) initial state so the floor contacts settle before the plan starts
        ns = int(round(settle / control_dt))
        t_r = np.concatenate([t_r[0] - control_dt * np.arange(ns, 0, -1), t_r])
        q_r = np.vstack([np.repeat(q_r[:1], ns, axis=0), q_r])
        v_r = np.vstack([np.zeros((ns, v_r.shape[1])), v_r])
        a_r = np.vstack([np.zeros((ns, a_r.shape[1])), a_r])
        if tau_ff is not None:
            tau_ff = np.vstack([np.repeat(tau_ff[:1], ns, axis=0), tau_ff])
    data = robot.model.createData()
    planned_toe = np.zeros((len(q_r), 3))
    for i, qi in enumerate(q_r):
        pin.forwardKinematics(robot.model, data, qi)
        planned_toe[i] = pin.updateFramePlacement(robot.model, data, robot.toe_frame_id).translation
    return t_r, q_r, v_r, tau_ff, planned_toe


def verdict(rep: dict, tolerance_pct: float = 1.0, max_rotation_deg: float = 30.0) -> dict:
    """Did the simulated kick do what the plan claims? ``{"success": bool, "reasons": [...]}``.

    It fails when the ball does not leave the foot or does not land, when the landing point
    is farther than ``tolerance_pct`` % of the planned distance from the goal, or when the
    robot falls (its base orientation more than ``max_rotation_deg`` from the plan's).
    """
    reasons = []
    if not rep.get("contact_episodes"):
        reasons.append("the foot never touched the ball")
    elif not rep.get("landed"):
        reasons.append("the ball did not come down to the goal height")
    else:
        err = float(rep.get("landing_error_pct", float("nan")))
        if not err <= tolerance_pct:
            reasons.append(f"landing error {err:.3g} % of the distance > tolerance {tolerance_pct:g} %")
    rot = rep.get("max_base_rotation_error_deg")
    if rot is not None and not rot < max_rotation_deg:
        t_fall = rep.get("fall_time")
        when = f" at t = {t_fall:.2f} s" if t_fall is not None else ""
        reasons.append(f"the robot fell (base {rot:.0f} deg from the plan{when})")
    return {"success": not reasons, "reasons": reasons, "tolerance_pct": float(tolerance_pct)}


def simulate_solution(
    solution_path_or_dict,
    outdir=None,
    *,
    kp=None,
    kd=None,
    timestep=None,
    feedforward: bool = True,
    replan_restitution: bool = False,
    progress: bool = False,
    coarse_timestep=None,
    control_dt: float = 2e-4,
    contact_time: float = 1e-4,
    floor_solref=(0.002, 1.0),
    floor_solimp=(0.999, 0.9999, 0.001, 0.5, 2.0),
    impact_switch: bool = True,
    kicking_foot_floor: bool = True,
    noslip_iterations: int = 0,
    floor_torsion=None,
    flight_timestep: float = 2e-5,
    t_after: float = 0.2,
    settle: float = 0.2,
    plots: bool = True,
    impratio: float = 1.0,
    ball_robot_solreffriction="stick",
    ball_robot_condim: int = 3,
    fine_distance=5e-3,
    digital_servo=None,
    switch_after_contact: bool = True,
    foot_calibration: bool = True,
    tolerance: float = 1.0,
    perturbation: Perturbation | None = None,
    trials: int = 0,
    spread: TrialSpread | None = None,
    seed: int = 0,
    _prepared=None,
) -> dict:
    """Simulate a planned kick in MuJoCo and compare it with the plan (paper Section X).

    Nothing of the simulator is tuned to the plan: the ball-floor contact is calibrated by a
    drop test on the floor, the ball-foot pairs by a drop test on the fixed foot
    (:func:`pedi_opt.simulation.calibrate_foot_contact`), the floor's Coulomb friction is
    the problem's ``motion.ground_friction`` with no torsional friction and no noslip
    iterations (docs/simulation.md).

    Args:
        solution_path_or_dict: ``solution.json`` path (or its directory), its dict, or a
            :class:`pedi_opt.solution.KickSolution`.
        outdir: Where to write ``simulation.json``, ``sim_ball_trajectory.png`` and
            ``sim_toe_trajectory.png`` (created if needed; None: write nothing).
        kp: Servo stiffness [N m/rad], scalar or per joint (model joint order). Default
            per robot, :data:`DEFAULT_GAINS` (paper's 8000 for unknown robots).
        kd: Servo damping [N m s/rad]. Default per robot.
        timestep: Physics timestep near the foot-ball contact [s] (default
            ``contact_time`` / 100).
        feedforward: Add the inverse-dynamics torques of the plan on the support foot
            (:func:`solution_feedforward`) to the PD servos.
        replan_restitution: Before simulating, measure the CoR of the simulated ball
            contact (drop test) and, when it differs from the problem's ``e`` by more than
            0.002, re-solve the plan with the measured value (warm-started).
        progress: Print the stages on stderr.
        coarse_timestep: Override the per-robot coarse timestep [s].
        control_dt: Control period (plan sampling, servo ticks, recording) [s].
        contact_time: Duration of the ball contacts [s] (sets the contact stiffness).
        floor_solref: solref of the sole-floor contacts.
        floor_solimp: solimp of the sole-floor contacts.
        impact_switch: Switch the servo reference to the post-impact plan at the detected
            contact (see :func:`pedi_opt.simulation.simulate_kick`).
        kicking_foot_floor: The kicking sole touches the floor too.
        noslip_iterations: MuJoCo ``noslip_iterations`` (0: none; a diagnostic only).
        floor_torsion: Torsional friction of the sole-floor contacts [m] (None: none; a
            diagnostic only: a flat sole's resistance to yaw comes from its four corner
            contacts' Coulomb friction).
        flight_timestep: Physics step of the ball's flight [s].
        t_after: Simulated time after the end of the plan [s].
        settle: Time [s] simulated before the plan's t = 0 with the robot holding the
            plan's first (resting) state, so the floor contacts build up.
        plots: Write the two plots (with ``outdir``).
        impratio: MuJoCo ``impratio``.
        ball_robot_solreffriction: Friction reference of the toe-ball pairs: ``"stick"``
            (slip decays within contact_time / 10, as Coulomb friction acting during the
            contact), None (MuJoCo's default contacts) or a solref pair.
        ball_robot_condim: condim of the toe-ball pairs (3: no torsional or rolling).
        fine_distance: The fine step is used only within this distance of the ball [m].
        digital_servo: PD torque computed at each control tick and held (default per
            robot, :data:`DIGITAL_SERVO_ROBOTS`).
        switch_after_contact: The post-impact reference starts after the contact ends.
        foot_calibration: Calibrate the ball-foot pairs by the foot drop test (False: they
            keep the floor drop test's parameters).
        tolerance: Largest landing error that passes [% of the planned distance]; see
            :func:`verdict`.
        perturbation: A :class:`Perturbation` of the physics (robustness trials).
        trials: After the nominal run, this many runs with physics perturbed by
            ``spread`` (:func:`run_trials`, random ``seed``); their summary goes under
            ``trials`` and, with ``outdir``, the plot ``sim_landing_spread.png``. The
            verdict stays the nominal run's.
        spread: :class:`TrialSpread` of the trials (default: its documented defaults).
        seed: Random seed of the trials.

    Returns:
        The report of :func:`pedi_opt.simulation.simulate_kick` plus ``robot_name``,
        ``kp``, ``kd``, ``feedforward``, ``solution_source``, ``kick_restitution`` (CoR of
        the toe-ball impact along the planned normal), ``kick_row_cor`` (CoR of the
        contact's normal constraint row), ``foot_drop_test``, ``settle``,
        ``toe_velocity_at_impact_plan_time``, ``verdict`` ({success, reasons}) and ``files``.

    Raises:
        ProblemFileError: One line, for a missing or corrupt file, a solution without a
            trajectory, or a robot / joint mismatch.
    """
    from .simulation import (  # noqa: PLC0415
        SimBall,
        ball_contact_solref,
        drop_test,
        plot_ball_comparison,
        plot_toe_comparison,
        simulate_kick,
    )

    wall0 = time.perf_counter()
    if _prepared is not None:
        sol, src, robot, plan, problem = _prepared
    else:
        sol, src = _load_solution(solution_path_or_dict)
        robot, plan, problem = _check(sol, src)
    _say(progress, f"{src}: robot {robot.name}, {len(plan['t'])} samples, impact at {_f(plan['impact_time'], 6)} s")
    if robot.urdf_path is None:
        raise ProblemFileError(f"robot '{robot.name}' has no URDF file to simulate")
    pert = perturbation or Perturbation()
    name = robot.name
    kp0, kd0, coarse0 = DEFAULT_GAINS.get(name, PAPER_GAINS)
    kp = np.asarray(kp0 if kp is None else kp, float)
    kd = np.asarray(kd0 if kd is None else kd, float)
    if pert.gain_scale is not None:
        kp = kp * np.asarray(pert.gain_scale)
        kd = kd * np.asarray(pert.gain_scale)
    timestep = contact_time / 100.0 if timestep is None else float(timestep)
    if digital_servo is None:
        digital_servo = name in DIGITAL_SERVO_ROBOTS
    if isinstance(ball_robot_solreffriction, str):
        if ball_robot_solreffriction != "stick":
            raise ValueError(
                f"ball_robot_solreffriction must be 'stick', None or a pair (got {ball_robot_solreffriction!r})"
            )
        # slip decays with time constant contact_time / STICK_RATE (Coulomb friction acting in the contact)
        ball_robot_solreffriction = (-0.0, -STICK_RATE / contact_time)
    coarse = coarse0 if coarse_timestep is None else coarse_timestep
    bp = dict(problem["ball"])
    for key, val in (("restitution", pert.restitution), ("friction", pert.ball_friction), ("mass", pert.ball_mass)):
        if val is not None:
            bp[key] = val
    ball = SimBall.from_any(bp)
    contact = ball_contact_solref(
        ball.restitution, ball.mass, contact_time=contact_time, timestep=timestep, radius=ball.radius
    )
    replanned = False
    if replan_restitution:
        e_meas = drop_test(ball=ball, contact=contact, timestep=timestep).e
        _say(progress, f"drop test: e = {e_meas:.4f} (problem {ball.restitution})")
        if abs(e_meas - ball.restitution) > 2e-3:
            from .problem import KickProblem  # noqa: PLC0415
            from .solve import solve_kick  # noqa: PLC0415

            _say(progress, "re-solving the plan with the measured restitution")
            prob = KickProblem.model_validate(problem).with_updates({"ball.restitution": float(e_meas)})
            sol = solve_kick(prob, warm_start=sol).to_dict()
            robot, plan, problem = _check(sol, src + " (replanned)")
            replanned = True

    # ---- geometry from the description
    desc = robot.description
    links, n_col = _urdf_links_and_collisions(robot.urdf_path)
    # the URDF plates already touch the ball when it has collision geometry
    sole_ball = n_col == 0
    thick = 0.004 if name == "gr001" else 0.01
    soles = [_sole_spec(robot, desc.support_foot_frame, desc.sole, links, thick)]
    if kicking_foot_floor:
        soles.append(_sole_spec(robot, desc.kicking_foot_frame, desc.kicking_sole, links, thick))
    toe_body, toe_pl = _body_and_offset(robot, desc.toe_frame, links)

    # ---- plan on the control grid, feed-forward (nominal model), planned toe path
    t_r, q_r, v_r, tau_ff, planned_toe = _settle_and_resample(plan, robot, control_dt, settle, feedforward)
    imp = sol.get("impact", {})
    ball_sol = sol.get("ball", {})
    goal = np.asarray(problem["goal"]["position"], float)
    start = np.asarray(bp["position"], float)
    gravity = float(problem.get("gravity", 9.81))
    t_imp = plan["impact_time"]
    mu_floor = float(problem.get("motion", {}).get("ground_friction", 0.7))
    if pert.floor_friction is not None:
        mu_floor = float(pert.floor_friction)
    _say(
        progress,
        f"simulating (kp {np.round(kp, 4).tolist() if kp.ndim else kp}, dt {timestep:g}/{coarse:g} s, "
        f"feed-forward {feedforward})",
    )
    rep = simulate_kick(
        str(robot.urdf_path),
        t_r,
        q_r,
        v_r,
        plan["joint_names"],
        ball=ball,
        ball_start=start[:2],
        goal=goal,
        planned_v0=ball_sol.get("v0"),
        planned_omega0=ball_sol.get("omega0"),
        impact_time=t_imp,
        planned_toe=planned_toe,
        planned_toe_velocity=imp.get("toe_velocity"),
        toe_body=toe_body,
        toe_offset=tuple(toe_pl.translation),
        soles=soles,
        kp=kp,
        kd=kd,
        tau_ff=tau_ff,
        control_dt=control_dt,
        timestep=timestep,
        coarse_timestep=coarse,
        t_after=t_after,
        contact=contact,
        gravity=gravity,
        armature=dict(zip(plan["joint_names"], robot.armature)),
        sole_ball_contact=sole_ball,
        floor_solref=floor_solref,
        floor_solimp=floor_solimp,
        stop_at_landing=False,
        impact_switch=impact_switch,
        noslip_iterations=noslip_iterations,
        floor_torsion=floor_torsion,
        flight_timestep=flight_timestep,
        impratio=impratio,
        ball_robot_solreffriction=ball_robot_solreffriction,
        ball_robot_condim=ball_robot_condim,
        fine_distance=fine_distance,
        digital_servo=digital_servo,
        switch_after_contact=switch_after_contact,
        foot_calibration=foot_calibration,
        floor_friction=mu_floor,
        servo_delay_ticks=pert.servo_delay_ticks,
        body_mass_scale=pert.body_mass_scale,
    )
    _say(progress, "simulated; measuring")
    # ---- extra diagnostics
    normal = np.asarray(imp.get("normal", [np.nan] * 3), float)
    rep["robot_name"] = name
    rep["problem_name"] = sol.get("problem_name", problem.get("name"))
    rep["solution_source"] = src
    rep["plan_success"] = bool((sol.get("status") or {}).get("success", False))
    rep["replanned"] = replanned
    rep["kp"], rep["kd"] = kp, kd
    rep["feedforward"] = bool(feedforward)
    rep["digital_servo"] = bool(digital_servo)
    rep["settle"] = float(settle)
    rep["floor_friction"] = mu_floor
    rep["perturbation"] = pert if perturbation is not None else None
    rep["planned_impact_point"] = np.asarray(imp.get("point", [np.nan] * 3), float)
    rep["planned_normal"] = normal
    rep["planned_effective_mass"] = (sol.get("robot") or {}).get("effective_mass")
    toe = rep["toe"]
    if toe["t"].size and t_imp is not None:
        k = int(np.argmin(np.abs(toe["t"] - rep["planned_impact_time"])))
        rep["toe_velocity_at_impact_plan_time"] = toe["v"][k]
        rep["toe_position_at_impact_plan_time"] = toe["p"][k]
    _posture_vs_plan(rep, t_r, q_r)
    rep["kick_restitution"] = _kick_restitution(rep, normal)
    hit = rep.get("first_hit")
    if hit is not None and np.all(np.isfinite(rep["planned_impact_point"])):
        # the planned contact point is on the ball's surface; the simulated one is mid-penetration
        rep["hit_point_offset"] = float(np.linalg.norm(hit["point"] - rep["planned_impact_point"]))
        if np.all(np.isfinite(normal)):
            rep["hit_normal_angle_deg"] = float(np.degrees(np.arccos(np.clip(hit["normal"] @ normal, -1.0, 1.0))))
    row = rep.get("kick_row_restitution")
    if row:
        rep["kick_row_cor"] = row["cor"]
        rep["kick_first_step_penetration"] = row["first_step_penetration"]
        rep["kick_first_step_dt"] = row["first_step_dt"]
    rep["paper_figures"] = dict(PAPER_FIGURES)
    rep["verdict"] = verdict(rep, tolerance)
    rep["success"], rep["reasons"] = rep["verdict"]["success"], rep["verdict"]["reasons"]
    opts = dict(
        kp=kp,
        kd=kd,
        timestep=timestep,
        feedforward=feedforward,
        coarse_timestep=coarse_timestep,
        control_dt=control_dt,
        contact_time=contact_time,
        floor_solref=floor_solref,
        floor_solimp=floor_solimp,
        impact_switch=impact_switch,
        kicking_foot_floor=kicking_foot_floor,
        noslip_iterations=noslip_iterations,
        floor_torsion=floor_torsion,
        flight_timestep=flight_timestep,
        t_after=t_after,
        settle=settle,
        impratio=impratio,
        ball_robot_solreffriction=ball_robot_solreffriction,
        ball_robot_condim=ball_robot_condim,
        fine_distance=fine_distance,
        digital_servo=digital_servo,
        switch_after_contact=switch_after_contact,
        foot_calibration=foot_calibration,
    )
    if trials:
        if perturbation is not None:
            raise ValueError("trials start from the nominal physics: do not pass a perturbation with trials")
        rep["trials"] = run_trials(
            sol,
            int(trials),
            outdir,
            spread=spread,
            seed=seed,
            tolerance=tolerance,
            progress=progress,
            nominal=rep,
            _prepared=(sol, src, robot, plan, problem),
            **opts,
        )
    files = []
    if outdir is not None:
        files = _write_outputs(
            rep, outdir, planned_toe, ball_sol, start, goal, gravity, plots, plot_ball_comparison, plot_toe_comparison
        )
    rep["files"] = files
    rep["total_wall_time"] = time.perf_counter() - wall0
    return rep


def _posture_vs_plan(rep, t_plan, q_plan, max_error_deg: float = 30.0):
    """Base orientation error against the plan; ``upright`` then means "within 30 deg of the plan".

    The planned waist may itself tilt (GR-001's plan leans up to ~67 deg), so the absolute
    tilt of :func:`simulate_kick` (kept as ``max_tilt_deg``) says little on its own.
    """
    rob = rep["robot"]
    if not rob["t"].size:
        return
    ts = rob["t"] + t_plan[0]
    qp = np.array([np.interp(ts, t_plan, q_plan[:, c]) for c in range(3, 7)]).T  # x y z w
    qp /= np.linalg.norm(qp, axis=1, keepdims=True)
    qs = rob["base_quat"]  # w x y z
    dots = np.abs(qs[:, 0] * qp[:, 3] + np.einsum("ij,ij->i", qs[:, 1:], qp[:, :3]))
    err = np.degrees(2 * np.arccos(np.clip(dots, -1.0, 1.0)))
    rep["max_base_rotation_error_deg"] = float(err.max())
    over = np.nonzero(err >= max_error_deg)[0]
    rep["fall_time"] = float(ts[over[0]]) if over.size else None  # plan clock
    rep["plan_max_tilt_deg"] = float(
        np.degrees(max(math.acos(min(1.0, 1 - 2 * (x * x + y * y))) for x, y, _z, _w in qp))
    )
    rep["upright_absolute"] = rep.get("upright")
    rep["upright"] = bool(err.max() < max_error_deg)


#: chi-square quantile of 2 degrees of freedom at 95 %: the 95 % ellipse is x^T C^-1 x <= 5.991
CHI2_2DOF_95 = 5.991464547107979


def landing_ellipse(points, level: float = CHI2_2DOF_95) -> dict:
    """Mean and 95 % ellipse of landing points (x, y) [m].

    The ellipse {p : (p - mean)^T C^-1 (p - mean) <= level} of the sample covariance C
    holds 95 % of a normal spread of landings. Returns ``mean``, ``cov``, ``semi_axes``
    (major, minor) [m] and ``angle`` of the major axis from x [rad].
    """
    pts = np.asarray(points, float)[:, :2]
    mean = pts.mean(axis=0)
    cov = np.cov(pts.T) if len(pts) > 1 else np.zeros((2, 2))
    w, vec = np.linalg.eigh(cov)
    w = np.clip(w, 0.0, None)
    return {
        "mean": mean,
        "cov": cov,
        "semi_axes": np.sqrt(level * w[::-1]),
        "angle": float(math.atan2(vec[1, 1], vec[0, 1])),
        "n": len(pts),
    }


def run_trials(
    solution_path_or_dict,
    n_trials: int,
    outdir=None,
    *,
    spread: TrialSpread | None = None,
    seed: int = 0,
    tolerance: float = 1.0,
    progress: bool = False,
    nominal: dict | None = None,
    _prepared=None,
    **options,
) -> dict:
    """Robustness trials: ``n_trials`` simulations of one plan with perturbed physics.

    Each trial draws a :class:`Perturbation` from ``spread`` (e, mu_s, floor friction, ball
    mass, every robot body's mass and inertia, every joint's servo gains, a servo delay)
    and runs :func:`simulate_solution` with it; the plan, its feed-forward torques and the
    servo reference stay nominal, as on a real robot whose model is off. ``options`` go to
    :func:`simulate_solution`.

    Returns:
        ``{"n", "seed", "spread", "trials": [per-trial figures], "landing": landing_ellipse
        of the landed trials, "goal", "nominal_landing", "passed", "fallen", "not_landed",
        "files"}``; with ``outdir``, the plot ``sim_landing_spread.png``.
    """
    spread = spread or TrialSpread()
    if _prepared is None:
        sol, src = _load_solution(solution_path_or_dict)
        robot, plan, problem = _check(sol, src)
        _prepared = (sol, src, robot, plan, problem)
    sol, src, robot, plan, problem = _prepared
    links, _ = _urdf_links_and_collisions(robot.urdf_path)
    rng = np.random.default_rng(seed)
    bp = problem["ball"]
    mu_floor = float(problem.get("motion", {}).get("ground_friction", 0.7))
    goal = np.asarray(problem["goal"]["position"], float)
    trials = []
    for i in range(int(n_trials)):
        pert = spread.draw(
            rng,
            float(bp["restitution"]),
            float(bp["friction"]),
            mu_floor,
            float(bp["mass"]),
            len(links),
            len(plan["joint_names"]),
        )
        rep = simulate_solution(
            sol, None, plots=False, tolerance=tolerance, perturbation=pert, _prepared=_prepared, **options
        )
        row = {
            "restitution": pert.restitution,
            "ball_friction": pert.ball_friction,
            "floor_friction": pert.floor_friction,
            "ball_mass": pert.ball_mass,
            "body_mass_scale_range": [min(pert.body_mass_scale), max(pert.body_mass_scale)],
            "gain_scale_range": [min(pert.gain_scale), max(pert.gain_scale)],
            "servo_delay_ticks": pert.servo_delay_ticks,
            "landed": bool(rep["landed"]),
            "landing_point": rep["landing_point"],
            "landing_error_pct": rep["landing_error_pct"],
            "apex_ratio": rep["apex_ratio"],
            "toe_velocity_error_pct": rep["toe_velocity_error_pct"],
            "upright": bool(rep["upright"]),
            "success": rep["verdict"]["success"],
            "reasons": rep["verdict"]["reasons"],
        }
        trials.append(row)
        _say(
            progress,
            f"trial {i + 1}/{n_trials}: e {pert.restitution:.3f}, delay {pert.servo_delay_ticks}: landing "
            f"{_v(rep['landing_point'], 1e3, 1)} mm, " + ("pass" if row["success"] else "; ".join(row["reasons"])),
        )
    landed = [r["landing_point"] for r in trials if r["landed"]]
    out = {
        "n": len(trials),
        "seed": int(seed),
        "spread": asdict(spread),
        "tolerance_pct": float(tolerance),
        "goal": goal,
        "trials": trials,
        "landing": landing_ellipse(landed) if len(landed) >= 2 else None,
        "passed": sum(r["success"] for r in trials),
        "fallen": sum(not r["upright"] for r in trials),
        "not_landed": sum(not r["landed"] for r in trials),
        "landing_error_pct_mean": float(np.nanmean([r["landing_error_pct"] for r in trials]))
        if trials
        else float("nan"),
        "landing_error_pct_max": float(np.nanmax([r["landing_error_pct"] for r in trials])) if landed else float("nan"),
        "nominal_landing": None if nominal is None else nominal.get("landing_point"),
        "files": [],
    }
    if outdir is not None and landed:
        Path(outdir).mkdir(parents=True, exist_ok=True)
        out["files"] = [
            plot_landing_spread(out, np.asarray(bp["position"], float), Path(outdir) / "sim_landing_spread.png")
        ]
    return out


def plot_landing_spread(trials: dict, start, path) -> str:
    """Landing points of the trials, their mean and 95 % ellipse, the goal (plan view)."""
    from matplotlib.patches import Ellipse  # noqa: PLC0415

    from .simulation import _plt  # noqa: PLC0415

    plt = _plt()
    goal = np.asarray(trials["goal"], float)
    dist = float(np.linalg.norm((goal - np.asarray(start, float))[:2]))
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    rows = [r for r in trials["trials"] if r["landed"]]
    pts = np.array([r["landing_point"][:2] for r in rows])
    ok = np.array([r["success"] for r in rows])
    mm = 1e3
    rel = (pts - goal[:2]) * mm
    if ok.any():
        ax.plot(rel[ok, 0], rel[ok, 1], "o", ms=4, color="tab:blue", alpha=0.7, label=f"trial, passed ({ok.sum()})")
    if (~ok).any():
        ax.plot(rel[~ok, 0], rel[~ok, 1], "x", ms=5, color="tab:red", label=f"trial, failed ({(~ok).sum()})")
    tol = trials["tolerance_pct"] / 100 * dist * mm
    ax.add_patch(
        plt.Circle((0, 0), tol, fill=False, ls="--", color="0.4", label=f"tolerance {trials['tolerance_pct']:g} %")
    )
    ax.plot(0, 0, "*", ms=14, color="tab:green", label="goal")
    land = trials.get("landing")
    if land:
        c = (np.asarray(land["mean"]) - goal[:2]) * mm
        a, b = np.asarray(land["semi_axes"]) * mm
        ax.add_patch(
            Ellipse(
                c,
                2 * a,
                2 * b,
                angle=math.degrees(land["angle"]),
                fill=False,
                lw=2,
                color="tab:orange",
                label="95 % ellipse",
            )
        )
        ax.plot(*c, "+", ms=12, mew=2, color="tab:orange", label="mean landing")
    if trials.get("nominal_landing") is not None and np.all(np.isfinite(trials["nominal_landing"])):
        nl = (np.asarray(trials["nominal_landing"])[:2] - goal[:2]) * mm
        ax.plot(*nl, "D", ms=7, color="k", label="nominal run")
    ax.set_xlabel("x - goal x [mm]")
    ax.set_ylabel("y - goal y [mm]")
    ax.set_title(f"Landing spread of {trials['n']} perturbed runs (distance {dist * mm:.0f} mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def _kick_restitution(rep, normal):
    """CoR of the toe-ball impact along n: -(v_B+ - v_T+).n / (v_B- - v_T-).n (ball at rest before)."""
    if not rep.get("contact_episodes") or not np.all(np.isfinite(normal)):
        return float("nan")
    t1 = rep["contact_episodes"][0][1]
    toe = rep["toe"]
    if not toe["t"].size:
        return float("nan")
    k = min(int(np.searchsorted(toe["t"], t1)), len(toe["t"]) - 1)
    v_toe_after = toe["v"][k]
    v_in = float(np.asarray(rep["toe_velocity_at_impact"]) @ normal)
    v_out = float((np.asarray(rep["launch_v0"]) - v_toe_after) @ normal)
    return v_out / v_in if v_in > 0 else float("nan")


def _planned_ball_path(v0, start, goal, gravity, n=200):
    v0 = np.asarray(v0, float)
    vz = v0[2]
    dz = goal[2] - start[2]
    tf = (vz + math.sqrt(max(vz**2 - 2 * gravity * dz, 0.0))) / gravity
    s = np.linspace(0.0, tf, n)[:, None]
    return start + v0 * s - 0.5 * np.array([0, 0, gravity]) * s**2


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if is_dataclass(x) and not isinstance(x, type):
        return _jsonable(asdict(x))
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if np.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def simulation_json(rep: dict, max_samples: int = 1500) -> dict:
    """The report as plain JSON: every summary key; the traces decimated to <= ``max_samples``."""
    out = {}
    for k, v in rep.items():
        if k in ("ball", "toe", "robot", "plan"):
            continue
        out[k] = _jsonable(v)

    def dec(rec, keys):
        n = len(rec["t"])
        step = max(1, int(math.ceil(n / max_samples)))
        return {k: _jsonable(np.asarray(rec[k])[::step]) for k in keys if k in rec}

    out["traces"] = {
        "ball": dec(rep["ball"], ("t", "p", "v", "omega")),
        "toe": dec(rep["toe"], ("t", "p", "v")),
        "robot": dec(rep["robot"], ("t", "base_pos", "base_quat", "tilt", "q", "q_ref", "tau", "cop", "zmp_margin")),
    }
    return out


def _write_outputs(rep, outdir, planned_toe, ball_sol, start, goal, gravity, plots, plot_ball, plot_toe):
    from .solution import write_json_atomic  # noqa: PLC0415

    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise PediOptError(f"{outdir}: output path exists and is not a directory")
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    if plots:
        bt = rep["ball"]
        sim_p = bt["p"]
        if rep.get("landed"):
            sim_p = sim_p[bt["t"] <= rep["landing_time"] + 1e-12]
        if rep.get("launch_time") is not None and np.isfinite(rep["launch_time"]):
            sim_p = sim_p[bt["t"][: len(sim_p)] >= rep["first_contact_time"] - 1e-3]
        if ball_sol.get("v0") is not None:
            files.append(
                plot_ball(
                    _planned_ball_path(ball_sol["v0"], start, goal, gravity),
                    sim_p,
                    outdir / "sim_ball_trajectory.png",
                    goal=goal,
                    landing_point=rep.get("landing_point") if rep.get("landed") else None,
                )
            )
        files.append(
            plot_toe(
                planned_toe,
                rep["toe"]["p"],
                rep["planned_impact_point"],
                outdir / "sim_toe_trajectory.png",
                ball_center=start,
            )
        )
    files += (rep.get("trials") or {}).get("files", [])
    rep["files"] = [str(f) for f in files] + [str(outdir / "simulation.json")]
    write_json_atomic(outdir / "simulation.json", simulation_json(rep))
    return rep["files"]


# --------------------------------------------------------------------------- report
def _f(x, digits=3):
    """A number rounded to ``digits`` significant figures ('-' when missing)."""
    if x is None:
        return "-"
    x = float(x)
    return "-" if not math.isfinite(x) else f"{x:.{digits}g}"


def _v(x, scale=1.0, digits=3):
    """A vector with each component at ``digits`` decimals after scaling."""
    a = np.asarray(x, float).reshape(-1) * scale
    return "-" if not np.all(np.isfinite(a)) else "[" + " ".join(f"{c:.{digits}f}" for c in a) + "]"


def _attr(obj, key):
    """``obj.key`` or ``obj[key]`` (a dataclass in a live report, a dict in a read one)."""
    if obj is None:
        return None
    return obj.get(key) if isinstance(obj, dict) else getattr(obj, key, None)


def _limits_comments(rep: dict) -> list[str]:
    """One line for each margin the run used up (at or beyond its limit)."""
    out = []
    zmp = rep.get("min_zmp_margin")
    if zmp is not None and math.isfinite(zmp) and zmp < 5e-4:
        out.append(
            f"centre of pressure at the sole edge (min margin {zmp * 1e3:.1f} mm): the support foot "
            "can tip or spin there; the planner's zmp_margin is used up"
        )
    yaw = rep.get("support_sole_yaw_before_impact_deg")
    if yaw is not None and yaw > 0.2:
        out.append(
            f"support sole spun {yaw:.2f} deg on the floor before the hit (the plan holds it fixed): the yaw "
            f"moment on it exceeded what Coulomb friction mu = {_f(rep.get('floor_friction'))} gives at its corners"
        )
    slip = rep.get("support_sole_slip_before_impact")
    if slip is not None and slip > 1e-3:
        out.append(f"support sole slid {slip * 1e3:.1f} mm before the hit")
    sat = rep.get("torque_saturation_fraction")
    if sat:
        out.append(
            f"a servo torque at its limit in {_f(100 * sat, 2)} % of the ticks "
            f"(peak {_f(rep.get('peak_torque'))} N m at {rep.get('peak_torque_joint')})"
        )
    over = rep.get("joints_over_velocity_limit")
    if over:
        out.append(f"joint speed over the URDF limit at {', '.join(over)}")
    dt1, dt = rep.get("kick_first_step_dt"), rep.get("timestep")
    if dt1 is not None and dt is not None and dt1 > 1.5 * dt:
        out.append(f"the foot-ball contact began on a {dt1 * 1e6:.0f} us step, not the {dt * 1e6:.0f} us contact "
                   "step: the foot met the ball away from the toe site; the first step of the contact is coarse")
    off = rep.get("hit_point_offset")
    if off is not None and off > 2e-3:
        out.append(
            f"the foot met the ball {off * 1e3:.1f} mm from the planned point (normal "
            f"{_f(rep.get('hit_normal_angle_deg'), 2)} deg off): the foot was not where the plan puts it, or its "
            "collision geometry is not where the plan's toe is"
        )
    wedge = rep.get("wedging_ratio")
    if wedge is not None and math.isfinite(wedge) and wedge > 0.05:
        out.append(f"ball wedged between foot and floor: floor impulse {100 * wedge:.0f} % of the kick's")
    if rep.get("plan_success") is False:
        out.append("the plan itself is not a successful solve (solution.json status)")
    return out


def format_simulation_report(report: dict) -> str:
    """The simulation report as a table a person can scan: plan vs simulated, the verdict.

    Times are on the plan's clock (t = 0 at the plan's start; the ``settle`` seconds before
    it hold the plan's first state so the floor contacts build up). Figures are rounded.
    """
    r = report
    settle = float(r.get("settle", 0.0) or 0.0)
    dist = r.get("planned_distance")
    kp, kd = np.asarray(r.get("kp", np.nan), float), np.asarray(r.get("kd", np.nan), float)
    gains = f"kp {_f(kp.mean())} N m/rad, kd {_f(kd.mean())} N m s/rad" + (" (mean)" if kp.ndim else "")
    servos = "digital" if r.get("digital_servo") else "analogue"
    e_target = _f(_attr(r.get("contact_params"), "target_e"))
    e_foot = _f(_attr(r.get("foot_drop_test"), "e"), 4)
    head = [
        f"MuJoCo check of '{r.get('problem_name')}' on {r.get('robot_name')}: {gains}, "
        f"feed-forward {'on' if r.get('feedforward') else 'off'}, {servos} servos",
        f"floor friction {_f(r.get('floor_friction'))} (the problem's), ball e {e_target}: "
        f"floor drop test {_f(r.get('measured_restitution'), 4)}, foot drop test {e_foot}",
        f"the run starts {settle:.2f} s before the plan's t = 0, holding its first state while the feet settle "
        "on the floor",
        "",
    ]
    land_err = r.get("landing_error")
    rows = [
        ("", "plan", "simulated", "difference"),
        (
            "landing point [mm]",
            _v(r.get("goal"), 1e3, 1),
            _v(r.get("landing_point"), 1e3, 1),
            f"{_f(land_err * 1e3 if land_err is not None else None, 4)} mm = {_f(r.get('landing_error_pct'))} % "
            f"of {(dist or float('nan')) * 1e3:.0f} mm",
        ),
        (
            "apex above the start [mm]",
            _f(1e3 * r.get("planned_apex_height", float("nan"))),
            _f(1e3 * r.get("apex_height", float("nan"))),
            f"{_f(100 * r.get('apex_ratio', float('nan')))} % of plan",
        ),
        ("launch velocity v0 [m/s]", _v(r.get("planned_v0")), _v(r.get("launch_v0")), f"{_f(r.get('v0_error_pct'))} %"),
        ("launch spin [rad/s]", _v(r.get("planned_omega0"), digits=2), _v(r.get("launch_omega0"), digits=2), ""),
        (
            "toe velocity at contact [m/s]",
            _v(r.get("planned_toe_velocity")),
            _v(r.get("toe_velocity_at_impact")),
            f"{_f(r.get('toe_velocity_error_pct'))} %",
        ),
        (
            "impact time [ms]",
            _f(1e3 * (r.get("planned_impact_time", float("nan")) - settle), 5),
            _f(1e3 * (r.get("first_contact_time", float("nan")) - settle), 5),
            f"{1e3 * r.get('impact_time_offset', float('nan')):+.2f} ms",
        ),
        (
            "contact [ms]",
            "",
            f"{_f(1e3 * r.get('contact_duration', float('nan')))} ms",
            f"CoR {_f(r.get('kick_row_cor'), 4)} (normal row)",
        ),
        (
            "first foot-ball contact",
            "toe point, normal n",
            f"{_attr(r.get('first_hit'), 'geom')} on {_attr(r.get('first_hit'), 'body')}",
            f"{_f(1e3 * r.get('hit_point_offset', float('nan')), 2)} mm from the "
            f"planned point, normal {_f(r.get('hit_normal_angle_deg'), 2)} deg off",
        ),
        (
            "support sole, before the hit",
            "fixed",
            f"yaw {_f(r.get('support_sole_yaw_before_impact_deg'), 2)} deg, "
            f"slip {_f(1e3 * r.get('support_sole_slip_before_impact', float('nan')), 2)} mm",
            "",
        ),
        (
            "base orientation",
            "",
            f"max {r.get('max_base_rotation_error_deg', float('nan')):.1f} deg from plan",
            "upright" if r.get("upright") else "FELL",
        ),
        ("min ZMP margin [mm]", "", f"{1e3 * r.get('min_zmp_margin', float('nan')):.1f}", ""),
        ("peak joint speed [rad/s]", "", f"{_f(r.get('peak_joint_speed'))} ({r.get('peak_joint_speed_joint')})", ""),
        ("peak torque [N m]", "", f"{_f(r.get('peak_torque'))} ({r.get('peak_torque_joint')})", ""),
    ]
    w = [max(len(str(row[i])) for row in rows) for i in range(4)]
    table = ["  ".join(str(c).ljust(w[i]) for i, c in enumerate(row)).rstrip() for row in rows]
    table.insert(1, "  ".join("-" * x for x in w))
    notes = [f"  ! {c}" for c in _limits_comments(r)]
    pf = r.get("paper_figures", PAPER_FIGURES)
    paper = (
        f"paper's OpenHRP3 check (GR-001): landing {pf['landing_error_pct']} %, apex {100 * pf['apex_ratio']:.1f} %, "
        f"toe speed error {pf['toe_velocity_error_pct']} %"
    )
    out = head + table + ([""] + notes if notes else []) + ["", paper]
    tr = r.get("trials")
    if tr:
        land = tr.get("landing")
        g = np.asarray(tr["goal"], float)
        out.append("")
        sp = tr["spread"]
        out.append(
            f"robustness trials: {tr['n']} runs (seed {tr['seed']}; sigma e {sp['sigma_e']:g}, mu {sp['sigma_mu']:g}, "
            f"mass {sp['sigma_mass']:g}, gains {sp['sigma_gain']:g}, delay 0-{sp['delay_ticks']} ticks): "
            f"{tr['passed']} passed, {tr['fallen']} fell, {tr['not_landed']} did not land"
        )
        if land:
            off = (np.asarray(land["mean"]) - g[:2]) * 1e3
            a, b = np.asarray(land["semi_axes"]) * 1e3
            out.append(
                f"  mean landing {_v(off, digits=1)} mm from the goal; 95 % ellipse {a:.1f} x {b:.1f} mm "
                f"(semi-axes, major at {math.degrees(land['angle']):.0f} deg); landing error mean "
                f"{_f(tr['landing_error_pct_mean'])} %, max {_f(tr['landing_error_pct_max'])} %"
            )
    v = r.get("verdict") or {}
    out.append("")
    if v.get("success"):
        out.append(f"verdict: PASS (landing within {v.get('tolerance_pct'):g} % of the distance, robot upright)")
    else:
        out.append("verdict: FAIL: " + "; ".join(v.get("reasons", ["?"])))
    out.append(f"wall time {r.get('total_wall_time', r.get('wall_time', float('nan'))):.0f} s")
    files = list(dict.fromkeys(r.get("files") or []))
    if files:
        out.append("wrote " + ", ".join(files))
    return "\n".join(out)
