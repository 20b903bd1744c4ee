"""pedi_opt.robot.rbd against Pinocchio numerics on Talos, G1, GR-001 and a synthetic
robot that carries the rarer joint types (unaligned, unbounded, prismatic)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from pedi_opt.exceptions import FrameNotFound
from pedi_opt.robot.rbd import CasadiRobot, integrate, quat_to_rot, zmp_from_wrench

GR001_URDF = os.path.join(os.path.dirname(__file__), "..", "models", "gr001", "gr001.urdf")
N_SAMPLES = 10
OP_FRAME = "test_op_frame"


def assert_close(x, ref, rtol=1e-9):
    """Relative check with an absolute floor scaled by the reference's size."""
    x = np.asarray(x, dtype=float).reshape(np.shape(ref))
    ref = np.asarray(ref, dtype=float)
    np.testing.assert_allclose(x, ref, rtol=rtol, atol=rtol * max(1.0, np.linalg.norm(ref)))


def _synthetic_model() -> pin.Model:
    """Free-flyer root and a small tree with every supported non-free-flyer joint
    type, random joint placements and inertias (Pinocchio's RNG, seeded by the fixture).
    JointModelRevoluteUnboundedUnaligned has only a default (x-axis) constructor in Python."""
    rng = np.random.default_rng(3)

    def unit():
        u = rng.normal(size=3)
        return u / np.linalg.norm(u)

    model = pin.Model()
    joints = [
        (0, pin.JointModelFreeFlyer()),
        (1, pin.JointModelRevoluteUnaligned(*unit())),
        (2, pin.JointModelRUBY()),
        (3, pin.JointModelPX()),
        (4, pin.JointModelPrismaticUnaligned(*unit())),
        (5, pin.JointModelRZ()),
        (1, pin.JointModelRevoluteUnboundedUnaligned()),
        (7, pin.JointModelPZ()),
        (8, pin.JointModelRUBX()),
        (9, pin.JointModelRY()),
        (9, pin.JointModelRUBZ()),
        (9, pin.JointModelPY()),
    ]
    for k, (parent, jm) in enumerate(joints):
        placement = pin.SE3.Identity() if k == 0 else pin.SE3.Random()
        jid = model.addJoint(parent, jm, placement, f"j{k}")
        inertia = pin.Inertia.Random()
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        joint_frame = model.addJointFrame(jid)
        model.addBodyFrame(f"body{k}", jid, pin.SE3.Random(), joint_frame)
    model.lowerPositionLimit = -np.ones(model.nq)
    model.upperPositionLimit = np.ones(model.nq)
    return model


def _load_model(name: str) -> pin.Model:
    if name == "gr001":
        return pin.buildModelFromUrdf(GR001_URDF, pin.JointModelFreeFlyer())
    if name == "synthetic":
        return _synthetic_model()
    import example_robot_data

    return example_robot_data.load(name).model


@dataclass
class Case:
    name: str
    model: pin.Model
    data: pin.Data
    robot: CasadiRobot
    frames: list[str]
    samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)


