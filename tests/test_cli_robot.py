"""The robot side from the command line: exit code 2 for bad input, 1 for an unreachable impact point.

Bad input is a one-line error, nothing written; an impact point the toe cannot reach is a
problem without a solution, the result written.
"""

import copy
import json
from pathlib import Path

import pytest
import yaml

from pedi_opt.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "problems" / "gr001_paper.yaml").read_text())


def _robot_yaml_missing_toe(tmp_path):
    d = yaml.safe_load((ROOT / "models" / "robots" / "gr001.yaml").read_text())
    d["urdf"] = str(ROOT / "models" / "gr001" / "gr001.urdf")
    d["toe_frame"] = "r_big_toe"
    p = tmp_path / "gr001_no_toe.yaml"
    p.write_text(yaml.safe_dump(d))
    return str(p)


CASES = [
    ("unknown_robot", lambda d, tmp: d["robot"].update(name="nao"), "unknown robot 'nao'"),
    ("missing_toe_frame",
     lambda d, tmp: d["robot"].update(name=None, description_file=_robot_yaml_missing_toe(tmp)), "r_big_toe"),
]


@pytest.mark.parametrize("case, change, expected", CASES, ids=[c[0] for c in CASES])
def test_robot_bad_input(tmp_path, capsys, case, change, expected):
    """Unknown robot, a description without the toe frame: exit 2, one line, no solution.json."""
    d = copy.deepcopy(BASE)
    change(d, tmp_path)
    d["solver"]["method"] = "impact"
    path = tmp_path / f"{case}.yaml"
    path.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    rc = main(["solve", str(path), "-o", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("pedi-opt: error: "), err
    assert expected in err, err
    assert not (out / "solution.json").exists()


UNSOLVABLE = [
    ("unreachable_impact_point", lambda d: (d["ball"].update(position=[0.6, -0.02, 0.0243]),
                                            d["goal"].update(position=[0.8, 0.0, 0.0243])),
     "cannot reach impact point"),
    ("waist_too_high", lambda d: d["robot"].update(waist_at_impact=[-0.0282, 0.0258, 0.30]), "remaining distance"),
]


@pytest.mark.parametrize("case, change, expected", UNSOLVABLE, ids=[c[0] for c in UNSOLVABLE])
def test_unreachable_impact_is_exit_1_with_the_result_written(tmp_path, capsys, case, change, expected):
    """Issue 10 item 8: the IK cannot reach the impact point: well-formed, no solution (as a sweep records it)."""
    d = copy.deepcopy(BASE)
    change(d)
    d["solver"]["method"] = "impact"
    path = tmp_path / f"{case}.yaml"
    path.write_text(yaml.safe_dump(d))
    out = tmp_path / "out"
    rc = main(["solve", str(path), "-o", str(out), "--no-plots", "-q"])
    assert rc == 1, capsys.readouterr().err
    st = json.loads((out / "solution.json").read_text())["status"]
    assert st["success"] is False and st["code"] == "impact_unreachable" and expected in st["message"]
