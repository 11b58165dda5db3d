"""The --until-ci measure: each group's median CI width (scenarios/campaign/until_ci.py)."""

from __future__ import annotations

import math

import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.until_ci import median_ci_width

FAST = {"n_resamples": 500}


def test_median_ci_width_per_scenario_and_controller():
    rows = [("a", 0.01 + 0.001 * i) for i in range(10)] + [("b", 0.02)] * 10 + [("c", 0.02)]
    table = {
        "scenario": ["s"] * len(rows),
        "controller": [controller for controller, _ in rows],
        "rmse_m": [value for _, value in rows],
    }
    widths = median_ci_width(table, "rmse_m", **FAST)
    assert set(widths) == {("s", "a"), ("s", "b"), ("s", "c")}
    assert 0.0 < widths[("s", "a")] < 0.009
    assert widths[("s", "b")] == 0.0
    assert widths[("s", "c")] == math.inf
    with pytest.raises(InputError, match="no metric"):
        median_ci_width(table, "rmse")


def test_grid_levels_split_the_groups():
    table = {
        "scenario": ["s"] * 6,
        "controller": ["a"] * 6,
        "link.delay_steps": [0.0, 0.0, 0.0, 2.0, 2.0, 2.0],
        "rmse_m": [1.0, 1.0, 1.0, 1.0, 2.0, 3.0],
    }
    widths = median_ci_width(table, "rmse_m", grid_factors=["link.delay_steps"], **FAST)
    assert widths[("s", "a", 0.0)] == 0.0 and widths[("s", "a", 2.0)] > 0.0
