"""Tests of pedi_opt.kick_plots on a small synthetic whole-kick solution (GR-001)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pedi_opt.kick_plots import kick_trajectory, plot_kick
from pedi_opt.robot import load_robot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
NAMES = ["toe_trajectory.png", "joint_velocities.png", "zmp.png", "kick_frames.png"]


@pytest.fixture(scope="module")
def robot():
    """The GR-001 model."""
    return load_robot("gr001")


def synthetic_solution(robot, n: int = 41, duration: float = 0.8) -> dict:
    """GR-001 standing on its left foot, swinging the right leg (a cosine bump) through a ball.

    The base is still; r_hip_pitch, r_knee and r_ankle_pitch follow ``q0 + A (1 - cos(2 pi
    t / T)) / 2`` (exact v and a); the impact is the middle sample, the ball touches the toe
    there along the toe's velocity, and the post-impact velocity is 60% of the pre-impact one.
    """
    t = np.linspace(0.0, duration, n)
    w = 2.0 * np.pi / duration
    q0 = robot.standing_configuration([0.0, 0.0196, 0.0])
    q = np.tile(q0, (n, 1))
    v = np.zeros((n, robot.nv))
    a = np.zeros((n, robot.nv))
    for jn, amp in (("r_hip_pitch_joint", -0.6), ("r_knee_joint", 0.8), ("r_ankle_pitch_joint", -0.3)):
        iq, iv = robot.q_index(jn), robot.v_index(jn)
        q[:, iq] += amp * (1.0 - np.cos(w * t)) / 2.0
        v[:, iv] = amp * w * np.sin(w * t) / 2.0
        a[:, iv] = amp * w**2 * np.cos(w * t) / 2.0
    k = n // 3
    data = robot.model.createData()
    fid = robot.toe_frame_id
    pin.forwardKinematics(robot.model, data, q[k], v[k])
    toe = pin.updateFramePlacement(robot.model, data, fid).translation.copy()
    toe_vel = pin.getFrameVelocity(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear.copy()
    normal = toe_vel / np.linalg.norm(toe_vel)
    radius = 0.0243
    ball = toe + radius * normal
    problem = {
        "robot": {"name": robot.name},
        "ball": {"radius": radius, "position": ball.tolist()},
        "motion": {"zmp_margin": 0.002},
    }
    return {
        "ball": {"start": ball.tolist()},
        "impact": {"point": toe.tolist(), "normal": normal.tolist(), "toe_velocity": toe_vel.tolist(),
                   "time": float(t[k])},
        "robot": {"name": robot.name},
        "status": {"success": True},
        "trajectory": {
            "t": t.tolist(), "q": q.tolist(), "v": v.tolist(), "a": a.tolist(),
            "joint_names": list(robot.joint_names), "impact_index": k, "impact_time": float(t[k]),
            "v_post_impact": (0.6 * v[k]).tolist(), "active_joints": list(robot.kicking_leg_joints),
        },
        "problem": problem,
    }


def _check_pngs(paths, outdir):
    assert [p.name for p in paths] == NAMES
    for p in paths:
        assert p.parent == outdir and p.is_file()
        assert p.read_bytes()[:8] == PNG_MAGIC, p
        assert p.stat().st_size > 10_000, (p, p.stat().st_size)


def test_plot_kick_synthetic(robot, tmp_path):
    """The four plots of a synthetic kick are valid PNG files of more than 10 kB."""
    sol = synthetic_solution(robot)
    out = tmp_path / "plots"
    _check_pngs(plot_kick(sol, out, robot=robot), out)


def test_plot_kick_loads_robot_by_name(robot, tmp_path):
    """Without ``robot=`` the robot is loaded from the solution's robot name."""
    sol = synthetic_solution(robot, n=21)
    _check_pngs(plot_kick(sol, tmp_path), tmp_path)


def test_joint_order_follows_joint_names(robot):
    """Joints stored in another order are put back in the model's order; a and v_post default."""
    sol = synthetic_solution(robot, n=11)
    tr = sol["trajectory"]
    perm = np.arange(len(robot.joint_names))[::-1]
    q, v = np.array(tr["q"]), np.array(tr["v"])
    tr["joint_names"] = [robot.joint_names[i] for i in perm]
    tr["q"] = np.c_[q[:, :7], q[:, 7:][:, perm]].tolist()
    tr["v"] = np.c_[v[:, :6], v[:, 6:][:, perm]].tolist()
    tr["a"] = None
    tr["v_post_impact"] = None
    got = kick_trajectory(sol, robot)
    np.testing.assert_allclose(got.q, q)
    np.testing.assert_allclose(got.v, v)
    np.testing.assert_allclose(got.v_post, v[tr["impact_index"]])


@pytest.mark.parametrize("traj", ["missing", None, {}, {"t": [0.0, 1.0]}])
def test_no_trajectory_raises(tmp_path, traj):
    """A solution without trajectory raises a ValueError naming the status, writes nothing."""
    sol = {"robot": {"name": "gr001"}, "status": {"success": False, "message": "infeasible"}}
    if traj != "missing":
        sol["trajectory"] = traj
    with pytest.raises(ValueError, match="no trajectory to plot.*infeasible"):
        plot_kick(sol, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_bad_shape_raises(robot, tmp_path):
    """A q of the wrong width raises a ValueError naming the shape."""
    sol = synthetic_solution(robot, n=11)
    sol["trajectory"]["q"] = np.zeros((11, 5)).tolist()
    with pytest.raises(ValueError, match=r"trajectory\.q has shape \(11, 5\)"):
        plot_kick(sol, tmp_path, robot=robot)


def test_plot_kick_sample_solution(robot, tmp_path, gr001_paper_solution):
    """A real GR-001 NLP solution, as written to solution.json and read back, renders."""
    path = gr001_paper_solution.to_json(tmp_path / "solution.json")
    _check_pngs(plot_kick(json.loads(path.read_text()), tmp_path, robot=robot), tmp_path)
