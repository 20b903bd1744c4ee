"""Fixtures shared by the test modules."""

import pytest

from pedi_opt.robot import load_robot


@pytest.fixture(scope="module")
def gr001():
    """The GR-001 model, loaded once per test module."""
    return load_robot("gr001")
