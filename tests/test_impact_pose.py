"""Inverse kinematics at impact (paper Section VI, eq 26) and the generic solve_ik."""

import numpy as np
import pinocchio as pin
import pytest

from pedi_opt.exceptions import FrameNotFound, UnreachableTarget
from pedi_opt.robot.impact_pose import FrameTarget, solve_ik, solve_impact_configuration
from pedi_opt.robot.model import load_robot

# Paper Section X
P_S = np.array([0.0, 0.0196, 0.0])  # eq (34)
P_C = np.array([-0.0282, 0.0258, 0.145])  # eq (35)
P_B = np.array([0.09, -0.02, 0.0243])  # eq (37)
R_BALL = 0.0243
PHI0, THETA0 = 0.0997, -0.2618
I3 = np.eye(3)


def paper_impact_point(phi=PHI0, theta=THETA0):
    """Eq (26) with n from eq (23), written out independently of the package."""
    n = np.array([np.cos(phi) * np.cos(theta), np.sin(phi) * np.cos(theta), -np.sin(theta)])
    return P_B - R_BALL * n


def _fk(robot, q, frame):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(frame)]


def _rot_err(R, R_target):
    return np.linalg.norm(pin.log3(R_target.T @ R))


def _check_within_limits(robot, q):
    assert np.all(q[7:] >= robot.lower_position_limits - 1e-12)
    assert np.all(q[7:] <= robot.upper_position_limits + 1e-12)
    assert abs(np.linalg.norm(q[3:7]) - 1) < 1e-12


def test_paper_impact_point_value():
    np.testing.assert_allclose(paper_impact_point(), [0.0666, -0.0223, 0.0180], atol=1e-4)


def test_paper_impact_posture_gr001(gr001):
    P_P = paper_impact_point()
    res = solve_impact_configuration(gr001, (I3, P_S), (I3, P_C), P_P, I3)
    assert res.success and res.residual < 1e-8 and res.rotation_residual < 1e-8
    q = res.q
    assert q.shape == (gr001.nq,)
    _check_within_limits(gr001, q)
    S = _fk(gr001, q, "l_sole")
    W = _fk(gr001, q, "waist")
    K = _fk(gr001, q, "r_sole")
    np.testing.assert_allclose(S.translation, P_S, atol=1e-8)
    assert _rot_err(S.rotation, I3) < 1e-8
    np.testing.assert_allclose(W.translation, P_C, atol=1e-8)
    assert _rot_err(W.rotation, I3) < 1e-8
    np.testing.assert_allclose(_fk(gr001, q, "r_toe").translation, P_P, atol=1e-8)
    assert _rot_err(K.rotation, I3) < 1e-8
    # knees bent, not on a limit
    for knee in ("l_knee_joint", "r_knee_joint"):
        i = gr001.joint_names.index(knee)
        assert gr001.lower_position_limits[i] + 0.1 < q[7 + i] < gr001.upper_position_limits[i] - 0.1
    assert not res.joints_at_limit
    # arms, waist, neck stay at the standing posture
    still = [i for i, n in enumerate(gr001.joint_names) if n not in res.active_joints]
    assert len(still) == 8
    np.testing.assert_array_equal(q[7:][still], gr001.standing_joint_positions[still])
    # the kicking foot is off the ground (the impact point is 0.018 m high)
    assert K.translation[2] == pytest.approx(P_P[2], abs=1e-8)


@pytest.mark.parametrize("phi", [-0.3, 0.0, 0.0997, 0.3])
@pytest.mark.parametrize("theta", [-0.6, -0.2618, 0.0, 0.3])
def test_gr001_reaches_around_the_ball(gr001, phi, theta):
    res = solve_impact_configuration(gr001, (I3, P_S), (I3, P_C), paper_impact_point(phi, theta), I3)
    assert res.residual < 1e-8
    _check_within_limits(gr001, res.q)
    knee = gr001.joint_names.index("r_knee_joint")
    assert res.q[7 + knee] > 0.1


def test_gr001_standing_posture_is_an_ik_solution(gr001):
    """Both soles flat at y = +-0.0196, toe at P_RP0 (eq 36), waist at the standing height."""
    q_stand = gr001.standing_configuration(P_S)
    W = _fk(gr001, q_stand, "waist")
    res = solve_impact_configuration(gr001, (I3, P_S), (W.rotation, W.translation), [0.03048, -0.0196, 0.0], I3)
    assert res.residual < 1e-9
    np.testing.assert_allclose(res.q[7:], q_stand[7:], atol=1e-6)
    # and with a lower waist (the paper's 0.145 m), knees bend more
    res = solve_impact_configuration(gr001, (I3, P_S), (I3, [0.0, 0.0, 0.145]), [0.03048, -0.0196, 0.0], I3)
    assert res.residual < 1e-9
    assert res.q[7 + gr001.joint_names.index("r_knee_joint")] > q_stand[7 + gr001.joint_names.index("r_knee_joint")]


