"""Paired tests on constructed data with known answers (scenarios/campaign/paired_tests.py)."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.scenarios.campaign import paired_tests


def test_a_shift_of_one_in_every_pair_gives_median_diff_one_and_a_tiny_p():
    a = np.random.default_rng(1).normal(0.3, 0.05, 20)
    result = paired_tests.paired_test(a + 1.0, a)
    assert result["n"] == 20
    assert result["median_diff"] == pytest.approx(1.0)
    assert result["ci95"] == pytest.approx((1.0, 1.0))
    assert result["p"] < 1e-3


def test_all_zero_differences_give_p_one_without_a_warning():
    a = np.linspace(0.0, 1.0, 12)
    assert paired_tests.paired_test(a, a.copy()) == {
        "n": 12,
        "median_diff": 0.0,
        "ci95": (0.0, 0.0),
        "p": 1.0,
    }


def test_pairs_with_a_missing_side_are_dropped():
    a = np.array([1.0, np.nan, 3.0, 4.0])
    b = np.array([0.0, 1.0, np.inf, 2.0])
    result = paired_tests.paired_test(a, b)
    assert result["n"] == 2 and result["median_diff"] == pytest.approx(1.5)
    assert paired_tests.paired_test([np.nan], [1.0]) == {
        "n": 0,
        "median_diff": None,
        "ci95": None,
        "p": None,
    }
    with pytest.raises(ValueError, match="equally long"):
        paired_tests.paired_test([1.0, 2.0], [1.0])


def test_holm_matches_a_hand_computation():
    # sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06
    adjusted = paired_tests.holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert paired_tests.holm([None, 0.2, 0.6]) == [None, pytest.approx(0.4), pytest.approx(0.6)]
    assert paired_tests.holm([0.9, 0.8]) == [1.0, 1.0]
    assert paired_tests.holm([]) == []


@pytest.mark.parametrize(
    "differences",
    [
        [0.5, 0.5, 1.0, -0.25, 2.0, 0.5, -1.0, 3.0],  # ties
        [0.0, 0.1, 0.2, -0.3, 0.4, 0.0, 0.6, 0.7, 0.8, 0.9],  # zeros
        [0.0, 0.0, 1.0],
        [1.0, -2.0, 3.0, 4.0, 5.0, 6.0, -7.0, 8.0],  # no ties: scipy's exact test
        np.round(np.random.default_rng(4).normal(0.3, 1.0, 30), 1),  # ties, n > 13: asymptotic
    ],
)
def test_signed_rank_p_is_scipys_wilcoxon_p(differences):
    import scipy.stats

    expected = scipy.stats.wilcoxon(differences).pvalue
    assert paired_tests.signed_rank_p(differences) == pytest.approx(expected, rel=1e-12)
