"""Paired tests: median paired difference and its CI, Wilcoxon signed-rank p, Holm correction.

Pure functions on arrays. Pair i is (a[i], b[i]); a pair with a non-finite side is dropped. The
CI of the median difference is estimates.bootstrap_ci's; p is the two-sided Wilcoxon
signed-rank p-value (scipy.stats.wilcoxon's default, 1 when every difference is 0); a family of
p-values is corrected by Holm-Bonferroni and called significant below SIGNIFICANCE.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign.estimates import bootstrap_ci, finite_values

SIGNIFICANCE = 0.05
"""A difference is significant when its Holm-corrected p is below this."""
TIED_EXACT_MAX_N = 13
"""scipy.stats.wilcoxon's limit for its exact permutation p-value with ties or zeros."""


def paired_test(a: Any, b: Any, **bootstrap: Any) -> dict[str, Any]:
    """Paired comparison of two equally long 1-D arrays, pair i = (a[i], b[i]).

    Pairs with a non-finite side are dropped. Returns n (pairs kept), median_diff (median of
    a − b), ci95 (its bootstrap CI, see bootstrap_ci) and p (two-sided Wilcoxon signed-rank;
    1.0 when every difference is 0; None without pairs).
    """
    first = np.asarray(a, dtype=float).ravel()
    second = np.asarray(b, dtype=float).ravel()
    if first.shape != second.shape:
        raise ValueError(
            f"paired_test needs equally long arrays, got {first.shape} and {second.shape}"
        )
    keep = np.isfinite(first) & np.isfinite(second)
    diff = first[keep] - second[keep]
    n = len(diff)
    if n == 0:
        return {"n": 0, "median_diff": None, "ci95": None, "p": None}
    return {
        "n": n,
        "median_diff": float(np.median(diff)),
        "ci95": bootstrap_ci(diff, np.median, **bootstrap),
        "p": signed_rank_p(diff),
    }


def signed_rank_p(differences: Any) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences: scipy.stats.wilcoxon's
    default (zeros dropped), and 1.0 when every difference is 0.

    With ties or zeros among at most TIED_EXACT_MAX_N differences scipy's default is the exact
    sign-flip permutation p-value, which it computes one sign pattern at a time (seconds per
    test); here the same null distribution is computed over all 2^n patterns at once.
    """
    import scipy.stats  # here: only a test or a CI needs scipy (~0.3 s of CPU to import)

    diff = finite_values(differences)
    nonzero = diff[diff != 0.0]
    if len(nonzero) == 0:
        return 1.0
    magnitude = np.abs(nonzero)
    tied = len(nonzero) < len(diff) or len(np.unique(magnitude)) < len(nonzero)
    if not tied or len(diff) > TIED_EXACT_MAX_N:
        return float(scipy.stats.wilcoxon(diff).pvalue)
    ranks = scipy.stats.rankdata(magnitude)
    observed = float(np.sum(ranks[nonzero > 0.0]))
    signs = (np.arange(2 ** len(ranks))[:, None] >> np.arange(len(ranks))) & 1
    null = signs @ ranks
    tolerance = abs(observed) * np.finfo(float).eps * 100  # as scipy's permutation_test
    at_most = np.mean(null <= observed + tolerance)
    at_least = np.mean(null >= observed - tolerance)
    return float(min(1.0, 2.0 * min(at_most, at_least)))


def holm(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm-Bonferroni adjusted p-values, in the order given; None (no test) stays None and is
    not part of the family. With p_(1) <= … <= p_(m) the m tested values sorted, the adjusted
    p_(i) is max over j <= i of min(1, (m − j + 1) p_(j))."""
    tested = sorted((p, i) for i, p in enumerate(p_values) if p is not None and math.isfinite(p))
    m = len(tested)
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for rank, (p, i) in enumerate(tested):
        running = max(running, min(1.0, (m - rank) * p))
        adjusted[i] = running
    return adjusted
