r"""Validation of kick plans in the MuJoCo physics engine.

Experiments, each independent of the planner:

* :func:`drop_test` drops the ball on the floor and measures its coefficient of
  restitution (CoR), as Farkas & Ramsier do with a real ball (paper ref [23]);
  :func:`ball_contact_solref` chooses MuJoCo contact parameters so that the measured
  CoR equals the paper's ``e`` (a linear mass-spring-damper, then a secant correction).
* :func:`foot_drop_test` throws the ball at the kicking foot held fixed (the robot in its
  URDF zero posture, no plan); :func:`calibrate_foot_contact` sets the ball-foot contact
  pairs' damping from it, as the floor drop test does for the ball-floor contact.
* :func:`simulate_ball_flight` launches a free ball (no robot) and reports where it
  crosses the goal height, to check the inverse ballistics (paper Section III).
* :func:`simulate_kick` builds robot + floor + ball from a URDF, tracks a planned
  whole-body trajectory with PD position servos (torques clipped to the URDF effort
  limits) and measures the launch, the landing point, the ZMP and the robot's posture,
  as the paper's OpenHRP3 validation does (Section X).

The contact model. MuJoCo's soft contact, with constant impedance :math:`d`
(``solimp = (d, d, ...)``) and the direct form ``solref = (-k, -b)``, gives the
penetration :math:`x` of a contact the dynamics

.. math:: \ddot x = -(1 - d)\,a_0 - b\,\dot x - k\,x

(:math:`a_0` the unconstrained acceleration, gravity for a ball on the floor): a linear
mass-spring-damper whose natural frequency and damping ratio do not depend on the mass.
Without the unilateral clamp its CoR is :math:`e = \exp(-\zeta\pi/\sqrt{1-\zeta^2})`.
The constraint force cannot pull, so the ball leaves a little early and the measured CoR
is about 0.01 higher; :func:`ball_contact_solref` removes that with a few drop tests.

Conventions. Plans are in Pinocchio's convention: ``q[:, :7]`` is the free-flyer base
``[x y z qx qy qz qw]`` and ``v[:, :6]`` its velocity in the base frame
(linear, angular); MuJoCo's free joint is ``[x y z qw qx qy qz]`` with the linear
velocity in the world frame. Everything else is world frame, SI units.
"""

from __future__ import annotations

import functools
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace

import numpy as np

from .exceptions import PediOptError

__all__ = [
    "ContactParams",
    "DropTestResult",
    "PlanShapeError",
    "SimBall",
    "SimulationError",
    "SoleSpec",
    "UnknownJointError",
    "UrdfLoadError",
    "ball_contact_solref",
    "FootDropResult",
    "calibrate_foot_contact",
    "foot_drop_test",
    "build_kick_model",
    "demo_swing_plan",
    "drop_test",
    "format_report",
    "linear_damping_ratio",
    "measure_toe_ball_contact",
    "plot_ball_comparison",
    "plot_toe_comparison",
    "simulate_ball_flight",
    "simulate_kick",
]

GRAVITY = 9.81


# --------------------------------------------------------------------------- errors
class SimulationError(PediOptError):
    """Root of the errors raised by the MuJoCo validation."""


class UrdfLoadError(SimulationError):
    """The URDF cannot be read, or MuJoCo cannot compile it."""


class UnknownJointError(SimulationError):
    """A joint named in the plan is not a joint of the simulated model."""


class PlanShapeError(SimulationError):
    """An array of the plan has the wrong shape or is not finite."""


def _mujoco():
    try:
        import mujoco  # noqa: PLC0415
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise SimulationError("the MuJoCo validation needs the 'mujoco' package (pip install mujoco)") from exc
    return mujoco


# --------------------------------------------------------------------------- ball
@dataclass(frozen=True)
class SimBall:
    """The ball as simulated (defaults: the paper's Section X rubber ball).

    Attributes:
        radius: r [m].
        mass: m_B [kg].
        rho: Construction coefficient; inertia rho m r^2 (2/5 for a solid sphere).
        friction: Static friction coefficient mu_s with the foot and the floor.
        restitution: Coefficient of restitution e the contact is tuned to.
    """

    radius: float = 0.0243
    mass: float = 0.010
    rho: float = 0.4
    friction: float = 0.5
    restitution: float = 0.74

    @property
    def inertia(self) -> float:
        """Principal moment of inertia rho m r^2 [kg m^2]."""
        return self.rho * self.mass * self.radius**2

    @classmethod
    def from_any(cls, obj) -> SimBall:
        """A SimBall from a SimBall, a dict or an object with similar attribute names.

        Accepted names: radius/r, mass/m/m_B, rho, friction/mu/mu_s,
        restitution/e/cor. Missing fields keep the paper's values.
        """
        if obj is None:
            return cls()
        if isinstance(obj, cls):
            return obj
        get = obj.get if isinstance(obj, dict) else (lambda k, _o=obj: getattr(_o, k, None))
        aliases = {
            "radius": ("radius", "r"),
            "mass": ("mass", "m", "m_B"),
            "rho": ("rho",),
            "friction": ("friction", "mu", "mu_s"),
            "restitution": ("restitution", "e", "cor"),
        }
        kw = {}
        for name, keys in aliases.items():
            for k in keys:
                val = get(k)
                if val is not None:
                    kw[name] = float(val)
                    break
        return cls(**kw)


@dataclass(frozen=True)
class ContactParams:
    """MuJoCo contact parameters of the ball (its geom has the highest priority).

    Attributes:
        solref: ``(-k, -b)``, MuJoCo's direct stiffness/damping form.
        solimp: ``(d, d, width, 0.5, 2)``, a constant impedance d.
        stiffness: k, penetration stiffness per unit effective mass [1/s^2].
        damping: b [1/s].
        damping_ratio: b / (2 sqrt(k)).
        contact_time: Half period of the damped oscillation pi / omega_d [s]; the
            unclamped contact lasts this long.
        target_e: CoR asked for.
        measured_e: CoR measured by the drop test with these parameters (nan if not
            measured).
        timestep: Physics timestep used for the calibration [s].
    """

    solref: tuple
    solimp: tuple
    stiffness: float
    damping: float
    damping_ratio: float
    contact_time: float
    target_e: float
    measured_e: float = float("nan")
    timestep: float = float("nan")

    def stiffness_n_per_m(self, mass: float) -> float:
        """Equivalent spring stiffness for a ball of ``mass`` on a fixed surface [N/m]."""
        return self.stiffness * mass

    def rest_penetration(self, gravity: float = GRAVITY) -> float:
        """Static penetration of a ball resting on the floor, (1 - d) g / k [m]."""
        return (1.0 - self.solimp[0]) * gravity / self.stiffness


def linear_damping_ratio(e: float) -> float:
    r"""Damping ratio of a linear spring-damper contact whose CoR is ``e``.

    Inverse of :math:`e = \exp(-\zeta\pi/\sqrt{1-\zeta^2})`:
    :math:`\zeta = -\ln e / \sqrt{\pi^2 + \ln^2 e}`.
    """
    if not 0.0 < e < 1.0:
        raise SimulationError(f"restitution must be in (0, 1) (got {e})")
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le**2)


def _contact_from_ratio(e, zeta, contact_time, impedance, omega_n=None):
    if omega_n is None:
        omega_n = math.pi / (contact_time * math.sqrt(1.0 - zeta**2))
    k = omega_n**2
    b = 2.0 * zeta * omega_n
    return ContactParams(
        solref=(-k, -b),
        solimp=(impedance, impedance, 0.001, 0.5, 2.0),
        stiffness=k,
        damping=b,
        damping_ratio=zeta,
        contact_time=contact_time,
        target_e=e,
    )


def ball_contact_solref(
    e: float,
    mass: float = 0.010,
    contact_time: float = 5e-4,
    timestep: float = 1e-5,
    calibrate: bool = True,
    impedance: float = 0.99,
    radius: float = 0.0243,
    drop_height: float = 0.2,
    tol: float = 2e-3,
) -> ContactParams:
    """Contact parameters giving the ball a coefficient of restitution ``e``.

    The stiffness sets the contact duration (``contact_time``, the half period of the
    damped oscillation); the damping starts at the linear model's value
    (:func:`linear_damping_ratio`) and, when ``calibrate``, is corrected by a secant
    iteration on the damping ratio until the drop test measures ``e`` within ``tol``.
    Results are cached.

    Args:
        e: Target CoR, in (0, 1).
        mass: Ball mass [kg]. The MuJoCo parameters do not depend on it; it only scales
            the equivalent stiffness in N/m (:meth:`ContactParams.stiffness_n_per_m`).
        contact_time: Wanted contact duration [s]. Must span >= ~20 timesteps.
        timestep: Physics timestep of the calibration drop tests [s]; use the one of
            the simulation.
        calibrate: Correct the damping by drop tests (otherwise the linear formula).
        impedance: Constant MuJoCo impedance d in (0, 1).
        radius: Ball radius for the drop test [m].
        drop_height: Drop height of the calibration [m] (sets the impact speed).
        tol: Tolerance on the measured CoR.
    """
    return _ball_contact_cached(
        float(e),
        float(mass),
        float(contact_time),
        float(timestep),
        bool(calibrate),
        float(impedance),
        float(radius),
        float(drop_height),
        float(tol),
    )


@functools.lru_cache(maxsize=64)
def _ball_contact_cached(e, mass, contact_time, timestep, calibrate, impedance, radius, drop_height, tol):
    zeta0 = linear_damping_ratio(e)
    omega_n = math.pi / (contact_time * math.sqrt(1.0 - zeta0**2))
    ball = SimBall(radius=radius, mass=mass, restitution=e)

    def measure(zeta):
        c = _contact_from_ratio(e, zeta, contact_time, impedance, omega_n)
        return drop_test(ball=ball, height=drop_height, timestep=timestep, contact=c).e, c

    m0, c0 = measure(zeta0)
    if not calibrate:
        return replace(c0, measured_e=m0, timestep=timestep)
    # the clamp makes the ball leave early: the CoR is higher than e, so more damping
    z1 = zeta0 * 1.1
    m1, c1 = measure(z1)
    best = min(((abs(m0 - e), m0, c0), (abs(m1 - e), m1, c1)), key=lambda x: x[0])
    za, ma, zb, mb = zeta0, m0, z1, m1
    for _ in range(8):
        if best[0] < tol or mb == ma:
            break
        zc = zb + (e - mb) * (zb - za) / (mb - ma)
        zc = min(max(zc, 1e-4), 0.999)
        mc, cc = measure(zc)
        if abs(mc - e) < best[0]:
            best = (abs(mc - e), mc, cc)
        za, ma, zb, mb = zb, mb, zc, mc
    return replace(best[2], measured_e=best[1], timestep=timestep)


def _ball_geom_xml(ball: SimBall, contact: ContactParams, name="ball") -> str:
    return (
        f'<geom name="{name}" type="sphere" size="{ball.radius!r}" priority="2" condim="3" '
        f'friction="{ball.friction!r} 0 0" solref="{contact.solref[0]!r} {contact.solref[1]!r}" '
        f'solimp="{" ".join(repr(float(s)) for s in contact.solimp)}" contype="1" conaffinity="1"/>'
    )


def _ball_body_xml(ball: SimBall, contact: ContactParams, pos) -> str:
    inertia = ball.inertia
    return (
        f'<body name="ball" pos="{float(pos[0])!r} {float(pos[1])!r} {float(pos[2])!r}"><freejoint name="ball"/>'
        f'<inertial pos="0 0 0" mass="{ball.mass!r}" diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>'
        f"{_ball_geom_xml(ball, contact)}</body>"
    )


@dataclass(frozen=True)
class DropTestResult:
    """What a drop test measured.

    Attributes:
        e: CoR v_out / v_in, both taken at the instant the ball centre crosses the
            height r (first touch / separation), so gravity during the steps is removed.
        e_height: sqrt(h_rebound / h_drop) from the rebound apex (Farkas & Ramsier).
        v_in: Impact speed [m/s].
        v_out: Rebound speed [m/s].
        contact_duration: Time with the ball-floor contact active [s].
        max_penetration: Deepest penetration of the ball into the floor [m].
        target_e: CoR the contact was tuned to.
    """

    e: float
    e_height: float
    v_in: float
    v_out: float
    contact_duration: float
    max_penetration: float
    target_e: float


