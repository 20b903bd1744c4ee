"""The one JSON writer (pedi_opt.solution.write_json_atomic): strict JSON, NaN as null and back."""

import dataclasses
import json
import math

import numpy as np

import pedi_opt
from pedi_opt.solution import KickSolution, write_json_atomic


def _strict(text):
    def no_constant(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=no_constant)


def test_numpy_and_non_finite_values_become_strict_json(tmp_path):
    path = tmp_path / "x.json"
    write_json_atomic(path, {"a": float("nan"), "b": [float("inf"), 1.5], "c": np.float64(2.0),
                             "d": np.array([1.0, np.nan]), "e": np.int64(3), "f": np.bool_(True), 4: -np.inf,
                             "g": np.arange(3)})
    assert _strict(path.read_text()) == {"a": None, "b": [None, 1.5], "c": 2.0, "d": [1.0, None], "e": 3, "f": True,
                                          "4": None, "g": [0, 1, 2]}


def test_a_non_finite_solution_field_reads_back_as_nan(tmp_path):
    sol = pedi_opt.solve_ball_side(pedi_opt.load_problem("problems/gr001_paper.yaml"))
    sol = dataclasses.replace(sol, impact=dataclasses.replace(sol.impact, gamma=float("nan")),
                              ball=dataclasses.replace(sol.ball, flight_time=float("inf")))
    path = sol.to_json(tmp_path / "solution.json")
    data = _strict(path.read_text())
    assert data["impact"]["gamma"] is None and data["ball"]["flight_time"] is None
    back = KickSolution.from_json(path)
    assert math.isnan(back.impact.gamma) and math.isnan(back.ball.flight_time)
    np.testing.assert_array_equal(back.ball.v0, sol.ball.v0)
    assert back.impact.friction_ratio == sol.impact.friction_ratio
