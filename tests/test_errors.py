"""One error family: every exception class of pedi_opt is in pedi_opt/exceptions.py, under PediOptError.

A private class (``_YAMLLimit``: the YAML loader's internal signal, turned into a
ProblemFileError before it leaves problem.py) is not part of the family.
"""

import ast
import inspect
from pathlib import Path

import pytest

from pedi_opt import exceptions
from pedi_opt.exceptions import PediOptError, PlotInputError

PACKAGE = Path(__file__).resolve().parents[1] / "pedi_opt"


def _exception_classes(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            bases = [b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases]
            if any(b.endswith(("Error", "Exception", "Unreachable", "NotFound")) for b in bases):
                yield node.name


def test_exception_classes_are_defined_in_exceptions_py_only():
    elsewhere = [(str(p.relative_to(PACKAGE)), name) for p in PACKAGE.rglob("*.py") if p.name != "exceptions.py"
                 for name in _exception_classes(ast.parse(p.read_text())) if not name.startswith("_")]
    assert elsewhere == []


def test_every_exception_is_a_pedi_opt_error():
    classes = [c for _, c in inspect.getmembers(exceptions, inspect.isclass) if c.__module__ == exceptions.__name__]
    assert len(classes) >= 10
    for c in classes:
        assert issubclass(c, PediOptError), c


def test_a_malformed_solution_gives_a_plot_input_error():
    from pedi_opt.plots.kick import kick_trajectory
    from pedi_opt.robot.model import load_robot

    with pytest.raises(PlotInputError, match="no trajectory") as err:
        kick_trajectory({"status": {"code": "max_iter"}}, load_robot("gr001"))
    assert isinstance(err.value, PediOptError) and isinstance(err.value, ValueError)
