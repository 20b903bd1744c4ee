"""A wall-clock limit on a solve (solver.time_limit) and on each case of a sweep (--case-timeout).

The limits are real and tiny (50 ms, far below a GR-001 solve's seconds): IPOPT must stop on its
wall-clock limit, the solve end with code time_limit (not a success), and a sweep record every
case that runs over as failed and go on. No test here measures a duration.
"""

import json
from pathlib import Path

import pytest
import yaml

import pedi_opt
from pedi_opt.cli import main as cli_main
from pedi_opt.sweep.store import read_results

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "data" / "sweep_tiny.yaml"


def test_a_solve_over_its_time_limit_ends_with_code_time_limit():
    problem = pedi_opt.load_problem(ROOT / "problems" / "gr001_paper.yaml")
    sol = pedi_opt.solve(problem.with_updates({"solver.time_limit": 0.05}))
    st = sol.status
    assert not st.success and st.code.value == "time_limit", st.message
    assert st.message.startswith("time_limit:") and "solver.time_limit = 0.05 s" in st.message
    assert st.extra["ipopt_status"] == "Maximum_WallTime_Exceeded"  # IPOPT itself was stopped
    assert st.extra["time_limit_s"] == 0.05


def test_the_time_limit_must_be_positive(tmp_path):
    raw = yaml.safe_load((ROOT / "problems" / "gr001_paper.yaml").read_text())
    raw.setdefault("solver", {})["time_limit"] = -1.0
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(pedi_opt.ProblemFileError, match="solver.time_limit"):
        pedi_opt.load_problem(path)


def test_sweep_records_cases_over_the_case_timeout_and_goes_on(tmp_path, capsys):
    out = tmp_path / "sweep"
    rc = cli_main(["sweep", str(TINY), "-o", str(out), "--workers", "1", "-q", "--no-plots", "--limit", "2",
                   "--case-timeout", "0.05"])
    assert rc == 1, capsys.readouterr().err  # failed cases: not a successful sweep
    recs = read_results(out / "results.jsonl")
    assert len({r["index"] for r in recs}) == 2  # the second case ran after the first timed out
    for r in recs:
        assert (r["status"], r["code"]) == ("failed", "time_limit"), r
        assert r["reason"].startswith("time_limit:")
    json.loads((out / "sweep.json").read_text())  # the manifest is the sweep's own, unchanged by the limit


@pytest.mark.parametrize("value", ["0", "-3", "nan"])
def test_case_timeout_must_be_a_positive_number(tmp_path, capsys, value):
    rc = cli_main(["sweep", str(TINY), "-o", str(tmp_path / "s"), "-q", "--case-timeout", value])
    err = capsys.readouterr().err
    assert rc == 2 and "--case-timeout" in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()
