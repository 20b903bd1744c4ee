"""Fixtures shared by the test modules."""

import pytest

from pedi_opt.robot.model import load_robot


@pytest.fixture(scope="module")
def gr001():
    """The GR-001 model, loaded once per test module."""
    return load_robot("gr001")


@pytest.fixture(scope="session")
def gr001_paper_solution():
    """One cold NLP solve of problems/gr001_paper.yaml (about 10 s), shared by the modules that only read it."""
    import pedi_opt

    return pedi_opt.solve("problems/gr001_paper.yaml")


def pytest_configure(config):
    """Tests run the sample functions on CasADi's VM unless they ask otherwise (tests/test_compiled.py):
    no background compiler while the suite runs, and no user cache touched."""
    import os

    os.environ.setdefault("PEDI_OPT_COMPILE", "never")
