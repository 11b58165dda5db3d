"""DIR/stats.json: per-group summaries, paired tests and divergence of a campaign's flights table.

A group is one scenario × controller (× one level of every grid factor, the `values` factors;
row_groups.py). Per group and metric: estimates.summarise (n finite values, n_missing rows
whose value is NaN or ±inf, mean, std, median, p5, p95, bootstrap 95 % CIs of mean and median).
A diverged or aborted flight counts with the metrics of what it flew; a failed one has none
(all NaN), so it shows in n_missing and in the group's n_failed.

Paired comparisons (FLIGHT_METRICS only: timing metrics are wall-clock, never paired): every
controller a against every later controller b of the campaign, on the samples both flew with a
finite value (rows paired by scenario, grid levels and sample): paired_tests.paired_test (the
median of a − b, its CI, the signed-rank p) and the Holm-corrected p over the family "every
pair, scenario and level of one metric".

stats.json (strict JSON: NaN and ±inf never appear, null instead):

    {"version", "confidence", "bootstrap": {"method", "n_resamples", "seed"},
     "scenarios", "controllers", "grid_factors": [dotted keys], "metrics": {"flight", "timing"},
     "flights": {"total", "completed", "aborted", "diverged", "failed"},
     "groups": [{"scenario", "controller", "levels": {factor: level}, "flights",
                 "status": {status: count}, "n_failed",
                 "metrics": {metric: {"n", "n_missing", "mean", "std", "median", "p5", "p95",
                                      "mean_ci95": [lo, hi] | null,
                                      "median_ci95": [lo, hi] | null}}}],
     "paired": [{"scenario", "levels", "metric", "a", "b", "n", "median_diff", "ci95", "p",
                 "p_holm"}],
     "diverges_at": [{"factor", "scenario", "controller", "level" (smallest level with a
                      diverged flight, or null), "max_level", "diverged"}],
     "sobol": {...}  (only with sampling "sobol": sobol_indices.py)}
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim import __version__
from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.campaign_folder import read_campaign, read_flights
from quadcosim.scenarios.campaign.estimates import (
    BOOTSTRAP_METHOD,
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    summarise,
)
from quadcosim.scenarios.campaign.paired_tests import holm, paired_test
from quadcosim.scenarios.campaign.row_groups import Grouping, GroupKey, columns_of, rows_of
from quadcosim.scenarios.campaign.rows import FAILED, STORED_STATUSES
from quadcosim.scenarios.campaign.sobol_indices import sobol_indices
from quadcosim.scenarios.flight.flight_record import DIVERGED
from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS, METRIC_NAMES, TIMING_METRICS
from quadcosim.scenarios.output.outputs import write_json

STATUSES = STORED_STATUSES
"""The values of a row's status, in the order stats.json and the report count them."""
REQUIRED_COLUMNS = ("scenario", "controller", "sample", "status")
STATS_FILE = "stats.json"


def _status_counts(status: np.ndarray) -> dict[str, int]:
    return {name: int(np.count_nonzero(status == name)) for name in STATUSES}


def group_summaries(
    columns: Mapping[str, np.ndarray],
    grouping: Grouping,
    metrics: Sequence[str] = METRIC_NAMES,
    **bootstrap: Any,
) -> list[dict[str, Any]]:
    """One record per group: scenario, controller, levels, flights, status counts, n_failed and
    summarise() of each metric the table holds (see the module docstring)."""
    records = []
    for key, rows in grouping.groups(columns).items():
        counts = _status_counts(columns["status"][rows])
        summaries = {m: summarise(columns[m][rows], **bootstrap) for m in metrics if m in columns}
        records.append(
            grouping.head(key)
            | {"flights": len(rows), "status": counts, "n_failed": counts[FAILED]}
            | {"metrics": summaries}
        )
    return records


def _by_sample(columns: Mapping[str, np.ndarray], rows: np.ndarray, key: GroupKey) -> dict:
    samples = np.asarray(columns["sample"])[rows]
    if len(np.unique(samples)) != len(samples):
        raise InputError(
            f"flights table: scenario {key[0]!r}, controller {key[1]!r}, levels {key[2]} "
            "holds a sample more than once"
        )
    return {int(sample): int(row) for sample, row in zip(samples, rows, strict=True)}


def _common_samples(values: np.ndarray, rows_a: dict, rows_b: dict) -> tuple[np.ndarray, ...]:
    """The values of a's and b's rows on the samples both flew, in sample order."""
    common = sorted(rows_a.keys() & rows_b.keys())
    if not common:
        return np.empty(0), np.empty(0)
    return values[[rows_a[s] for s in common]], values[[rows_b[s] for s in common]]


