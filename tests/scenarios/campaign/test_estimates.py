"""Estimates of 1-D samples on data with known answers (scenarios/campaign/estimates.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.scenarios.campaign import estimates

FAST = {"n_resamples": 500}


def test_constant_data_has_its_value_as_ci_and_no_warning():
    summary = estimates.summarise(np.full(15, 0.1))
    assert summary["mean"] == summary["median"] == 0.1
    assert summary["std"] == 0.0
    assert summary["mean_ci95"] == summary["median_ci95"] == (0.1, 0.1)


def test_non_finite_values_are_excluded_and_counted_and_n_below_two_has_no_ci():
    summary = estimates.summarise([np.nan, 2.0, np.inf, np.nan])
    assert summary["n"] == 1 and summary["n_missing"] == 3
    assert summary["mean"] == summary["median"] == summary["p5"] == 2.0
    assert summary["std"] is None and summary["mean_ci95"] is None
    assert summary["median_ci95"] is None
    empty = estimates.summarise([np.nan])
    assert empty["n"] == 0 and empty["n_missing"] == 1
    assert all(empty[k] is None for k in ("mean", "std", "median", "p5", "p95", "mean_ci95"))


def test_summary_values_and_a_seeded_ci_that_covers_the_mean():
    data = np.random.default_rng(2).normal(5.0, 1.0, 200)
    summary = estimates.summarise(data, **FAST)
    assert summary["mean"] == pytest.approx(np.mean(data))
    assert summary["std"] == pytest.approx(np.std(data, ddof=1))
    assert summary["p5"] == pytest.approx(np.percentile(data, 5))
    low, high = summary["mean_ci95"]
    assert low < summary["mean"] < high
    assert high - low == pytest.approx(2 * 1.96 / math.sqrt(200), rel=0.25)
    assert estimates.summarise(data, **FAST) == summary  # seeded: the same CI every time


def test_binned_medians_follow_a_line():
    x = np.linspace(0.0, 1.0, 100)
    centres, medians, lows, highs = estimates.binned_median_ci(x, 2.0 * x, 5, **FAST)
    assert len(centres) == 5
    assert medians == pytest.approx(2.0 * centres)
    assert np.all(lows <= medians) and np.all(medians <= highs)
    one = estimates.binned_median_ci(np.ones(3), [1.0, 2.0, np.nan], 5)
    assert len(one[0]) == 1 and one[1][0] == 1.5
    assert all(len(part) == 0 for part in estimates.binned_median_ci([], [], 5))


def test_level_medians_are_per_level_and_nan_where_no_value_is_finite():
    x = np.array([2.0, 0.0, 2.0, 0.0, 4.0, np.nan, 0.0])
    y = np.array([5.0, 1.0, 7.0, 3.0, np.nan, 9.0, 2.0])
    levels, medians, lows, highs = estimates.level_median_ci(x, y, **FAST)
    assert levels.tolist() == [0.0, 2.0, 4.0]
    assert medians[:2].tolist() == [2.0, 6.0] and math.isnan(medians[2])
    assert lows[0] <= 2.0 <= highs[0] and math.isnan(lows[2]) and math.isnan(highs[2])
    assert all(len(part) == 0 for part in estimates.level_median_ci([], []))