def drop_test(
    e: float | None = None,
    ball: SimBall | None = None,
    height: float = 0.2,
    timestep: float = 1e-5,
    contact: ContactParams | None = None,
    integrator: str = "implicitfast",
) -> DropTestResult:
    """Drop the ball on the floor in MuJoCo and measure its coefficient of restitution.

    The free fall is exact, so the ball starts 1 mm above the floor with the speed of a
    fall from ``height``; the contact and the rebound are simulated.

    Args:
        e: CoR to build the contact for (``ball.restitution`` if None). Ignored when
            ``contact`` is given.
        ball: Ball parameters (paper's ball if None).
        height: Drop height of the ball's bottom above the floor [m].
        timestep: Physics timestep [s].
        contact: Contact parameters to test (default: :func:`ball_contact_solref`).
        integrator: MuJoCo integrator name.
    """
    mujoco = _mujoco()
    ball = SimBall.from_any(ball)
    target = ball.restitution if e is None else float(e)
    if contact is None:
        contact = ball_contact_solref(target, ball.mass, timestep=timestep, radius=ball.radius)
    gap = 1e-3
    r = ball.radius
    v_in = math.sqrt(2 * GRAVITY * height)
    v_start = math.sqrt(max(v_in**2 - 2 * GRAVITY * gap, 0.0))
    xml = (
        f'<mujoco><option timestep="{timestep!r}" integrator="{integrator}"/><worldbody>'
        '<geom name="floor" type="plane" size="1 1 0.1" contype="1" conaffinity="1"/>'
        f"{_ball_body_xml(ball, contact, (0.0, 0.0, r + gap))}</worldbody></mujoco>"
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qvel[2] = -v_start
    state, t_on, pen, v_out_surface = 0, 0.0, 0.0, float("nan")
    v_in_surface = v_in
    t_limit = 2 * gap / max(v_start, 1e-6) + 0.2 + 4 * contact.contact_time
    while d.time < t_limit:
        z_prev, vz_prev = float(d.qpos[2]), float(d.qvel[2])
        mujoco.mj_step(m, d)
        if state == 0 and d.ncon > 0:
            state, t_on = 1, d.time
            # speed at the crossing of z = r, from the last free-flight state
            v_in_surface = math.sqrt(vz_prev**2 + 2 * GRAVITY * max(z_prev - r, 0.0))
        if state == 1:
            pen = max(pen, r - float(d.qpos[2]))
            if d.ncon == 0:
                state = 2
                duration = d.time - t_on
                vz, z = float(d.qvel[2]), float(d.qpos[2])
                v_out_surface = math.sqrt(max(vz**2 + 2 * GRAVITY * (z - r), 0.0)) if vz > 0 else 0.0
                z_apex = z + max(vz, 0.0) ** 2 / (2 * GRAVITY)
                break
    if state != 2:
        raise SimulationError(f"drop test: the ball did not rebound within {t_limit:.3g} s")
    h_rebound = z_apex - r
    return DropTestResult(
        e=v_out_surface / v_in_surface,
        e_height=math.sqrt(max(h_rebound, 0.0) / height),
        v_in=v_in_surface,
        v_out=v_out_surface,
        contact_duration=duration,
        max_penetration=pen,
        target_e=target,
    )


# --------------------------------------------------------------------------- free flight
def _goal_crossing(t0, z0, vz0, z_goal, gravity):
    """Time after ``t0`` at which a ballistic z(t) descends through ``z_goal`` (exact)."""
    # z0 + vz0 s - g s^2 / 2 = z_goal, the later root
    disc = vz0**2 + 2 * gravity * (z0 - z_goal)
    return (vz0 + math.sqrt(max(disc, 0.0))) / gravity


def simulate_ball_flight(
    p0,
    v0,
    omega0=(0.0, 0.0, 0.0),
    ball: SimBall | None = None,
    z_end: float | None = None,
    timestep: float = 1e-4,
    t_max: float = 5.0,
    gravity: float = GRAVITY,
    integrator: str = "RK4",
) -> dict:
    """Fly a free ball in MuJoCo (no robot, no floor) until its centre returns to ``z_end``.

    The ball is a free joint with a sphere geom of mass m and inertia rho m r^2 (explicit
    ``diaginertia``). The crossing of ``z_end`` is located exactly inside the last step
    (the motion in a step is ballistic).

    Args:
        p0: Ball centre at launch [m], world frame. Shape (3,).
        v0: Launch velocity [m/s]. Shape (3,).
        omega0: Launch angular velocity [rad/s], world frame. Shape (3,).
        ball: Ball parameters.
        z_end: Height of the centre that ends the flight [m] (default p0[2]).
        timestep: Physics timestep [s].
        t_max: Give up after this flight time [s].
        gravity: g [m/s^2] along -Z.
        integrator: MuJoCo integrator ("RK4" integrates the parabola exactly).

    Returns:
        Dict with ``t`` (N,), ``p`` (N, 3), ``v`` (N, 3), ``omega`` (N, 3), the last
        sample being the landing; ``landing_point`` (3,), ``landing_time`` [s],
        ``apex`` (3,) (highest sample, refined analytically).
    """
    mujoco = _mujoco()
    ball = SimBall.from_any(ball)
    p0 = _vec(p0, 3, "p0")
    v0 = _vec(v0, 3, "v0")
    omega0 = _vec(omega0, 3, "omega0")
    z_end = float(p0[2]) if z_end is None else float(z_end)
    contact = _contact_from_ratio(0.74, linear_damping_ratio(0.74), 5e-4, 0.99)
    xml = (
        f'<mujoco><option timestep="{timestep!r}" integrator="{integrator}" gravity="0 0 {-gravity!r}"/>'
        f"<worldbody>{_ball_body_xml(ball, contact, (0.0, 0.0, 0.0))}</worldbody></mujoco>"
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qpos[:3] = p0
    d.qpos[3:7] = (1, 0, 0, 0)
    d.qvel[:3] = v0
    d.qvel[3:6] = omega0  # the body frame is the world frame at t = 0
    ts, ps, vs, ws = [0.0], [p0.copy()], [v0.copy()], [omega0.copy()]
    landed = False
    while d.time < t_max:
        z_prev, vz_prev, t_prev = float(d.qpos[2]), float(d.qvel[2]), float(d.time)
        p_prev, v_prev = d.qpos[:3].copy(), d.qvel[:3].copy()
        mujoco.mj_step(m, d)
        if d.qvel[2] < 0 and d.qpos[2] <= z_end and d.time > timestep * 0.5:
            s = _goal_crossing(t_prev, z_prev, vz_prev, z_end, gravity)
            ts.append(t_prev + s)
            ps.append(p_prev + v_prev * s - 0.5 * np.array([0, 0, gravity]) * s**2)
            vs.append(v_prev - np.array([0, 0, gravity]) * s)
            ws.append(_world_angvel(d, 0))
            landed = True
            break
        ts.append(float(d.time))
        ps.append(d.qpos[:3].copy())
        vs.append(d.qvel[:3].copy())
        ws.append(_world_angvel(d, 0))
    if not landed:
        raise SimulationError(f"ball flight: the ball did not come back to z = {z_end:.4g} m within {t_max} s")
    p = np.array(ps)
    t_apex = max(0.0, float(v0[2]) / gravity)
    apex = p0 + v0 * t_apex - 0.5 * np.array([0, 0, gravity]) * t_apex**2
    return {
        "t": np.array(ts),
        "p": p,
        "v": np.array(vs),
        "omega": np.array(ws),
        "landing_point": p[-1].copy(),
        "landing_time": ts[-1],
        "apex": apex if p[:, 2].max() <= apex[2] + 1e-9 else p[np.argmax(p[:, 2])],
    }


def _world_angvel(d, qvel_adr):
    """World-frame angular velocity of a free joint (MuJoCo stores it in the body frame)."""
    quat = d.qpos[qvel_adr + 3 : qvel_adr + 7] if qvel_adr == 0 else None
    if quat is None:
        raise AssertionError
    return _quat_wxyz_to_mat(quat) @ d.qvel[qvel_adr + 3 : qvel_adr + 6]


def _quat_wxyz_to_mat(qw):
    w, x, y, z = np.asarray(qw, float) / np.linalg.norm(qw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _vec(x, n, name):
    a = np.asarray(x, float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise PlanShapeError(f"{name} must be a finite vector of length {n} (got shape {np.shape(x)})")
    return a


# --------------------------------------------------------------------------- robot model
@dataclass(frozen=True)
class SoleSpec:
    """A support-foot sole: a box added below ``body`` whose bottom face is the sole.

    The box is what touches the floor (the URDF collision geometry only touches the
    ball), and its footprint is the support rectangle of the ZMP margin.

    Attributes:
        body: URDF link whose frame is on the sole surface (e.g. ``right_sole_link``).
        length: Size along the link's x axis [m].
        width: Size along the link's y axis [m].
        offset: (x, y) of the rectangle centre in the link frame [m].
        thickness: Box height above the sole [m].
        height: z of the sole plane in the link frame [m] (0: the link frame is on the sole).
    """

    body: str
    length: float
    width: float
    offset: tuple = (0.0, 0.0)
    thickness: float = 0.01
    height: float = 0.0


@dataclass
class KickModel:
    """A compiled MuJoCo model of robot + floor + ball, with the index maps.

    Attributes:
        model: ``mujoco.MjModel``.
        data: ``mujoco.MjData``.
        joint_names: Planned joints, in the plan's column order.
        qpos_adr: qpos address of each planned joint. Shape (nj,).
        qvel_adr: qvel address of each planned joint. Shape (nj,).
        actuator_ids: Actuator of each planned joint. Shape (nj,).
        effort: Torque limit of each planned joint [N m]. Shape (nj,).
        velocity_limit: URDF velocity limit [rad/s] (inf when absent). Shape (nj,).
        other_joints: Model joints not in the plan (held at their initial value).
        ball_body, ball_geom, floor_geom: ids.
        sole_geoms: geom id per sole body name.
        soles: The SoleSpec list.
        robot_geoms: ids of every robot geom (those that can touch the ball).
        toe_site: id of the toe site (-1 if none).
        contact: ball ContactParams.
        base_body: id of the floating root body.
    """

    model: object
    data: object
    joint_names: list
    qpos_adr: np.ndarray
    qvel_adr: np.ndarray
    actuator_ids: np.ndarray
    effort: np.ndarray
    velocity_limit: np.ndarray
    other_joints: list
    ball_body: int
    ball_geom: int
    floor_geom: int
    sole_geoms: dict
    soles: list
    robot_geoms: np.ndarray
    toe_site: int
    contact: ContactParams
    base_body: int
    ball_qpos_adr: int = 0
    ball_qvel_adr: int = 0
    info: dict = field(default_factory=dict)


def _resolve_mesh(filename, urdf_dir, package_dirs):
    if filename.startswith("package://"):
        pkg, _, sub = filename[len("package://") :].partition("/")
        roots = list(package_dirs or [])
        d = urdf_dir
        while True:
            roots.append(d)
            parent = os.path.dirname(d)
            if parent == d:
                break
            d = parent
        for root in roots:
            for cand in (
                os.path.join(root, pkg, sub),
                os.path.join(root, sub) if os.path.basename(root) == pkg else None,
            ):
                if cand and os.path.isfile(cand):
                    return cand
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = filename if os.path.isabs(filename) else os.path.join(urdf_dir, filename)
    return path if os.path.isfile(path) else None


def _prepare_urdf(urdf_path, package_dirs):
    """URDF text for MuJoCo: no visuals, absolute mesh paths, unusable meshes dropped."""
    try:
        tree = ET.parse(urdf_path)
    except (OSError, ET.ParseError) as exc:
        raise UrdfLoadError(f"cannot read URDF '{urdf_path}': {exc}") from exc
    root = tree.getroot()
    if root.tag != "robot":
        raise UrdfLoadError(f"'{urdf_path}' is not a URDF (root element <{root.tag}>, expected <robot>)")
    urdf_dir = os.path.dirname(os.path.abspath(urdf_path))
    dropped = []
    limits = {}
    for link in root.findall("link"):
        for vis in link.findall("visual"):
            link.remove(vis)
        for col in link.findall("collision"):
            mesh = col.find("geometry/mesh")
            if mesh is None:
                continue
            path = _resolve_mesh(mesh.get("filename", ""), urdf_dir, package_dirs)
            if path is None or not path.lower().endswith((".stl", ".obj", ".msh")):
                dropped.append(mesh.get("filename", ""))
                link.remove(col)
            else:
                mesh.set("filename", path)
    for joint in root.findall("joint"):
        lim = joint.find("limit")
        if lim is not None:
            limits[joint.get("name")] = (float(lim.get("effort", "inf")), float(lim.get("velocity", "inf")))
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mj,
        "compiler",
        {"discardvisual": "true", "fusestatic": "false", "balanceinertia": "true", "strippath": "false"},
    )
    return ET.tostring(root, encoding="unicode"), limits, dropped


def build_kick_model(
    urdf_path: str,
    joint_names,
    ball: SimBall | None = None,
    ball_position=(0.2, 0.0, None),
    contact: ContactParams | None = None,
    soles=(),
    toe_body: str | None = None,
    toe_offset=(0.0, 0.0, 0.0),
    kp=8000.0,
    kd=500.0,
    effort_limits=None,
    timestep: float = 2e-5,
    floor_friction: float = 1.0,
    floor_solref=(0.004, 1.0),
    package_dirs=(),
    integrator: str = "implicitfast",
    ball_floor_contact: bool = True,
    robot_floor_contact: bool = False,
    armature=None,
    sole_ball_contact: bool = True,
    floor_solimp=None,
    floor_torsion: float | None = None,
    ball_robot_solreffriction=None,
    ball_robot_condim: int = 3,
    digital_servo: bool = False,
) -> KickModel:
    """Robot (from a URDF, floating base) + floor plane + free ball, with PD servos.

    Each planned joint gets a MuJoCo ``general`` actuator
    ``tau = kp * u - kp * q - kd * qdot``, clipped to the URDF effort; the servo's
    input ``u = q_ref + (kd * v_ref + tau_ff) / kp`` carries the velocity reference and
    the feed-forward torque, so ``tau = kp (q_ref - q) + kd (v_ref - qdot) + tau_ff``.
    The damping term is integrated implicitly (``implicitfast``), so stiff gains are
    stable. Unplanned joints get the same servo, held at their initial angle.

    Collisions: the URDF collision geometry touches only the ball; the floor touches the
    sole boxes (``soles``) and the ball. The ball geom has the highest priority, so
    every ball contact uses its friction and ``contact`` parameters.

    Args:
        urdf_path: URDF file. ``package://`` mesh paths are looked up above the file
            and in ``package_dirs``; meshes that cannot be found or read are dropped.
        joint_names: Planned joints (URDF joint names), in the plan's column order.
        ball: Ball parameters.
        ball_position: Ball centre [m]; a None z means resting (r minus the static
            penetration).
        contact: Ball contact (default :func:`ball_contact_solref` at ``timestep``).
        soles: SoleSpec list (the feet on the floor).
        toe_body: Link carrying the toe site (the point that hits the ball).
        toe_offset: Toe position in the ``toe_body`` frame [m].
        kp: Proportional gain [N m/rad], scalar or per planned joint.
        kd: Derivative gain [N m s/rad], scalar or per planned joint.
        effort_limits: Torque limits overriding the URDF ones [N m] (scalar, array or
            dict by joint name).
        timestep: Physics timestep [s].
        floor_friction: Coulomb friction coefficient of every robot-floor contact: the
            floor geom has priority 1, so its coefficient (not the element-wise maximum
            with the robot geom's MuJoCo default 1.0) is the one used. The ball (priority
            2) keeps its own.
        floor_solref: solref of the floor contacts with the robot.
        package_dirs: Extra directories for ``package://`` look-ups.
        integrator: MuJoCo integrator.
        ball_floor_contact: False removes the ball-floor contact (a ball floating at
            rest, to isolate the wedging effect).
        robot_floor_contact: Also let the URDF collision geometry touch the floor.
        armature: Reflected rotor inertia added to the joints [kg m^2] (scalar, array
            per planned joint, or dict by joint name); URDFs carry none, so pass the
            value the planner's model uses (``pinocchio.Model.armature``).
        sole_ball_contact: False makes the sole boxes touch the floor only (use it when
            the URDF collision geometry already contains the sole plates, so the ball
            does not meet two coincident boxes).
        floor_solimp: solimp of the floor and the sole boxes (None: MuJoCo's default
            (0.9, 0.95, 0.001, 0.5, 2)).
        floor_torsion: None: sole-floor contacts are condim 3, Coulomb friction at the
            sole box's four corner contacts only (their yaw capacity is the Coulomb
            bound of a rectangular sole). A length [m]: condim 4 with this torsional
            friction (torque limit = it x normal force at each contact), a diagnostic.
        ball_robot_solreffriction: None: the ball-robot contacts are ordinary (dynamic)
            contacts, whose friction rows use the ball's ``solref`` damping. A pair
            (MuJoCo ``solreffriction``, e.g. the direct form ``(-0, -b_t)``): every
            robot geom that can touch the ball gets an explicit contact pair with the
            ball (same friction, solref and solimp as the ball; the dynamic contacts
            of those bodies with the ball are excluded) whose friction rows use this
            reference instead, i.e. a tangential slip decay rate b_t [1/s]. Large b_t
            enforces sticking, as the rigid impact law assumes (docs/simulation.md).
        ball_robot_condim: condim of those pairs (3: sliding friction only, as a rigid
            point contact; 4: + torsional; 6: + rolling). Only with
            ``ball_robot_solreffriction``.
        digital_servo: False: the PD is part of the actuator (``general``, affine
            bias) and acts at every physics step. True: plain torque motors (clipped
            to the effort); :func:`simulate_kick` computes the PD torque at each
            control tick and holds it until the next one, as a digital servo does.
    """
    mujoco = _mujoco()
    ball = SimBall.from_any(ball)
    joint_names = [str(n) for n in joint_names]
    if contact is None:
        contact = ball_contact_solref(ball.restitution, ball.mass, timestep=timestep, radius=ball.radius)
    if not os.path.isfile(str(urdf_path)):
        raise UrdfLoadError(f"URDF file not found: '{urdf_path}'")
    text, limits, dropped = _prepare_urdf(str(urdf_path), package_dirs)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except Exception as exc:  # mujoco raises a plain ValueError
        raise UrdfLoadError(f"MuJoCo cannot load URDF '{urdf_path}': {str(exc).splitlines()[0]}") from exc
    spec.option.timestep = timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + integrator.upper())
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC

    world = spec.worldbody
    roots = [b for b in world.bodies]
    if len(roots) != 1:
        raise UrdfLoadError(f"URDF '{urdf_path}' must have one root link (found {len(roots)})")
    base = roots[0]
    base.add_freejoint(name="root")
    body_names = {b.name for b in spec.bodies}

    # URDF collision geometry: touches the ball (bit 2) and optionally the floor (bit 1)
    robot_geom_names = []
    for i, g in enumerate(spec.geoms):
        if not g.name:
            g.name = f"robot_geom_{i}"
        g.contype = 2 | (1 if robot_floor_contact else 0)
        g.conaffinity = 0
        robot_geom_names.append(g.name)
    # Coulomb friction only: no torsional or rolling friction unless floor_torsion is given
    floor_mu = [float(floor_friction), 0.0 if floor_torsion is None else float(floor_torsion), 0.0]
    floor = world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[5, 5, 0.1],
        friction=floor_mu,
        priority=1,  # the floor's friction wins over the robot geoms' default 1.0
        contype=0,
        conaffinity=1 | 4,
        solref=list(floor_solref),
        condim=3 if floor_torsion is None else 4,
    )
    if floor_solimp is not None:
        floor.solimp = list(floor_solimp)
    del floor
    soles = list(soles)
    for s in soles:
        if s.body not in body_names:
            raise UrdfLoadError(f"sole body '{s.body}' is not a link of '{urdf_path}'")
        b = spec.body(s.body)
        b.add_geom(
            name=f"sole_{s.body}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[s.length / 2, s.width / 2, s.thickness / 2],
            pos=[s.offset[0], s.offset[1], s.height + s.thickness / 2],
            contype=(4 | 2) if sole_ball_contact else 4,
            conaffinity=0,
            mass=0,
            density=0,
            group=3,
            solref=list(floor_solref),
            friction=floor_mu,
            condim=3 if floor_torsion is None else 4,
        )
        if floor_solimp is not None:
            spec.geom(f"sole_{s.body}").solimp = list(floor_solimp)
        robot_geom_names.append(f"sole_{s.body}")
    if toe_body is not None:
        if toe_body not in body_names:
            raise UrdfLoadError(f"toe body '{toe_body}' is not a link of '{urdf_path}'")
        spec.body(toe_body).add_site(name="toe", pos=list(np.asarray(toe_offset, float)), size=[0.002, 0, 0])

    r = ball.radius
    pos = [
        float(ball_position[0]),
        float(ball_position[1]),
        r - contact.rest_penetration() if ball_position[2] is None else float(ball_position[2]),
    ]
    bb = world.add_body(name="ball", pos=pos)
    bb.add_freejoint(name="ball")
    bb.mass = ball.mass
    bb.ipos = [0.0, 0.0, 0.0]
    bb.iquat = [1.0, 0.0, 0.0, 0.0]
    bb.inertia = [ball.inertia] * 3
    bb.explicitinertial = True
    bb.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[r, 0, 0],
        priority=2,
        condim=3,
        friction=[ball.friction, 0, 0],
        solref=list(contact.solref),
        solimp=list(contact.solimp),
        contype=1 if ball_floor_contact else 0,
        conaffinity=2,
    )
    n_pairs = 0
    if ball_robot_solreffriction is not None:
        # explicit toe-ball pairs: their friction rows get their own reference (solreffriction)
        condim = int(ball_robot_condim)
        if condim not in (3, 4, 6):
            raise ValueError(f"ball_robot_condim must be 3, 4 or 6 (got {condim})")
        excluded = set()
        for gname in robot_geom_names:
            g = spec.geom(gname)
            if not (g.contype & 2):
                continue
            body = g.parent.name if hasattr(g, "parent") and g.parent is not None else None
            pr = spec.add_pair(geomname1=gname, geomname2="ball")
            pr.name = f"ball_pair_{gname}"
            pr.condim = condim
            # torsional / rolling coefficients of the ball (x radius): a small patch
            pr.friction = (
                [ball.friction, ball.friction, 0.0, 0.0, 0.0]
                if condim == 3
                else [
                    ball.friction,
                    ball.friction,
                    ball.friction * 0.1 * r,
                    ball.friction * 0.01 * r,
                    ball.friction * 0.01 * r,
                ]
            )
            pr.solref = list(contact.solref)
            pr.solimp = list(contact.solimp)
            pr.solreffriction = list(np.asarray(ball_robot_solreffriction, float))
            n_pairs += 1
            if body and body not in excluded:
                spec.add_exclude(bodyname1=body, bodyname2="ball")
                excluded.add(body)

    # servos
    model_joints = [j.name for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE]
    missing = [n for n in joint_names if n not in model_joints]
    if missing:
        raise UnknownJointError(
            f"plan joints not in '{os.path.basename(str(urdf_path))}': {', '.join(missing[:6])}"
            + (" ..." if len(missing) > 6 else "")
        )
    if len(set(joint_names)) != len(joint_names):
        raise PlanShapeError("joint_names has duplicates")
    other = [n for n in model_joints if n not in joint_names]
    servo_joints = joint_names + other
    nj = len(joint_names)
    kp_all = _per_joint(kp, nj, "kp", len(other))
    kd_all = _per_joint(kd, nj, "kd", len(other))
    effort = np.array([limits.get(n, (np.inf, np.inf))[0] for n in servo_joints])
    vel_lim = np.array([limits.get(n, (np.inf, np.inf))[1] for n in joint_names])
    if effort_limits is not None:
        if isinstance(effort_limits, dict):
            for n, val in effort_limits.items():
                if n in servo_joints:
                    effort[servo_joints.index(n)] = float(val)
        else:
            effort[:nj] = np.broadcast_to(np.asarray(effort_limits, float), (nj,))
    if armature is not None:
        if isinstance(armature, dict):
            arm = {str(n): float(val) for n, val in armature.items()}
        else:
            vals = np.broadcast_to(np.asarray(armature, float), (nj,))
            arm = dict(zip(joint_names, (float(x) for x in vals)))
        for j in spec.joints:
            if j.name in arm:
                j.armature = arm[j.name]
    for k, n in enumerate(servo_joints):
        act = spec.add_actuator(name=f"servo_{n}", target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        if digital_servo:
            act.biastype = mujoco.mjtBias.mjBIAS_NONE
            act.gainprm[0] = 1.0
        else:
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.gainprm[0] = kp_all[k]
            act.biasprm[0:3] = [0.0, -kp_all[k], -kd_all[k]]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if np.isfinite(effort[k]) and effort[k] > 0:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-effort[k], effort[k]]
    try:
        m = spec.compile()
    except Exception as exc:
        raise UrdfLoadError(f"MuJoCo cannot compile '{urdf_path}': {str(exc).splitlines()[0]}") from exc
    d = mujoco.MjData(m)
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in servo_joints]
    ball_jnt = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "ball")
    return KickModel(
        model=m,
        data=d,
        joint_names=joint_names,
        qpos_adr=np.array([m.jnt_qposadr[j] for j in jid]),
        qvel_adr=np.array([m.jnt_dofadr[j] for j in jid]),
        actuator_ids=np.arange(len(servo_joints)),
        effort=effort,
        velocity_limit=vel_lim,
        other_joints=other,
        ball_body=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball"),
        ball_geom=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball"),
        floor_geom=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        sole_geoms={s.body: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"sole_{s.body}") for s in soles},
        soles=soles,
        robot_geoms=np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in robot_geom_names]),
        toe_site=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "toe") if toe_body is not None else -1,
        contact=contact,
        base_body=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, base.name),
        ball_qpos_adr=int(m.jnt_qposadr[ball_jnt]),
        ball_qvel_adr=int(m.jnt_dofadr[ball_jnt]),
        info={
            "robot_weight": float(sum(m.body_mass[1:]) - ball.mass) * GRAVITY,
            "dropped_meshes": dropped,
            "base_name": base.name,
            "kp": kp_all,
            "kd": kd_all,
            "digital_servo": bool(digital_servo),
        },
    )