def test_free_waist_and_free_foot_rotation(gr001):
    P_P = paper_impact_point()
    q_stand = gr001.standing_configuration(P_S)
    for waist, rot in [(None, I3), (None, None), ((I3, P_C), None)]:
        res = solve_impact_configuration(gr001, (I3, P_S), waist, P_P, rot)
        assert res.residual < 1e-9 and res.rotation_residual < 1e-9
        _check_within_limits(gr001, res.q)
        np.testing.assert_allclose(_fk(gr001, res.q, "r_toe").translation, P_P, atol=1e-9)
        S = _fk(gr001, res.q, "l_sole")
        np.testing.assert_allclose(S.translation, P_S, atol=1e-9)
        assert _rot_err(S.rotation, I3) < 1e-9
        if waist is None:  # regularised towards standing: the waist stays roughly level
            assert _fk(gr001, res.q, "waist").rotation[2, 2] > 0.95
        # the redundant solution stays close to the standing posture
        assert np.max(np.abs(res.q[7:] - q_stand[7:])) < 1.5


@pytest.mark.parametrize("name, lower", [("talos", 0.05), ("talos_legs", 0.05), ("g1", 0.04)])
def test_big_robots_reach_in_front(name, lower):
    robot = load_robot(name)
    d = robot.description
    q0 = robot.standing_configuration()
    half_width = -0.5 * _fk(robot, q0, d.kicking_foot_frame).translation[1]
    support = np.array([0.0, half_width, 0.0])
    q = robot.standing_configuration(support)
    W = _fk(robot, q, d.waist_frame)
    h = W.translation[2]
    waist_p = W.translation + np.array([-0.02 * h, 0.03 * h, -lower * h])  # lowered, over the support foot
    toe = _fk(robot, q, d.toe_frame).translation
    P_P = toe + np.array([0.15 * h, 0.0, 0.05 * h])  # in front of the kicking foot, off the ground
    res = solve_impact_configuration(robot, (I3, support), (W.rotation, waist_p), P_P, I3)
    assert res.residual < 1e-8 and res.rotation_residual < 1e-8
    _check_within_limits(robot, res.q)
    np.testing.assert_allclose(_fk(robot, res.q, d.toe_frame).translation, P_P, atol=1e-8)
    np.testing.assert_allclose(_fk(robot, res.q, d.waist_frame).translation, waist_p, atol=1e-8)
    S = _fk(robot, res.q, d.support_foot_frame)
    np.testing.assert_allclose(S.translation, support, atol=1e-8)
    assert _rot_err(S.rotation, I3) < 1e-8


def test_unreachable_impact_point(gr001):
    far = paper_impact_point() + np.array([1.0, 0.0, 0.0])
    with pytest.raises(UnreachableTarget) as exc:
        solve_impact_configuration(gr001, (I3, P_S), (I3, P_C), far, I3)
    msg = str(exc.value)
    assert "toe 'r_toe' cannot reach impact point [1.0666, -0.0223, 0.0180]" in msg
    assert "remaining distance" in msg and " m" in msg and "\n" not in msg
    assert 0.85 < exc.value.residual < 1.0
    assert "support foot" not in msg  # the support leg is fine


def test_waist_too_high(gr001):
    with pytest.raises(UnreachableTarget) as exc:
        solve_impact_configuration(gr001, (I3, P_S), (I3, [-0.0282, 0.0258, 0.30]), paper_impact_point(), I3)
    msg = str(exc.value)
    assert "support foot 'l_sole' cannot reach support pose" in msg
    assert "remaining distance" in msg
    assert "l_knee_joint (lower limit 0 rad)" in msg
    # straight legs: waist-to-sole 0.167 m, so the foot misses by about 0.30 - 0.167
    assert exc.value.residual == pytest.approx(0.30 - 0.167, abs=0.01)


def test_solve_ik_generic(gr001):
    """Trajectory-style use: toe along a path, support foot fixed, warm started."""
    q = gr001.standing_configuration(P_S)
    start = _fk(gr001, q, "r_toe").translation
    end = paper_impact_point()
    for s in np.linspace(0, 1, 6):
        p = (1 - s) * start + s * end + np.array([0, 0, 0.01 * np.sin(np.pi * s)])
        res = solve_ik(
            gr001,
            [
                FrameTarget("l_sole", P_S, I3),
                FrameTarget("r_toe", p),
                FrameTarget("r_sole", rotation=I3),
                FrameTarget("waist", rotation=I3),
            ],
            q,
        )
        assert res.success and res.residual < 1e-9
        assert np.max(np.abs(res.q[7:] - q[7:])) < 0.6  # continuity with the warm start
        q = res.q
    with pytest.raises(FrameNotFound):
        solve_ik(gr001, [FrameTarget("no_such_frame", [0, 0, 0])])
    res = solve_ik(gr001, [FrameTarget("r_toe", [2.0, 0, 0])], free_base=False, raise_on_failure=False)
    assert not res.success and res.residual > 1.0
