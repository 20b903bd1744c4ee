"""Bad input on the robot side: each a one-line error naming the problem, exit code 2, nothing written."""

import copy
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
    ("missing_toe_frame", lambda d, tmp: d["robot"].update(name=_robot_yaml_missing_toe(tmp)), "r_big_toe"),
    ("unreachable_impact_point", lambda d, tmp: (d["ball"].update(position=[0.6, -0.02, 0.0243]),
                                                 d["goal"].update(position=[0.8, 0.0, 0.0243])),
     "cannot reach impact point"),
    ("waist_too_high", lambda d, tmp: d["robot"].update(waist_at_impact=[-0.0282, 0.0258, 0.30]),
     "remaining distance"),
]


@pytest.mark.parametrize("case, change, expected", CASES, ids=[c[0] for c in CASES])
def test_robot_bad_input(tmp_path, capsys, case, change, expected):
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
