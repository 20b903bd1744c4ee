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


def _toe_inverse_inertia(robot, q):
    """J M_c^-1 J^T at the toe, by one KKT solve of Pinocchio's CRBA and frame Jacobians with the
    support sole held (J_c dv = 0): the toe's velocity jump per unit impulse [1/kg]."""
    model, data, d = robot.model, robot.model.createData(), robot.description
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId(d.toe_frame), pin.LOCAL_WORLD_ALIGNED)[:3]
    Jc = pin.computeFrameJacobian(model, data, q, model.getFrameId(d.support_foot_frame), pin.LOCAL_WORLD_ALIGNED)
    K = np.block([[M, Jc.T], [Jc, np.zeros((6, 6))]])
    dv = np.linalg.solve(K, np.r_[J.T, np.zeros((6, 3))])[:model.nv]
    return J @ dv


def _ball_inverse_inertia(mass, radius, rho, normal):
    """The ball's contact-point velocity per unit impulse at -r n from its centre [1/kg]:
    translation 1/m plus the rotation of a solid of inertia rho m r^2."""
    r = -radius * np.asarray(normal, float)
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return np.eye(3) / mass - skew @ skew / (rho * mass * radius**2)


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
    # effective mass along n: the inverse of the toe's normal velocity jump per unit normal impulse
    n = imp.normal
    assert st["effective_mass"] == pytest.approx(1 / (n @ _toe_inverse_inertia(gr001, q) @ n), rel=1e-9)
    assert 0.01 < st["effective_mass"] < 0.3


def test_normal_toe_speed_is_eq32(gr001, paper_config):
    """The toe's normal speed is eq (32), n.(N_R + N_B) f / (1 + e), with N_R and N_B built here
    (a KKT solve of Pinocchio's CRBA, the ball's rigid-body inertia); the paper's eq (33), whose
    tangential part omits N_R, launches the ball off the planned velocity when the collision is
    resolved forward, while the sticking form lands it."""
    sol, q = paper_config
    b = PAPER.ball
    st = impact_state(gr001, q, PAPER, sol.impact)
    n, f = sol.impact.normal, sol.impact.impulse
    N = _toe_inverse_inertia(gr001, q) + _ball_inverse_inertia(b.mass, b.radius, b.rho, n)
    for form in ("toe_velocity", "toe_velocity_paper_eq33"):
        assert st[form] @ n == pytest.approx(n @ N @ f / (1 + b.restitution), rel=1e-9)
    v0 = b.mass ** -1 * np.asarray(f, float)
    launched = {form: _forward_collision(gr001, q, st[form], np.array(b.position), b.mass, b.radius, b.rho,
                                         b.restitution, n)[0] for form in ("toe_velocity", "toe_velocity_paper_eq33")}
    np.testing.assert_allclose(launched["toe_velocity"], v0, rtol=1e-9, atol=1e-9)
    assert np.linalg.norm(launched["toe_velocity_paper_eq33"] - v0) > 1e-2 * np.linalg.norm(v0)  # 4 % on the paper kick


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