@dataclass(frozen=True)
class FootDropResult:
    """What :func:`foot_drop_test` measured: the ball thrown at the kicking foot held fixed.

    Attributes:
        e: Mean CoR over the step phases, -(v_out . n) / (v_in . n).
        e_phases: CoR at each step phase (first active step at (k + 1/2) / P steps of
            approach of penetration).
        speed: Approach speed [m/s].
        normal: Contact normal, foot to ball (world frame).
        geom: Name of the foot geom the ball met.
        contact_duration: Contact duration of the first phase [s].
        damping: Damping b of the toe-ball pairs' solref (-k, -b) [1/s].
        target_e: CoR asked for (nan when only measured).
    """

    e: float
    e_phases: tuple
    speed: float
    normal: tuple
    geom: str
    contact_duration: float
    damping: float
    target_e: float = float("nan")


def _heavy_robot(km):
    """Save and scale the robot's inertia by 1e4: the foot becomes (nearly) a fixed body for the ball."""
    m = km.model
    bodies = np.array([b for b in range(1, m.nbody) if b != km.ball_body])
    saved = (
        m.body_mass.copy(),
        m.body_inertia.copy(),
        m.dof_armature.copy(),
        m.opt.gravity.copy(),
        int(m.geom_contype[km.ball_geom]),
        m.actuator_gainprm[:, 0].copy(),
        m.actuator_biasprm[:, :3].copy(),
        int(m.geom_conaffinity[km.floor_geom]),
    )
    m.body_mass[bodies] *= 1e4
    m.body_inertia[bodies] *= 1e4
    m.dof_armature[:] *= 1e4
    m.opt.gravity[:] = 0.0
    m.geom_contype[km.ball_geom] = 0  # no ball-floor contact
    m.geom_conaffinity[km.floor_geom] = 0  # nor robot-floor: the zero posture may put the feet below the floor
    m.actuator_gainprm[:, 0] = 0.0
    m.actuator_biasprm[:, :3] = 0.0
    return saved


