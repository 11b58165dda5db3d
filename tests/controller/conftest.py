"""Fixtures the controller tests share."""

import pytest

from quadcosim.controller.fuzzy import FuzzyConfig, build_control_system


@pytest.fixture(scope="session")
def system():
    """scikit-fuzzy's Mamdani system of the default FuzzyConfig, built once per test process
    (seconds: scikit-fuzzy composes its rule graph once per rule added): the independent
    reference the fuzzy table and the fuzzy system are held to."""
    return build_control_system(FuzzyConfig())
