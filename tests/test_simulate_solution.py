"""Tests of pedi_opt.simulate_solution (``pedi-opt simulate``): bad inputs and a closed-loop GR-001 kick.

The closed-loop test solves problems/gr001_paper.yaml itself (whole-kick NLP, ~15-70 s) in a
module-scoped fixture, then simulates the plan (~10 s). The rest takes well under 1 s.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

from pedi_opt.exceptions import PediOptError  # noqa: E402
from pedi_opt.simulate_solution import (  # noqa: E402
    format_simulation_report,
    simulate_solution,
    solution_feedforward,
)

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(exc_info):
    msg = str(exc_info.value)
    assert msg and "\n" not in msg, msg
    return msg


def _tiny_solution(robot_name="gr001", joint_names=None):
    """A structurally valid (static) solution for the input checks; never simulated."""
    from pedi_opt.robot import load_robot

    robot = load_robot("gr001")
    names = list(robot.joint_names) if joint_names is None else list(joint_names)
    q0 = robot.standing_configuration((0.0, 0.0196, 0.0))
    nq, nv = 7 + len(names), 6 + len(names)
    q = np.zeros((3, nq))
    q[:, : min(nq, q0.size)] = q0[: min(nq, q0.size)]
    return {
        "status": {"success": True},
        "ball": {"v0": [1.9, 0.19, 0.51], "omega0": [0, 0, 0]},
        "impact": {"toe_velocity": [1.3, 0.1, 0.4], "normal": [1, 0, 0], "point": [0.07, -0.02, 0.02]},
        "robot": {"name": robot_name},
        "trajectory": {
            "t": [0.0, 0.1, 0.2], "q": q.tolist(), "v": np.zeros((3, nv)).tolist(),
            "a": np.zeros((3, nv)).tolist(), "joint_names": names, "impact_index": 1, "impact_time": 0.1,
        },
        "problem": {
            "robot": {"name": robot_name}, "gravity": 9.81,
            "ball": {"radius": 0.0243, "mass": 0.01, "rho": 0.4, "friction": 0.5, "restitution": 0.74,
                     "position": [0.09, -0.02, 0.0243]},
            "goal": {"position": [0.29, 0.0, 0.0243]},
        },
    }


# --------------------------------------------------------------------------- bad inputs
def test_missing_file(tmp_path):
    with pytest.raises(PediOptError) as e:
        simulate_solution(tmp_path / "nope" / "solution.json")
    assert "no such solution file" in _one_line_error(e)


def test_corrupt_json(tmp_path):
    p = tmp_path / "solution.json"
    p.write_text('{"status": {"success": tru')
    with pytest.raises(PediOptError) as e:
        simulate_solution(p)
    assert "JSON" in _one_line_error(e)


def test_no_trajectory(tmp_path):
    sol = _tiny_solution()
    del sol["trajectory"]
    p = tmp_path / "solution.json"
    p.write_text(json.dumps(sol))
    with pytest.raises(PediOptError) as e:
        simulate_solution(p)
    assert "no trajectory" in _one_line_error(e)


def test_talos_joints_with_gr001():
    talos_names = ["leg_left_1_joint", "leg_left_2_joint", "leg_left_3_joint", "leg_left_4_joint",
                   "leg_left_5_joint", "leg_left_6_joint", "leg_right_1_joint", "leg_right_2_joint",
                   "leg_right_3_joint", "leg_right_4_joint", "leg_right_5_joint", "leg_right_6_joint"]
    with pytest.raises(PediOptError) as e:
        simulate_solution(_tiny_solution(joint_names=talos_names))
    msg = _one_line_error(e)
    assert "joint_names do not match robot 'gr001'" in msg and "leg_left_1_joint" in msg


def test_unknown_robot():
    with pytest.raises(PediOptError) as e:
        simulate_solution(_tiny_solution(robot_name="no_such_robot"))
    assert "no_such_robot" in _one_line_error(e)


def test_robot_names_disagree():
    sol = _tiny_solution()
    sol["problem"]["robot"]["name"] = "talos"
    with pytest.raises(PediOptError) as e:
        simulate_solution(sol)
    assert "differs" in _one_line_error(e)


def test_bad_trajectory_shape():
    sol = _tiny_solution()
    sol["trajectory"]["v"] = sol["trajectory"]["v"][:2]
    with pytest.raises(PediOptError) as e:
        simulate_solution(sol)
    assert "trajectory 'v'" in _one_line_error(e)


def test_feedforward_static_balances_gravity():
    """Standing still on the support foot: the feed-forward equals the static joint torques."""
    import pinocchio as pin

    from pedi_opt.robot import load_robot

    robot = load_robot("gr001")
    q = robot.standing_configuration((0.0, 0.0196, 0.0))
    zero = np.zeros(robot.nv)
    tau = solution_feedforward(robot, q[None], zero[None], zero[None])[0]
    # check: g(q) = S^T tau + Jc^T lambda has a solution with these tau
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    jc = pin.computeFrameJacobian(robot.model, robot.model.createData(), q, robot.support_foot_frame_id,
                                  pin.LOCAL_WORLD_ALIGNED)
    lam = np.linalg.solve(jc[:, :6].T, g[:6])
    np.testing.assert_allclose(tau, g[6:] - jc[:, 6:].T @ lam, atol=1e-12)
    assert abs(lam[2] - robot.total_mass * 9.81) < 1e-9  # the support carries the weight


# --------------------------------------------------------------------------- closed loop
@pytest.fixture(scope="module")
def gr001_plan():
    """The paper's GR-001 kick solved by the whole-kick NLP (~45-70 s, once per module)."""
    from pedi_opt.problem import load_problem
    from pedi_opt.solve import solve_kick

    sol = solve_kick(load_problem(ROOT / "problems" / "gr001_paper.yaml"))
    assert sol.status.success, sol.status.message
    return sol.to_dict()


