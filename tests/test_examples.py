"""The runnable examples in docs/examples/, run and checked against numbers worked out here.

embed_ball_side.py: the gentlest kick with a backspin has a closed form (below); the spin is
re-derived from the rigid-sphere impulse law and the flight integrated numerically.
custom_kick_constraint.py: the added constraints hold and the plan is re-checked with
Pinocchio (toe at the impact point, joint speeds by finite differences) and ballistics.
swap_support_polygon.py: the support constraint put in the wrench cone's place holds, by the
centre of pressure of Pinocchio's inverse dynamics of the plan, and binds.
"""

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from pedi_opt import solve_ball_side
from pedi_opt.robot.model import load_robot
from pedi_opt.kick.sampling import KickSampler

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def _landing(p0, v0, z_goal, g):
    """Where the ball centre comes down to z_goal, by numerical integration of the flight."""
    hit = lambda t, y: y[2] - z_goal if t > 1e-4 else 1.0
    hit.terminal, hit.direction = True, -1
    out = solve_ivp(lambda t, y: np.r_[y[3:], 0, 0, -g], (0, 5), np.r_[p0, v0], events=hit, rtol=1e-12, atol=1e-14)
    return out.y_events[0][0][:3]


# -- embed_ball_side.py -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def ball_side():
    return _load("embed_ball_side")


@pytest.mark.parametrize("backspin", [30.0, 80.0])
def test_gentlest_kick_closed_form(ball_side, backspin):
    out = ball_side.gentlest_kick(backspin)
    p = out["problem"]
    b, g = p.ball, p.gravity
    p0, pg = np.array(b.position), np.array(p.goal.position)
    D, h = np.hypot(*(pg - p0)[:2]), (pg - p0)[2]
    # A horizontal spin perpendicular to the flight is perpendicular to every impulse in the flight's
    # plane, so it needs a tangential impulse rho m r |omega| and, by friction, |f| >= that sqrt(1 + 1/mu^2);
    # the slowest projectile to the goal has v^2 = g (h + sqrt(h^2 + D^2)). The gentlest kick is the larger.
    v_projectile = np.sqrt(g * (h + np.hypot(h, D)))
    v_friction = b.rho * b.radius * backspin * np.sqrt(1 + 1 / b.friction**2)
    speed = np.linalg.norm(out["v0"])
    assert speed == pytest.approx(max(v_projectile, v_friction), rel=1e-6)
    assert (v_friction > v_projectile) == (backspin == 80.0)  # one case of each kind
    if backspin == 30.0:
        assert out["approach_angle"] == pytest.approx(-np.pi / 4, abs=1e-5)  # h = 0: 45 degrees
        assert out["friction_ratio"] < b.friction
    else:
        assert out["friction_ratio"] == pytest.approx(b.friction, abs=1e-6)
        launch = np.arctan2(out["v0"][2], np.hypot(*out["v0"][:2]))
        assert np.sin(2 * launch) == pytest.approx(g * D / speed**2, rel=1e-6)  # range equation, h = 0
    # the impulse at the impact point gives the spin asked for: I omega = (P_P - P_B) x f
    f = out["impulse"]
    np.testing.assert_allclose(f, b.mass * out["v0"], rtol=1e-9)
    lever = out["impact_point"] - p0
    assert np.linalg.norm(lever) == pytest.approx(b.radius, rel=1e-12)
    omega = np.cross(lever, f) / (b.rho * b.mass * b.radius**2)
    np.testing.assert_allclose(omega, out["omega_wanted"], atol=1e-6 * backspin)
    np.testing.assert_allclose(out["omega_launch"], omega, atol=1e-6 * backspin)
    # the contact point's velocity jump is that of a point of the spinning ball: f/m + omega x lever
    np.testing.assert_allclose(out["contact_velocity_jump"], f / b.mass + np.cross(omega, lever), atol=1e-9)
    np.testing.assert_allclose(_landing(p0, out["v0"], pg[2], g), pg, atol=1e-7)


