"""The fit of the cost model's figures to emulated points, and its error on held-out points.

Each point is a counted region: the counts of the model's terms for its work (a QpWork's
cost_model.QP_TERMS counts, or a KernelWork's counts) and its cycles by the cycle table. The
figures are the non-negative least-squares solution on the fitted points with every row
divided by its measured cycles, so a point's weight is its relative error (a 4000-iteration
solve does not outweigh a 10-iteration one). The held-out points are then predicted with them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Point:
    """One emulated region: its name (e.g. "full-np20-nc10 solve 3"), the counts of each term,
    its measured cycles, and whether the fit leaves it out."""

    name: str
    counts: tuple[float, ...]
    cycles: float
    held_out: bool


@dataclass(frozen=True)
class FitResult:
    """The fitted figures (cycles per unit of each term) and per point the prediction and the
    relative error (predicted - measured) / measured."""

    keys: tuple[str, ...]
    figures: tuple[float, ...]
    predicted: tuple[float, ...]
    errors: tuple[float, ...]

    def worst(self, points: Sequence[Point], held_out: bool) -> float:
        """The largest |error| over the held-out (or the fitted) points, 0 with none."""
        chosen = [
            abs(e) for e, p in zip(self.errors, points, strict=True) if p.held_out == held_out
        ]
        return max(chosen, default=0.0)


def fit(keys: tuple[str, ...], points: Sequence[Point]) -> FitResult:
    """Non-negative figures for `keys` fitted on the points not held out (ValueError when a
    term is never counted on them: its figure would be undetermined)."""
    from scipy.optimize import nnls  # here: importing the calibration code needs no scipy

    fitted = [p for p in points if not p.held_out]
    design = np.array([p.counts for p in fitted], float)
    measured = np.array([p.cycles for p in fitted], float)
    unused = [k for k, column in zip(keys, design.T, strict=True) if not column.any()]
    if unused:
        raise ValueError(f"no fitted point counts {', '.join(unused)}: its figure is undetermined")
    figures, _ = nnls(design / measured[:, None], np.ones(len(fitted)), maxiter=50 * len(keys))
    predicted = np.array([p.counts for p in points], float) @ figures
    errors = predicted / np.array([p.cycles for p in points], float) - 1.0
    return FitResult(
        keys, tuple(figures.tolist()), tuple(predicted.tolist()), tuple(errors.tolist())
    )
