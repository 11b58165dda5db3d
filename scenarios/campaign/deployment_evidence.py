"""The deployment campaigns' statistics: per group medians with CIs, paired effects (issue 20).

From a run of `deployment` (flight computers ideal, stm32h743, stm32f405 × the paper's
scenarios and controllers) and of `deployment-mpc` (the MPC's arms on stm32f405): every
statistic is over the paired samples (sample i: the same vehicle and the same wind on every
target and in every arm); medians with bootstrap 95 % CIs, paired differences with the
Wilcoxon signed-rank p, Holm-corrected over each family (scenarios/campaign/estimates.py,
paired_tests.py). tools/deployment_results.py stores them and renders docs/controllers.md.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.registry import FLIGHT_COMPUTER_NAMES
from quadcosim.scenarios.campaign.campaign_folder import read_campaign, read_flights
from quadcosim.scenarios.campaign.estimates import median_and_ci
from quadcosim.scenarios.campaign.paired_tests import holm, paired_test
from quadcosim.scenarios.campaign.row_groups import columns_of

TARGETS = ("ideal", "stm32h743", "stm32f405")
"""The deployment campaign's flight computers, from no compute time to the slowest core."""
CHALLENGERS = {
    "parallel": ("pid", "mpc", "cascade"),
    "parallel-of": ("pid", "mpc-of", "cascade-of"),
}
BASE_ARM = "osqp"
"""The deployment-mpc arm the others are compared with: the default MPC."""
METRICS = ("rmse_m", "deadline_miss_fraction", "command_response_ms_p99")


def _summary(values: np.ndarray) -> list[float | None]:
    """[median, CI low, CI high] of the finite values, None where undefined."""
    return [None if np.isnan(v) else v for v in median_and_ci(values)]


def _flights(columns: Mapping[str, np.ndarray]) -> dict[str, int]:
    statuses, counts = np.unique(columns["status"].astype(str), return_counts=True)
    return {"total": int(len(columns["status"]))} | dict(
        zip(statuses.tolist(), counts.tolist(), strict=True)
    )


def _group(columns: Mapping[str, np.ndarray], mask: np.ndarray) -> dict[str, Any]:
    """The statistics of one group's rows, in sample order."""
    order = np.argsort(columns["sample"][mask])
    group: dict[str, Any] = {
        "n": int(mask.sum()),
        "diverged": int(np.sum(columns["status"][mask] == "diverged")),
        "samples": columns["sample"][mask][order].tolist(),
    }
    for metric in METRICS:
        values = np.asarray(columns[metric][mask], dtype=float)[order]
        group[metric] = _summary(values)
        group[f"{metric}_values"] = values
    return group


def _paired(a: Mapping[str, Any], b: Mapping[str, Any], metric: str) -> dict[str, Any]:
    """Paired test of a − b on the samples both flew."""
    common = sorted(set(a["samples"]) & set(b["samples"]))
    pick = {
        name: np.array([g[f"{metric}_values"][g["samples"].index(s)] for s in common])
        for name, g in (("a", a), ("b", b))
    }
    test = paired_test(pick["a"], pick["b"])
    return test | {"ci95": None if test["ci95"] is None else list(test["ci95"])}


def _with_holm(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    for record, p in zip(records, holm([r["p"] for r in records]), strict=True):
        record["p_holm"] = p
    return records


def deployment_statistics(folder: Path) -> dict[str, Any]:
    """Groups (scenario, controller, target), the target's and the architectures' paired
    effects on the RMSE, from a run of `deployment`."""
    document = read_campaign(folder)
    columns = columns_of(read_flights(folder, document))
    spec = document["campaign"]
    target = np.array([FLIGHT_COMPUTER_NAMES[int(v)] for v in columns["flight_computer"]])
    groups = {}
    for scenario in spec["scenarios"]:
        for controller in spec["controllers"]:
            for name in TARGETS:
                mask = (
                    (columns["scenario"] == scenario)
                    & (columns["controller"] == controller)
                    & (target == name)
                )
                groups[(scenario, controller, name)] = _group(columns, mask)
    effect = _with_holm(
        [
            {"scenario": s, "controller": c, "target": t}
            | _paired(groups[(s, c, t)], groups[(s, c, "ideal")], "rmse_m")
            for s in spec["scenarios"]
            for c in spec["controllers"]
            for t in TARGETS[1:]
        ]
    )
    architecture = _with_holm(
        [
            {"scenario": s, "target": t, "a": a, "b": b}
            | _paired(groups[(s, a, t)], groups[(s, b, t)], "rmse_m")
            for a, others in CHALLENGERS.items()
            for b in others
            for s in spec["scenarios"]
            for t in TARGETS
        ]
    )
    best = []
    for t in TARGETS:
        for s in spec["scenarios"]:
            ranked = sorted(spec["controllers"], key=lambda c: median_rmse(groups[(s, c, t)]))
            pair = {"target": t, "scenario": s, "a": ranked[0], "b": ranked[1]}
            best.append(
                pair | _paired(groups[(s, ranked[0], t)], groups[(s, ranked[1], t)], "rmse_m")
            )
    return {
        "description": spec["description"],
        "samples": spec["samples"],
        "best": _with_holm(best),
        "scenarios": spec["scenarios"],
        "controllers": spec["controllers"],
        "flights": _flights(columns),
        "groups": [
            {"scenario": s, "controller": c, "target": t} | g for (s, c, t), g in groups.items()
        ],
        "target_effect": effect,
        "architecture": architecture,
    }


def mpc_statistics(folder: Path) -> dict[str, Any]:
    """Groups (scenario, arm, controller) and each arm's paired effect against BASE_ARM on the
    RMSE and the deadline misses, from a run of `deployment-mpc` (arm: the scenario file's
    name after its scenario's, e.g. figure8-daqp-np10 -> daqp-np10)."""
    document = read_campaign(folder)
    columns = columns_of(read_flights(folder, document))
    spec = document["campaign"]
    groups = {}
    for location in spec["scenarios"]:
        scenario, arm = split_arm(Path(location).stem)
        for controller in spec["controllers"]:
            mask = (columns["scenario"] == location) & (columns["controller"] == controller)
            groups[(scenario, arm, controller)] = _group(columns, mask)
    paired = _with_holm(
        [
            {"scenario": s, "arm": arm, "controller": c, "metric": metric}
            | _paired(groups[(s, arm, c)], groups[(s, BASE_ARM, c)], metric)
            for (s, arm, c) in groups
            if arm != BASE_ARM
            for metric in ("rmse_m", "deadline_miss_fraction")
        ]
    )
    return {
        "description": spec["description"],
        "samples": spec["samples"],
        "flights": _flights(columns),
        "groups": [
            {"scenario": s, "arm": a, "controller": c} | g for (s, a, c), g in groups.items()
        ],
        "paired": paired,
    }


def split_arm(name: str) -> tuple[str, str]:
    for arm in ("osqp", "daqp"):
        head, found, tail = name.partition(f"-{arm}")
        if found:
            return head, arm + tail
    raise ValueError(f"{name}: not a deployment-mpc scenario (SCENARIO-osqp..., SCENARIO-daqp...)")


def median_rmse(group: Mapping[str, Any]) -> float:
    """A group's median RMSE (inf when it has none: ranked last)."""
    median = group["rmse_m"][0]
    return float("inf") if median is None else median
