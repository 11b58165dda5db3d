"""fmu/integration.py states the FMU's numerical limits for Python; they equal config.h's."""

from __future__ import annotations

import re

import pytest

from quadcosim.fmu import integration
from quadcosim.fmu.build import MODEL_IDENTIFIER, source_root

CONFIG_H = source_root() / MODEL_IDENTIFIER / "config.h"


def _define(name: str) -> float:
    text = CONFIG_H.read_text(encoding="utf-8")
    match = re.search(rf"#define {name} ([0-9.eE+-]+)(?:ULL)?\b", text)
    assert match, f"{name} not defined in {CONFIG_H}"
    return float(match.group(1))


def test_python_states_the_c_limits() -> None:
    low, high = integration.INTEGRATION_STEP_RANGE_S
    assert (low, high) == (_define("H_INTERNAL_MIN"), _define("H_INTERNAL_MAX"))
    assert integration.MAX_STEPS_PER_CALL == _define("MAX_STEPS_PER_DO_STEP")


@pytest.mark.parametrize(
    ("period_s", "multiple"),
    [(0.01, True), (0.001, True), (0.004, True), (0.0105, False), (0.0005, False), (1e-9, False)],
)
def test_a_control_period_is_a_whole_number_of_internal_steps(period_s, multiple) -> None:
    assert integration.is_multiple_of_step(period_s) is multiple
