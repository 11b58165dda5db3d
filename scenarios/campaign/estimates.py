"""Estimates of 1-D samples: summaries, seeded percentile-bootstrap CIs, medians per bin or level.

Pure functions on arrays, in the samples' own unit; NaN and ±inf are missing values, dropped
and, where a result says so, counted. A CI is (lo, hi) at CONFIDENCE: scipy.stats.bootstrap,
percentile method, BOOTSTRAP_RESAMPLES resamples, every bootstrap seeded with BOOTSTRAP_SEED.
It is (v, v) for constant data and None (NaN in the per-bin arrays) for fewer than 2 values.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 12
"""Every bootstrap starts from this seed, so a CI never depends on what was computed before."""
BOOTSTRAP_METHOD = "percentile"

Interval = tuple[float, float]
PerBin = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(centres, medians, lows, highs): one entry per bin, the CI's bounds NaN where undefined."""


def finite_values(values: Any) -> np.ndarray:
    """The finite entries of a 1-D array-like as float64 (NaN and ±inf dropped)."""
    array = np.asarray(values, dtype=float).ravel()
    return array[np.isfinite(array)]


def bootstrap_ci(
    values: Any,
    statistic: Callable[..., Any],
    *,
    confidence: float = CONFIDENCE,
    n_resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Interval | None:
    """Percentile bootstrap CI of statistic(values, axis=-1) over finite 1-D values.

    None for fewer than 2 values; (v, v) for constant data (no resampling, no warning).
    """
    data = finite_values(values)
    if len(data) < 2:
        return None
    if np.all(data == data[0]):
        return (float(data[0]), float(data[0]))
    import scipy.stats  # here: only a test or a CI needs scipy (~0.3 s of CPU to import)

    result = scipy.stats.bootstrap(
        (data,),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method=BOOTSTRAP_METHOD,
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    return (float(interval.low), float(interval.high))


def summarise(values: Any, **bootstrap: Any) -> dict[str, Any]:
    """n, n_missing, mean, std (ddof 1), median, p5, p95, mean_ci95, median_ci95 of 1-D values.

    Non-finite values are excluded and counted in n_missing; statistics of no value are None,
    std and the CIs need n >= 2. `bootstrap` is passed to bootstrap_ci (confidence, ...).
    """
    array = np.asarray(values, dtype=float).ravel()
    data = array[np.isfinite(array)]
    n = len(data)
    summary: dict[str, Any] = {"n": n, "n_missing": len(array) - n}
    if n == 0:
        return summary | dict.fromkeys(
            ("mean", "std", "median", "p5", "p95", "mean_ci95", "median_ci95")
        )
    constant = bool(np.all(data == data[0]))
    return summary | {
        "mean": float(data[0]) if constant else float(np.mean(data)),
        "std": (0.0 if constant else float(np.std(data, ddof=1))) if n >= 2 else None,
        "median": float(np.median(data)),
        "p5": float(np.percentile(data, 5)),
        "p95": float(np.percentile(data, 95)),
        "mean_ci95": bootstrap_ci(data, np.mean, **bootstrap),
        "median_ci95": bootstrap_ci(data, np.median, **bootstrap),
    }


def median_and_ci(values: Any, **bootstrap: Any) -> tuple[float, float, float]:
    """(median, lo, hi) of the finite values: NaN where undefined (no value; n < 2 for the CI)."""
    data = finite_values(values)
    low, high = bootstrap_ci(data, np.median, **bootstrap) or (math.nan, math.nan)
    return (float(np.median(data)) if len(data) else math.nan, low, high)


def _per_bin(rows: list[tuple[float, float, float, float]]) -> PerBin:
    if not rows:
        empty = np.empty(0)
        return empty, empty, empty, empty
    centres, medians, lows, highs = (
        np.asarray(column, dtype=float) for column in zip(*rows, strict=True)
    )
    return centres, medians, lows, highs


def binned_median_ci(x: Any, y: Any, bins: int, **bootstrap: Any) -> PerBin:
    """Median of y in each of up to `bins` quantile bins of x, with its bootstrap CI.

    Pairs with a non-finite x or y are dropped. One entry per non-empty bin: the bin's median
    x, median y and the CI (NaN where undefined).
    """
    xs = np.asarray(x, dtype=float).ravel()
    ys = np.asarray(y, dtype=float).ravel()
    keep = np.isfinite(xs) & np.isfinite(ys)
    xs, ys = xs[keep], ys[keep]
    if len(xs) == 0:
        return _per_bin([])
    edges = np.unique(np.quantile(xs, np.linspace(0.0, 1.0, bins + 1)))
    if len(edges) < 2:
        edges = np.array([xs[0], xs[0]])
    index = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, len(edges) - 2)
    return _per_bin(
        [
            (np.median(xs[index == b]), *median_and_ci(ys[index == b], **bootstrap))
            for b in np.unique(index)
        ]
    )


def level_median_ci(x: Any, y: Any, **bootstrap: Any) -> PerBin:
    """Median of y at each distinct finite level of x (a grid factor), with its bootstrap CI.

    One entry per level, in increasing order: the level, the median of the finite y flown at
    it and the CI (NaN where undefined, e.g. a level at which no y is finite).
    """
    xs = np.asarray(x, dtype=float).ravel()
    ys = np.asarray(y, dtype=float).ravel()
    levels = np.unique(xs[np.isfinite(xs)])
    return _per_bin([(level, *median_and_ci(ys[xs == level], **bootstrap)) for level in levels])
