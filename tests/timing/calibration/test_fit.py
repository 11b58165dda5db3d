"""The fit: figures recovered from exact points, held-out points predicted, bad input refused."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.timing.calibration.fit import Point, fit

KEYS = ("per_solve", "per_iteration", "per_nonzero")
TRUE = np.array([900.0, 120.0, 30.0])


def points(rng: np.random.Generator, held_out: bool, count: int) -> list[Point]:
    out = []
    for i in range(count):
        counts = (1.0, float(rng.integers(5, 200)), float(rng.integers(5, 200) * 800))
        out.append(Point(f"p{i}", counts, float(np.dot(TRUE, counts)), held_out))
    return out


def test_exact_points_give_back_the_figures_and_predict_the_held_out_ones() -> None:
    rng = np.random.default_rng(7)
    data = points(rng, False, 20) + points(rng, True, 5)
    result = fit(KEYS, data)
    assert np.allclose(result.figures, TRUE, rtol=1e-9)
    assert result.worst(data, held_out=True) < 1e-9


def test_a_wrong_model_shows_in_the_held_out_error() -> None:
    rng = np.random.default_rng(8)
    data = points(rng, False, 20) + points(rng, True, 5)
    result = fit(KEYS[:2], [Point(p.name, p.counts[:2], p.cycles, p.held_out) for p in data])
    assert result.worst(data, held_out=True) > 0.25  # the per-nonzero cost is missing


def test_a_term_no_fitted_point_counts_is_an_error() -> None:
    data = [Point("a", (1.0, 0.0), 5.0, False), Point("b", (2.0, 3.0), 9.0, True)]
    with pytest.raises(ValueError, match="no fitted point counts b_term"):
        fit(("a_term", "b_term"), data)
