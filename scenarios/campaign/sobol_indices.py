"""Sobol sensitivity indices of a campaign flown on SALib's Saltelli design (sampling "sobol").

With sampling "sobol" sample i is row i of `SALib.sample.sobol.sample(problem, N,
calc_second_order=False)`: N·(D+2) samples for the D names of campaign.json's "salib_problem"
(one of them may be "seed", the wind seed as a dimension), and every scenario × controller
(× grid level) flew all of them. Per such group and FLIGHT_METRIC, SALib.analyze.sobol gives each
name's first-order index S1 (the share of the metric's variance that name explains alone) and
total index ST (alone and with every other name), each with the half-width of its 95 %
confidence interval (S1_conf, ST_conf: bootstrap over the base samples, seeded).

A group is skipped, with the reason written down, when its samples are not the whole design
0 … M−1 with M a multiple of D+2 (an interrupted campaign), when a flight has no finite value
of the metric (diverged, failed, or not applicable), or when the metric is constant.

The "sobol" entry of stats.json:

    {"names": [...], "num_vars": D, "seed", "num_resamples", "conf_level", "reason": null or why
     nothing was computed,
     "indices": [{"scenario", "controller", "levels", "metric", "n",
                  "S1": {name: value}, "S1_conf": {...}, "ST": {...}, "ST_conf": {...}}],
     "skipped": [{"scenario", "controller", "levels", "metric", "reason"}]}
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quadcosim.scenarios.campaign.row_groups import Grouping
from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS

SOBOL_SEED = 12
"""Seed of SALib's confidence bootstrap; not 0, which SALib takes for "no seed"."""
NUM_RESAMPLES = 100
CONF_LEVEL = 0.95
INDEX_KEYS = ("S1", "S1_conf", "ST", "ST_conf")


def design_order(samples: Any, num_vars: int) -> np.ndarray | str:
    """Row order that sorts a group's flights by sample index, or why they are not a whole
    Saltelli design (indices 0 … M−1, M > 0 a multiple of num_vars + 2)."""
    samples = np.asarray(samples, dtype=np.int64)
    order = np.argsort(samples, kind="stable")
    block = num_vars + 2
    if len(samples) == 0 or len(samples) % block or np.any(samples[order] != np.arange(len(order))):
        largest = int(samples.max()) if len(samples) else None
        return (
            f"incomplete design: samples are not 0 … M−1 with M a multiple of D+2 = {block} "
            f"(got {len(samples)} flights, largest sample {largest})"
        )
    return order


def output_problem(outputs: np.ndarray, num_vars: int) -> str | None:
    """Why SALib cannot compute indices of these ordered outputs (None if it can): a non-finite
    value, a constant output, or an output constant on the base samples A and B."""
    bad = ~np.isfinite(outputs)
    if np.any(bad):
        return f"{int(np.count_nonzero(bad))} of {len(outputs)} flights have no finite value"
    if np.ptp(outputs) == 0.0:
        return f"constant output ({float(outputs[0])!r} on every flight)"
    block = num_vars + 2
    normalised = (outputs - outputs.mean()) / outputs.std()
    base = np.r_[normalised[0::block], normalised[block - 1 :: block]]
    if np.ptp(base) <= np.finfo(float).eps:
        return "constant on the base samples A and B: the indices are undefined"
    return None


def first_and_total(
    problem: Mapping[str, Any],
    outputs: np.ndarray,
    *,
    seed: int = SOBOL_SEED,
    num_resamples: int = NUM_RESAMPLES,
    conf_level: float = CONF_LEVEL,
) -> dict[str, dict[str, float]]:
    """S1, S1_conf, ST, ST_conf of outputs (one per design row, in sample order) by name.

    The caller checks output_problem() first; a result that is still not finite raises
    ValueError.
    """
    from SALib.analyze import sobol

    with np.errstate(divide="ignore", invalid="ignore"):
        result = sobol.analyze(
            dict(problem),
            np.asarray(outputs, dtype=float),
            calc_second_order=False,
            num_resamples=num_resamples,
            conf_level=conf_level,
            print_to_console=False,
            seed=seed,
        )
    names = list(problem["names"])
    indices = {key: dict(zip(names, map(float, result[key]), strict=True)) for key in INDEX_KEYS}
    if not all(np.isfinite(list(values.values())).all() for values in indices.values()):
        raise ValueError(f"SALib returned non-finite Sobol indices: {indices}")
    return indices


def sobol_indices(
    columns: Mapping[str, np.ndarray],
    problem: Mapping[str, Any] | None,
    grouping: Grouping,
    *,
    metrics: Sequence[str] = FLIGHT_METRICS,
    seed: int = SOBOL_SEED,
) -> dict[str, Any]:
    """The "sobol" entry of stats.json (module docstring) of a flights table's columns."""
    document: dict[str, Any] = {
        "names": list(problem["names"]) if problem else [],
        "num_vars": int(problem["num_vars"]) if problem else 0,
        "seed": seed,
        "num_resamples": NUM_RESAMPLES,
        "conf_level": CONF_LEVEL,
        "reason": None,
        "indices": [],
        "skipped": [],
    }
    if not problem:
        document["reason"] = "campaign.json has no salib_problem"
        return document
    num_vars = document["num_vars"]
    for key, rows in grouping.groups(columns).items():
        order = design_order(columns["sample"][rows], num_vars)
        for metric in (m for m in metrics if m in columns):
            entry = grouping.head(key) | {"metric": metric}
            if isinstance(order, str):
                document["skipped"].append(entry | {"reason": order})
                continue
            outputs = np.asarray(columns[metric], dtype=float)[rows[order]]
            reason = output_problem(outputs, num_vars)
            if reason is not None:
                document["skipped"].append(entry | {"reason": reason})
                continue
            indices = first_and_total(problem, outputs, seed=seed)
            document["indices"].append(entry | {"n": len(outputs)} | indices)
    return document