def _restore_robot(km, saved):
    m = km.model
    (
        m.body_mass[:],
        m.body_inertia[:],
        m.dof_armature[:],
        m.opt.gravity[:],
        ct,
        m.actuator_gainprm[:, 0],
        m.actuator_biasprm[:, :3],
        ca,
    ) = saved
    m.geom_contype[km.ball_geom] = ct
    m.geom_conaffinity[km.floor_geom] = ca


def _one_foot_drop(km, d, speed, phase, max_steps):
    """One ball-foot contact at a given step phase: (CoR, normal, geom id, duration)."""
    mujoco = _mujoco()
    m = km.model
    bq, bv = km.ball_qpos_adr, km.ball_qvel_adr
    r = float(m.geom_size[km.ball_geom][0])
    d.qpos[:] = m.qpos0
    d.qvel[:] = 0.0
    d.time = 0.0
    mujoco.mj_kinematics(m, d)
    # the ball in front of the toe along the foot's forward axis; the nearest foot surface sets n
    fwd = d.site_xmat[km.toe_site].reshape(3, 3)[:, 0] if km.toe_site >= 0 else np.array([1.0, 0, 0])
    p_toe = d.site_xpos[km.toe_site].copy()
    d.qpos[bq : bq + 3] = p_toe + (r + 0.01) * fwd + np.array([0.0, 0.0, 0.002])
    d.qpos[bq + 3 : bq + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(m, d)
    geoms = [int(g) for g in m.pair_geom1] if m.npair else [int(g) for g in km.robot_geoms]
    fromto = np.zeros(6)
    best = (float("inf"), -1, None)
    for g in geoms:
        dist = float(mujoco.mj_geomDistance(m, d, g, km.ball_geom, 0.05, fromto))
        if dist < best[0]:
            best = (dist, g, fromto.copy())
    dist, g, ft = best
    if g < 0 or not np.isfinite(dist) or dist >= 0.05:
        raise SimulationError("foot drop test: no foot geometry within 5 cm of the toe")
    n = ft[3:] - ft[:3]
    n /= np.linalg.norm(n)
    gap = (1.0 + phase) * speed * m.opt.timestep
    d.qpos[bq : bq + 3] += (gap - dist) * n
    d.qvel[bv : bv + 3] = -speed * n
    in_contact, n_steps = False, 0
    for _ in range(max_steps):
        mujoco.mj_step(m, d)
        touching = (
            any(
                (int(c.geom1) == km.ball_geom or int(c.geom2) == km.ball_geom) and c.dist < 0
                for c in d.contact[: d.ncon]
            )
            if d.ncon
            else False
        )
        if touching:
            in_contact = True
            n_steps += 1
        elif in_contact:
            break
    else:
        raise SimulationError("foot drop test: the ball-foot contact did not end")
    if not in_contact:
        raise SimulationError("foot drop test: the ball did not meet the foot")
    jr = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jr, None, ft[:3], m.geom_bodyid[g])
    v_out = float((d.qvel[bv : bv + 3] - jr @ d.qvel) @ n)  # relative to the foot, along n
    return v_out / speed, n, g, n_steps * float(m.opt.timestep)


def foot_drop_test(km: KickModel, speed: float = 1.98, phases: int = 4) -> FootDropResult:
    """Throw the ball at the kicking foot held fixed and measure the ball-foot CoR.

    The ball-foot counterpart of :func:`drop_test`, with nothing from a plan: the robot in
    its URDF zero posture, made nearly immobile (its masses, inertias and armature scaled by 1e4,
    gravity, servos and the floor off), the ball started just outside the
    foot's collision surface nearest to a point in front of the toe site, moving at
    ``speed`` along that surface's normal. The contact is run at the model's timestep with
    its toe-ball pairs (solref, solimp, sticking friction reference); the CoR is averaged
    over ``phases`` step phases (the first active step at (k + 1/2) / phases steps of
    approach of penetration), so the calibration does not depend on where one run's first
    step falls. The model is restored on return.
    """
    mujoco = _mujoco()
    m = km.model
    d = mujoco.MjData(m)
    saved = _heavy_robot(km)
    k_b = m.pair_solref[0] if m.npair else m.geom_solref[km.ball_geom]
    contact_time = math.pi / math.sqrt(-float(k_b[0])) if k_b[0] < 0 else 1e-3
    max_steps = int(20 * contact_time / m.opt.timestep) + 200
    try:
        runs = [_one_foot_drop(km, d, speed, (k + 0.5) / phases, max_steps) for k in range(phases)]
    finally:
        _restore_robot(km, saved)
    e = [x[0] for x in runs]
    return FootDropResult(
        e=float(np.mean(e)),
        e_phases=tuple(e),
        speed=float(speed),
        normal=tuple(runs[0][1]),
        geom=mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, runs[0][2]) or str(runs[0][2]),
        contact_duration=runs[0][3],
        damping=-float(k_b[1]),
    )


def calibrate_foot_contact(
    km: KickModel, e: float, tol: float = 2e-4, max_iter: int = 10, speed: float = 1.98, phases: int = 4
) -> FootDropResult:
    """Set the damping of the toe-ball pairs so that :func:`foot_drop_test` measures ``e``.

    Secant iteration on the damping b of the pairs' solref (-k, -b), the stiffness k (the
    contact duration) unchanged; the ball-floor contact keeps its own drop-test
    calibration. The pairs keep the result. No plan enters: the test uses the foot's
    collision geometry in the URDF zero posture.
    """
    m = km.model
    if not m.npair:
        raise SimulationError("calibrate_foot_contact needs the explicit toe-ball pairs (ball_robot_solreffriction)")
    k0, b0 = -float(m.pair_solref[0, 0]), -float(m.pair_solref[0, 1])
    if k0 <= 0 or b0 <= 0:
        raise SimulationError("calibrate_foot_contact needs the direct solref form (-k, -b) on the pairs")

    def measure(b):
        m.pair_solref[:, 0] = -k0
        m.pair_solref[:, 1] = -b
        return foot_drop_test(km, speed, phases)

    r_a = measure(b0)
    b_a, best = b0, r_a
    b_b = b0 * (1.0 + (r_a.e - e) / max(0.5 * e, 1e-3))
    for _ in range(max_iter):
        if abs(best.e - e) <= tol:
            break
        r_b = measure(b_b)
        if abs(r_b.e - e) < abs(best.e - e):
            best = r_b
        if abs(best.e - e) <= tol or r_b.e == r_a.e:
            break
        b_c = b_b + (e - r_b.e) * (b_b - b_a) / (r_b.e - r_a.e)
        b_a, r_a, b_b = b_b, r_b, min(max(b_c, 0.5 * b_b), 2.0 * b_b)
    m.pair_solref[:, 0] = -k0
    m.pair_solref[:, 1] = -best.damping
    return replace(best, target_e=float(e))


def _per_joint(x, nj, name, n_other):
    a = np.asarray(x, float).reshape(-1)
    if a.size == 1:
        return np.full(nj + n_other, float(a[0]))
    if a.size != nj:
        raise PlanShapeError(f"{name} must be a scalar or have one value per planned joint ({nj}), got {a.size}")
    return np.concatenate([a, np.full(n_other, float(np.median(a)))])


# --------------------------------------------------------------------------- plan handling
def _check_plan(t, q, v, joint_names, tau_ff):
    t = np.asarray(t, float)
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    if t.ndim != 1 or t.size < 2:
        raise PlanShapeError(f"t must have shape (N,) with N >= 2 (got {t.shape})")
    if np.any(np.diff(t) <= 0):
        raise PlanShapeError("t must be strictly increasing")
    n, nj = t.size, len(joint_names)
    if q.shape != (n, 7 + nj):
        raise PlanShapeError(f"q must have shape (N, 7 + n_joints) = ({n}, {7 + nj}) (got {q.shape})")
    if v.shape != (n, 6 + nj):
        raise PlanShapeError(f"v must have shape (N, 6 + n_joints) = ({n}, {6 + nj}) (got {v.shape})")
    if tau_ff is not None:
        tau_ff = np.asarray(tau_ff, float)
        if tau_ff.shape not in ((n, nj), (n, 6 + nj)):
            raise PlanShapeError(f"tau_ff must have shape (N, n_joints) = ({n}, {nj}) (got {tau_ff.shape})")
        tau_ff = tau_ff[:, -nj:]
    for name, a in (("t", t), ("q", q), ("v", v)):
        if not np.all(np.isfinite(a)):
            raise PlanShapeError(f"{name} has non-finite values")
    return t, q, v, tau_ff


class _Hermite:
    """Cubic Hermite interpolation of joint angles from samples of q and v (held outside)."""

    def __init__(self, t, q, v):
        self.t, self.q, self.v = t, q, v

    def __call__(self, s):
        t = self.t
        if s <= t[0]:
            return self.q[0].copy(), np.zeros_like(self.v[0]) if s < t[0] else self.v[0].copy()
        if s >= t[-1]:
            return self.q[-1].copy(), np.zeros_like(self.v[-1]) if s > t[-1] else self.v[-1].copy()
        i = int(np.searchsorted(t, s) - 1)
        h = t[i + 1] - t[i]
        u = (s - t[i]) / h
        q0, q1, v0, v1 = self.q[i], self.q[i + 1], self.v[i] * h, self.v[i + 1] * h
        h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
        d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
        return h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1, (d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1) / h