def test_closed_loop_gr001(gr001_plan, tmp_path):
    """Tracking the plan in MuJoCo lands the ball near the goal (paper Section X: 0.52 %).

    Every contact is on. With the defaults (toe-ball friction that sticks as the plan's impact
    law assumes, digital servos, reference switched after the contact, 1 us steps in a 0.1 ms
    contact, toe-ball pairs calibrated on the kick's own contact) this plan measured:
    landing error 0.25 %, apex 100.3 %, toe speed error 0.06 %, |v0| +0.11 %, upright;
    the toe-ball contact phase-locked (first active step at 0.5 step of approach of
    penetration, calibration at the same phase): the run's normal-row CoR 0.73996
    (unlocked: 0.7424, the top of the 1 us phase band; docs/simulation.md). The bounds
    leave margin for the NLP's plan varying a little with the machine.
    """
    rep = simulate_solution(copy.deepcopy(gr001_plan), tmp_path)
    text = format_simulation_report(rep)
    assert "landing error" in text
    assert rep["landed"], text
    assert rep["landing_error_pct"] < 0.5, text
    assert abs(rep["apex_ratio"] - 1.0) < 0.03, text
    assert rep["toe_velocity_error_pct"] < 1.0, text
    assert rep["v0_error_pct"] < 0.5, text
    assert abs(rep["impact_time_offset"]) < 1e-3, text
    assert rep["upright"], text
    assert rep["max_base_rotation_error_deg"] < 2.0, text
    assert rep["wedging_ratio"] < 0.05, text
    assert np.linalg.norm(rep["launch_omega0"]) < 1.0, text  # no friction-made spin
    # toe-ball pairs calibrated on the kick's own contact at the locked phase (0.5); the run's
    # contact starts at that phase, so its normal-row CoR is e (unlocked it roamed the 1 us
    # step-phase band 0.7377-0.7425 of this contact)
    cal = rep["kick_contact_calibration"]
    assert cal["converged"] and abs(cal["cor"] - 0.74) <= 1e-4, cal
    assert cal["lock_phase"] == 0.5 and abs(cal["first_step_penetration"][0] - 0.5) < 1e-3, cal
    assert abs(rep["kick_contact_damping"] / rep["kick_contact_damping_drop"] - 1) < 0.02, cal
    assert abs(rep["measured_restitution"] - 0.74) < 2e-3, text  # ball-floor: drop-test calibration
    assert abs(rep["kick_first_step_penetration"] - 0.5) < 1e-3, text
    assert abs(rep["kick_row_cor"] - 0.74) < 1e-3, text
    for name in ("simulation.json", "sim_ball_trajectory.png", "sim_toe_trajectory.png"):
        assert (tmp_path / name).stat().st_size > 0
    data = json.loads((tmp_path / "simulation.json").read_text())
    for key in ("landing_point", "landing_error_pct", "apex_ratio", "launch_v0", "planned_v0",
                "toe_velocity_error_pct", "impact_time_offset", "peak_joint_speed", "peak_torque",
                "min_zmp_margin", "upright", "measured_restitution", "wedging_ratio", "traces",
                "kick_contact_calibration", "kick_contact_damping", "kick_contact_calibration_cor",
                "kick_row_cor", "kick_first_step_penetration"):
        assert key in data, key


