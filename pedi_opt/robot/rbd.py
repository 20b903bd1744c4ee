"""Symbolic (CasADi) rigid-body dynamics over a ``pinocchio.Model``.

PyPI's ``pin`` wheels ship no ``pinocchio.casadi``, so this module re-implements
the few algorithms the kick planner needs (forward kinematics, frame Jacobians,
centre of mass, CRBA, RNEA, configuration integration) as CasADi expressions,
reading only the numeric data of a ``pinocchio.Model`` (tree, joint placements,
joint types, inertias, frames, gravity, armature).

Conventions (all identical to Pinocchio's):

* ``q`` is Pinocchio's configuration vector, shape (nq,). A free-flyer joint
  uses ``[x, y, z, qx, qy, qz, qw]`` (position in m of the base joint origin in
  the parent frame, then a unit quaternion, scalar last).
* ``v`` and ``a`` are tangent vectors, shape (nv,). For a free-flyer the six
  components are ``[v_lin, w]`` expressed in the base joint's LOCAL frame
  (m/s, rad/s; m/s^2, rad/s^2 for ``a``), exactly as in Pinocchio.
* Spatial vectors (6,) are ``[linear; angular]``; wrenches ``[force; moment]``.
* "World-aligned" (Pinocchio's ``LOCAL_WORLD_ALIGNED``) means: expressed in
  world axes, taken at the origin of the frame in question.

Internally every quantity is computed in the world frame about the world origin
(spatial motion subspaces ``S_i`` of each joint mapped to the world), which
makes CRBA and RNEA free of per-joint transforms in their backward passes.

All public ``casadi.Function`` objects are built from ``casadi.SX`` graphs,
have named inputs (``q``, ``v``, ``a``) and named outputs, are cached per robot
and accept ``SX``, ``MX``, ``DM`` or numpy arguments.
"""

from __future__ import annotations

from typing import Callable, Sequence

import casadi as ca
import numpy as np
import pinocchio as pin

from pedi_opt.exceptions import FrameNotFound

__all__ = [
    "CasadiRobot",
    "integrate",
    "quat_to_rot",
    "zmp_from_wrench",
]

# Below this squared angle (rad^2) the SO(3)/SE(3) exponential uses its Taylor
# series (error O(theta^6) < 1e-18 there), which also keeps derivatives finite at 0.
_SMALL_THETA2 = 1e-6