def _xyzw_to_wxyz(qx):
    return np.array([qx[3], qx[0], qx[1], qx[2]])


def _tilt(quat_wxyz):
    """Angle between the base z axis and the world vertical [rad]."""
    w, x, y, z = quat_wxyz / np.linalg.norm(quat_wxyz)
    return math.acos(min(1.0, max(-1.0, 1 - 2 * (x * x + y * y))))


def _sole_corners(km, d):
    """World (x, y) corners of each sole rectangle. Dict body -> (4, 2)."""
    out = {}
    for s in km.soles:
        gid = km.sole_geoms[s.body]
        pos = d.geom_xpos[gid]
        rot = d.geom_xmat[gid].reshape(3, 3)
        hx, hy, hz = km.model.geom_size[gid]
        corners = [pos + rot @ np.array([sx * hx, sy * hy, -hz]) for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
        out[s.body] = np.array(corners)
    return out


def _support_margin(points_xy, cop):
    """Signed distance of ``cop`` to the convex hull of ``points_xy`` (positive inside) [m]."""
    from scipy.spatial import ConvexHull  # noqa: PLC0415

    hull = ConvexHull(points_xy)
    # equations: n . x + c <= 0 inside, n unit
    return float(np.min(-(hull.equations[:, :2] @ cop + hull.equations[:, 2])))


# --------------------------------------------------------------------------- kick
def simulate_kick(
    urdf_path: str,
    t,
    q,
    v,
    joint_names,
    *,
    ball: SimBall | None = None,
    ball_start=None,
    goal=None,
    planned_v0=None,
    planned_omega0=None,
    impact_time: float | None = None,
    planned_toe=None,
    planned_toe_velocity=None,
    toe_body: str | None = None,
    toe_offset=(0.0, 0.0, 0.0),
    soles=(),
    kp=8000.0,
    kd=500.0,
    tau_ff=None,
    effort_limits=None,
    control_dt: float = 1e-3,
    timestep: float = 2e-5,
    coarse_timestep: float | None = None,
    fine_window: float = 0.02,
    switch_distance: float = 0.05,
    t_after: float = 0.5,
    contact: ContactParams | None = None,
    max_tilt_deg: float = 30.0,
    align_soles: bool = True,
    ball_floor_contact: bool = True,
    package_dirs=(),
    gravity: float = GRAVITY,
    armature=None,
    sole_ball_contact: bool = True,
    floor_solref=(0.004, 1.0),
    floor_solimp=None,
    floor_torsion: float | None = None,
    floor_friction: float = 1.0,
    stop_at_landing: bool = True,
    impact_switch: bool = False,
    switch_window: float = 0.01,
    noslip_iterations: int = 0,
    flight_timestep: float | None = None,
    impratio: float = 1.0,
    ball_robot_solreffriction=None,
    ball_robot_condim: int = 3,
    fine_distance: float | None = None,
    digital_servo: bool = False,
    switch_after_contact: bool = False,
    foot_calibration: bool = True,
    servo_delay_ticks: int = 0,
    body_mass_scale=None,
) -> dict:
    """Track a planned kick with PD servos in MuJoCo and measure what the ball does.

    The robot starts in the plan's first state (base pose and velocity, joints), the
    soles shifted onto the floor when ``align_soles``; the ball rests on the floor at
    ``ball_start``. At each control tick the plan is interpolated (cubic Hermite on
    q, v) and fed to the servos (see :func:`build_kick_model`). Physics runs at
    ``timestep``; with ``coarse_timestep`` it runs coarse while the ball is at rest and
    far from the toe (outside ``impact_time +- fine_window`` and beyond
    ``switch_distance`` of the toe site), fine from then on until the ball lands.

    Args:
        urdf_path: Robot URDF.
        t: Plan times [s]. Shape (N,).
        q: Plan configurations, Pinocchio order (base [x y z qx qy qz qw], then the
            joints of ``joint_names``). Shape (N, 7 + nj).
        v: Plan velocities (base linear, angular in the base frame; joints).
            Shape (N, 6 + nj).
        joint_names: URDF joint names of the columns ``q[:, 7:]``.
        ball: Ball parameters.
        ball_start: Ball centre before the kick [m] (z None or absent: resting).
        goal: Planned landing point P_G [m]; the flight ends when the centre descends
            through goal[2] (ball_start z if None).
        planned_v0: Planned launch velocity [m/s]. Shape (3,).
        planned_omega0: Planned launch angular velocity [rad/s]. Shape (3,).
        impact_time: Planned impact time [s] (plan clock).
        planned_toe: Planned toe positions at ``t`` [m]. Shape (N, 3).
        planned_toe_velocity: Planned toe velocity at impact v_RP [m/s]. Shape (3,).
        toe_body: Link carrying the toe; ``toe_offset`` its position in that link [m].
        soles: SoleSpec list of the feet that touch the floor.
        kp: Servo stiffness [N m/rad], scalar or per joint.
        kd: Servo damping [N m s/rad], scalar or per joint.
        tau_ff: Feed-forward joint torques [N m]. Shape (N, nj).
        effort_limits: Override of the URDF effort limits [N m].
        control_dt: Control period: plan sampling and recording [s].
        timestep: Physics timestep around the impact [s].
        coarse_timestep: Physics timestep away from the impact [s] (None: always fine).
        fine_window: Half width of the fine window around ``impact_time`` [s].
        switch_distance: Toe-to-ball-surface distance below which physics is fine [m].
        t_after: Time simulated after the plan's end, waiting for the landing [s].
        contact: Ball contact parameters (default: calibrated for the ball's e).
        max_tilt_deg: Largest base tilt still called upright [deg].
        align_soles: Shift the initial base height so the lowest sole corner is on the
            floor.
        ball_floor_contact: False removes the ball-floor contact.
        package_dirs: Extra directories for ``package://`` mesh paths.
        gravity: g [m/s^2].
        armature: Rotor inertia added to the joints [kg m^2] (see
            :func:`build_kick_model`).
        sole_ball_contact: False: the sole boxes touch the floor only.
        floor_solref: solref of the robot-floor contacts.
        floor_solimp: solimp of the robot-floor contacts (None: MuJoCo's default).
        floor_torsion: Torsional friction of the sole-floor contacts [m] (None: none,
            condim 3). See :func:`build_kick_model`.
        floor_friction: Sliding friction of the sole-floor contacts.
        stop_at_landing: End the run when the ball lands (False: run the whole plan
            plus ``t_after``; physics is coarse again after the landing).
        impact_switch: Switch the reference at the detected contact instead of at
            ``impact_time`` ("reference spreading"): until the first foot-ball contact
            (at most ``switch_window`` after ``impact_time``) the servos follow the
            pre-impact reference extended at the pre-impact velocity; from the contact
            on, the post-impact plan, shifted in time by (contact - impact_time). The
            plan must then hold the pre-impact state at the last sample with
            ``t <= impact_time`` and the post-impact state after it.
        switch_window: Longest extension of the pre-impact reference [s].
        switch_after_contact: With ``impact_switch``: False switches at the first
            control tick after the contact starts (which may fall inside the
            contact); True at the first tick after the first contact episode ends.
        flight_timestep: Physics timestep of the ball's free flight (after the launch,
            farther than ``switch_distance`` from the toe) [s]; None: ``timestep``.
        noslip_iterations: MuJoCo's ``opt.noslip_iterations``: removes the slow creep
            that soft friction allows (a foot under a sustained torsion slowly spins).
        impratio: MuJoCo's ``opt.impratio`` (friction-to-normal impedance ratio of the
            elliptic cones; > 1 makes friction harder, i.e. less regularised).
        ball_robot_solreffriction: Friction reference of the ball-robot contacts (None:
            the ball's solref); see :func:`build_kick_model`.
        ball_robot_condim: condim of the ball-robot contacts with
            ``ball_robot_solreffriction`` (3, 4 or 6).
        fine_distance: None: ``timestep`` wherever physics is fine (above). A distance
            [m]: ``timestep`` only while the ball touches the robot or the toe site is
            closer than this to the ball's surface; elsewhere in the fine zone the step
            is ``flight_timestep`` (or ``coarse_timestep``), and a resting ball keeps
            the safe contact of the coarse mode. This makes micro-steps (1 us) cheap.
        digital_servo: False: analogue PD acting at every physics step (the servo
            damping then also acts during the sub-millisecond toe-ball contact). True:
            the PD torque is computed at each control tick (``control_dt``) and held
            in between, as a digital servo; see :func:`build_kick_model`.
        foot_calibration: With the toe-ball pairs: set their damping by
            :func:`calibrate_foot_contact` (the ball thrown at the fixed foot, no plan)
            so that the ball-foot CoR is the ball's restitution; reported under
            ``foot_drop_test``. False: the pairs keep ``contact`` (floor drop test).
        servo_delay_ticks: The servo command computed at a control tick is applied
            this many ticks later (0: at once) [ticks of ``control_dt``].
        body_mass_scale: Factor on the mass and inertia of every robot body (scalar
            or one per body, MuJoCo body order without the world and the ball); the
            controller's reference and feed-forward are not changed.

    Returns:
        Report dict (see :func:`format_report` and ``docs/simulation.md``); arrays of
        the run under ``"ball"``, ``"toe"`` and ``"robot"``.
    """
    import time as _time  # noqa: PLC0415

    mujoco = _mujoco()
    wall0 = _time.perf_counter()
    joint_names = [str(n) for n in joint_names]
    t, q, v, tau_ff = _check_plan(t, q, v, joint_names, tau_ff)
    ball = SimBall.from_any(ball)
    if contact is None:
        contact = ball_contact_solref(ball.restitution, ball.mass, timestep=timestep, radius=ball.radius)
    if ball_start is None:
        raise PlanShapeError("ball_start (the ball centre before the kick) is required")
    bs = np.asarray(ball_start, dtype=object).reshape(-1)
    if bs.size not in (2, 3):
        raise PlanShapeError(f"ball_start must have 2 or 3 entries (got {bs.size})")
    ball_xyz = (float(bs[0]), float(bs[1]), None if bs.size == 2 or bs[2] is None else float(bs[2]))
    km = build_kick_model(
        urdf_path,
        joint_names,
        ball=ball,
        ball_position=ball_xyz,
        contact=contact,
        soles=soles,
        toe_body=toe_body,
        toe_offset=toe_offset,
        kp=kp,
        kd=kd,
        effort_limits=effort_limits,
        timestep=timestep,
        package_dirs=package_dirs,
        ball_floor_contact=ball_floor_contact,
        armature=armature,
        sole_ball_contact=sole_ball_contact,
        floor_solref=floor_solref,
        floor_solimp=floor_solimp,
        floor_torsion=floor_torsion,
        floor_friction=floor_friction,
        ball_robot_solreffriction=ball_robot_solreffriction,
        ball_robot_condim=ball_robot_condim,
        digital_servo=digital_servo,
    )
    m, d = km.model, km.data
    m.opt.gravity[:] = (0, 0, -gravity)
    m.opt.noslip_iterations = int(noslip_iterations)
    m.opt.impratio = float(impratio)
    nj = len(joint_names)
    foot_drop = None
    if foot_calibration and m.npair:
        # toe-ball pairs: ball thrown at the fixed foot (no plan); the ball's own solref, from
        # the floor drop test, stays on the ball-floor contact
        foot_drop = calibrate_foot_contact(km, ball.restitution)
    robot_bodies = np.array([b for b in range(1, m.nbody) if b != km.ball_body])
    if body_mass_scale is not None:
        scale = np.broadcast_to(np.asarray(body_mass_scale, float), robot_bodies.shape)
        m.body_mass[robot_bodies] *= scale
        m.body_inertia[robot_bodies] *= scale[:, None]
        km.info["robot_weight"] = float(m.body_mass[robot_bodies].sum()) * GRAVITY
    delay = int(servo_delay_ticks)
    pending = []  # servo commands waiting for their tick
    bq, bv = km.ball_qpos_adr, km.ball_qvel_adr
    ball_geom, floor_geom = km.ball_geom, km.floor_geom
    robot_geoms = set(int(g) for g in km.robot_geoms)
    sole_by_geom = {g: b for b, g in km.sole_geoms.items()}

    # ---- initial state from the plan
    root_j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "root")
    ra, rv = m.jnt_qposadr[root_j], m.jnt_dofadr[root_j]
    d.qpos[ra : ra + 3] = q[0, :3]
    quat0 = _xyzw_to_wxyz(q[0, 3:7])
    d.qpos[ra + 3 : ra + 7] = quat0 / np.linalg.norm(quat0)
    rot0 = _quat_wxyz_to_mat(quat0)
    d.qvel[rv : rv + 3] = rot0 @ v[0, :3]
    d.qvel[rv + 3 : rv + 6] = v[0, 3:6]
    d.qpos[km.qpos_adr[:nj]] = q[0, 7:]
    d.qvel[km.qvel_adr[:nj]] = v[0, 6:]
    hold_other = d.qpos[km.qpos_adr[nj:]].copy()
    mujoco.mj_kinematics(m, d)
    sole_height = float("nan")
    if km.soles:
        sole_height = float(min(c[:, 2].min() for c in _sole_corners(km, d).values()))
        if align_soles:
            d.qpos[ra + 2] -= sole_height
    mujoco.mj_forward(m, d)
    ball_p_init = d.qpos[bq : bq + 3].copy()
    z_goal = float(goal[2]) if goal is not None else float(ball_p_init[2])
    kp_all, kd_all = km.info["kp"], km.info["kd"]
    ff = np.zeros(nj)
    interp = _Hermite(t, q[:, 7:], v[:, 6:])
    t_end_plan = float(t[-1] - t[0])
    t_stop = t_end_plan + t_after

    safe_solref = None
    mid_step = flight_timestep if flight_timestep is not None else (coarse_timestep or timestep)
    if coarse_timestep is not None or fine_distance is not None:
        safe_solref = np.array([max(2.5 * max(coarse_timestep or 0.0, mid_step), 1e-3), 1.0])
    fine_solref = m.geom_solref[ball_geom].copy()
    fine_pair_solref = m.pair_solref.copy() if m.npair else None

    # ---- records
    rec_ball = {"t": [], "p": [], "v": [], "omega": []}
    rec_toe = {"t": [], "p": [], "v": []}
    rec_rob = {
        k: []
        for k in (
            "t",
            "base_pos",
            "base_quat",
            "tilt",
            "q",
            "dq",
            "tau",
            "cop",
            "zmp_margin",
            "ground_wrench",
            "q_ref",
            "support_sole",
        )
    }
    toe_vel6 = np.zeros(6)
    episodes = []  # [t_start, t_end]
    in_contact = False
    impulse = np.zeros(3)
    floor_impulse_kick = np.zeros(3)
    launch = None
    landed = None
    first_toe = None
    prev_toe = (None, None)
    next_ctrl = 0.0
    f6 = np.zeros(6)
    n_fine = n_coarse = 0
    ball_max_pen_before = 0.0
    row_in = row_last = None
    first_hit = None
    kick_row = None

    def ball_state():
        p = d.qpos[bq : bq + 3].copy()
        vel = d.qvel[bv : bv + 3].copy()
        w = _quat_wxyz_to_mat(d.qpos[bq + 3 : bq + 7]) @ d.qvel[bv + 3 : bv + 6]
        return p, vel, w

    def toe_state():
        if km.toe_site < 0:
            return None, None
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, km.toe_site, toe_vel6, 0)
        return d.site_xpos[km.toe_site].copy(), toe_vel6[3:].copy()

    near_geoms = [int(g) for g in m.pair_geom1] if m.npair else [int(g) for g in km.robot_geoms]
    use_switch = bool(impact_switch) and impact_time is not None
    t_imp_sim = float(impact_time - t[0]) if impact_time is not None else float("inf")
    k_imp = max(int(np.searchsorted(t, impact_time + 1e-12, side="right")) - 1, 0) if use_switch else 0
    shift, switched = 0.0, not use_switch
    while d.time <= t_stop + 1e-12:
        tc = float(d.time)
        # ---- control tick
        if tc >= next_ctrl - 1e-12:
            if not switched:
                if episodes and (episodes[0][1] is not None or not switch_after_contact):
                    # the post-impact plan starts once the impact is over: a servo switched
                    # to the post-impact velocities during the contact brakes the toe
                    # while it still pushes the ball
                    switched, shift = True, episodes[0][0] - t_imp_sim
                elif tc - t_imp_sim > switch_window:
                    switched, shift = True, float(switch_window)
            if not switched and tc >= t_imp_sim:
                # pre-impact reference extended at the pre-impact velocity
                qr = q[k_imp, 7:] + v[k_imp, 6:] * (tc - t_imp_sim)
                vr = v[k_imp, 6:].copy()
                if tau_ff is not None:
                    ff = tau_ff[k_imp]
            else:
                qr, vr = interp(t[0] + tc - shift)
                if tau_ff is not None:
                    k = min(int(np.searchsorted(t - t[0], tc - shift, side="right")) - 1, len(t) - 1)
                    ff = tau_ff[max(k, 0)]
            u = np.empty(m.nu)
            if digital_servo:
                qa, va = d.qpos[km.qpos_adr], d.qvel[km.qvel_adr]
                u[:nj] = kp_all[:nj] * (qr - qa[:nj]) + kd_all[:nj] * (vr - va[:nj]) + ff
                u[nj:] = kp_all[nj:] * (hold_other - qa[nj:]) - kd_all[nj:] * va[nj:]
            else:
                u[:nj] = qr + (kd_all[:nj] * vr + ff) / kp_all[:nj]
                u[nj:] = hold_other
            pending.append(u)
            if len(pending) > delay:
                d.ctrl[:] = pending.pop(0)
            elif len(pending) == 1:  # the first ticks of a delayed servo: the initial command
                d.ctrl[:] = u
            next_ctrl += control_dt
            _record_robot(km, d, rec_rob, tc, qr, ra, sole_by_geom, floor_geom, f6)
            p_t, v_t = toe_state()
            if p_t is not None:
                rec_toe["t"].append(tc)
                rec_toe["p"].append(p_t)
                rec_toe["v"].append(v_t)
        # ---- choose the timestep
        fine = True
        if coarse_timestep is not None and (launch is None or landed is not None) and not in_contact:
            near_impact = impact_time is not None and abs(tc - (impact_time - t[0])) <= fine_window
            near_toe = False
            if km.toe_site >= 0:
                near_toe = (
                    np.linalg.norm(d.site_xpos[km.toe_site] - d.qpos[bq : bq + 3]) - ball.radius < switch_distance
                )
            fine = near_impact or near_toe or (impact_time is None and km.toe_site < 0)
            if landed is not None:
                fine = False
        stiff = fine  # the ball's own (stiff) contact parameters are on
        if fine:
            m.opt.timestep = timestep
            if (
                not in_contact
                and km.toe_site >= 0
                and (
                    (fine_distance is not None and landed is None)
                    or (flight_timestep is not None and launch is not None and landed is None)
                )
            ):
                gap = np.linalg.norm(d.site_xpos[km.toe_site] - d.qpos[bq : bq + 3]) - ball.radius
                if fine_distance is not None and fine_distance < gap < switch_distance:
                    # another part of the foot may be nearer the ball than the toe site
                    gap = min(gap, _ball_robot_gap(km, d, near_geoms, fine_distance))
                if fine_distance is not None and gap > fine_distance:
                    # toe still far from the ball: the robot alone needs no micro-steps
                    m.opt.timestep = mid_step
                    stiff = launch is not None  # a resting ball keeps the safe contact
                elif flight_timestep is not None and launch is not None and gap > switch_distance:
                    m.opt.timestep = flight_timestep
            n_fine += 1
        else:
            m.opt.timestep = coarse_timestep
            n_coarse += 1
        if stiff or safe_solref is None:
            m.geom_solref[ball_geom] = fine_solref
            if fine_pair_solref is not None:
                m.pair_solref[:] = fine_pair_solref
        else:
            m.geom_solref[ball_geom] = safe_solref
            if fine_pair_solref is not None:
                m.pair_solref[:] = safe_solref
        dt = m.opt.timestep
        p_prev, v_prev, _ = ball_state()
        prev_toe = toe_state() if (fine and km.toe_site >= 0) else prev_toe
        mujoco.mj_step(m, d)
        # ---- ball contacts
        ncon = d.ncon
        touching_robot = False
        if ncon:
            g1 = d.contact.geom1[:ncon]
            g2 = d.contact.geom2[:ncon]
            idx = np.nonzero((g1 == ball_geom) | (g2 == ball_geom))[0]
            for i in idx:
                other = int(g2[i] if g1[i] == ball_geom else g1[i])
                mujoco.mj_contactForce(m, d, int(i), f6)
                frame = d.contact.frame[i].reshape(3, 3)
                f_world = frame.T @ f6[:3]  # force of geom1 on geom2
                if g1[i] == ball_geom:
                    f_world = -f_world
                if other in robot_geoms:
                    touching_robot = True
                    if launch is None:
                        impulse += f_world * dt
                        if d.contact.efc_address[i] >= 0:
                            # normal row of the first toe-ball contact (robot -> ball normal)
                            nrm = frame[0] if g1[i] != ball_geom else -frame[0]
                            row_last = (d.contact.pos[i].copy(), nrm.copy(), other)
                            if row_in is None:
                                row_in = (float(d.efc_vel[d.contact.efc_address[i]]), -float(d.contact.dist[i]), dt)
                                first_hit = {  # where and with what the foot first meets the ball
                                    "point": d.contact.pos[i].copy(),
                                    "normal": nrm.copy(),
                                    "geom": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, other) or str(other),
                                    "body": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[other])),
                                }
                elif other == floor_geom and episodes and launch is None:
                    floor_impulse_kick += f_world * dt
                if other == floor_geom and not episodes:
                    ball_max_pen_before = max(ball_max_pen_before, -float(d.contact.dist[i]))
        if touching_robot and not in_contact:
            episodes.append([tc, None])
            if first_toe is None:
                first_toe = prev_toe
        if not touching_robot and in_contact:
            episodes[-1][1] = float(d.time)
            if launch is None:
                p_l, v_l, w_l = ball_state()
                launch = {"time": float(d.time), "p": p_l, "v": v_l, "omega": w_l}
                if row_in is not None and row_last is not None:
                    jb, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
                    mujoco.mj_jac(m, d, jb, None, row_last[0], m.geom_bodyid[ball_geom])
                    mujoco.mj_jac(m, d, jr, None, row_last[0], m.geom_bodyid[row_last[2]])
                    v_out = float(row_last[1] @ ((jb - jr) @ d.qvel))
                    kick_row = {
                        "cor": -v_out / row_in[0] if row_in[0] < 0 else float("nan"),
                        "v_in": row_in[0],
                        "v_out": v_out,
                        # penetration at the first active step, in steps of approach
                        "first_step_penetration": row_in[1] / (abs(row_in[0]) * row_in[2])
                        if row_in[0]
                        else float("nan"),
                        "first_step_dt": row_in[2],  # the physics step on which the contact began [s]
                    }
        in_contact = touching_robot
        p_b, v_b, w_b = ball_state()
        rec_ball["t"].append(float(d.time))
        rec_ball["p"].append(p_b)
        rec_ball["v"].append(v_b)
        rec_ball["omega"].append(w_b)
        if launch is not None and landed is None and v_b[2] < 0 and p_b[2] <= z_goal and not in_contact:
            s = _goal_crossing(tc, p_prev[2], v_prev[2], z_goal, gravity)
            g_vec = np.array([0, 0, gravity])
            landed = {"time": tc + s, "p": p_prev + v_prev * s - 0.5 * g_vec * s**2}
            rec_ball["t"][-1] = tc + s
            rec_ball["p"][-1] = landed["p"]
            if stop_at_landing:
                break
    if in_contact and episodes:
        episodes[-1][1] = float(d.time)

    ball_arr = {k: np.array(val) for k, val in rec_ball.items()}
    toe_arr = {k: np.array(val) for k, val in rec_toe.items()}
    rob_arr = {k: np.array(val) for k, val in rec_rob.items()}
    report = _kick_report(
        km,
        ball,
        contact,
        t,
        q,
        ball_p_init,
        goal,
        planned_v0,
        planned_omega0,
        impact_time,
        planned_toe,
        planned_toe_velocity,
        episodes,
        impulse,
        floor_impulse_kick,
        launch,
        landed,
        first_toe,
        ball_arr,
        toe_arr,
        rob_arr,
        max_tilt_deg,
        z_goal,
        gravity,
        sole_height,
        ball_max_pen_before,
    )
    report.update(
        timestep=timestep,
        coarse_timestep=coarse_timestep,
        control_dt=control_dt,
        physics_steps_fine=n_fine,
        physics_steps_coarse=n_coarse,
        reference_shift=shift,
        wall_time=_time.perf_counter() - wall0,
        ball=ball_arr,
        toe=toe_arr,
        robot=rob_arr,
        plan={"t": t - t[0], "q": q, "v": v, "toe": None if planned_toe is None else np.asarray(planned_toe, float)},
        joint_names=joint_names,
        foot_drop_test=foot_drop,
        first_hit=first_hit,
        kick_row_restitution=kick_row,
    )
    return report


