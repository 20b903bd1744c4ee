"""Plots people would rather look at than read. Matplotlib, Agg backend, PNG files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .ballistics import BallLaunch  # noqa: E402

__all__ = ["plot_ball_trajectory"]


def plot_ball_trajectory(launch: BallLaunch, path: str | Path, samples: int = 200) -> Path:
    """The ball's planned flight in 3D and in its plane of motion, goal marked.

    Args:
        launch: The planned launch state.
        path: Output PNG path.
        samples: Points along the flight.
    """
    t = np.linspace(0.0, launch.flight_time, samples)
    p = launch.position(t)
    fig = plt.figure(figsize=(11, 4.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot(p[:, 0], p[:, 1], p[:, 2], "b-", label="planned flight")
    ax3.scatter(*launch.start, color="k", s=30, label="ball at impact")
    ax3.scatter(*launch.goal, color="r", marker="*", s=120, label="goal")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title("Ball flight (world frame)")
    span = np.ptp(np.vstack([p, launch.goal[None]]), axis=0).max()
    c = 0.5 * (p.max(axis=0) + p.min(axis=0))
    ax3.set_xlim(c[0] - span / 2, c[0] + span / 2)
    ax3.set_ylim(c[1] - span / 2, c[1] + span / 2)
    ax3.set_zlim(max(0.0, c[2] - span / 2), c[2] + span / 2)
    ax3.legend(loc="upper left", fontsize=8)

    ax = fig.add_subplot(1, 2, 2)
    u = np.array([np.cos(launch.heading), np.sin(launch.heading)])
    s = (p[:, :2] - launch.start[:2]) @ u
    s_goal = (launch.goal[:2] - launch.start[:2]) @ u
    ax.plot(s, p[:, 2], "b-", label="planned flight")
    ax.plot([0], [launch.start[2]], "ko", label="ball at impact")
    ax.plot([s_goal], [launch.goal[2]], "r*", ms=14, label="goal")
    v = launch.v0
    scale = 0.15 * max(s_goal, 1e-3) / max(np.linalg.norm(v), 1e-9)
    ax.annotate("", xy=(np.hypot(v[0], v[1]) * scale, launch.start[2] + v[2] * scale),
                xytext=(0, launch.start[2]), arrowprops=dict(arrowstyle="->", color="g"))
    ax.set_xlabel("distance along the plane of motion [m]")
    ax.set_ylabel("height z [m]")
    ax.set_title(
        f"Plane of motion: heading {np.degrees(launch.heading):.2f} deg, "
        f"launch {np.degrees(launch.launch_angle):.2f} deg, T = {launch.flight_time:.4f} s",
        fontsize=9,
    )
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
