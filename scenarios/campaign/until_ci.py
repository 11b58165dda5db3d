"""What `campaign run --until-ci METRIC=WIDTH` measures: the width of each group's median CI."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.estimates import bootstrap_ci
from quadcosim.scenarios.campaign.row_groups import columns_of, group_rows


def median_ci_width(
    table: Any, metric: str, *, grid_factors: Sequence[str] = (), **bootstrap: Any
) -> dict[tuple, float]:
    """Width (hi − lo, in the metric's unit) of the bootstrap 95 % CI of the median of `metric`
    per group, keys (scenario, controller, *grid levels in grid_factors' order); math.inf where
    fewer than 2 finite values leave the CI undefined."""
    columns = columns_of(table)
    if metric not in columns:
        raise InputError(f"--until-ci: the flights table has no metric {metric!r}")
    widths = {}
    for (scenario, controller, levels), rows in group_rows(columns, grid_factors).items():
        interval = bootstrap_ci(columns[metric][rows], np.median, **bootstrap)
        width = math.inf if interval is None else interval[1] - interval[0]
        widths[(scenario, controller, *levels)] = width
    return widths