def _ball_robot_gap(km, d, geoms, distmax):
    """Smallest distance between the ball and the robot geoms ``geoms`` [m] (``distmax`` if none is nearer)."""
    mujoco = _mujoco()
    best = float(distmax)
    for g in geoms:
        dist = float(mujoco.mj_geomDistance(km.model, d, g, km.ball_geom, best, None))
        best = min(best, dist)
    return best


def _record_robot(km, d, rec, tc, q_ref, ra, sole_by_geom, floor_geom, f6):
    mujoco = _mujoco()
    m = km.model
    nj = len(km.joint_names)
    rec["t"].append(tc)
    rec["base_pos"].append(d.qpos[ra : ra + 3].copy())
    rec["tilt"].append(_tilt(d.qpos[ra + 3 : ra + 7]))
    rec["base_quat"].append(d.qpos[ra + 3 : ra + 7].copy())
    rec["q"].append(d.qpos[km.qpos_adr[:nj]].copy())
    rec["q_ref"].append(q_ref.copy())
    rec["dq"].append(d.qvel[km.qvel_adr[:nj]].copy())
    rec["tau"].append(d.actuator_force[km.actuator_ids[:nj]].copy())
    if km.soles:  # the support sole (the first SoleSpec): position and yaw, to see it slip or spin
        g = km.sole_geoms[km.soles[0].body]
        rot = d.geom_xmat[g].reshape(3, 3)
        rec["support_sole"].append(np.array([*d.geom_xpos[g][:2], math.atan2(rot[1, 0], rot[0, 0])]))
    # sole-floor contacts -> centre of pressure and ground wrench (about the world origin)
    force = np.zeros(3)
    torque = np.zeros(3)
    fz_x = np.zeros(2)
    fz = 0.0
    in_contact = set()
    for i in range(d.ncon):
        c = d.contact[i]
        pair = (int(c.geom1), int(c.geom2))
        if floor_geom not in pair:
            continue
        other = pair[1] if pair[0] == floor_geom else pair[0]
        if other not in sole_by_geom:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        f_world = c.frame.reshape(3, 3).T @ f6[:3]
        if pair[1] == floor_geom:
            f_world = -f_world
        force += f_world
        torque += np.cross(c.pos, f_world)
        fz += f_world[2]
        fz_x += f_world[2] * c.pos[:2]
        if f_world[2] > 1e-9:
            in_contact.add(sole_by_geom[other])
    cop = fz_x / fz if fz > 1e-6 else np.full(2, np.nan)
    margin = float("nan")
    if fz > 0.05 * km.info["robot_weight"] and in_contact:
        corners = _sole_corners(km, d)
        pts = np.vstack([corners[b][:, :2] for b in in_contact])
        margin = _support_margin(pts, cop)
    rec["cop"].append(cop)
    rec["zmp_margin"].append(margin)
    rec["ground_wrench"].append(np.concatenate([force, torque]))


