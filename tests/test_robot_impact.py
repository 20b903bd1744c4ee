"""The robot's impact model (eqs 27-33): both support models agree, and a forward collision
resolution from the computed toe velocity gives back the planned ball launch."""

import numpy as np
import pinocchio as pin
import pytest

from pedi_opt.ball.ballistics import solve_launch
from pedi_opt.robot.impact_pose import solve_impact_configuration
from pedi_opt.ball.impact_point import solve_impact_point
from pedi_opt.problem import load_problem
from pedi_opt.robot.model import load_robot
from pedi_opt.robot.impact import inverse_inertia_fixed_support, inverse_inertia_floating_base
from pedi_opt.pipeline.robot_side import impact_state, solve_robot_side
from pedi_opt.pipeline.solve import solve_ball_side

PAPER = load_problem("problems/gr001_paper.yaml")


@pytest.fixture(scope="module")
def paper_config(gr001):
    sol = solve_ball_side(PAPER)
    rs = PAPER.robot
    ik = solve_impact_configuration(gr001, (np.eye(3), np.array(rs.support_foot)),
                                    (np.eye(3), np.array(rs.waist_at_impact)), sol.impact.point, np.eye(3))
    return sol, ik.q


def _forward_collision(robot, q, v_toe, P_B, mass, radius, rho, e, normal):
    """Resolve toe-ball collision forward: momentum balance, Newton restitution along n, sticking."""
    M, J, Jc = robot.impact_matrices(q)
    nv = robot.nv
    n = normal
    t1 = np.cross(n, [0.0, 0.0, 1.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    r_PB = -radius * n  # impact point relative to the ball centre
    skew = np.array([[0, -r_PB[2], r_PB[1]], [r_PB[2], 0, -r_PB[0]], [-r_PB[1], r_PB[0], 0]])
    # ball point velocity after: f/m + (I^-1 (r x f)) x r = B f
    B = np.eye(3) / mass - skew @ skew / (rho * mass * radius**2)
    # unknowns x = [dv_R (nv), lam (6), f (3)]
    A = np.zeros((nv + 6 + 3, nv + 9))
    rhs = np.zeros(nv + 9)
    A[:nv, :nv], A[:nv, nv:nv + 6], A[:nv, nv + 6:] = M, -Jc.T, J.T
    A[nv:nv + 6, :nv] = Jc
    # relative velocity after = B f - (v_toe + J dv)
    A[nv + 6, :nv], A[nv + 6, nv + 6:] = -n @ J, n @ B
    for k, t in enumerate((t1, t2)):
        A[nv + 7 + k, :nv], A[nv + 7 + k, nv + 6:] = -t @ J, t @ B
        rhs[nv + 7 + k] = t @ v_toe
    # Newton: n.(vB+ - vR+) = -e n.(vB- - vR-) = e n.v_toe, i.e. n.(B f) - n.J dv = (1 + e) n.v_toe
    rhs[nv + 6] = (1 + e) * (n @ v_toe)
    x = np.linalg.solve(A, rhs)
    f = x[nv + 6:]
    return f / mass, np.cross(r_PB, f) / (rho * mass * radius**2)


def test_fixed_and_floating_support_agree(gr001, paper_config):
    _, q = paper_config
    M, J, Jc = gr001.impact_matrices(q)
    np.testing.assert_allclose(inverse_inertia_fixed_support(M, J, Jc), inverse_inertia_floating_base(M, J, Jc),
                               rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_fixed_and_floating_agree_other_robots(robot_name):
    robot = load_robot(robot_name)
    rng = np.random.default_rng(1)
    q = robot.standing_configuration([0, 0.1, 0])
    q[7:] += rng.normal(scale=0.05, size=robot.nv - 6)
    q = robot.clamp_to_limits(q)
    M, J, Jc = robot.impact_matrices(q)
    a, b = inverse_inertia_fixed_support(M, J, Jc), inverse_inertia_floating_base(M, J, Jc)
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-9 * np.abs(b).max())


@pytest.mark.parametrize("spin", [(0.0, 0.0, 0.0), "reachable"])
def test_forward_collision_recovers_launch(gr001, paper_config, spin):
    _, q = paper_config
    b = PAPER.ball
    launch = solve_launch(b.position, PAPER.goal.position, PAPER.goal.approach_angle)
    w0 = np.zeros(3)
    if spin == "reachable":  # a spin perpendicular to v0 needing friction ratio 0.3
        f = b.mass * launch.v0
        u = np.cross(launch.v0, [0, 0, 1.0])
        u /= np.linalg.norm(u)
        n = np.cos(np.arctan(0.3)) * f / np.linalg.norm(f) + np.sin(np.arctan(0.3)) * u
        w0 = np.cross(f, n) / (b.rho * b.mass * b.radius)
    imp = solve_impact_point(launch.v0, w0, b.position, b.mass, b.radius, b.rho, b.friction)
    assert imp.success
    st = impact_state(gr001, q, PAPER, imp)
    v0, om = _forward_collision(gr001, q, st["toe_velocity"], np.array(b.position), b.mass, b.radius, b.rho,
                                b.restitution, imp.normal)
    np.testing.assert_allclose(v0, launch.v0, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(om, w0, atol=1e-9 * max(1, np.linalg.norm(w0)))
    # effective mass along n: 1 / n^T N_R n, and the toe's velocity after the impact
    assert st["effective_mass"] == pytest.approx(1 / (imp.normal @ st["N_R"] @ imp.normal), rel=1e-12)
    assert 0.01 < st["effective_mass"] < 0.3


def test_paper_form_of_eq33_agrees_on_the_normal(gr001, paper_config):
    sol, q = paper_config
    st = impact_state(gr001, q, PAPER, sol.impact)
    n = sol.impact.normal
    assert st["toe_velocity"] @ n == pytest.approx(st["toe_velocity_paper_eq33"] @ n, rel=1e-12)


def test_robot_side_impact_fields(gr001):
    p = PAPER.with_updates({"solver.method": "impact"})
    sol = solve_robot_side(p, solve_ball_side(p))
    d = sol.to_dict()
    assert d["robot"]["name"] == "gr001" and d["robot"]["effective_mass"] > 0
    assert len(d["impact"]["toe_velocity"]) == 3
    names = d["impact"]["configuration"]["joint_names"]
    assert len(names) == 20 and len(d["impact"]["configuration"]["q"]) == 20
    # the configuration puts the toe on the impact point (independent Pinocchio FK)
    q = np.r_[d["impact"]["configuration"]["base"], d["impact"]["configuration"]["q"]]
    pin.framesForwardKinematics(gr001.model, gr001.data, q)
    np.testing.assert_allclose(gr001.data.oMf[gr001.frame_id("r_toe")].translation, d["impact"]["point"], atol=1e-8)
