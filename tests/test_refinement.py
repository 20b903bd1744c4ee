"""Mesh refinement of the whole-kick NLP.

A plan whose sampled constraints hold at the NLP's samples but fail between them (the dense
Pinocchio re-check) is solved again on a finer mesh, and reported as such.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pedi_opt.problem import load_problem, problem_from_dict
from pedi_opt.robot import load_robot
from pedi_opt.robot_side import SAMPLED_CONSTRAINTS
from pedi_opt.solve import solve_kick
from pedi_opt.sweep import apply_inputs
from pedi_opt.validation import evaluate_trajectory

ROOT = Path(__file__).resolve().parents[1]


def test_zmp_between_samples_triggers_a_finer_mesh_that_holds_on_the_dense_grid():
    # The goal straight ahead of the ball: with 12 samples per phase the NLP converges, but the
    # ZMP leaves the sole by about 0.9 mm between two samples just before the impact.
    base = load_problem(ROOT / "problems" / "gr001_paper.yaml")
    prob = problem_from_dict(apply_inputs(base.model_dump(), {"goal.ahead": 0.2, "goal.side": 0.0}))
    assert prob.motion.samples_per_phase == 12
    sol = solve_kick(prob)
    ex = sol.status.extra
    assert ex["refinements"], "expected the 12-sample plan to fail between samples"
    first = ex["refinements"][0]
    assert first["samples_per_phase"] == 12 and set(first["violated"]) <= SAMPLED_CONSTRAINTS
    assert ex["samples_per_phase"] > 12
    assert sol.status.success and "mesh refinement" in sol.status.message
    # independent re-check of the refined plan on a dense grid with Pinocchio
    robot = load_robot("gr001")
    rep = evaluate_trajectory(robot, sol.trajectory, prob, sol.impact)
    assert rep["min_zmp_margin"] >= 0.0
    assert rep["all_ok"]
    assert np.isclose(rep["min_zmp_margin"], ex["min_zmp_margin"])
