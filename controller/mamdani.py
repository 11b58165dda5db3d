"""The fuzzy system's Mamdani inference in numpy, vectorised over points, as scikit-fuzzy does it.

Used to build the lookup table (fuzzy_table.FuzzyTable.build): the default 73 x 73 grid in a few
tenths of a second, where scikit-fuzzy takes ~1.5 ms per point (8-15 s). scikit-fuzzy
(fuzzy.evaluate_reference) stays the independent reference the tests hold this module to.

Per point (e_n, edot_n) and output, the steps of scikit-fuzzy 0.5.0's ControlSystemSimulation
with array inputs, each with the same floating-point operations in the same order:
1. fuzzification: the membership of each input set is np.interp of its sampled triangle;
2. rule firing: min(mu_e, mu_edot) (np.fmin), one rule per (e set, edot set);
3. the cut of each output set: the max (np.fmax) of the firings of the rules that name it;
4. the aggregated output: the output universe refined by the points where each sampled set
   crosses its cut (skfuzzy's _interp_universe_fast, same formula), and on it the membership
   max over sets of min(cut, np.interp of the set);
5. centroid: skfuzzy.defuzzify.centroid's moment and area of each segment (rectangle, rising or
   falling triangle, trapezoid; zero-width and zero-height segments add nothing), summed
   segment by segment in universe order like its Python loop (np.sum would add pairwise), then
   sum(moment * area) / max(sum(area), eps).
Min, max, and np.interp at a sample are exact, and every other value comes from the same
expression, so the result equals scikit-fuzzy's bit for bit: tests/controller/test_fuzzy_table.py
checks it with tolerance 0 at every node of two grids and at points next to the set peaks.

The refined universe as an array: scikit-fuzzy takes np.union1d of the universe and the
crossing points, a length per point. Here every point gets the universe, its crossing points
and, up to a common length, copies of the universe's first sample, in order: a repeated
abscissa only adds zero-width segments, which add nothing to the sums. Arrays are laid out
(universe position, point), so each step is one numpy call for a chunk of points, and the
outputs are computed once per distinct set of cuts (many grid nodes share theirs).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from quadcosim.controller.fuzzy import (
    NORMALISED_LIMIT,
    OUTPUT_LABELS,
    SET_NAMES,
    FuzzyConfig,
    FuzzyGains,
    set_feet,
)

POINTS_PER_CHUNK = 1024
"""Points evaluated together: bounds the temporaries to a few MB per array."""
_EPS = np.finfo(float).eps
_TWO_THIRDS = 2.0 / 3.0
_ONE_THIRD = 1.0 / 3.0


class SampledSet(NamedTuple):
    """One fuzzy set sampled on its universe, split at its peak for the cut searches."""

    membership: np.ndarray
    """(samples,) membership at each universe sample."""
    peak: int
    """Index of the (first) largest sample."""
    rising: np.ndarray
    """membership[: peak + 1], non-decreasing."""
    falling_reversed: np.ndarray
    """membership[peak:] reversed, so non-decreasing too."""
    support: slice
    """The samples where the membership is non-zero."""


def triangle_membership(universe: np.ndarray, feet: tuple[float, float, float]) -> np.ndarray:
    """skfuzzy.trimf: the triangle (a, b, c) sampled on `universe` (1 at b, 0 outside (a, c))."""
    a, b, c = feet
    membership = np.zeros(len(universe))
    if a != b:
        rising = (a < universe) & (universe < b)
        membership[rising] = (universe[rising] - a) / (b - a)
    if b != c:
        falling = (b < universe) & (universe < c)
        membership[falling] = (c - universe[falling]) / (c - b)
    membership[universe == b] = 1.0
    return membership


def sampled_sets(low: float, high: float, samples: int) -> tuple[np.ndarray, list[SampledSet]]:
    """The universe (samples,) on [low, high] and its seven sets (fuzzy.set_feet), sampled.

    A sampled triangle rises to one peak and falls (checked), so where it is at or above a cut
    is one run of samples, found by two binary searches.
    """
    universe = np.linspace(low, high, samples)
    sets = []
    for feet in set_feet(low, high):
        membership = triangle_membership(universe, feet)
        peak = int(np.argmax(membership))
        rising, falling = membership[: peak + 1], membership[peak:]
        if np.any(np.diff(rising) < 0.0) or np.any(np.diff(falling) > 0.0):
            raise ValueError(f"fuzzy set {feet} sampled on [{low}, {high}] is not unimodal")
        nonzero = np.flatnonzero(membership)
        support = slice(int(nonzero[0]), int(nonzero[-1]) + 1)
        sets.append(SampledSet(membership, peak, rising, falling[::-1].copy(), support))
    return universe, sets


def evaluate(config: FuzzyConfig, e_n: np.ndarray, edot_n: np.ndarray) -> FuzzyGains:
    """The fuzzy system's outputs at normalised inputs (clipped to [-1, 1]), as arrays.

    e_n, edot_n: broadcastable arrays; the outputs have their broadcast shape. NaN raises
    ValueError naming the input.
    """
    e_arr, edot_arr = np.broadcast_arrays(np.asarray(e_n, float), np.asarray(edot_n, float))
    for name, arr in (("e_n", e_arr), ("edot_n", edot_arr)):
        if np.isnan(arr).any():
            raise ValueError(f"fuzzy input {name} contains NaN")
    lim = NORMALISED_LIMIT
    e_flat = np.clip(e_arr, -lim, lim).ravel()
    edot_flat = np.clip(edot_arr, -lim, lim).ravel()
    n = config.universe_points
    input_universe, input_sets = sampled_sets(-lim, lim, n)
    outputs = [sampled_sets(*config.output_range(label), n) for label in OUTPUT_LABELS]
    rule_sets = [_rule_set_indices(config, label) for label in OUTPUT_LABELS]
    cuts = np.empty((len(OUTPUT_LABELS), len(SET_NAMES), e_flat.size))
    for start in range(0, e_flat.size, POINTS_PER_CHUNK):
        chunk = slice(start, start + POINTS_PER_CHUNK)
        firing = _firing(input_universe, input_sets, e_flat[chunk], edot_flat[chunk])
        for k, rules in enumerate(rule_sets):
            cuts[k, :, chunk] = _cuts(firing, rules, len(SET_NAMES))
    values = []
    for (universe, sets), output_cuts in zip(outputs, cuts, strict=True):
        # Points with the same cuts have the same output: each distinct set of cuts once
        # (a quarter to a half of the default grid's nodes repeat another's).
        distinct, where = np.unique(output_cuts, axis=1, return_inverse=True)
        centroids = np.empty(distinct.shape[1])
        for start in range(0, distinct.shape[1], POINTS_PER_CHUNK):
            chunk = slice(start, start + POINTS_PER_CHUNK)
            centroids[chunk] = _centroid(*_aggregate(universe, sets, distinct[:, chunk]))
        values.append(centroids[where.ravel()].reshape(e_arr.shape))
    return FuzzyGains(*values)


def _rule_set_indices(config: FuzzyConfig, label: str) -> np.ndarray:
    """(7, 7) index of the output set each rule (row e set, column edot set) names."""
    return np.array([[SET_NAMES.index(name) for name in row] for row in config.rules(label)])


def _firing(
    universe: np.ndarray, sets: list[SampledSet], e_n: np.ndarray, edot_n: np.ndarray
) -> np.ndarray:
    """(7, 7, points) rule firing strength min(mu_e[i], mu_edot[j])."""
    mu_e = np.stack([np.interp(e_n, universe, s.membership, left=0.0, right=0.0) for s in sets])
    mu_edot = np.stack(
        [np.interp(edot_n, universe, s.membership, left=0.0, right=0.0) for s in sets]
    )
    return np.fmin(mu_e[:, None, :], mu_edot[None, :, :])


def _cuts(firing: np.ndarray, rules: np.ndarray, set_count: int) -> np.ndarray:
    """(sets, points) cut of each output set: the max firing of the rules that name it."""
    cuts = np.zeros((set_count, firing.shape[-1]))
    for s in range(set_count):
        cuts[s] = np.fmax.reduce(firing[rules == s], axis=0)  # every set is named (checked)
    return cuts


def _crossings(universe: np.ndarray, sampled: SampledSet, cut: np.ndarray) -> np.ndarray:
    """(2, points) where the sampled set crosses its cut (the run's start and end), or
    universe[0] where it does not (a repeated first sample adds nothing).

    skfuzzy's _interp_universe_fast: the samples where (membership >= cut), or (membership > 0)
    at cut 0, switch, interpolated linearly. That run of samples is [first, last].
    """
    mf, samples = sampled.membership, universe.size
    zero = cut == 0.0
    first = np.where(
        zero,
        np.searchsorted(sampled.rising, 0.0, side="right"),
        np.searchsorted(sampled.rising, cut, side="left"),
    )
    falling_count = sampled.falling_reversed.size - np.where(
        zero,
        np.searchsorted(sampled.falling_reversed, 0.0, side="right"),
        np.searchsorted(sampled.falling_reversed, cut, side="left"),
    )
    last = sampled.peak + falling_count - 1
    run = first <= last
    out = np.full((2, cut.size), universe[0])
    for row, (idx, switches) in enumerate(
        ((first - 1, run & (first >= 1)), (last, run & (last <= samples - 2)))
    ):
        i, level = idx[switches], cut[switches]
        out[row, switches] = universe[i] + (level - mf[i]) * (universe[i + 1] - universe[i]) / (
            mf[i + 1] - mf[i]
        )
    return out


def _aggregate(
    universe: np.ndarray, sets: list[SampledSet], cuts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(x, y), each (m, points): every point's refined universe in order (column per point) and
    the output membership on it, max over sets of min(cut, set)."""
    samples, points = universe.size, cuts.shape[1]
    y_samples = np.zeros((samples, points))  # np.interp at a sample returns the sample itself
    for sampled, cut in zip(sets, cuts, strict=True):
        part = sampled.support
        np.maximum(
            y_samples[part], np.minimum(cut, sampled.membership[part, None]), out=y_samples[part]
        )
    extra = np.concatenate([_crossings(universe, s, c) for s, c in zip(sets, cuts, strict=True)])
    extra.sort(axis=0)
    y_extra = np.zeros(extra.shape)
    for sampled, cut in zip(sets, cuts, strict=True):
        upsampled = np.interp(extra, universe, sampled.membership, left=0.0, right=0.0)
        np.maximum(y_extra, np.minimum(cut, upsampled), out=y_extra)
    # Merge: the j-th extra point lands after the samples <= it and the j extra points before
    # it; sample k moves down by the number of extra points with at most k + 1 samples <= them.
    columns = np.arange(points)
    below = np.searchsorted(universe, extra, side="right")
    per_slot = np.bincount((below * points + columns).ravel(), minlength=(samples + 1) * points)
    sample_rows = per_slot.reshape(samples + 1, points)[:samples]
    for k in range(1, samples):  # running count down the rows (np.cumsum is slow on axis 0)
        sample_rows[k] += sample_rows[k - 1]
    sample_rows += np.arange(samples)[:, None]
    extra_rows = below + np.arange(extra.shape[0])[:, None]
    x = np.empty((samples + extra.shape[0], points))
    y = np.empty(x.shape)
    for rows, x_values, y_values in (
        (sample_rows, np.broadcast_to(universe[:, None], sample_rows.shape), y_samples),
        (extra_rows, extra, y_extra),
    ):
        flat = rows * points
        flat += columns
        x.ravel()[flat.ravel()] = x_values.ravel()
        y.ravel()[flat.ravel()] = y_values.ravel()
    return x, y


def _centroid(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """skfuzzy.defuzzify.centroid of the piecewise-linear membership (x, y), each (m, points).

    Its area formulas all equal 0.5 * width * (y1 + y2) exactly (a rectangle's width * y1 too:
    halving and doubling are exact), so one expression serves; the moments differ per shape.
    A segment skfuzzy skips (zero width or height) has zero area here, so it adds zero.
    """
    x1, x2, y1, y2 = x[:-1], x[1:], y[:-1], y[1:]
    width = x2 - x1
    height = y1 + y2
    area = 0.5 * width
    area *= height
    # trapezoid (in place; + and * commute exactly): 2/3 width (y2 + y1 / 2) / height + x1
    moment = 0.5 * y1
    moment += y2
    shape = _TWO_THIRDS * width
    moment *= shape
    with np.errstate(invalid="ignore", divide="ignore"):  # 0 / 0 at zero height: a rectangle
        moment /= height
    moment += x1
    shape += x1
    np.copyto(moment, shape, where=y1 == 0.0)  # rising triangle: 2/3 width + x1
    np.multiply(_ONE_THIRD, width, out=shape)
    shape += x1
    np.copyto(moment, shape, where=y2 == 0.0)  # falling triangle: 1/3 width + x1
    np.add(x1, x2, out=shape)
    shape *= 0.5
    np.copyto(moment, shape, where=y1 == y2)  # rectangle, the shape skfuzzy checks first
    moment *= area
    # skfuzzy's Python loop adds segment by segment; np.sum would add pairwise
    sum_moment_area, sum_area = moment[0].copy(), area[0].copy()
    for segment_moment, segment_area in zip(moment[1:], area[1:], strict=True):
        sum_moment_area += segment_moment
        sum_area += segment_area
    return sum_moment_area / np.fmax(sum_area, _EPS)
