"""Campaign statistics: per-group summaries with bootstrap CIs, paired tests, and DIR/stats.json.

A group is one scenario × controller (× one level of every grid factor, the `values` factors).
Per group and metric: n (finite values), n_missing (rows whose value is NaN or ±inf: excluded),
mean, std (ddof 1), median, p5, p95 and the bootstrap 95 % CIs of the mean and the median
(scipy.stats.bootstrap, percentile method, seeded). A CI is [v, v] for constant data and null
for n < 2. A diverged or aborted flight counts with the metrics of what it flew; a failed one has
none (all NaN), so it shows in n_missing and in the group's n_failed.

Paired comparisons (FLIGHT_METRICS only: timing metrics are wall-clock, never paired): every
controller a against every later controller b of the campaign, on the samples both flew with a
finite value (rows paired by scenario, grid levels and sample): the median of a − b, its
bootstrap CI, the Wilcoxon signed-rank p-value (scipy's default; 1 when every difference is
0; signed_rank_p) and the Holm-corrected p over the family "every pair, scenario and level of
one metric".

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
     "sobol": {...}  (only with sampling "sobol": scenarios/campaign/sobol.py)}
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from quadcosim import __version__
from quadcosim.errors import InputError
from quadcosim.scenarios.metrics import FLIGHT_METRICS, METRIC_NAMES, TIMING_METRICS
from quadcosim.scenarios.outputs import write_json

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 12
"""Every bootstrap starts from this seed, so a CI never depends on what was computed before."""
SIGNIFICANCE = 0.05
TIED_EXACT_MAX_N = 13
"""scipy.stats.wilcoxon's limit for its exact permutation p-value with ties or zeros."""
STATUSES = ("completed", "aborted", "diverged", "failed")
FLIGHTS_TABLE = "flights.parquet"
CAMPAIGN_FILE = "campaign.json"
STATS_FILE = "stats.json"

Interval = tuple[float, float]
Levels = tuple[float, ...]
GroupKey = tuple[str, str, Levels]