def _pct(err, ref):
    ref = float(np.linalg.norm(ref))
    return float(100.0 * np.linalg.norm(err) / ref) if ref > 0 else float("nan")


def _kick_report(
    km,
    ball,
    contact,
    t,
    q,
    ball_p_init,
    goal,
    planned_v0,
    planned_omega0,
    impact_time,
    planned_toe,
    planned_toe_velocity,
    episodes,
    impulse,
    floor_impulse,
    launch,
    landed,
    first_toe,
    ball_arr,
    toe_arr,
    rob_arr,
    max_tilt_deg,
    z_goal,
    gravity,
    sole_height,
    pen_before,
):
    nan3 = np.full(3, np.nan)
    rep = {}
    # ---- ball landing and apex
    p_start = ball_p_init
    rep["ball_start"] = p_start
    rep["ball_initial_penetration"] = float(ball.radius - p_start[2])
    rep["ball_max_penetration_before_kick"] = float(pen_before)
    t0_contact = episodes[0][0] if episodes else None
    if t0_contact is not None:
        k = int(np.searchsorted(ball_arr["t"], t0_contact))
        rep["ball_drift_before_impact"] = float(np.linalg.norm(ball_arr["p"][max(k - 1, 0)] - p_start)) if k else 0.0
    else:
        rep["ball_drift_before_impact"] = float(np.linalg.norm(ball_arr["p"][-1] - p_start))
    rep["landed"] = landed is not None
    rep["landing_point"] = landed["p"] if landed else nan3
    rep["landing_time"] = landed["time"] if landed else float("nan")
    if goal is not None:
        goal = np.asarray(goal, float)
        dist = float(np.linalg.norm((goal - p_start)[:2]))
        err = float(np.linalg.norm(rep["landing_point"] - goal)) if landed else float("nan")
        rep.update(
            goal=goal,
            planned_distance=dist,
            landing_error=err,
            landing_error_pct=100 * err / dist if dist > 0 else float("nan"),
        )
    else:
        rep.update(goal=nan3, planned_distance=float("nan"), landing_error=float("nan"), landing_error_pct=float("nan"))
    if launch is not None:
        after = ball_arr["t"] >= launch["time"]
        z_apex = float(ball_arr["p"][after, 2].max())
        # refine: the apex of the parabola through the launch state
        vz = launch["v"][2]
        if vz > 0:
            z_apex = max(z_apex, float(launch["p"][2] + vz**2 / (2 * gravity)))
        rep["apex_height"] = z_apex - p_start[2]
    else:
        rep["apex_height"] = float("nan")
    if planned_v0 is not None:
        pv = np.asarray(planned_v0, float)
        rep["planned_v0"] = pv
        rep["planned_apex_height"] = max(pv[2], 0.0) ** 2 / (2 * gravity)
        rep["apex_ratio"] = rep["apex_height"] / rep["planned_apex_height"] if pv[2] > 0 else float("nan")
    else:
        rep.update(planned_v0=nan3, planned_apex_height=float("nan"), apex_ratio=float("nan"))
    rep["planned_omega0"] = np.asarray(planned_omega0, float) if planned_omega0 is not None else nan3
    rep["launch_v0"] = launch["v"] if launch else nan3
    rep["launch_omega0"] = launch["omega"] if launch else nan3
    rep["launch_time"] = launch["time"] if launch else float("nan")
    rep["v0_error_pct"] = _pct(rep["launch_v0"] - rep["planned_v0"], rep["planned_v0"])
    # ---- contact events
    rep["contact_episodes"] = [(float(a), float(b)) for a, b in episodes]
    rep["first_contact_time"] = float(t0_contact) if t0_contact is not None else float("nan")
    rep["contact_duration"] = float(episodes[0][1] - episodes[0][0]) if episodes else float("nan")
    rep["kick_impulse"] = impulse
    rep["ball_floor_impulse_during_kick"] = floor_impulse
    rep["wedging_ratio"] = (
        float(np.linalg.norm(floor_impulse) / np.linalg.norm(impulse)) if np.linalg.norm(impulse) > 0 else float("nan")
    )
    rep["planned_impact_time"] = float(impact_time - t[0]) if impact_time is not None else float("nan")
    rep["impact_time_offset"] = rep["first_contact_time"] - rep["planned_impact_time"]
    # ---- toe
    if first_toe is not None and first_toe[0] is not None:
        rep["toe_position_at_impact"], rep["toe_velocity_at_impact"] = first_toe
    else:
        rep["toe_position_at_impact"], rep["toe_velocity_at_impact"] = nan3, nan3
    if planned_toe_velocity is not None:
        rep["planned_toe_velocity"] = np.asarray(planned_toe_velocity, float)
        rep["toe_velocity_error_pct"] = _pct(
            rep["toe_velocity_at_impact"] - rep["planned_toe_velocity"], rep["planned_toe_velocity"]
        )
    else:
        rep["planned_toe_velocity"] = nan3
        rep["toe_velocity_error_pct"] = float("nan")
    # ---- robot
    dq, tau = rob_arr["dq"], rob_arr["tau"]
    names = km.joint_names
    if dq.size:
        jv = int(np.argmax(np.abs(dq).max(axis=0)))
        jt = int(np.argmax(np.abs(tau).max(axis=0)))
        rep["peak_joint_speed"] = float(np.abs(dq).max())
        rep["peak_joint_speed_joint"] = names[jv]
        rep["peak_torque"] = float(np.abs(tau).max())
        rep["peak_torque_joint"] = names[jt]
        eff = km.effort[: len(names)]
        sat = np.abs(tau) >= 0.999 * eff
        rep["torque_saturation_fraction"] = float(sat.any(axis=1).mean())
        over = np.abs(dq).max(axis=0) > km.velocity_limit
        rep["joints_over_velocity_limit"] = [n for n, o in zip(names, over) if o]
    margins = rob_arr["zmp_margin"]
    # the first 20 ms are the robot settling onto the floor (contacts building up)
    margins = margins[rob_arr["t"] >= 0.02] if margins.size else margins
    finite = margins[np.isfinite(margins)] if margins.size else margins
    rep["min_zmp_margin"] = float(finite.min()) if finite.size else float("nan")
    rep["zmp_lost_fraction"] = float(np.mean(~np.isfinite(margins))) if margins.size else float("nan")
    tilt = rob_arr["tilt"]
    rep["max_tilt_deg"] = float(np.degrees(tilt.max())) if tilt.size else float("nan")
    rep["upright"] = bool(rep["max_tilt_deg"] < max_tilt_deg)
    base_plan = np.array([np.interp(rob_arr["t"] + t[0], t, q[:, i]) for i in range(3)]).T
    drift = rob_arr["base_pos"] - base_plan
    rep["base_drift_max"] = float(np.linalg.norm(drift[:, :2], axis=1).max()) if drift.size else float("nan")
    rep["base_drift_final"] = float(np.linalg.norm(drift[-1])) if drift.size else float("nan")
    rep["base_height_change"] = float(drift[-1, 2]) if drift.size else float("nan")
    rep["initial_sole_height"] = sole_height
    sole = rob_arr.get("support_sole")
    if sole is not None and sole.size:
        # slip and spin of the support sole on the floor, from the plan's t = 0 to the first contact
        t_rob = rob_arr["t"]
        k0 = int(np.searchsorted(t_rob, -float(t[0])))  # the plan's t = 0 on the run's clock
        k1 = int(np.searchsorted(t_rob, t0_contact)) if t0_contact is not None else len(t_rob)
        seg = sole[k0 : max(k1, k0 + 1)]
        yaw = np.unwrap(seg[:, 2])
        rep["support_sole_yaw_before_impact_deg"] = float(np.degrees(np.abs(yaw - yaw[0]).max()))
        rep["support_sole_slip_before_impact"] = float(np.linalg.norm(seg[:, :2] - seg[0, :2], axis=1).max())
        yaw_all = np.unwrap(sole[k0:, 2])
        rep["support_sole_yaw_max_deg"] = float(np.degrees(np.abs(yaw_all - yaw_all[0]).max())) if yaw_all.size else 0.0
    rep["contact_params"] = contact
    rep["measured_restitution"] = drop_test(
        ball=ball, contact=contact, timestep=contact.timestep if np.isfinite(contact.timestep) else 1e-5
    ).e
    return rep


_REPORT_ROWS = [
    ("landing point", "landing_point", "m"),
    ("goal", "goal", "m"),
    ("landing error", "landing_error", "m"),
    ("landing error / planned distance", "landing_error_pct", "%"),
    ("apex height ratio (sim / plan)", "apex_ratio", "-"),
    ("launch v0 (sim)", "launch_v0", "m/s"),
    ("launch v0 (plan)", "planned_v0", "m/s"),
    ("v0 error", "v0_error_pct", "%"),
    ("launch omega0 (sim)", "launch_omega0", "rad/s"),
    ("launch omega0 (plan)", "planned_omega0", "rad/s"),
    ("toe velocity at impact (sim)", "toe_velocity_at_impact", "m/s"),
    ("toe velocity v_RP (plan)", "planned_toe_velocity", "m/s"),
    ("toe velocity error", "toe_velocity_error_pct", "%"),
    ("first foot-ball contact", "first_contact_time", "s"),
    ("impact time offset (sim - plan)", "impact_time_offset", "s"),
    ("contact duration", "contact_duration", "s"),
    ("ball-floor impulse / kick impulse", "wedging_ratio", "-"),
    ("ball initial penetration", "ball_initial_penetration", "m"),
    ("ball drift before impact", "ball_drift_before_impact", "m"),
    ("peak joint speed", "peak_joint_speed", "rad/s"),
    ("  at joint", "peak_joint_speed_joint", ""),
    ("peak torque", "peak_torque", "N m"),
    ("  at joint", "peak_torque_joint", ""),
    ("time with a saturated torque", "torque_saturation_fraction", "-"),
    ("min ZMP margin (+ inside)", "min_zmp_margin", "m"),
    ("max base tilt", "max_tilt_deg", "deg"),
    ("upright", "upright", ""),
    ("max horizontal base drift", "base_drift_max", "m"),
    ("measured restitution (drop test)", "measured_restitution", "-"),
    ("physics timestep (fine / coarse)", "_timesteps", "s"),
]


