"""Sobol indices of a campaign on SALib's Saltelli design (scenarios/campaign/sobol_indices.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.scenarios.campaign import sobol_indices as sobol
from quadcosim.scenarios.campaign import stats_document as stats
from quadcosim.scenarios.campaign.row_groups import Grouping
from quadcosim.scenarios.flight.metrics import METRIC_NAMES

ISHIGAMI = {"num_vars": 3, "names": ["x1", "x2", "x3"], "bounds": [[-math.pi, math.pi]] * 3}
ISHIGAMI_S1 = {"x1": 0.3139, "x2": 0.4424, "x3": 0.0}
ISHIGAMI_ST = {"x1": 0.5576, "x2": 0.4424, "x3": 0.2437}
LINEAR = {"num_vars": 2, "names": ["plant.mass_scale", "seed"], "bounds": [[0.8, 1.2], [0, 1]]}


def ishigami(x: np.ndarray) -> np.ndarray:
    return np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def design(problem: dict, n: int) -> np.ndarray:
    from SALib.sample import sobol as saltelli  # here: SALib costs collection ~0.5 s of CPU

    return saltelli.sample(problem, n, calc_second_order=False, seed=3)


def columns(outputs_by_group: dict[tuple[str, str], np.ndarray], shuffle: bool = True) -> dict:
    """Flights table columns: one row per (group, sample), rows shuffled as a pool writes them."""
    parts = {name: [] for name in ("scenario", "controller", "sample", "status", *METRIC_NAMES)}
    for (scenario, controller), outputs in outputs_by_group.items():
        for sample, value in enumerate(outputs):
            parts["scenario"].append(scenario)
            parts["controller"].append(controller)
            parts["sample"].append(sample)
            parts["status"].append("completed" if np.isfinite(value) else "failed")
            for metric in METRIC_NAMES:
                parts[metric].append(value if metric == "rmse_m" else math.nan)
    order = np.random.default_rng(0).permutation(len(parts["sample"])) if shuffle else None
    return {
        name: np.asarray(values if order is None else [values[i] for i in order])
        for name, values in parts.items()
    }


def test_ishigami_indices_are_the_known_ones_within_salib_confidence():
    outputs = ishigami(design(ISHIGAMI, 1024))
    result = sobol.sobol_indices(
        columns({("s", "a"): outputs}),
        ISHIGAMI,
        Grouping(("s",), ("a",)),
        metrics=["rmse_m"],
    )
    (record,) = result["indices"]
    assert record["n"] == 1024 * 5
    for name in ISHIGAMI["names"]:
        assert record["S1"][name] == pytest.approx(ISHIGAMI_S1[name], abs=record["S1_conf"][name])
        assert record["ST"][name] == pytest.approx(ISHIGAMI_ST[name], abs=record["ST_conf"][name])
    assert record["ST"]["x1"] > record["S1"]["x1"] + 0.1  # x1 acts through x3 too


def test_a_linear_metric_is_driven_by_its_big_term_and_rows_follow_the_sample_index():
    x = design(LINEAR, 256)
    outputs = 3.0 * x[:, 0] + 0.03 * x[:, 1]
    shuffled = sobol.sobol_indices(columns({("s", "a"): outputs}), LINEAR, Grouping(("s",), ("a",)))
    ordered = sobol.sobol_indices(
        columns({("s", "a"): outputs}, shuffle=False), LINEAR, Grouping(("s",), ("a",))
    )
    assert shuffled == ordered
    (record,) = shuffled["indices"]
    assert record["metric"] == "rmse_m"
    # var(3·mass) = 9·0.4²/12 and var(0.03·seed) = 0.0009/12: S1 ≈ 0.9994 and 0.0006
    assert record["S1"]["plant.mass_scale"] == pytest.approx(0.9994, abs=0.02)
    assert record["ST"]["seed"] == pytest.approx(0.0006, abs=0.001)
    assert record["S1"]["plant.mass_scale"] > 10 * record["ST"]["seed"]


def test_groups_that_cannot_be_analysed_are_skipped_with_the_reason():
    x = design(LINEAR, 16)
    good = 3.0 * x[:, 0]
    with_nan = good.copy()
    with_nan[7] = math.nan
    result = sobol.sobol_indices(
        columns(
            {
                ("s", "good"): good,
                ("s", "nan"): with_nan,
                ("s", "constant"): np.full(len(good), 0.01),
                ("s", "short"): good[:-3],
            }
        ),
        LINEAR,
        Grouping(("s",), ("good", "nan", "constant", "short")),
        metrics=["rmse_m"],
    )
    assert [r["controller"] for r in result["indices"]] == ["good"]
    reasons = {r["controller"]: r["reason"] for r in result["skipped"]}
    assert reasons["nan"].startswith("1 of 64 flights have no finite value")
    assert reasons["constant"].startswith("constant output")
    assert reasons["short"].startswith("incomplete design")


def test_an_output_constant_on_the_base_samples_is_skipped():
    outputs = np.zeros(4 * 8)
    outputs[1::4] = np.arange(8.0)  # only the AB rows vary
    assert "base samples" in sobol.output_problem(outputs, 2)


def test_stats_json_holds_sobol_only_for_a_sobol_campaign():
    x = design(LINEAR, 8)
    table = columns({("s", "a"): 3.0 * x[:, 0], ("s", "b"): 3.0 * x[:, 0] + x[:, 1]})
    spec = {"campaign": {"scenarios": ["s"], "controllers": ["a", "b"], "factors": []}}
    fast = {"n_resamples": 200}
    assert "sobol" not in stats.campaign_stats(table, spec, **fast)
    spec["campaign"]["sampling"] = "sobol"
    spec["salib_problem"] = LINEAR
    document = stats.campaign_stats(table, spec, **fast)["sobol"]
    assert [(r["controller"], r["metric"]) for r in document["indices"]] == [
        ("a", "rmse_m"),
        ("b", "rmse_m"),
    ]
    assert {r["reason"] for r in document["skipped"]} == {"32 of 32 flights have no finite value"}
    spec["salib_problem"] = None
    no_problem = stats.campaign_stats(table, spec, **fast)["sobol"]
    assert no_problem["reason"] == "campaign.json has no salib_problem"
    assert no_problem["indices"] == []