_REVOLUTE_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC_AXES = {"JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}
_UNBOUNDED_AXES = {"JointModelRUBX": 0, "JointModelRUBY": 1, "JointModelRUBZ": 2}
_SUPPORTED = (
    ["JointModelFreeFlyer", "JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned",
     "JointModelRevoluteUnboundedUnaligned"]
    + list(_REVOLUTE_AXES) + list(_PRISMATIC_AXES) + list(_UNBOUNDED_AXES)
)


# --------------------------------------------------------------------------
# Small spatial-algebra helpers on CasADi 3-vectors (pure functions).
# A motion is a pair (v, w), a force a pair (f, n), both about the same point.
# --------------------------------------------------------------------------

def _cross(a, b):
    """Cross product of two 3x1 CasADi columns (SX/MX/DM)."""
    return ca.vertcat(
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def _skew(a):
    """Skew-symmetric matrix [a]x, shape (3, 3), such that [a]x b = a x b."""
    z = 0 * a[0]
    return ca.vertcat(
        ca.horzcat(z, -a[2], a[1]),
        ca.horzcat(a[2], z, -a[0]),
        ca.horzcat(-a[1], a[0], z),
    )


def _motion_cross(m1, m2):
    """Spatial motion cross product m1 x m2 (same reference point)."""
    v1, w1 = m1
    v2, w2 = m2
    return (_cross(w1, v2) + _cross(v1, w2), _cross(w1, w2))


def _force_cross(m, f):
    """Dual cross product m x* f of a motion and a force (same reference point)."""
    v, w = m
    fl, n = f
    return (_cross(w, fl), _cross(w, n) + _cross(v, fl))


def _inertia_apply(inertia, m):
    """Spatial inertia (mass, first moment h = m c, rotational inertia about the
    reference point I_o) times a motion (v, w) -> force (f, n)."""
    mass, h, i_o = inertia
    v, w = m
    return (mass * v - _cross(h, w), _cross(h, v) + ca.mtimes(i_o, w))


def _dot_mf(m, f):
    """Power pairing <motion, force> = v.f + w.n (a scalar)."""
    return ca.dot(m[0], f[0]) + ca.dot(m[1], f[1])


def quat_to_rot(quat):
    """Rotation matrix of a quaternion, Eigen's ``toRotationMatrix`` formula.

    Args:
        quat: Quaternion ``[qx, qy, qz, qw]`` (scalar last), shape (4,), CasADi
            or numpy. Not renormalised, exactly like Pinocchio/Eigen: for a
            non-unit quaternion the result is not a rotation matrix.

    Returns:
        Rotation matrix, shape (3, 3), same CasADi type as ``quat``.
    """
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    tx, ty, tz = 2 * x, 2 * y, 2 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return ca.vertcat(
        ca.horzcat(1 - (tyy + tzz), txy - twz, txz + twy),
        ca.horzcat(txy + twz, 1 - (txx + tzz), tyz - twx),
        ca.horzcat(txz - twy, tyz + twx, 1 - (txx + tyy)),
    )


def _axis_rotation(axis: int, c, s):
    """Rotation about the x (0), y (1) or z (2) axis with cos c and sin s."""
    one, zero = 1 + 0 * c, 0 * c
    if axis == 0:
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == 1:
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    else:
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def _unaligned_rotation(u: np.ndarray, c, s):
    """Rodrigues rotation about the unit axis u: c I + s [u]x + (1 - c) u u^T."""
    uu = np.outer(u, u)
    ux = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return c * ca.DM(np.eye(3) - uu) + s * ca.DM(ux) + ca.DM(uu)


# --------------------------------------------------------------------------
# ZMP and configuration integration (free functions, any CasADi type / numpy)
# --------------------------------------------------------------------------

def zmp_from_wrench(wrench, ground_height=0.0):
    """Zero-moment point of a contact wrench on the horizontal plane z = h.

    The wrench ``[f; n]`` is the total external (contact) wrench acting on the
    robot, force in N and moment in N m *about the world origin*, both in world
    axes. Its moment about a point P = (px, py, h) is ``n_P = n - P x f``;
    requiring the horizontal components of ``n_P`` to vanish gives::

        px = (h * f_x - n_y) / f_z
        py = (h * f_y + n_x) / f_z

    (for h = 0: px = -n_y / f_z, py = n_x / f_z). Undefined for f_z = 0.

    Args:
        wrench: Shape (6,), ``[f_x, f_y, f_z, n_x, n_y, n_z]``; numpy, DM, SX or MX.
        ground_height: Height h of the ground plane in the world frame, m.

    Returns:
        Tuple ``(px, py)`` of the ZMP coordinates in the world frame, m (scalars
        of the input's type).
    """
    fx, fy, fz = wrench[0], wrench[1], wrench[2]
    nx, ny = wrench[3], wrench[4]
    h = ground_height
    return (h * fx - ny) / fz, (h * fy + nx) / fz


def _exp_coefficients(theta2):
    """SO(3)/SE(3) exponential coefficients as functions of theta^2 (rad^2).

    Returns (sin(t/2)/t, cos(t/2), (1 - cos t)/t^2, (t - sin t)/t^3), switching
    to Taylor series near 0 so values and derivatives stay finite at 0.
    """
    small = theta2 < _SMALL_THETA2
    safe2 = ca.if_else(small, 1.0, theta2)  # avoids sqrt(0)/0 in the unused branch
    th = ca.sqrt(safe2)
    t2, t4 = theta2, theta2 * theta2
    exact = (ca.sin(th / 2) / th, ca.cos(th / 2), (1 - ca.cos(th)) / safe2,
             (th - ca.sin(th)) / (safe2 * th))
    taylor = (0.5 - t2 / 48 + t4 / 3840, 1 - t2 / 8 + t4 / 384,
              0.5 - t2 / 24 + t4 / 720, 1.0 / 6 - t2 / 120 + t4 / 5040)
    return tuple(ca.if_else(small, ta, ex) for ta, ex in zip(taylor, exact))


def _quat_mul(q1, q2):
    """Hamilton product q1 * q2 of quaternions stored [x, y, z, w]."""
    x1, y1, z1, w1 = q1[0], q1[1], q1[2], q1[3]
    x2, y2, z2, w2 = q2[0], q2[1], q2[2], q2[3]
    return ca.vertcat(
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    )


def _integrate_free_flyer(qj, vj):
    """Pinocchio's free-flyer integrate: M(q) * exp6(v), v in the LOCAL frame.

    Returns the new [p; quat] (7,) with Pinocchio's first-order renormalisation
    of the quaternion. The product quaternion stays in the input's hemisphere
    for |w| < pi, as Pinocchio enforces.
    """
    p, quat = qj[0:3], qj[3:7]
    lin, w = vj[0:3], vj[3:6]
    a, b, c1, c2 = _exp_coefficients(ca.dot(w, w))
    dquat = ca.vertcat(a * w, b)
    wx_lin = _cross(w, lin)
    transl = lin + c1 * wx_lin + c2 * _cross(w, wx_lin)  # V(w) * lin
    p_new = p + ca.mtimes(quat_to_rot(quat), transl)
    q_new = _quat_mul(quat, dquat)
    q_new = q_new * (3 - ca.dot(q_new, q_new)) / 2
    return ca.vertcat(p_new, q_new)


def integrate(model: pin.Model, q, dq):
    """CasADi version of ``pin.integrate(model, q, dq)``.

    Supports free-flyer (SE(3) exponential of the LOCAL twist, quaternion
    product plus Pinocchio's first-order renormalisation), revolute and
    prismatic joints (q + dq) and unbounded revolute joints (rotation of
    (cos, sin) plus first-order renormalisation).

    Args:
        model: The Pinocchio model (only its joints are read).
        q: Configuration, shape (nq,); numpy, DM, SX or MX.
        dq: Tangent displacement, shape (nv,) (rad, m; free-flyer part LOCAL).

    Returns:
        The integrated configuration, shape (nq,). A numpy array if both inputs
        are numpy/lists, otherwise a column of the CasADi type of the inputs.
    """
    numeric = not any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in (q, dq))
    if numeric:
        q, dq = ca.DM(np.asarray(q, dtype=float)), ca.DM(np.asarray(dq, dtype=float))
    parts = []
    for jmodel in list(model.joints)[1:]:
        name = jmodel.shortname()
        iq, iv, nq, nv = jmodel.idx_q, jmodel.idx_v, jmodel.nq, jmodel.nv
        qj, vj = q[iq:iq + nq], dq[iv:iv + nv]
        if name == "JointModelFreeFlyer":
            parts.append(_integrate_free_flyer(qj, vj))
        elif name in _UNBOUNDED_AXES or name == "JointModelRevoluteUnboundedUnaligned":
            c, s = ca.cos(vj[0]), ca.sin(vj[0])
            res = ca.vertcat(c * qj[0] - s * qj[1], s * qj[0] + c * qj[1])
            parts.append(res * (3 - ca.dot(res, res)) / 2)
        elif name in _SUPPORTED:
            parts.append(qj + vj)
        else:
            raise NotImplementedError(_unsupported_message(name))
    out = ca.vertcat(*parts)
    return np.array(out).ravel() if numeric else out


def _unsupported_message(name: str) -> str:
    return (f"pedi_opt.robot.rbd: joint type {name} is not supported "
            f"(supported: {', '.join(_SUPPORTED)})")


# --------------------------------------------------------------------------
# The robot
# --------------------------------------------------------------------------

class CasadiRobot:
    """Cached symbolic kinematics and dynamics of one Pinocchio model.

    Each accessor returns a named ``casadi.Function`` built once (on first
    request) from an ``SX`` graph and cached; call it with numpy/DM values or
    embed it in an NLP by calling it with ``MX`` symbols.

    Args:
        model: A ``pinocchio.Model``; supported joints are free-flyer, revolute
            (RX/RY/RZ, unaligned), prismatic (PX/PY/PZ, unaligned) and
            unbounded revolute (RUBX/RUBY/RUBZ, unbounded unaligned).
        armature: Rotor inertia added on the mass-matrix diagonal and as
            ``armature * a`` in RNEA, shape (nv,) (kg m^2 or kg). ``None`` uses
            ``model.armature``.

    Raises:
        NotImplementedError: The model contains an unsupported joint type.
        ValueError: ``armature`` has the wrong length.
    """

    def __init__(self, model: pin.Model, armature: np.ndarray | None = None):
        self.model = model
        self.nq, self.nv, self.njoints = model.nq, model.nv, model.njoints
        arm = np.array(model.armature if armature is None else armature, dtype=float).ravel()
        if arm.shape != (self.nv,):
            raise ValueError(f"armature must have shape ({self.nv},), got {arm.shape}")
        self.armature = arm
        self._joint_info = [self._parse_joint(i) for i in range(1, self.njoints)]
        self.total_mass = float(sum(model.inertias[i].mass for i in range(1, self.njoints)))
        self._frame_ids: dict[str, int] = {}
        for fid, frame in enumerate(model.frames):  # first match, like getFrameId
            self._frame_ids.setdefault(frame.name, fid)
        self._cache: dict = {}
        self._sym: dict = {}

    # ---------------------------------------------------------------- parsing
    def _parse_joint(self, i: int) -> tuple:
        jm = self.model.joints[i]
        name = jm.shortname()
        if name not in _SUPPORTED:
            raise NotImplementedError(
                _unsupported_message(name) + f"; found at joint '{self.model.names[i]}'")
        if name == "JointModelRevoluteUnaligned" or name == "JointModelPrismaticUnaligned":
            axis = np.array(jm.extract().axis, dtype=float)
        elif name == "JointModelRevoluteUnboundedUnaligned":
            jd = jm.createData()  # the axis is not exposed to Python: read S
            jm.calc(jd, np.array([1.0, 0.0]))
            axis = np.array(jd.S, dtype=float).ravel()[3:6]
        else:
            axis = None
        return name, axis

    def _frame_id(self, frame_name: str) -> int:
        try:
            return self._frame_ids[frame_name]
        except KeyError:
            raise FrameNotFound(frame_name, list(self._frame_ids)) from None

    def _cached(self, key, build: Callable[[], ca.Function]) -> ca.Function:
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    # ------------------------------------------------------- symbolic passes
    def _kinematics(self) -> dict:
        """Forward pass of world placements and world motion subspaces (SX)."""
        if "kin" in self._sym:
            return self._sym["kin"]
        model = self.model
        q = ca.SX.sym("q", self.nq)
        rot = [ca.SX(ca.DM.eye(3))] + [None] * (self.njoints - 1)
        pos = [ca.SX.zeros(3, 1)] + [None] * (self.njoints - 1)
        subspace = [[]] + [None] * (self.njoints - 1)  # world (v@origin, w) columns
        for i in range(1, self.njoints):
            jm = model.joints[i]
            name, axis = self._joint_info[i - 1]
            par = model.parents[i]
            place = model.jointPlacements[i]
            r0 = ca.mtimes(rot[par], ca.DM(place.rotation))
            p0 = pos[par] + ca.mtimes(rot[par], ca.DM(place.translation))
            qj = q[jm.idx_q:jm.idx_q + jm.nq]
            rot[i], pos[i], subspace[i] = self._joint_forward(name, axis, qj, r0, p0)
        self._sym["kin"] = {"q": q, "R": rot, "p": pos, "S": subspace}
        return self._sym["kin"]

    @staticmethod
    def _joint_forward(name: str, axis, qj, r0, p0):
        """World placement (R, p) of a joint after its motion, and its world
        motion subspace as a list of (v at world origin, w) columns, given the
        placement (r0, p0) of the joint frame before the motion."""
        if name == "JointModelFreeFlyer":
            r = ca.mtimes(r0, quat_to_rot(qj[3:7]))
            p = p0 + ca.mtimes(r0, qj[0:3])
            cols = [(r[:, k], ca.SX.zeros(3, 1)) for k in range(3)]
            cols += [(_cross(p, r[:, k]), r[:, k]) for k in range(3)]
            return r, p, cols
        if name in _PRISMATIC_AXES or name == "JointModelPrismaticUnaligned":
            u_local = np.eye(3)[_PRISMATIC_AXES[name]] if axis is None else axis
            u = ca.mtimes(r0, ca.DM(u_local))
            return r0, p0 + u * qj[0], [(u, ca.SX.zeros(3, 1))]
        if name in _REVOLUTE_AXES:
            k = _REVOLUTE_AXES[name]
            rj, u = _axis_rotation(k, ca.cos(qj[0]), ca.sin(qj[0])), r0[:, k]
        elif name in _UNBOUNDED_AXES:
            k = _UNBOUNDED_AXES[name]
            rj, u = _axis_rotation(k, qj[0], qj[1]), r0[:, k]
        elif name == "JointModelRevoluteUnaligned":
            rj, u = _unaligned_rotation(axis, ca.cos(qj[0]), ca.sin(qj[0])), ca.mtimes(r0, ca.DM(axis))
        else:  # JointModelRevoluteUnboundedUnaligned
            rj, u = _unaligned_rotation(axis, qj[0], qj[1]), ca.mtimes(r0, ca.DM(axis))
        return ca.mtimes(r0, rj), p0, [(_cross(p0, u), u)]

    def _velocities(self) -> dict:
        """World spatial velocities/accelerations (about the world origin) of
        every joint body, without gravity (SX)."""
        if "vel" in self._sym:
            return self._sym["vel"]
        kin = self._kinematics()
        model = self.model
        v, a = ca.SX.sym("v", self.nv), ca.SX.sym("a", self.nv)
        zero = ca.SX.zeros(3, 1)
        vel = [(zero, zero)] + [None] * (self.njoints - 1)
        acc = [(zero, zero)] + [None] * (self.njoints - 1)
        for i in range(1, self.njoints):
            par, iv = model.parents[i], model.joints[i].idx_v
            sv, sa = (zero, zero), (zero, zero)
            for k, (cv, cw) in enumerate(kin["S"][i]):
                sv = (sv[0] + cv * v[iv + k], sv[1] + cw * v[iv + k])
                sa = (sa[0] + cv * a[iv + k], sa[1] + cw * a[iv + k])
            vi = (vel[par][0] + sv[0], vel[par][1] + sv[1])
            bias = _motion_cross(vi, sv)  # dS/dt qdot = v_i x (S qdot) in the world
            acc[i] = (acc[par][0] + sa[0] + bias[0], acc[par][1] + sa[1] + bias[1])
            vel[i] = vi
        self._sym["vel"] = {"v": v, "a": a, "vel": vel, "acc": acc}
        return self._sym["vel"]

    def _world_inertias(self) -> list:
        """Spatial inertias (m, h, I_o) about the world origin in world axes."""
        if "inertia" in self._sym:
            return self._sym["inertia"]
        kin = self._kinematics()
        out = [None]
        for i in range(1, self.njoints):
            inert = self.model.inertias[i]
            r, p = kin["R"][i], kin["p"][i]
            mass = inert.mass
            c = p + ca.mtimes(r, ca.DM(inert.lever))
            i_c = ca.mtimes([r, ca.DM(inert.inertia), r.T])
            i_o = i_c + mass * (ca.dot(c, c) * ca.DM.eye(3) - ca.mtimes(c, c.T))
            out.append((mass, mass * c, i_o))
        self._sym["inertia"] = out
        return out

    def _composite_inertias(self) -> list:
        """Subtree (composite) inertias about the world origin, index by joint."""
        if "composite" in self._sym:
            return self._sym["composite"]
        comp = [None] + list(self._world_inertias()[1:])
        for i in range(self.njoints - 1, 1, -1):  # children have larger indices
            par = self.model.parents[i]
            if par > 0:
                comp[par] = tuple(x + y for x, y in zip(comp[par], comp[i]))
        self._sym["composite"] = comp
        return comp

    def _support(self, joint_id: int) -> list[int]:
        """Joint ids from the root to joint_id (inclusive), universe excluded."""
        chain = []
        while joint_id > 0:
            chain.append(joint_id)
            joint_id = self.model.parents[joint_id]
        return chain[::-1]

    def _frame_world(self, fid: int):
        """World placement (R, p) of frame fid as SX expressions of q."""
        kin = self._kinematics()
        frame = self.model.frames[fid]
        j = frame.parentJoint
        r = ca.mtimes(kin["R"][j], ca.DM(frame.placement.rotation))
        p = kin["p"][j] + ca.mtimes(kin["R"][j], ca.DM(frame.placement.translation))
        return r, p, j

    def _point_jacobian(self, joint_id: int, point) -> ca.SX:
        """6 x nv world-aligned Jacobian of a point rigidly attached to joint_id
        (linear rows: velocity of the point; angular rows: world angular velocity)."""
        kin = self._kinematics()
        jac = ca.SX(6, self.nv)
        for j in self._support(joint_id):
            iv = self.model.joints[j].idx_v
            for k, (cv, cw) in enumerate(kin["S"][j]):
                jac[0:3, iv + k] = cv + _cross(cw, point)
                jac[3:6, iv + k] = cw
        return jac

    # ------------------------------------------------------------- public API
    def frame_placement(self, frame_name: str) -> ca.Function:
        """World placement of a frame.

        Args:
            frame_name: Name of any frame in ``model.frames`` (bodies, joints,
                operational frames...).

        Returns:
            Function ``q (nq,) -> (R (3, 3), p (3,))``: rotation from the frame
            to the world and position of the frame origin in the world, m.

        Raises:
            FrameNotFound: No frame has this name.
        """
        fid = self._frame_id(frame_name)

        def build():
            r, p, _ = self._frame_world(fid)
            q = self._kinematics()["q"]
            return ca.Function(f"placement_{_safe(frame_name)}", [q], [r, p], ["q"], ["R", "p"])

        return self._cached(("placement", fid), build)

    def frame_position(self, frame_name: str) -> ca.Function:
        """World position of a frame origin: Function ``q (nq,) -> p (3,)``, m."""
        fid = self._frame_id(frame_name)

        def build():
            _, p, _ = self._frame_world(fid)
            q = self._kinematics()["q"]
            return ca.Function(f"position_{_safe(frame_name)}", [q], [p], ["q"], ["p"])

        return self._cached(("position", fid), build)

    def frame_jacobian(self, frame_name: str) -> ca.Function:
        """LOCAL_WORLD_ALIGNED Jacobian of a frame.

        Same as ``pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)``:
        ``J v = [velocity of the frame origin; angular velocity]`` in world axes.

        Returns:
            Function ``q (nq,) -> J (6, nv)`` (structurally sparse: columns of
            joints not supporting the frame are structural zeros).
        """
        fid = self._frame_id(frame_name)

        def build():
            _, p, j = self._frame_world(fid)
            q = self._kinematics()["q"]
            jac = self._point_jacobian(j, p)
            return ca.Function(f"jacobian_{_safe(frame_name)}", [q], [jac], ["q"], ["J"])

        return self._cached(("jacobian", fid), build)

    def frame_velocity(self, frame_name: str) -> ca.Function:
        """World-aligned spatial velocity of a frame.

        Returns:
            Function ``(q (nq,), v (nv,)) -> twist (6,)``: linear velocity of the
            frame origin (m/s) then angular velocity (rad/s), world axes, as
            ``pin.getFrameVelocity(..., pin.LOCAL_WORLD_ALIGNED)``.
        """
        fid = self._frame_id(frame_name)

        def build():
            _, p, j = self._frame_world(fid)
            vel = self._velocities()
            v0, w = vel["vel"][j]
            twist = ca.vertcat(v0 + _cross(w, p), w)
            return ca.Function(f"velocity_{_safe(frame_name)}", [self._kinematics()["q"], vel["v"]],
                               [twist], ["q", "v"], ["twist"])

        return self._cached(("velocity", fid), build)

    def frame_acceleration(self, frame_name: str) -> ca.Function:
        """Classical world-aligned acceleration of a frame.

        Returns:
            Function ``(q, v, a) -> acc (6,)``: second time derivative of the
            frame origin's world position (m/s^2) then the angular acceleration
            (rad/s^2), world axes, as
            ``pin.getFrameClassicalAcceleration(..., pin.LOCAL_WORLD_ALIGNED)``.
        """
        fid = self._frame_id(frame_name)

        def build():
            _, p, j = self._frame_world(fid)
            vel = self._velocities()
            v0, w = vel["vel"][j]
            dv0, dw = vel["acc"][j]
            v_point = v0 + _cross(w, p)
            lin = dv0 + _cross(dw, p) + _cross(w, v_point)
            return ca.Function(f"acceleration_{_safe(frame_name)}",
                               [self._kinematics()["q"], vel["v"], vel["a"]],
                               [ca.vertcat(lin, dw)], ["q", "v", "a"], ["acc"])

        return self._cached(("acceleration", fid), build)

    def com(self) -> ca.Function:
        """Centre of mass of the whole robot: Function ``q (nq,) -> com (3,)``, m, world."""

        def build():
            h = sum((inert[1] for inert in self._world_inertias()[1:]), ca.SX.zeros(3, 1))
            return ca.Function("com", [self._kinematics()["q"]], [h / self.total_mass],
                               ["q"], ["com"])

        return self._cached("com", build)

    def com_jacobian(self) -> ca.Function:
        """Jacobian of the centre of mass: Function ``q (nq,) -> Jcom (3, nv)``.

        Column of joint dof k: (m_sub v_k + w_k x h_sub) / M with the subtree
        mass and first moment, (v_k, w_k) the world motion subspace column.
        """

        def build():
            kin, comp = self._kinematics(), self._composite_inertias()
            jac = ca.SX(3, self.nv)
            for i in range(1, self.njoints):
                mass, h, _ = comp[i]
                iv = self.model.joints[i].idx_v
                for k, (cv, cw) in enumerate(kin["S"][i]):
                    jac[:, iv + k] = (mass * cv + _cross(cw, h)) / self.total_mass
            return ca.Function("com_jacobian", [kin["q"]], [jac], ["q"], ["Jcom"])

        return self._cached("com_jacobian", build)

    def mass_matrix(self) -> ca.Function:
        """Joint-space mass matrix by CRBA (world-frame composite inertias).

        Returns:
            Function ``q (nq,) -> M (nv, nv)``, symmetric, with ``armature`` on
            the diagonal (as ``pin.crba`` with ``model.armature`` set).
            Structural zeros between dofs on different branches.
        """

        def build():
            kin, comp = self._kinematics(), self._composite_inertias()
            mat = ca.SX(self.nv, self.nv)
            for i in range(1, self.njoints):
                iv = self.model.joints[i].idx_v
                for k, col in enumerate(kin["S"][i]):
                    force = _inertia_apply(comp[i], col)
                    for j in self._support(i):
                        jv = self.model.joints[j].idx_v
                        for m, col_j in enumerate(kin["S"][j]):
                            if jv + m > iv + k:
                                continue
                            val = _dot_mf(col_j, force)
                            mat[jv + m, iv + k] = val
                            mat[iv + k, jv + m] = val
            for d in range(self.nv):
                if self.armature[d] != 0.0:
                    mat[d, d] = mat[d, d] + self.armature[d]
            return ca.Function("mass_matrix", [kin["q"]], [mat], ["q"], ["M"])

        return self._cached("mass_matrix", build)

    def _rnea_expr(self):
        """Joint torques and the world root wrenches (SX), Featherstone RNEA
        carried out in the world frame about the world origin."""
        if "rnea" in self._sym:
            return self._sym["rnea"]
        kin, vel, inert = self._kinematics(), self._velocities(), self._world_inertias()
        g = ca.DM(np.array(self.model.gravity.linear, dtype=float))
        forces = [None] * self.njoints
        for i in range(1, self.njoints):
            vi = vel["vel"][i]
            ai = (vel["acc"][i][0] - g, vel["acc"][i][1])  # a_gf = a - gravity
            f_in = _inertia_apply(inert[i], ai)
            f_b = _force_cross(vi, _inertia_apply(inert[i], vi))
            forces[i] = (f_in[0] + f_b[0], f_in[1] + f_b[1])
        tau = [None] * self.nv
        for i in range(self.njoints - 1, 0, -1):
            iv = self.model.joints[i].idx_v
            for k, col in enumerate(kin["S"][i]):
                tau[iv + k] = _dot_mf(col, forces[i])
            par = self.model.parents[i]
            if par > 0:
                forces[par] = (forces[par][0] + forces[i][0], forces[par][1] + forces[i][1])
        tau = ca.vertcat(*tau) + ca.DM(self.armature) * vel["a"]
        self._sym["rnea"] = tau
        return tau

    def rnea(self) -> ca.Function:
        """Inverse dynamics, as ``pin.rnea(model, data, q, v, a)``.

        Gravity is ``model.gravity``; ``armature * a`` is added. For a
        free-flyer root, ``tau[:6]`` is the wrench ``[force; moment]`` (N, N m)
        the base joint must transmit, in the base joint LOCAL frame about its
        origin.

        Returns:
            Function ``(q (nq,), v (nv,), a (nv,)) -> tau (nv,)``.
        """

        def build():
            vel = self._velocities()
            return ca.Function("rnea", [self._kinematics()["q"], vel["v"], vel["a"]],
                               [self._rnea_expr()], ["q", "v", "a"], ["tau"])

        return self._cached("rnea", build)

    def base_wrench_world(self) -> ca.Function:
        """Total external wrench needed to realise (q, v, a), world frame.

        ``tau[:6]`` of RNEA (base joint LOCAL frame) mapped to the world by the
        dual action of the base placement oM1 = (R, p):
        ``f_w = R f``, ``n_w = R n + p x f_w`` (moment about the world origin).
        For a floating-base robot this is the contact wrench the environment
        must apply; feed it to :func:`zmp_from_wrench`.

        Returns:
            Function ``(q, v, a) -> wrench (6,)``: ``[force (N); moment about the
            world origin (N m)]`` in world axes.

        Raises:
            NotImplementedError: The root joint is not a free-flyer.
        """
        if self._joint_info[0][0] != "JointModelFreeFlyer" or any(
                self.model.parents[i] == 0 for i in range(2, self.njoints)):
            raise NotImplementedError("base_wrench_world needs a single free-flyer root joint")

        def build():
            kin, vel = self._kinematics(), self._velocities()
            tau = self._rnea_expr()
            r, p = kin["R"][1], kin["p"][1]
            f_w = ca.mtimes(r, tau[0:3])
            n_w = ca.mtimes(r, tau[3:6]) + _cross(p, f_w)
            return ca.Function("base_wrench_world", [kin["q"], vel["v"], vel["a"]],
                               [ca.vertcat(f_w, n_w)], ["q", "v", "a"], ["wrench"])

        return self._cached("base_wrench_world", build)

    def integrate(self) -> ca.Function:
        """Cached Function ``(q (nq,), dq (nv,)) -> q_next (nq,)`` of :func:`integrate`."""

        def build():
            q, dq = ca.SX.sym("q", self.nq), ca.SX.sym("dq", self.nv)
            return ca.Function("integrate", [q, dq], [integrate(self.model, q, dq)],
                               ["q", "dq"], ["q_next"])

        return self._cached("integrate", build)

    def frame_names(self) -> Sequence[str]:
        """Names of all frames of the model, in model order."""
        return list(self._frame_ids)


def _safe(name: str) -> str:
    """A CasADi-legal Function name fragment from a frame name."""
    return "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in name)