def format_report(report: dict) -> str:
    """The kick report as a two-column text table (quantity, value with unit)."""

    def fmt(x):
        if isinstance(x, (bool, np.bool_)):
            return "yes" if x else "NO"
        if isinstance(x, str):
            return x
        a = np.asarray(x, float)
        if a.ndim == 0:
            return f"{float(a):.5g}"
        return "[" + " ".join(f"{float(y):.5g}" for y in a) + "]"

    rows = []
    for label, key, unit in _REPORT_ROWS:
        if key == "_timesteps":
            val = f"{report.get('timestep')} / {report.get('coarse_timestep')}"
        elif key in report:
            val = fmt(report[key])
        else:
            continue
        rows.append((label, f"{val} {unit}".rstrip()))
    width = max(len(r[0]) for r in rows)
    line = "-" * (width + 40)
    return "\n".join([line] + [f"{a:<{width}}  {b}" for a, b in rows] + [line])


# --------------------------------------------------------------------------- demo plan
def _smooth(s):
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def demo_swing_plan(
    model,
    q0,
    support_sole: str,
    kick_sole: str,
    base_shift=(0.0, 0.075, 0.0),
    lift: float = 0.012,
    back: float = 0.06,
    forward: float = 0.12,
    phases=(0.4, 0.2, 0.15, 0.15),
    dt: float = 0.005,
    toe_offset=(0.0, 0.0, 0.0),
) -> dict:
    """A scripted kick for testing the simulator (an example helper, not part of the API).

    Whole-body inverse kinematics (Pinocchio) with both soles held: the base shifts by
    ``base_shift`` over the support foot, the kicking sole lifts by ``lift`` and moves
    ``back``, then swings ``forward`` (quintic profiles), then holds.

    Args:
        model: ``pinocchio.Model`` with a free-flyer root.
        q0: Standing configuration. Shape (nq,).
        support_sole: Frame of the support sole.
        kick_sole: Frame of the kicking sole.
        base_shift: Base displacement of the first phase [m], world frame.
        lift: Height of the kicking sole during the swing [m].
        back: Wind-up distance along -x [m].
        forward: Swing distance past the initial sole position along +x [m].
        phases: Durations of shift, wind-up, swing, hold [s].
        dt: Sample period of the plan [s].
        toe_offset: Toe point in the kicking sole frame [m], for the ``toe`` output.

    Returns:
        Dict with ``t`` (N,), ``q`` (N, nq), ``v`` (N, nv), ``joint_names``, ``toe``
        (N, 3) planned toe positions and ``toe_velocity`` (N, 3).
    """
    import pinocchio as pin  # noqa: PLC0415

    data = model.createData()
    q0 = np.asarray(q0, float).copy()
    pin.framesForwardKinematics(model, data, q0)
    fs, fk = model.getFrameId(support_sole), model.getFrameId(kick_sole)
    oms, omk0 = data.oMf[fs].copy(), data.oMf[fk].copy()
    base0 = q0[:3].copy()
    t1, t2, t3, t4 = np.cumsum(phases)
    ts = np.arange(0.0, t4 + 1e-9, dt)
    qs = []
    q = q0.copy()
    for tk in ts:
        base = base0 + np.asarray(base_shift) * _smooth(tk / phases[0])
        if tk <= t1:
            dx, dz = 0.0, 0.0
        elif tk <= t2:
            s = _smooth((tk - t1) / phases[1])
            dx, dz = -back * s, lift * s
        else:
            s = _smooth((tk - t2) / phases[2])
            dx, dz = -back + (back + forward) * s, lift
        target_k = pin.SE3(omk0.rotation, omk0.translation + np.array([dx, 0.0, dz]))
        for _ in range(50):
            q[:3] = base
            q[3:7] = q0[3:7]
            pin.framesForwardKinematics(model, data, q)
            errs, jacs = [], []
            for fid, target in ((fs, oms), (fk, target_k)):
                err = pin.log6(data.oMf[fid].actInv(target)).vector
                jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
                errs.append(err)
                jacs.append(jac[:, 6:])
            e = np.concatenate(errs)
            if np.linalg.norm(e) < 1e-10:
                break
            jm = np.vstack(jacs)
            dq = np.linalg.lstsq(jm, e, rcond=None)[0]
            q[7:] += dq
        qs.append(q.copy())
    qs = np.array(qs)
    vs = np.zeros((len(ts), model.nv))
    for k in range(len(ts)):
        a, b = max(k - 1, 0), min(k + 1, len(ts) - 1)
        vs[k] = pin.difference(model, qs[a], qs[b]) / (ts[b] - ts[a])
    vs[0] = vs[-1] = 0.0
    toe = []
    for qk in qs:
        pin.framesForwardKinematics(model, data, qk)
        toe.append(data.oMf[fk].act(np.asarray(toe_offset, float)))
    toe = np.array(toe)
    names = [model.names[j] for j in range(2, model.njoints)]
    return {"t": ts, "q": qs, "v": vs, "joint_names": names, "toe": toe, "toe_velocity": np.gradient(toe, ts, axis=0)}


# --------------------------------------------------------------------------- toe-ball experiment
def measure_toe_ball_contact(
    toe_speed: float = 1.3898,
    elevation: float = 0.2618,
    toe_mass: float = 0.3,
    ball: SimBall | None = None,
    timestep: float = 1e-5,
    contact: ContactParams | None = None,
    ball_floor_contact: bool = True,
    ball_lift: float = 0.0,
) -> dict:
    r"""A toe (flat plate of mass ``toe_mass`` on a prismatic joint) hits a resting ball.

    The plate moves along :math:`\hat n` (``elevation`` above the horizontal, in the XZ
    plane) and hits the ball at :math:`P_B - r\hat n`, so the impulse passes through the
    centre. The rigid-impact law (paper eqs 29-31, point masses) predicts the ball's
    speed :math:`(1+e)\,M/(M+m)\,v_{toe}`; the difference measures the soft contact and
    the floor (wedging: with a downward ``elevation`` the floor pushes back).

    Args:
        toe_speed: Plate speed along n before contact [m/s].
        elevation: Angle of n above the horizontal [rad] (negative: pushes down).
        toe_mass: Effective mass of the toe along n [kg].
        ball: Ball parameters.
        timestep: Physics timestep [s].
        contact: Ball contact parameters (default calibrated at ``timestep``).
        ball_floor_contact: False removes the floor contact of the ball.
        ball_lift: Extra height of the ball above its resting height [m].

    Returns:
        Dict: ``contact_duration`` [s], ``v0`` (3,), ``omega0`` (3,), ``predicted_v0``
        (3,), ``speed_error_pct``, ``floor_impulse`` (3,), ``toe_impulse`` (3,),
        ``max_penetration`` [m], ``ball_rest_penetration`` [m].
    """
    mujoco = _mujoco()
    ball = SimBall.from_any(ball)
    if contact is None:
        contact = ball_contact_solref(ball.restitution, ball.mass, timestep=timestep, radius=ball.radius)
    r = ball.radius
    n = np.array([math.cos(elevation), 0.0, math.sin(elevation)])
    z_ball = r - contact.rest_penetration() + ball_lift
    pc = np.array([0.0, 0.0, z_ball]) - r * n
    gap = 2e-4
    start = pc - (gap + 0.002) * n  # plate centre: its face (half thickness 2 mm) at gap
    zaxis = np.cross(n, [0, 1, 0])  # plate frame: x along n
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([n, [0, 1, 0], zaxis]).reshape(-1))
    xml = (
        f'<mujoco><option timestep="{timestep!r}" integrator="implicitfast" cone="elliptic"/><worldbody>'
        '<geom name="floor" type="plane" size="1 1 .1" contype="1" conaffinity="1"/>'
        f'<body name="toe" pos="{" ".join(repr(float(x)) for x in start)}" quat="{" ".join(repr(float(x)) for x in quat)}">'
        f'<joint name="slide" type="slide" axis="1 0 0"/><inertial pos="0 0 0" mass="{toe_mass!r}" diaginertia="1e-3 1e-3 1e-3"/>'
        '<geom name="plate" type="box" size="0.002 0.015 0.006" contype="2" conaffinity="0"/></body>'
        f"{_ball_body_xml(ball, contact, (0.0, 0.0, z_ball))}</worldbody></mujoco>"
    )
    if not ball_floor_contact:
        xml = xml.replace('contype="1" conaffinity="1"/></body>', 'contype="0" conaffinity="2"/></body>')
    else:
        xml = xml.replace('contype="1" conaffinity="1"/></body>', 'contype="1" conaffinity="3"/></body>')
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.gravity[:] = (0, 0, -GRAVITY)
    d = mujoco.MjData(m)
    d.qvel[0] = toe_speed
    m.body_gravcomp[1] = 1.0  # the toe moves at constant speed until contact
    gb = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
    gp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "plate")
    gf = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    bq = m.jnt_qposadr[1]
    f6 = np.zeros(6)
    t_on = t_off = None
    imp_toe, imp_floor = np.zeros(3), np.zeros(3)
    pen = 0.0
    while d.time < 0.05:
        mujoco.mj_step(m, d)
        touching = False
        for i in range(d.ncon):
            c = d.contact[i]
            pair = (int(c.geom1), int(c.geom2))
            if gb not in pair:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            f = c.frame.reshape(3, 3).T @ f6[:3]
            f = -f if pair[0] == gb else f
            if gp in pair:
                touching = True
                imp_toe += f * m.opt.timestep
                pen = max(pen, -float(c.dist))
            elif gf in pair and t_on is not None and t_off is None:
                imp_floor += f * m.opt.timestep
        if touching and t_on is None:
            t_on = d.time
        if t_on is not None and not touching and t_off is None:
            t_off = d.time
            break
    if t_on is None or t_off is None:
        raise SimulationError("toe-ball experiment: no complete contact within 50 ms")
    v0 = d.qvel[m.jnt_dofadr[1] : m.jnt_dofadr[1] + 3].copy()
    w0 = _quat_wxyz_to_mat(d.qpos[bq + 3 : bq + 7]) @ d.qvel[m.jnt_dofadr[1] + 3 : m.jnt_dofadr[1] + 6]
    pred = (1 + ball.restitution) * toe_mass / (toe_mass + ball.mass) * toe_speed * n
    return {
        "contact_duration": t_off - t_on,
        "v0": v0,
        "omega0": w0,
        "predicted_v0": pred,
        "speed_error_pct": 100 * (np.linalg.norm(v0) - np.linalg.norm(pred)) / np.linalg.norm(pred),
        "direction_error_deg": float(
            np.degrees(math.acos(min(1.0, v0 @ pred / np.linalg.norm(v0) / np.linalg.norm(pred))))
        ),
        "toe_impulse": imp_toe,
        "floor_impulse": imp_floor,
        "max_penetration": pen,
        "ball_rest_penetration": r - z_ball + ball_lift,
    }


# --------------------------------------------------------------------------- plots
def _plt():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def plot_ball_comparison(planned_p, simulated_p, path, goal=None, landing_point=None) -> str:
    """Planned vs simulated ball path (paper Fig. 7): :func:`pedi_opt.kick_plots.plot_ball_comparison`."""
    from .kick_plots import plot_ball_comparison as plot  # noqa: PLC0415

    return str(plot(planned_p, simulated_p, path, goal=goal, landing_point=landing_point))


def plot_toe_comparison(planned_toe, simulated_toe, impact_point, path, zoom: float = 0.01, ball_center=None) -> str:
    """Planned vs simulated toe path (Figs 9-10): :func:`pedi_opt.kick_plots.plot_toe_comparison`."""
    from .kick_plots import plot_toe_comparison as plot  # noqa: PLC0415

    return str(plot(planned_toe, simulated_toe, impact_point, path, zoom=zoom, ball_center=ball_center))