def test_kick_contact_calibration_gr001(gr001_plan):
    """calibrate_kick_contact: the kick's own toe-ball contact (robot at the planned impact state,
    gravity and servos off) reaches the CoR e to 1e-4, leaves the model as it was, and is cached."""
    import mujoco

    from pedi_opt.simulate_solution import _body_and_offset, _check, _sole_spec, _urdf_links_and_collisions
    from pedi_opt.simulation import SimBall, ball_contact_solref, build_kick_model, calibrate_kick_contact

    robot, plan, problem = _check(copy.deepcopy(gr001_plan), "plan")
    links, _ = _urdf_links_and_collisions(robot.urdf_path)
    desc = robot.description
    toe_body, toe_pl = _body_and_offset(robot, desc.toe_frame, links)
    ball = SimBall.from_any(problem["ball"])
    contact = ball_contact_solref(ball.restitution, ball.mass, contact_time=1e-4, timestep=1e-6, radius=ball.radius)
    km = build_kick_model(
        str(robot.urdf_path), plan["joint_names"], ball=ball, contact=contact, timestep=1e-6,
        soles=[_sole_spec(robot, desc.support_foot_frame, desc.sole, links, 0.004)],
        toe_body=toe_body, toe_offset=tuple(toe_pl.translation), sole_ball_contact=False,
        armature=dict(zip(plan["joint_names"], robot.armature)), ball_robot_solreffriction=(-0.0, -1e5),
        digital_servo=True,
    )
    m = km.model
    before = (m.pair_solref.copy(), m.opt.gravity.copy(), m.geom_contype.copy(), m.actuator_gainprm.copy())
    k = plan["impact_index"]
    normal = gr001_plan["impact"]["normal"]
    cal = calibrate_kick_contact(km, plan["q"][k], plan["v"][k], normal, ball.restitution)
    assert cal["converged"] and abs(cal["cor"] - ball.restitution) <= 1e-4, cal
    assert cal["solref"][0] == pytest.approx(contact.solref[0])  # stiffness unchanged
    # the toe approaches at the plan's speed along n; one contact of ~0.1 ms
    v_rp = np.asarray(gr001_plan["impact"]["toe_velocity"]) @ np.asarray(normal)
    assert abs(-cal["v_in"] / v_rp - 1) < 5e-3, cal
    assert abs(cal["contact_duration"] - 1e-4) < 5e-6, cal
    # single-contact CoR depends on the step phase, within a few 1e-3 of the mean
    assert min(cal["cor_phases"]) < ball.restitution < max(cal["cor_phases"]), cal
    assert max(cal["cor_phases"]) - min(cal["cor_phases"]) < 0.01, cal
    for a, b in zip(before, (m.pair_solref, m.opt.gravity, m.geom_contype, m.actuator_gainprm)):
        np.testing.assert_array_equal(a, b)
    assert calibrate_kick_contact(km, plan["q"][k], plan["v"][k], normal, ball.restitution) == cal  # cached
    # phase-locked: one contact whose first active step has exactly the chosen penetration;
    # its damping lies between the phase band's ends, and the model is restored as well
    locked = calibrate_kick_contact(km, plan["q"][k], plan["v"][k], normal, ball.restitution, lock_phase=0.5)
    assert locked["converged"] and abs(locked["cor"] - ball.restitution) <= 1e-4, locked
    assert len(locked["cor_phases"]) == 1 and abs(locked["first_step_penetration"][0] - 0.5) < 1e-3, locked
    assert abs(locked["contact_duration"] - 1e-4) < 5e-6, locked
    assert abs(locked["damping"] / cal["damping"] - 1) < 0.02, (locked, cal)
    assert locked != cal
    for a, b in zip(before, (m.pair_solref, m.opt.gravity, m.geom_contype, m.actuator_gainprm)):
        np.testing.assert_array_equal(a, b)
    assert m.opt.timestep == 1e-6
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball") == km.ball_geom
