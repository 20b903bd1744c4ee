"""Tests of the MuJoCo validation (pedi_opt.simulation)."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("mujoco")

from pedi_opt.ballistics import solve_launch  # noqa: E402
from pedi_opt.exceptions import PediOptError  # noqa: E402
from pedi_opt.simulation import (  # noqa: E402
    PlanShapeError,
    SimBall,
    SoleSpec,
    UnknownJointError,
    UrdfLoadError,
    ball_contact_solref,
    demo_swing_plan,
    drop_test,
    format_report,
    linear_damping_ratio,
    measure_toe_ball_contact,
    plot_ball_comparison,
    plot_toe_comparison,
    simulate_ball_flight,
    simulate_kick,
)

PAPER_BALL = [0.09, -0.02, 0.0243]
PAPER_GOAL = [0.29, 0.0, 0.0243]
GR001_URDF = os.path.join(os.path.dirname(__file__), "..", "models", "gr001", "gr001.urdf")
TALOS_SOLES = [
    SoleSpec("left_sole_link", 0.21, 0.138, (-0.005, 0.0)),
    SoleSpec("right_sole_link", 0.21, 0.138, (-0.005, 0.0)),
]
TALOS_TOE = (0.1, 0.0, 0.006)  # front edge of the right sole box


@pytest.fixture(scope="module")
def talos():
    erd = pytest.importorskip("example_robot_data")
    return erd.load("talos")


@pytest.fixture(scope="module")
def talos_kick(talos):
    """The scripted Talos swing hitting a ball in front of the right foot."""
    m = talos.model
    plan = demo_swing_plan(m, m.referenceConfigurations["half_sitting"], "left_sole_link", "right_sole_link",
                           toe_offset=TALOS_TOE)
    x_ball = plan["toe"][0, 0] + 0.0243 + 0.02
    k = int(np.argmax(plan["toe"][:, 0] >= x_ball - 0.0243))
    rep = simulate_kick(
        talos.urdf, plan["t"], plan["q"], plan["v"], plan["joint_names"], ball_start=(x_ball, -0.085),
        soles=TALOS_SOLES, toe_body="right_sole_link", toe_offset=TALOS_TOE, timestep=2e-5,
        coarse_timestep=5e-4, t_after=0.3, impact_time=plan["t"][k], planned_toe=plan["toe"],
        planned_toe_velocity=plan["toe_velocity"][k],
    )
    return plan, rep


def test_linear_damping_ratio_inverts_the_cor_formula():
    for e in (0.3, 0.74, 0.95):
        z = linear_damping_ratio(e)
        assert np.exp(-z * np.pi / np.sqrt(1 - z**2)) == pytest.approx(e, abs=1e-12)
    with pytest.raises(PediOptError):
        linear_damping_ratio(1.2)


@pytest.mark.parametrize("e", [0.5, 0.74, 0.9])
def test_drop_test_restitution(e):
    res = drop_test(e, SimBall(restitution=e), height=0.2, timestep=1e-5)
    assert abs(res.e - e) < 0.03
    assert abs(res.e_height - e) < 0.03
    assert res.contact_duration < 1e-3


def test_calibration_holds_at_another_timestep():
    c = ball_contact_solref(0.74, timestep=2e-5)
    assert abs(drop_test(0.74, timestep=2e-5, contact=c).e - 0.74) < 0.01


def test_free_flight_lands_on_the_analytic_goal():
    launch = solve_launch(PAPER_BALL, PAPER_GOAL, -0.2618)
    np.testing.assert_allclose(launch.v0, [1.9087, 0.19087, 0.51397], atol=1e-4)
    flight = simulate_ball_flight(launch.start, launch.v0, launch.omega0, SimBall(), z_end=PAPER_GOAL[2])
    assert np.linalg.norm(flight["landing_point"] - np.array(PAPER_GOAL)) < 1e-3
    assert flight["landing_time"] == pytest.approx(launch.flight_time, abs=1e-6)


def test_toe_ball_contact_matches_the_impact_law():
    res = measure_toe_ball_contact(toe_speed=1.3898, elevation=0.2618, toe_mass=0.3)
    assert res["contact_duration"] < 1e-3
    assert abs(res["speed_error_pct"]) < 2.0
    assert np.linalg.norm(res["floor_impulse"]) < 1e-6  # an upward hit is not wedged


def test_talos_standing_still_stays_upright(talos):
    m = talos.model
    q0 = m.referenceConfigurations["half_sitting"]
    n = 11
    t = np.linspace(0.0, 0.5, n)
    names = [m.names[j] for j in range(2, m.njoints)]
    rep = simulate_kick(
        talos.urdf, t, np.tile(q0, (n, 1)), np.zeros((n, m.nv)), names, ball_start=(0.4, -0.3),
        soles=TALOS_SOLES, timestep=2e-5, coarse_timestep=5e-4, t_after=0.0,
    )
    assert rep["upright"] and rep["max_tilt_deg"] < 5.0
    assert rep["base_drift_max"] < 0.02
    assert rep["min_zmp_margin"] > 0.0
    assert not rep["landed"]
    assert rep["ball_drift_before_impact"] < 1e-5


@pytest.mark.skipif(not os.path.isfile(GR001_URDF), reason="GR-001 URDF not written yet")
def test_gr001_standing_still():
    pin = pytest.importorskip("pinocchio")
    m = pin.buildModelFromUrdf(GR001_URDF, pin.JointModelFreeFlyer())
    d = m.createData()
    q0 = pin.neutral(m)
    pin.framesForwardKinematics(m, d, q0)
    q0[2] -= min(d.oMf[m.getFrameId(f)].translation[2] for f in ("l_sole", "r_sole"))
    n = 6
    names = [m.names[j] for j in range(2, m.njoints)]
    soles = [SoleSpec("l_sole", 0.06096, 0.034), SoleSpec("r_sole", 0.06096, 0.034)]
    rep = simulate_kick(
        GR001_URDF, np.linspace(0, 0.5, n), np.tile(q0, (n, 1)), np.zeros((n, m.nv)), names,
        ball_start=(0.3, 0.0), soles=soles, kp=20.0, kd=0.5, timestep=1e-4, coarse_timestep=5e-4, t_after=0.0,
    )
    assert rep["upright"]
    assert rep["base_drift_max"] < 0.01


def test_synthetic_kick_launches_the_ball_forward(talos_kick):
    _, rep = talos_kick
    assert rep["launch_v0"][0] > 0.5
    assert rep["landed"]
    assert 0 < rep["contact_duration"] < 2e-3
    for key in (
        "landing_point", "landing_error", "landing_error_pct", "apex_ratio", "launch_v0", "launch_omega0",
        "planned_v0", "toe_velocity_at_impact", "toe_velocity_error_pct", "impact_time_offset",
        "first_contact_time", "contact_duration", "peak_joint_speed", "peak_torque", "min_zmp_margin",
        "upright", "max_tilt_deg", "measured_restitution", "ball_initial_penetration",
        "ball_floor_impulse_during_kick", "wedging_ratio",
    ):
        assert key in rep, key
    assert abs(rep["impact_time_offset"]) < 0.02
    assert rep["toe_velocity_error_pct"] < 10
    text = format_report(rep)
    assert "landing point" in text and "min ZMP margin" in text


def test_plots(talos_kick, tmp_path):
    plan, rep = talos_kick
    launch = solve_launch(PAPER_BALL, PAPER_GOAL, -0.2618)
    planned = launch.position(np.linspace(0, launch.flight_time, 50))
    flight = simulate_ball_flight(launch.start, launch.v0 * 0.98)
    p1 = plot_ball_comparison(planned, flight["p"], tmp_path / "ball.png")
    p2 = plot_toe_comparison(plan["toe"], rep["toe"]["p"], rep["toe_position_at_impact"], tmp_path / "toe.png")
    assert os.path.getsize(p1) > 1000 and os.path.getsize(p2) > 1000


def test_clear_errors(talos, tmp_path):
    m = talos.model
    names = [m.names[j] for j in range(2, m.njoints)]
    q = np.tile(m.referenceConfigurations["half_sitting"], (3, 1))
    v = np.zeros((3, m.nv))
    t = np.array([0.0, 0.1, 0.2])
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint")
    with pytest.raises(UrdfLoadError) as err:
        simulate_kick(str(bad), t, q[:, :7], v[:, :6], [], ball_start=(0.3, 0))
    assert "\n" not in str(err.value)
    with pytest.raises(UrdfLoadError):
        simulate_kick(str(tmp_path / "missing.urdf"), t, q[:, :7], v[:, :6], [], ball_start=(0.3, 0))
    with pytest.raises(UnknownJointError, match="not_a_joint"):
        simulate_kick(talos.urdf, t, q, v, names[:-1] + ["not_a_joint"], ball_start=(0.3, 0))
    with pytest.raises(PlanShapeError, match="q must have shape"):
        simulate_kick(talos.urdf, t, q[:, :-1], v, names, ball_start=(0.3, 0))
    with pytest.raises(PlanShapeError, match="t must"):
        simulate_kick(talos.urdf, t[::-1], q, v, names, ball_start=(0.3, 0))
    assert issubclass(UrdfLoadError, PediOptError)


@pytest.mark.skipif(not os.path.isfile(GR001_URDF), reason="GR-001 URDF not written yet")
def test_sticking_toe_ball_pairs_and_digital_servos():
    """The toe-ball friction option makes explicit pairs (own solreffriction) and excludes the
    dynamic contacts of those bodies with the ball; digital servos are plain torque motors."""
    import mujoco

    from pedi_opt.simulation import build_kick_model

    km = build_kick_model(GR001_URDF, ["r_knee_joint"], ball=SimBall(), ball_position=(0.2, 0.0, None),
                          ball_robot_solreffriction=(-0.0, -1e5), digital_servo=True)
    m = km.model
    assert m.npair > 0 and m.nexclude > 0
    ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
    assert np.all(m.pair_geom2 == ball)
    np.testing.assert_allclose(m.pair_solreffriction, np.tile([-0.0, -1e5], (m.npair, 1)))
    np.testing.assert_allclose(m.pair_solref, np.tile(m.geom_solref[ball], (m.npair, 1)))
    assert np.all(m.pair_dim == 3)
    assert np.all(m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE)
    assert np.all(m.actuator_gainprm[:, 0] == 1.0)
    km0 = build_kick_model(GR001_URDF, ["r_knee_joint"], ball=SimBall(), ball_position=(0.2, 0.0, None))
    assert km0.model.npair == 0 and km0.model.nexclude == 0
