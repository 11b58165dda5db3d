"""The published compare table is pinned: every in-process flight is deterministic, so each
tracking metric and trigger rate must match docs/results/compare.json to 1e-6 relative."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RELATIVE_TOLERANCE = 1e-6


def _results_tool():
    spec = importlib.util.spec_from_file_location("results_tool", ROOT / "tools" / "results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def tool():
    return _results_tool()


@pytest.fixture(scope="module")
def flown(tool):
    return tool.fly_table()


def test_pin_covers_every_controller_and_paper_scenario(tool):
    from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS

    pin = tool.read_pin()
    assert tuple(pin["flights"]) == PAPER_SCENARIOS
    for scenario in PAPER_SCENARIOS:
        assert tuple(pin["flights"][scenario]) == ALL_CONTROLLER_NAMES
    assert tuple(pin["metrics"]) == tool.PINNED_METRICS


def test_every_pinned_number_is_reproduced(tool, flown):
    pinned = tool.read_pin()["flights"]
    moved = []
    for scenario, controllers in pinned.items():
        for controller, metrics in controllers.items():
            for name, expected in metrics.items():
                actual = flown[scenario][controller][name]
                if expected is None or actual is None:
                    if expected != actual:
                        moved.append((scenario, controller, name, expected, actual))
                elif not math.isclose(actual, expected, rel_tol=RELATIVE_TOLERANCE, abs_tol=0.0):
                    moved.append((scenario, controller, name, expected, actual))
    assert not moved, "numbers moved (update the pin on purpose: tools/results.py fly): " + str(
        moved
    )