# ---------------------------------------------------------------- pure statistics on arrays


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
    result = scipy.stats.bootstrap(
        (data,),
        statistic,
        n_resamples=n_resamples,
        confidence_level=confidence,
        method="percentile",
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


def binned_median_ci(
    x: Any, y: Any, bins: int, **bootstrap: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Median of y in each of up to `bins` quantile bins of x, with its bootstrap CI.

    Pairs with a non-finite x or y are dropped. Returns (centres, medians, lows, highs), one
    entry per non-empty bin: the bin's median x, median y and the CI (NaN where undefined).
    """
    xs = np.asarray(x, dtype=float).ravel()
    ys = np.asarray(y, dtype=float).ravel()
    keep = np.isfinite(xs) & np.isfinite(ys)
    xs, ys = xs[keep], ys[keep]
    if len(xs) == 0:
        empty = np.empty(0)
        return empty, empty, empty, empty
    edges = np.unique(np.quantile(xs, np.linspace(0.0, 1.0, bins + 1)))
    if len(edges) < 2:
        edges = np.array([xs[0], xs[0]])
    index = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, len(edges) - 2)
    rows = []
    for b in np.unique(index):
        inside = index == b
        interval = bootstrap_ci(ys[inside], np.median, **bootstrap) or (math.nan, math.nan)
        rows.append((np.median(xs[inside]), np.median(ys[inside]), *interval))
    centres, medians, lows, highs = (
        np.asarray(column, dtype=float) for column in zip(*rows, strict=True)
    )
    return centres, medians, lows, highs


# ---------------------------------------------------------------- the flights table


def columns_of(table: Any) -> dict[str, np.ndarray]:
    """A pyarrow Table (or a mapping of column name -> array-like) as numpy arrays by name:
    strings as object arrays, numbers as they are (nulls of a number column as NaN)."""
    if isinstance(table, Mapping):
        return {name: np.asarray(values) for name, values in table.items()}
    return {name: np.asarray(table.column(name).to_numpy()) for name in table.column_names}


def ordered(found: Sequence[str], preferred: Sequence[str] = ()) -> list[str]:
    """The distinct values of `found`: those in `preferred` in its order, then the rest in
    order of first appearance."""
    present = dict.fromkeys(str(value) for value in found)
    return [name for name in preferred if name in present] + [
        name for name in present if name not in preferred
    ]


def grid_factor_names(campaign: Mapping[str, Any], columns: Mapping[str, Any]) -> list[str]:
    """The dotted keys of the campaign's grid factors (kind "values") that the table holds."""
    factors = campaign.get("factors") or []
    return [f["key"] for f in factors if f.get("kind") == "values" and f["key"] in columns]


def group_rows(columns: Mapping[str, np.ndarray], grid_factors: Sequence[str]) -> dict:
    """Row indices of every (scenario, controller, levels) group, levels a tuple of the grid
    factors' values (in grid_factors' order), groups sorted by levels within first appearance."""
    scenario, controller = columns["scenario"], columns["controller"]
    level_columns = [np.asarray(columns[name], dtype=float) for name in grid_factors]
    groups: dict[GroupKey, list[int]] = {}
    for row in range(len(scenario)):
        levels = tuple(float(column[row]) for column in level_columns)
        groups.setdefault((str(scenario[row]), str(controller[row]), levels), []).append(row)
    return {key: np.asarray(rows, dtype=int) for key, rows in groups.items()}


def sorted_group_keys(
    groups: Mapping, scenarios: Sequence[str], controllers: Sequence[str]
) -> list:
    """The keys of group_rows() in report order: scenario, then levels, then controller."""
    scenario_rank = {name: i for i, name in enumerate(scenarios)}
    controller_rank = {name: i for i, name in enumerate(controllers)}
    return sorted(groups, key=lambda k: (scenario_rank[k[0]], k[2], controller_rank[k[1]]))


def _levels_dict(grid_factors: Sequence[str], levels: Levels) -> dict[str, float]:
    return dict(zip(grid_factors, levels, strict=True))


def group_summaries(
    columns: Mapping[str, np.ndarray],
    *,
    scenarios: Sequence[str],
    controllers: Sequence[str],
    grid_factors: Sequence[str] = (),
    metrics: Sequence[str] = METRIC_NAMES,
    **bootstrap: Any,
) -> list[dict[str, Any]]:
    """One record per group: scenario, controller, levels, flights, status counts, n_failed and
    summarise() of each metric the table holds (see the module docstring)."""
    groups = group_rows(columns, grid_factors)
    status = columns["status"]
    records = []
    for key in sorted_group_keys(groups, scenarios, controllers):
        rows = groups[key]
        counts = {name: int(np.count_nonzero(status[rows] == name)) for name in STATUSES}
        records.append(
            {
                "scenario": key[0],
                "controller": key[1],
                "levels": _levels_dict(grid_factors, key[2]),
                "flights": len(rows),
                "status": counts,
                "n_failed": counts["failed"],
                "metrics": {
                    metric: summarise(columns[metric][rows], **bootstrap)
                    for metric in metrics
                    if metric in columns
                },
            }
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


def paired_comparisons(
    columns: Mapping[str, np.ndarray],
    *,
    scenarios: Sequence[str],
    controllers: Sequence[str],
    grid_factors: Sequence[str] = (),
    metrics: Sequence[str] = FLIGHT_METRICS,
    **bootstrap: Any,
) -> list[dict[str, Any]]:
    """paired_test() of every controller pair (a before b in `controllers`) in every scenario
    and grid level on the samples both flew, for each metric, with p_holm per metric family."""
    groups = group_rows(columns, grid_factors)
    index = {key: _by_sample(columns, rows, key) for key, rows in groups.items()}
    level_sets = sorted({key[2] for key in groups})
    records = []
    for metric in (m for m in metrics if m in columns):
        values = np.asarray(columns[metric], dtype=float)
        family = []
        for scenario, levels in itertools.product(scenarios, level_sets):
            for a, b in itertools.combinations(controllers, 2):
                rows_a = index.get((scenario, a, levels))
                rows_b = index.get((scenario, b, levels))
                if rows_a is None or rows_b is None:
                    continue
                common = sorted(rows_a.keys() & rows_b.keys())
                pairs_a = values[[rows_a[s] for s in common]] if common else np.empty(0)
                pairs_b = values[[rows_b[s] for s in common]] if common else np.empty(0)
                family.append(
                    {
                        "scenario": scenario,
                        "levels": _levels_dict(grid_factors, levels),
                        "metric": metric,
                        "a": a,
                        "b": b,
                    }
                    | paired_test(pairs_a, pairs_b, **bootstrap)
                )
        for record, p_holm in zip(family, holm([r["p"] for r in family]), strict=True):
            record["p_holm"] = p_holm
        records.extend(family)
    return records


def diverges_at(
    columns: Mapping[str, np.ndarray],
    *,
    scenarios: Sequence[str],
    controllers: Sequence[str],
    grid_factors: Sequence[str],
) -> list[dict[str, Any]]:
    """Per grid factor, scenario and controller: the smallest level at which a flight diverged
    (null if none did), the largest level flown and the number of diverged flights."""
    status = columns["status"]
    scenario_column, controller_column = columns["scenario"], columns["controller"]
    records = []
    for factor in grid_factors:
        level = np.asarray(columns[factor], dtype=float)
        for scenario, controller in itertools.product(scenarios, controllers):
            rows = (scenario_column == scenario) & (controller_column == controller)
            if not np.any(rows):
                continue
            diverged = rows & (status == "diverged")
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


def median_ci_width(
    table: Any, metric: str, *, grid_factors: Sequence[str] = (), **bootstrap: Any
) -> dict[tuple, float]:
    """Width (hi − lo, in the metric's unit) of the bootstrap 95 % CI of the median of `metric`
    per group, for `--until-ci METRIC=WIDTH`: keys (scenario, controller, *grid levels in
    grid_factors' order); math.inf where fewer than 2 finite values leave the CI undefined."""
    columns = columns_of(table)
    if metric not in columns:
        raise InputError(f"--until-ci: the flights table has no metric {metric!r}")
    widths = {}
    for (scenario, controller, levels), rows in group_rows(columns, grid_factors).items():
        interval = bootstrap_ci(columns[metric][rows], np.median, **bootstrap)
        width = math.inf if interval is None else interval[1] - interval[0]
        widths[(scenario, controller, *levels)] = width
    return widths


def campaign_stats(table: Any, campaign: Mapping[str, Any], **bootstrap: Any) -> dict[str, Any]:
    """The stats.json document (module docstring) of a flights table and its campaign.json
    document; with sampling "sobol" it includes the Sobol indices (sobol.sobol_indices)."""
    columns = columns_of(table)
    spec = campaign.get("campaign") or {}
    if not columns or not len(next(iter(columns.values()))):
        raise InputError("the flights table holds no flight yet")
    for name in ("scenario", "controller", "sample", "status"):
        if name not in columns:
            raise InputError(f"flights table has no column {name!r}")
    scenarios = ordered(columns["scenario"], spec.get("scenarios") or ())
    controllers = ordered(columns["controller"], spec.get("controllers") or ())
    grid = grid_factor_names(spec, columns)
    names = {"scenarios": scenarios, "controllers": controllers, "grid_factors": grid}
    status = columns["status"]
    document = {
        "version": __version__,
        "confidence": bootstrap.get("confidence", CONFIDENCE),
        "bootstrap": {
            "method": "percentile",
            "n_resamples": bootstrap.get("n_resamples", BOOTSTRAP_RESAMPLES),
            "seed": bootstrap.get("seed", BOOTSTRAP_SEED),
        },
        **names,
        "metrics": {"flight": list(FLIGHT_METRICS), "timing": list(TIMING_METRICS)},
        "flights": {"total": len(status)}
        | {name: int(np.count_nonzero(status == name)) for name in STATUSES},
        "groups": group_summaries(columns, **names, **bootstrap),
        "paired": paired_comparisons(columns, **names, **bootstrap),
        "diverges_at": diverges_at(columns, **names),
    }
    if spec.get("sampling") == "sobol":
        from quadcosim.scenarios.campaign.sobol import sobol_indices

        document["sobol"] = sobol_indices(
            columns,
            campaign.get("salib_problem"),
            scenarios=scenarios,
            controllers=controllers,
            grid_factors=grid,
        )
    return document


# ---------------------------------------------------------------- files


def read_flights(directory: Path) -> Any:
    """DIR/flights.parquet (a dataset folder of part files) as one pyarrow Table."""
    import pyarrow.parquet

    path = Path(directory) / FLIGHTS_TABLE
    if not path.exists():
        raise InputError(f"no flights table {path}: fly the campaign first (campaign run)")
    return pyarrow.parquet.read_table(path)


def read_campaign(directory: Path) -> dict[str, Any]:
    """DIR/campaign.json as a dict."""
    path = Path(directory) / CAMPAIGN_FILE
    try:
        return json.loads(path.read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"no campaign file {path}: not a campaign folder") from None
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON ({error})") from None


def write_stats(directory: Path) -> Path:
    """Compute the statistics of campaign folder DIR and write DIR/stats.json; returns its path."""
    directory = Path(directory)
    document = campaign_stats(read_flights(directory), read_campaign(directory))
    return write_json(document, directory / STATS_FILE)