def test_embed_ball_side_runs_as_a_script():
    res = subprocess.run([sys.executable, str(EXAMPLES / "embed_ball_side.py")], capture_output=True, text=True,
                         cwd=EXAMPLES.parents[1], timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("backspin") == 2


# -- custom_kick_constraint.py ------------------------------------------------------------------

@pytest.fixture(scope="module")
def custom():
    mod = _load("custom_kick_constraint")
    return mod, mod.main()


def test_custom_constraints_hold_and_bind(custom):
    mod, out = custom
    assert out["success"], out["ipopt_status"]
    assert max(out["violations"].values()) < 1e-6
    assert out["gamma"] < 1e-6
    assert out["T_kick"] <= mod.T_KICK_MAX + 1e-8
    assert out["T_kick"] == pytest.approx(mod.T_KICK_MAX, abs=1e-6)  # binding: the default plan takes 0.6 s
    assert out["trajectory"]["impact_time"] == pytest.approx(out["T_kick"])
    # the via point, by Pinocchio forward kinematics of the plan at the middle of the kick phase
    robot = load_robot("gr001")
    p = out["problem"]
    sampler = KickSampler(robot, out["splines"], p.robot.support_foot, p.robot.support_foot_yaw,
                          solve_ball_side(p).ball)
    q_mid = sampler(0.5 * out["T_kick"]).q
    pin.framesForwardKinematics(robot.model, robot.data, q_mid)
    toe_mid = robot.data.oMf[robot.frame_id(robot.description.toe_frame)].translation
    assert toe_mid[2] >= mod.VIA_HEIGHT - 1e-7
    np.testing.assert_allclose(toe_mid, out["toe_mid_kick"], atol=1e-9)


def test_custom_plan_rechecked_with_pinocchio(custom):
    _, out = custom
    p, tr = out["problem"], out["trajectory"]
    robot = load_robot("gr001")
    model, data = robot.model, robot.data
    k = tr["impact_index"]
    pin.framesForwardKinematics(model, data, tr["q"][k])
    toe = data.oMf[robot.frame_id(robot.description.toe_frame)].translation
    phi, th = out["phi0"], out["theta0"]
    normal = np.array([np.cos(phi) * np.cos(th), np.sin(phi) * np.cos(th), -np.sin(th)])  # eq (23)
    np.testing.assert_allclose(toe, np.array(p.ball.position) - p.ball.radius * normal, atol=1e-6)
    # joint speeds within the servo limits, from finite differences of the configurations, phase by phase
    t, q = tr["t"], tr["q"]
    for sl in (slice(0, k + 1), slice(k + 1, len(t))):
        dq = np.array([pin.difference(model, a, b) for a, b in zip(q[sl][:-1], q[sl][1:], strict=True)])
        assert np.all(np.abs(dq[:, 6:]) / np.diff(t[sl])[:, None] <= robot.velocity_limits * 1.01)
    # the ball reaches the goal
    np.testing.assert_allclose(_landing(np.array(p.ball.position), out["v0"], p.goal.position[2], p.gravity),
                               p.goal.position, atol=1e-4)


# -- swap_support_polygon.py --------------------------------------------------------------------

@pytest.fixture(scope="module")
def swapped():
    mod = _load("swap_support_polygon")
    return mod, mod.main()


def _cop_by_rnea(robot, trajectory, support_xy):
    """Centre of pressure [m] of the support wrench, sole frame (yaw 0), from Pinocchio's inverse
    dynamics of the dense trajectory: the base joint's wrench is the support's, the only contact."""
    model, data = robot.model, robot.data
    cop = []
    for q, v, a in zip(np.array(trajectory["q"]), np.array(trajectory["v"]), np.array(trajectory["a"])):
        tau = pin.rnea(model, data, q, v, a)
        pin.forwardKinematics(model, data, q)
        w = data.oMi[1].act(pin.Force(tau[:6]))  # in the world, about the origin (the floor is z = 0)
        assert w.linear[2] > 0
        cop.append(np.array([-w.angular[1], w.angular[0]]) / w.linear[2] - support_xy)
    return np.array(cop)


def test_swapped_support_region_holds_and_binds(swapped):
    mod, out = swapped
    assert out["success"], out["ipopt_status"]
    assert out["gamma"] < 1e-6 and max(out["violations"].values()) < 1e-6
    p, r, s = out["problem"], out["region"], out["sole"]
    assert p.robot.support_foot_yaw == 0.0
    # the region is the sole's middle 60 %
    assert (r.x_max - r.x_min) == pytest.approx(mod.SCALE * (s.x_max - s.x_min))
    assert (r.y_max - r.y_min) == pytest.approx(mod.SCALE * (s.y_max - s.y_min))
    robot = load_robot("gr001")
    cop = _cop_by_rnea(robot, out["trajectory"], np.array(p.robot.support_foot[:2]))
    # between the NLP's samples the CoP may pass the region's edge by a little (the pipeline's
    # tightening handles that for the default cone); never by a millimetre, and never near the sole's edge
    tol = 1e-3
    assert np.all(cop[:, 0] >= r.x_min - tol) and np.all(cop[:, 0] <= r.x_max + tol)
    assert np.all(cop[:, 1] >= r.y_min - tol) and np.all(cop[:, 1] <= r.y_max + tol)
    # binding: the plan uses the region to its edge (the default plan goes to within 2.5 mm of the sole's)
    assert max(cop[:, 0].max() - r.x_max, r.x_min - cop[:, 0].min()) > -tol


def test_swap_support_polygon_runs_as_a_script():
    res = subprocess.run([sys.executable, str(EXAMPLES / "swap_support_polygon.py")], capture_output=True, text=True,
                         cwd=EXAMPLES.parents[1], timeout=600)
    assert res.returncode == 0, res.stderr
    assert "Solve_Succeeded" in res.stdout