def _test_frames(model: pin.Model) -> list[str]:
    """Feet/ankle frames, the operational test frame, the universe frame (fixed:
    zero Jacobian) and a spread of others."""
    names = [f.name for f in model.frames]
    feet = [n for n in names if any(k in n for k in ("sole", "foot", "ankle_roll", "toe"))]
    spread = names[1::max(1, len(names) // 6)]
    return list(dict.fromkeys(feet[:4] + [OP_FRAME, "universe"] + spread))


@pytest.fixture(scope="module", params=["talos", "g1", "gr001", "synthetic"])
def case(request) -> Case:
    pin.seed(0)
    np.random.seed(0)
    model = _load_model(request.param)
    model.lowerPositionLimit[:3] = -1.0
    model.upperPositionLimit[:3] = 1.0
    parent = model.frames[model.nframes - 1].parentJoint
    model.addFrame(pin.Frame(OP_FRAME, parent, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    cs = Case(request.param, model, model.createData(), CasadiRobot(model), _test_frames(model))
    for _ in range(N_SAMPLES):
        q = pin.randomConfiguration(model)
        cs.samples.append((q, np.random.randn(model.nv), np.random.randn(model.nv)))
    return cs


def test_frame_placement(case):
    m, d = case.model, case.data
    for name in case.frames:
        fid = m.getFrameId(name)
        f_rp, f_p = case.robot.frame_placement(name), case.robot.frame_position(name)
        for q, _, _ in case.samples:
            pin.forwardKinematics(m, d, q)
            pin.updateFramePlacements(m, d)
            rot, pos = f_rp(q)
            assert_close(rot, d.oMf[fid].rotation)
            assert_close(pos, d.oMf[fid].translation)
            assert_close(f_p(q), d.oMf[fid].translation)


def test_frame_jacobian_velocity_acceleration(case):
    m, d = case.model, case.data
    for name in case.frames:
        fid = m.getFrameId(name)
        f_j = case.robot.frame_jacobian(name)
        f_v = case.robot.frame_velocity(name)
        f_a = case.robot.frame_acceleration(name)
        for q, v, a in case.samples:
            jac = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)
            assert_close(f_j(q), jac)
            pin.forwardKinematics(m, d, q, v, a)
            pin.updateFramePlacements(m, d)
            assert_close(f_v(q, v), pin.getFrameVelocity(m, d, fid, pin.LOCAL_WORLD_ALIGNED).vector)
            ref = pin.getFrameClassicalAcceleration(m, d, fid, pin.LOCAL_WORLD_ALIGNED).vector
            assert_close(f_a(q, v, a), ref)


def test_com_and_com_jacobian(case):
    m, d = case.model, case.data
    f_c, f_jc = case.robot.com(), case.robot.com_jacobian()
    for q, _, _ in case.samples:
        assert_close(f_c(q), pin.centerOfMass(m, d, q))
        assert_close(f_jc(q), pin.jacobianCenterOfMass(m, d, q))
    assert case.robot.total_mass == pytest.approx(pin.computeTotalMass(m), rel=1e-12)


@pytest.fixture(scope="module")
def armed(case):
    """The same robot with a random armature, in both Pinocchio and pedi_opt."""
    model = case.model.copy()
    arm = np.random.default_rng(1).uniform(0.0, 0.5, model.nv)
    model.armature = arm
    return model, model.createData(), CasadiRobot(model, armature=arm)


def test_mass_matrix_with_armature(case, armed):
    model, data, robot = armed
    f_m = robot.mass_matrix()
    for q, _, _ in case.samples:
        upper = pin.crba(model, data, q)
        ref = np.triu(upper) + np.triu(upper, 1).T
        got = np.array(f_m(q))
        assert_close(got, ref)
        np.testing.assert_array_equal(got, got.T)


def test_rnea(case, armed):
    m, d = case.model, case.data
    model_a, data_a, robot_a = armed
    f_tau, f_tau_a = case.robot.rnea(), robot_a.rnea()
    for q, v, a in case.samples:
        assert_close(f_tau(q, v, a), pin.rnea(m, d, q, v, a))
        assert_close(f_tau_a(q, v, a), pin.rnea(model_a, data_a, q, v, a))


def test_base_wrench_world(case):
    """Against oM1.act(tau[:6]) and, independently, against the centroidal
    momentum rate: f = dh_lin - m g, n_O = dh_ang + c x f."""
    m, d = case.model, case.data
    f_w = case.robot.base_wrench_world()
    mass = pin.computeTotalMass(m)
    for q, v, a in case.samples:
        tau = pin.rnea(m, d, q, v, a)
        pin.forwardKinematics(m, d, q)  # rnea leaves data.oMi stale
        via_rnea = d.oMi[1].act(pin.Force(tau[:6])).vector
        got = np.array(f_w(q, v, a)).ravel()
        assert_close(got, via_rnea)
        dhg = pin.computeCentroidalMomentumTimeVariation(m, d, q, v, a)
        c = d.com[0]
        force = dhg.linear - mass * m.gravity.linear
        moment = dhg.angular + np.cross(c, force)
        assert_close(got, np.concatenate([force, moment]), rtol=1e-8)


def test_zmp_standing_still_is_com_projection(case):
    f_w, f_c = case.robot.base_wrench_world(), case.robot.com()
    zero = np.zeros(case.model.nv)
    for q, _, _ in case.samples:
        wrench = np.array(f_w(q, zero, zero)).ravel()
        com = np.array(f_c(q)).ravel()
        for height in (0.0, 0.3):
            px, py = zmp_from_wrench(wrench, height)
            assert_close([px, py], com[:2])


def test_zmp_moment_vanishes_at_height():
    rng = np.random.default_rng(5)
    for _ in range(10):
        wrench, height = rng.normal(size=6), rng.normal()
        px, py = zmp_from_wrench(wrench, height)
        point = np.array([px, py, height])
        moment = wrench[3:] - np.cross(point, wrench[:3])
        np.testing.assert_allclose(moment[:2], 0.0, atol=1e-12)
    sym = ca.SX.sym("w", 6)
    px, py = zmp_from_wrench(sym, 0.1)
    f = ca.Function("zmp", [sym], [px, py])
    assert_close([float(x) for x in f(wrench)], zmp_from_wrench(wrench, 0.1))


def test_integrate(case):
    m = case.model
    f_int = case.robot.integrate()
    for q, v, _ in case.samples:
        ref = pin.integrate(m, q, v)
        assert_close(integrate(m, q, v), ref)
        assert_close(f_int(q, v), ref)
        small = 1e-5 * v
        assert_close(integrate(m, q, small), pin.integrate(m, q, small))
    # derivatives are finite at dq = 0 (where the NLP linearises) and match
    # central differences of pin.integrate
    q = case.samples[0][0]
    dq = ca.SX.sym("dq", m.nv)
    jac = ca.Function("j", [dq], [ca.jacobian(integrate(m, ca.DM(q), dq), dq)])
    got = np.array(jac(np.zeros(m.nv)))
    assert np.all(np.isfinite(got))
    step, eye = 1e-6, np.eye(m.nv)
    fd = np.column_stack([(pin.integrate(m, q, step * e) - pin.integrate(m, q, -step * e)) / (2 * step)
                          for e in eye])
    np.testing.assert_allclose(got, fd, atol=1e-8)


def test_functions_accept_mx(case):
    r, (q, v, a) = case.robot, case.samples[0]
    qs, vs, as_ = ca.MX.sym("q", case.model.nq), ca.MX.sym("v", case.model.nv), ca.MX.sym("a", case.model.nv)
    foot = case.frames[0]  # a foot, or the operational frame on the last joint
    outs = [
        r.frame_placement(foot)(qs)[1],
        r.frame_jacobian(foot)(qs),
        r.frame_velocity(foot)(qs, vs),
        r.com()(qs),
        r.mass_matrix()(qs),
        r.rnea()(qs, vs, as_),
        r.base_wrench_world()(qs, vs, as_),
        r.integrate()(qs, vs),
        integrate(case.model, qs, vs),
    ]
    mx_fun = ca.Function("mx", [qs, vs, as_], outs)
    refs = [
        r.frame_position(foot)(q),
        r.frame_jacobian(foot)(q),
        r.frame_velocity(foot)(q, v),
        r.com()(q),
        r.mass_matrix()(q),
        r.rnea()(q, v, a),
        r.base_wrench_world()(q, v, a),
        pin.integrate(case.model, q, v),
        pin.integrate(case.model, q, v),
    ]
    for got, ref in zip(mx_fun(q, v, a), refs):
        assert_close(got, np.array(ref))
    # named keyword calls
    res = r.rnea()(q=q, v=v, a=a)
    assert set(res) == {"tau"}


def test_functions_are_cached(case):
    r = case.robot
    assert r.mass_matrix() is r.mass_matrix()
    assert r.frame_jacobian(case.frames[0]) is r.frame_jacobian(case.frames[0])
    assert r.rnea().name_in() == ["q", "v", "a"]


def test_unknown_frame_raises(case):
    with pytest.raises(FrameNotFound):
        case.robot.frame_placement("no_such_frame")


def test_unsupported_joint_raises():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(NotImplementedError, match="JointModelSpherical.*ball"):
        CasadiRobot(model)


def test_quat_to_rot_matches_pinocchio():
    rng = np.random.default_rng(7)
    for _ in range(10):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        ref = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
        assert_close(quat_to_rot(ca.DM(quat)), ref)
