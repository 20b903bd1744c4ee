"""Tests of pedi_opt.plots.kick on a small synthetic whole-kick solution (GR-001)."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from pedi_opt.plots.kick import kick_trajectory, plot_kick
from pedi_opt.robot.model import load_robot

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
    # a solver's solution also has the landing ellipse (its impact.landing_sensitivity); a synthetic one not
    names = [p.name for p in paths]
    assert names in (NAMES, NAMES + ["landing_ellipse.png"])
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


# ----------------------------------------------------------------------------- what the figures show
#
# The figures are inspected before they are closed: ``plt.close`` is held back for these tests
# (matplotlib only; nothing of the solver or the plotted data is replaced).


@pytest.fixture
def figures(monkeypatch):
    """Keep every figure a plot function makes open; yield a function returning them."""
    import matplotlib.pyplot as plt

    close = plt.close
    plt.close("all")
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)
    yield lambda: [plt.figure(n) for n in plt.get_fignums()]
    close("all")


def _labels(fig):
    legends = [lg for ax in fig.axes for lg in [ax.get_legend()] if lg] + list(fig.legends)
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def test_joint_velocity_limit_written_and_legend_once(robot, tmp_path, figures):
    """The limit's value is written on the plot; the marker legend appears once for all panels."""
    from pedi_opt.plots.kick import plot_joint_velocities

    sol = synthetic_solution(robot)
    plot_joint_velocities(sol, tmp_path / "jv.png", robot=robot)
    (fig,) = figures()
    limits = {float(robot.velocity_limits[robot.v_index(j) - 6]) for j in robot.kicking_leg_joints}
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    for lim in limits:
        assert f"+{lim:.2f} rad/s limit" in texts and f"-{lim:.2f} rad/s limit" in texts
    labels = _labels(fig)
    for generic in ("+- velocity limit", "pre-impact velocity", "post-impact velocity"):
        assert labels.count(generic) == 1, (generic, labels)
    assert len(labels) == len(set(labels))


def _inside_with_margin(ax, points, frac=0.04):
    for lim, x in ((ax.get_xlim(), points[:, 0]), (ax.get_ylim(), points[:, 1]), (ax.get_zlim(), points[:, 2])):
        span = lim[1] - lim[0]
        if not (np.all(x >= lim[0] + frac * span) and np.all(x <= lim[1] - frac * span)):
            return False
    return True


def test_ball_trajectory_launch_in_legend_and_3d_readable(tmp_path, figures):
    """The launch arrow has a legend entry; the 3D axes have few ticks and no marker on the box edge."""
    from pedi_opt.ball.ballistics import solve_launch
    from pedi_opt.plots.kick import plot_ball_trajectory

    start, goal = np.array([0.09, -0.02, 0.0243]), np.array([0.29, 0.0, 0.0243])
    launch = solve_launch(start, goal, approach_angle=-0.2618)
    plot_ball_trajectory(launch, tmp_path / "ball.png")
    (fig,) = figures()
    ax3 = next(ax for ax in fig.axes if ax.name == "3d")
    speed = np.linalg.norm(launch.v0)
    assert any(lab.startswith(f"launch velocity v0: {speed:.3f} m/s") for lab in _labels(fig))
    fig.canvas.draw()
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        lo, hi = axis.get_view_interval()
        assert sum(lo <= t <= hi for t in axis.get_ticklocs()) <= 5
    assert _inside_with_margin(ax3, np.vstack([start, goal]))


def test_kick_frames_one_instant_per_panel(robot, tmp_path, figures):
    """Each panel holds one stick figure: as many chain lines as the model has leaf joints."""
    from pedi_opt.plots.kick import plot_kick_frames

    sol = synthetic_solution(robot)
    plot_kick_frames(sol, tmp_path / "frames.png", robot=robot)
    (fig,) = figures()
    parents = list(robot.model.parents)
    leaves = [j for j in range(1, robot.model.njoints) if j not in parents[2:]]
    panels = [ax for ax in fig.axes if ax.get_lines()]
    assert len(panels) % 2 == 0 and len(panels) >= 4
    for ax in panels:
        chains = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
        assert len(chains) == len(leaves)


