"""`pedi-opt solve` on the paper example (ball side): fields of solution.json and the paper's figures."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pedi_opt.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "problems" / "gr001_paper.yaml"

REQUIRED = {
    "ball": ["v0", "omega0", "flight_time", "launch_angle", "heading"],
    "impact": ["impulse", "normal", "point", "phi0", "theta0", "friction_ratio", "gamma"],
    "status": ["success", "message"],
}


@pytest.fixture(scope="module")
def ball_solution(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_ball")
    assert main(["solve", str(PAPER), "-o", str(out), "--ball-only", "-q"]) == 0
    return out, json.loads((out / "solution.json").read_text())


def test_solution_fields(ball_solution):
    out, d = ball_solution
    for group, keys in REQUIRED.items():
        for k in keys:
            assert k in d[group], f"{group}.{k}"
    assert (out / "ball_trajectory.png").stat().st_size > 10_000


def test_paper_eqs_39_40_and_impact_coordinates(ball_solution):
    _, d = ball_solution
    sig4 = lambda x: float(f"{x:.4g}")
    assert [sig4(x) for x in d["ball"]["v0"]] == [1.909, 0.1909, 0.514]  # eq (39) to 4 s.f.
    assert [sig4(x) for x in d["impact"]["impulse"]] == [0.01909, 0.001909, 0.00514]  # eq (40)
    np.testing.assert_allclose(d["ball"]["v0"], [1.9087, 0.19087, 0.51397], rtol=1e-4)
    np.testing.assert_allclose(d["impact"]["impulse"], [0.019087, 0.0019087, 0.0051397], rtol=1e-4)
    assert sig4(d["impact"]["phi0"]) == 0.09967 and round(d["impact"]["phi0"], 4) == 0.0997
    assert sig4(d["impact"]["theta0"]) == -0.2618
    assert d["status"]["success"] is True
    n, p = np.array(d["impact"]["normal"]), np.array(d["impact"]["point"])
    # normal is the unit vector from P_P to the ball centre
    np.testing.assert_allclose((np.array([0.09, -0.02, 0.0243]) - p) / 0.0243, n, atol=1e-12)


def test_help_explains_every_option():
    for args in (["--help"], ["solve", "--help"], ["validate", "--help"], ["simulate", "--help"]):
        proc = subprocess.run([sys.executable, "-m", "pedi_opt.cli", *args], capture_output=True, text=True)
        assert proc.returncode == 0
        assert "usage: pedi-opt" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "pedi_opt.cli", "solve", "--help"], capture_output=True, text=True)
    for opt in ("--output", "--method", "--ball-only", "--warm-start", "--no-plots", "--quiet", "--simulate"):
        assert opt in proc.stdout


def test_unattainable_spin_reports_compromise(tmp_path):
    import yaml

    d = yaml.safe_load(PAPER.read_text())
    d["goal"]["angular_velocity"] = [30.0, 3.0, 8.0]  # mostly along v0
    p = tmp_path / "spin.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["solve", str(p), "-o", str(tmp_path / "o"), "--ball-only", "-q"]) == 1
    s = json.loads((tmp_path / "o" / "solution.json").read_text())
    assert s["status"]["success"] is False and s["status"]["code"] == "spin_unattainable"
    assert s["impact"]["gamma"] > 1e-3 and "along v0" in s["status"]["message"]
