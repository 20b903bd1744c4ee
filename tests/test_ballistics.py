"""Inverse ballistics (eqs 1-7) checked by integrating the flight forward with scipy."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pedi_opt.ball.ballistics import launch_velocity_function, line_of_sight_angle, solve_launch
from pedi_opt.exceptions import GoalUnreachable


def _fly(p0, v0, g, t_end):
    sol = solve_ivp(lambda t, y: np.r_[y[3:], 0, 0, -g], (0, t_end), np.r_[p0, v0], rtol=1e-12, atol=1e-14)
    return sol.y[:3, -1], sol.y[3:, -1]


def test_paper_eq39():
    b = solve_launch([0.09, -0.02, 0.0243], [0.29, 0.0, 0.0243], -0.2618)
    np.testing.assert_allclose(b.v0, [1.9087, 0.19087, 0.51397], rtol=5e-5)
    assert b.launch_angle == pytest.approx(0.2618, abs=1e-12)  # level goal: launch = -approach


@pytest.mark.parametrize("seed", range(40))
def test_random_goals_land_on_goal_at_approach_angle(seed):
    rng = np.random.default_rng(seed)
    p0 = rng.uniform(-1, 1, 3)
    heading = rng.uniform(-np.pi, np.pi)
    if seed < 4:  # the headings where the paper's eqs 5-6 divide by zero, and their neighbours
        heading = [np.pi / 2, -np.pi / 2, np.pi, 0.0][seed]
    dist = rng.uniform(0.05, 20)
    goal = p0 + np.r_[dist * np.cos(heading), dist * np.sin(heading), rng.uniform(-2, 2)]
    g = rng.uniform(1.0, 25.0)
    sight = line_of_sight_angle(p0, goal)
    approach = rng.uniform(-np.pi / 2 + 0.05, sight - 0.02)
    b = solve_launch(p0, goal, approach, omega_f=rng.normal(size=3), gravity=g)
    p_end, v_end = _fly(p0, b.v0, g, b.flight_time)
    np.testing.assert_allclose(p_end, goal, atol=1e-8 * max(1, dist))
    assert np.arctan2(v_end[2], np.hypot(v_end[0], v_end[1])) == pytest.approx(approach, abs=1e-9)
    assert np.arctan2(b.v0[1], b.v0[0]) == pytest.approx(b.heading, abs=1e-12)
    assert b.speed * np.sin(b.launch_angle) == pytest.approx(b.v0[2], rel=1e-12)


def test_casadi_function_lands_on_the_goal_at_the_approach_angle():
    """The CasADi launch function (the NLP's ballistics): its v0 and flight time, flown forward, end
    on the goal at the approach angle, for goals above, below and level with the ball."""
    f = launch_velocity_function()
    rng = np.random.default_rng(11)
    for k in range(12):
        p0 = rng.uniform(-1, 1, 3)
        heading, dist = rng.uniform(-np.pi, np.pi), rng.uniform(0.1, 5.0)
        dz = 0.0 if k % 3 == 0 else rng.uniform(-1, 1)  # every third goal level with the ball
        goal = p0 + np.r_[dist * np.cos(heading), dist * np.sin(heading), dz]
        g = rng.uniform(3.0, 12.0)
        approach = rng.uniform(-np.pi / 2 + 0.05, line_of_sight_angle(p0, goal) - 0.02)
        v0, T, _th0, _phi = f(p0, goal, approach, g)
        v0, T = np.array(v0, float).ravel(), float(T)
        p_end, v_end = _fly(p0, v0, g, T)
        np.testing.assert_allclose(p_end, goal, atol=1e-9 * max(1, dist))
        assert np.arctan2(v_end[2], np.hypot(v_end[0], v_end[1])) == pytest.approx(approach, abs=1e-9)


@pytest.mark.parametrize(
    "goal, approach",
    [([0.0, 0.0, 1.0], -0.2), ([1.0, 0.0, 0.0], 0.0), ([1.0, 0.0, 1.0], 0.8), ([1.0, 0.0, 0.0], -np.pi / 2)],
)
def test_unreachable_goals_raise(goal, approach):
    with pytest.raises(GoalUnreachable):
        solve_launch([0, 0, 0], goal, approach)