def test_toe_trajectory_ball_over_the_recovery(robot, tmp_path, figures):
    """The ball is drawn translucent above the recovery path, and its departure is drawn."""
    from matplotlib.patches import Circle

    from pedi_opt.plots.kick import plot_toe_trajectory

    sol = synthetic_solution(robot)
    sol["ball"]["v0"] = [1.9, 0.19, 0.51]
    sol["ball"]["flight_time"] = 0.1
    plot_toe_trajectory(sol, tmp_path / "toe.png", robot=robot)
    (fig,) = figures()
    main = fig.axes[0]
    ball = next(p for p in main.patches if isinstance(p, Circle))
    recovery = next(ln for ln in main.get_lines() if ln.get_label() == "toe, recovery phase")
    assert ball.get_zorder() > recovery.get_zorder() and ball.get_alpha() < 1
    assert any(lab.startswith("ball centre after the impact") for lab in _labels(fig))


def test_toe_comparison_title_ball_and_zoom_beside(tmp_path, figures):
    """Plan vs simulation toe plot: titled, with the ball, and its zoom beside the path, not over it."""
    from matplotlib.patches import Circle

    from pedi_opt.plots.kick import plot_toe_comparison

    s = np.linspace(0, 1, 50)
    planned = np.c_[0.1 * s, np.zeros_like(s), 0.02 * np.sin(np.pi * s)]
    simulated = planned + [0.0, 0.0, 1e-4]
    centre = np.array([0.06, 0.0, 0.0243])
    impact = centre - 0.0243 * np.array([1.0, 0.0, 0.0])
    plot_toe_comparison(planned, simulated, impact, tmp_path / "toe.png", ball_center=centre)
    (fig,) = figures()
    main, zoom = fig.axes
    assert main.get_title() and zoom.get_title()
    ball = next(p for p in main.patches if isinstance(p, Circle))
    assert ball.get_radius() == pytest.approx(0.0243)
    fig.canvas.draw()
    a, b = main.get_position(), zoom.get_position()
    assert a.x1 <= b.x0  # side by side
    closest = np.min(np.linalg.norm(simulated - impact, axis=1))
    assert f"{1e3 * closest:.3f} mm" in zoom.get_title()


def test_ball_comparison_landing_in_title(tmp_path, figures):
    """The simulated landing's distance to the goal, computed here, is the one in the title."""
    from pedi_opt.plots.kick import plot_ball_comparison

    t = np.linspace(0, 0.1, 40)[:, None]
    planned = np.array([0.09, -0.02, 0.0243]) + t * [2.0, 0.2, 0.5] - 0.5 * 9.81 * t**2 * [0, 0, 1]
    goal = planned[-1]
    landing = goal + [0.003, -0.004, 0.0]
    plot_ball_comparison(planned, planned[:-2] + [0, 0.001, 0], tmp_path / "b.png", goal=goal, landing_point=landing)
    (fig,) = figures()
    title = " ".join(ax.get_title() for ax in fig.axes)
    assert "5.00 mm from the goal" in title


def test_landing_ellipse_plot(tmp_path):
    """The landing ellipse figure: drawn from impact.landing_sensitivity, refused without it."""
    import matplotlib.image as mpimg
    import pytest

    from pedi_opt.plots.kick import plot_landing_ellipse

    sens = {"parameters": ["restitution", "toe_speed"], "sigma": {"restitution": 0.03, "toe_speed": 0.02},
            "landing_sigma": [[0.006, 0.0006], [0.008, 0.0008]],
            "ellipse_95": {"semi_axes": [0.03, 0.001], "angle": 0.1}}
    sol = {"impact": {"landing_sensitivity": sens},
           "problem": {"goal": {"position": [0.29, 0.0, 0.02]}, "ball": {"position": [0.09, -0.02, 0.02]}}}
    out = plot_landing_ellipse(sol, tmp_path / "landing_ellipse.png")
    img = mpimg.imread(out)
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert img[..., :3].std() > 0.05  # not a blank canvas
    with pytest.raises(ValueError, match="landing_sensitivity"):
        plot_landing_ellipse({"impact": {}}, tmp_path / "none.png")