def paired_comparisons(
    columns: Mapping[str, np.ndarray],
    grouping: Grouping,
    metrics: Sequence[str] = FLIGHT_METRICS,
    **bootstrap: Any,
) -> list[dict[str, Any]]:
    """paired_test() of every controller pair (a before b in the grouping) in every scenario
    and grid level on the samples both flew, for each metric, with p_holm per metric family."""
    groups = grouping.groups(columns)
    index = {key: _by_sample(columns, rows, key) for key, rows in groups.items()}
    level_sets = sorted({key[2] for key in groups})
    records = []
    for metric in (m for m in metrics if m in columns):
        values = np.asarray(columns[metric], dtype=float)
        family = []
        for scenario, levels in itertools.product(grouping.scenarios, level_sets):
            for a, b in itertools.combinations(grouping.controllers, 2):
                rows_a = index.get((scenario, a, levels))
                rows_b = index.get((scenario, b, levels))
                if rows_a is None or rows_b is None:
                    continue
                where = {"scenario": scenario, "levels": grouping.levels(levels)}
                family.append(
                    where
                    | {"metric": metric, "a": a, "b": b}
                    | paired_test(*_common_samples(values, rows_a, rows_b), **bootstrap)
                )
        for record, p_holm in zip(family, holm([r["p"] for r in family]), strict=True):
            record["p_holm"] = p_holm
        records.extend(family)
    return records


def diverges_at(columns: Mapping[str, np.ndarray], grouping: Grouping) -> list[dict[str, Any]]:
    """Per grid factor, scenario and controller: the smallest level at which a flight diverged
    (null if none did), the largest level flown and the number of diverged flights."""
    records = []
    for factor in grouping.grid_factors:
        level = np.asarray(columns[factor], dtype=float)
        for scenario, controller in itertools.product(grouping.scenarios, grouping.controllers):
            rows = rows_of(columns, scenario, controller)
            if not np.any(rows):
                continue
            diverged = rows & (columns["status"] == DIVERGED)
            records.append(
                {
                    "factor": factor,
                    "scenario": scenario,
                    "controller": controller,
                    "level": float(np.min(level[diverged])) if np.any(diverged) else None,
                    "max_level": float(np.max(level[rows])),
                    "diverged": int(np.count_nonzero(diverged)),
                }
            )
    return records


def _checked_columns(table: Any) -> dict[str, np.ndarray]:
    columns = columns_of(table)
    if not columns or not len(next(iter(columns.values()))):
        raise InputError("the flights table holds no flight yet")
    for name in REQUIRED_COLUMNS:
        if name not in columns:
            raise InputError(f"flights table has no column {name!r}")
    return columns


def campaign_stats(table: Any, campaign: Mapping[str, Any], **bootstrap: Any) -> dict[str, Any]:
    """The stats.json document (module docstring) of a flights table and its campaign.json
    document; with sampling "sobol" it includes the Sobol indices (sobol_indices.py)."""
    columns = _checked_columns(table)
    grouping = Grouping.of_campaign(columns, campaign)
    status = columns["status"]
    document = {
        "version": __version__,
        "confidence": bootstrap.get("confidence", CONFIDENCE),
        "bootstrap": {
            "method": BOOTSTRAP_METHOD,
            "n_resamples": bootstrap.get("n_resamples", BOOTSTRAP_RESAMPLES),
            "seed": bootstrap.get("seed", BOOTSTRAP_SEED),
        },
        **grouping.names(),
        "metrics": {"flight": list(FLIGHT_METRICS), "timing": list(TIMING_METRICS)},
        "flights": {"total": len(status)} | _status_counts(status),
        "groups": group_summaries(columns, grouping, **bootstrap),
        "paired": paired_comparisons(columns, grouping, **bootstrap),
        "diverges_at": diverges_at(columns, grouping),
    }
    if (campaign.get("campaign") or {}).get("sampling") == "sobol":
        problem = campaign.get("salib_problem")
        document["sobol"] = sobol_indices(columns, problem, grouping)
    return document


def folder_stats(directory: Path) -> dict[str, Any]:
    """The stats.json document of campaign folder DIR (its files read back and checked:
    campaign_folder.py)."""
    campaign = read_campaign(directory)
    return campaign_stats(read_flights(directory, campaign), campaign)


def write_stats(directory: Path, document: Mapping[str, Any] | None = None) -> Path:
    """Write DIR/stats.json (`document`, None: folder_stats(DIR)); returns its path."""
    document = folder_stats(directory) if document is None else document
    return write_json(document, Path(directory) / STATS_FILE)
