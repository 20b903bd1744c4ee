"""The servo-sag measurement of docs/simulation.md ("PD only", ``bench/pd_sag.py``) against
independent statics: at rest the support sole carries the robot's weight at its centre of mass."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import pinocchio as pin  # noqa: E402

from pedi_opt.robot.model import load_robot  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("pd_sag", ROOT / "bench" / "pd_sag.py")
pd_sag = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(pd_sag)


def _weight_wrench(model, data, fid, q):
    """The support sole wrench of a robot at rest [N, N m]: its weight at the centre of mass,
    as a force and a moment about the sole origin (world axes)."""
    com = pin.centerOfMass(model, data, q)
    weight = sum(inertia.mass for inertia in model.inertias) * np.linalg.norm(model.gravity.linear)
    pin.framesForwardKinematics(model, data, q)
    f = np.array([0.0, 0.0, weight])
    return np.concatenate([f, np.cross(com - data.oMf[fid].translation, f)])


@pytest.fixture(scope="module")
def gr001_leaning():
    """GR-001 on its left sole with the standing posture bent a little (hip roll, ankle pitch)."""
    robot = load_robot("gr001")
    q = robot.standing_configuration((0.0, 0.0196, 0.0))
    for name, dq in (("l_hip_roll_joint", 0.05), ("l_ankle_pitch_joint", -0.04), ("r_hip_pitch_joint", -0.3)):
        q[robot.q_index(name)] += dq
    return robot, q


def test_support_cop_at_rest_is_the_weight_under_the_centre_of_mass(gr001_leaning):
    robot, q = gr001_leaning
    model, data = robot.model, robot.model.createData()
    fid, zero = robot.support_foot_frame_id, np.zeros(robot.model.nv)
    cop, tau = pd_sag.support_cop(model, data, fid, q, zero, zero)
    lam = _weight_wrench(model, data, fid, q)
    rot = data.oMf[fid].rotation  # the sole is tilted here: the CoP is on its own plane
    f, m = rot.T @ lam[:3], rot.T @ lam[3:]
    np.testing.assert_allclose(cop, [-m[1] / f[2], m[0] / f[2]], atol=1e-10)
    # joint torques: gravity minus the weight wrench through the sole Jacobian
    g = pin.rnea(model, data, q, zero, zero)
    jc = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(tau, g[6:] - jc[:, 6:].T @ lam, atol=1e-9)
    assert np.abs(tau).max() > 0.05  # a loaded posture: the check is not 0 = 0


@pytest.mark.parametrize("kp", [30.0, 300.0])
def test_quasi_static_sag_is_the_servo_equilibrium(gr001_leaning, kp):
    """The servo law kp (q_ref - q) = tau(q) at the sagged posture, with tau from the weight alone; the support
    sole stays where it is; the sag shrinks as 1 / kp."""
    robot, q = gr001_leaning
    model, data = robot.model, robot.model.createData()
    fid, zero = robot.support_foot_frame_id, np.zeros(robot.model.nv)
    qs = pd_sag.sagged(model, data, fid, q, zero, zero, kp)
    pin.framesForwardKinematics(model, data, q)
    sole_ref = data.oMf[fid].copy()
    pin.framesForwardKinematics(model, data, qs)
    assert np.abs(pin.log6(sole_ref.inverse() * data.oMf[fid]).vector).max() < 1e-10
    g = pin.rnea(model, data, qs, zero, zero)
    jc = pin.computeFrameJacobian(model, data, qs, fid, pin.LOCAL_WORLD_ALIGNED)
    tau_weight = g[6:] - jc[:, 6:].T @ _weight_wrench(model, data, fid, qs)
    np.testing.assert_allclose(kp * (q[7:] - qs[7:]), tau_weight, atol=1e-9)
    # to first order the sag is the unsagged posture's torque over kp
    _, tau_ref = pd_sag.support_cop(model, data, fid, q, zero, zero)
    assert np.abs(tau_ref).max() > 0.05
    np.testing.assert_allclose(q[7:] - qs[7:], tau_ref / kp, atol=0.05 * np.abs(tau_ref).max() / kp)
