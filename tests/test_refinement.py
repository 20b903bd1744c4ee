"""Mesh refinement of the whole-kick NLP.

A plan whose sampled constraints hold at the NLP's samples but fail between them (the dense
Pinocchio re-check) is solved again on a finer mesh, and reported as such.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pedi_opt.problem import load_problem, problem_from_dict
from pedi_opt.robot.model import load_robot
from pedi_opt.pipeline.robot_side import SAMPLED_CONSTRAINTS
from pedi_opt.pipeline.solve import solve_kick
from pedi_opt.sweep.spec import apply_inputs

ROOT = Path(__file__).resolve().parents[1]


def test_balance_between_samples_is_tightened_until_it_holds_on_the_dense_grid():
    # The goal straight ahead of the ball: with 12 samples per phase the NLP converges, but the
    # ZMP margin (2 mm asked) and the support sole's yaw moment fall short between samples; the
    # NLP is solved again with those constraints backed off at the samples (or on a finer mesh).
    base = load_problem(ROOT / "problems" / "gr001_paper.yaml")
    prob = problem_from_dict(apply_inputs(base.model_dump(), {"goal.ahead": 0.2, "goal.side": 0.0}))
    assert prob.motion.samples_per_phase == 12
    sol = solve_kick(prob)
    ex = sol.status.extra
    steps = ex["tightenings"] + ex["refinements"]
    assert steps, "expected the 12-sample plan to fail between samples"
    assert set(steps[0]["violated"]) <= SAMPLED_CONSTRAINTS
    assert sol.status.success and ("tightening" in sol.status.message or "refinement" in sol.status.message)
    # independent re-check of the final plan: the ZMP from Pinocchio's RNEA on the dense trajectory
    robot = load_robot("gr001")
    d = robot.description
    margin = _zmp_margin_pinocchio(robot, sol.trajectory, d.support_foot_frame, d.sole)
    assert margin >= prob.motion.zmp_margin
    assert margin == pytest.approx(ex["min_zmp_margin"], rel=0, abs=1e-12)  # the same trajectory, two routes


def _zmp_margin_pinocchio(robot, traj, support_frame, sole) -> float:
    """Smallest ZMP margin inside the support sole, from Pinocchio's RNEA alone.

    The base rows of RNEA(q, v, a) are the wrench the support must supply (base frame, at the
    base origin); moved to the sole point and to world axes, the ZMP is where its horizontal
    moment vanishes on the floor plane.
    """
    import pinocchio as pin

    model, data = robot.model, robot.data
    fid = model.getFrameId(support_frame)
    worst = np.inf
    for q, v, a in zip(traj["q"], traj["v"], traj["a"], strict=True):
        tau = pin.rnea(model, data, q, v, a)
        pin.framesForwardKinematics(model, data, q)
        R_b, p_b = data.oMi[1].rotation, data.oMi[1].translation
        f = R_b @ tau[0:3]
        n = R_b @ tau[3:6]
        sole_pose = data.oMf[fid]
        p_s = sole_pose.translation
        n_s = n + np.cross(p_b - p_s, f)
        zmp = np.array([p_s[0] - n_s[1] / f[2], p_s[1] + n_s[0] / f[2]])
        local = sole_pose.rotation[:2, :2].T @ (zmp - p_s[:2])
        margin = min(local[0] - sole.x_min, sole.x_max - local[0], local[1] - sole.y_min, sole.y_max - local[1])
        worst = min(worst, margin)
    return float(worst)



def test_sample_backoff_makes_the_rows_around_a_bulge_bind():
    """A ratio that peaks 0.25 % over its limit between two samples at 0.97 and 0.95 of it: a
    back-off by the shortfall leaves those samples' rows inactive, the one from the samples makes
    them bind, and if the motion keeps its shape as they are pushed in (the curve scaled until its
    largest sample value is the backed-off limit) the peak ends half its shortfall inside the
    limit. The ZMP margin is the same with shifts instead of scalings; samples that already bind
    give no floor."""
    from pedi_opt.pipeline.robot_side import TIGHTEN_FACTOR, _sample_backoffs

    t = np.linspace(0.0, 1.0, 201)
    samples = np.linspace(0.0, 1.0, 11)  # every 0.1 s; the peak at 0.53 s sits between two
    bump = np.exp(-((t - 0.53) / 0.03) ** 2)
    ratio = 0.9 + 0.1025 * bump
    at = np.interp(samples, t, ratio)
    assert 0.9 < at.max() < 0.98 and ratio.max() == pytest.approx(1.0025)
    series = {"t": t, "yaw": ratio, "torque": ratio, "zmp_margin": 0.004 - 0.0025 * bump}
    short = {"friction": 1 - 1 / ratio.max(), "torque": 1 - 1 / ratio.max(), "zmp": 0.002 - series["zmp_margin"].min()}
    b = _sample_backoffs(series, samples, short, 0.002, {"zmp": 0.0, "friction": 0.0, "torque": 0.0})
    assert b["friction"] > TIGHTEN_FACTOR * short["friction"]  # more than the shortfall rule
    r_s = np.interp(samples[[5, 6]], t, ratio).max()  # the samples on either side of 0.53 s
    pushed = ratio * (1 - b["friction"]) / r_s
    assert pushed.max() == pytest.approx(1 - (TIGHTEN_FACTOR - 1) * (ratio.max() - 1), rel=1e-12)
    assert b["torque"] == b["friction"]
    m = series["zmp_margin"]
    m_s = np.interp(samples[[5, 6]], t, m).min()
    shifted = m + (0.002 + b["zmp"] - m_s)  # the samples around the dip pushed to the backed-off margin
    assert shifted.min() == pytest.approx(0.002 + (TIGHTEN_FACTOR - 1) * short["zmp"], rel=1e-9)
    # samples already at the backed-off bound: nothing more from them
    bound = _sample_backoffs(series, samples, short, 0.002, {"zmp": m_s, "friction": 1 - r_s, "torque": 0.5})
    assert bound == {"zmp": 0.0, "friction": 0.0, "torque": 0.0}
