"""Campaign statistics on constructed data with known answers (scenarios/campaign/stats.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign import stats
from quadcosim.scenarios.metrics import FLIGHT_METRICS, METRIC_NAMES

FAST = {"n_resamples": 500}


def flights_table(rows: list[dict]) -> pa.Table:
    """A flights table in the runner's layout; metrics not given are NaN."""
    full = []
    for i, row in enumerate(rows):
        base = {
            "key": f"k{i}",
            "sample": 0,
            "seed": row.get("sample", 0),
            "status": "completed",
            "message": "",
            "worker": "w0",
        }
        full.append(base | {m: math.nan for m in METRIC_NAMES} | row)
    return pa.Table.from_pylist(full)


def campaign(controllers=("a", "b"), scenarios=("figure8",), factors=(), sampling="random"):
    return {
        "campaign": {
            "description": "test",
            "scenarios": list(scenarios),
            "controllers": list(controllers),
            "samples": 0,
            "sampling": sampling,
            "factors": list(factors),
        },
        "salib_problem": None,
        "version": "0",
        "started": "2024-01-01T00:00:00",
    }


DELAY = {"key": "link.delay_steps", "kind": "values", "params": [0, 2], "relative": False}


def test_a_shift_of_one_in_every_pair_gives_median_diff_one_and_a_tiny_p():
    a = np.random.default_rng(1).normal(0.3, 0.05, 20)
    result = stats.paired_test(a + 1.0, a)
    assert result["n"] == 20
    assert result["median_diff"] == pytest.approx(1.0)
    assert result["ci95"] == pytest.approx((1.0, 1.0))
    assert result["p"] < 1e-3


def test_all_zero_differences_give_p_one_without_a_warning():
    a = np.linspace(0.0, 1.0, 12)
    assert stats.paired_test(a, a.copy()) == {
        "n": 12,
        "median_diff": 0.0,
        "ci95": (0.0, 0.0),
        "p": 1.0,
    }


def test_pairs_with_a_missing_side_are_dropped():
    a = np.array([1.0, np.nan, 3.0, 4.0])
    b = np.array([0.0, 1.0, np.inf, 2.0])
    result = stats.paired_test(a, b)
    assert result["n"] == 2 and result["median_diff"] == pytest.approx(1.5)
    assert stats.paired_test([np.nan], [1.0]) == {
        "n": 0,
        "median_diff": None,
        "ci95": None,
        "p": None,
    }
    with pytest.raises(ValueError, match="equally long"):
        stats.paired_test([1.0, 2.0], [1.0])


def test_constant_data_has_its_value_as_ci_and_no_warning():
    summary = stats.summarise(np.full(15, 0.1))
    assert summary["mean"] == summary["median"] == 0.1
    assert summary["std"] == 0.0
    assert summary["mean_ci95"] == summary["median_ci95"] == (0.1, 0.1)


def test_non_finite_values_are_excluded_and_counted_and_n_below_two_has_no_ci():
    summary = stats.summarise([np.nan, 2.0, np.inf, np.nan])
    assert summary["n"] == 1 and summary["n_missing"] == 3
    assert summary["mean"] == summary["median"] == summary["p5"] == 2.0
    assert summary["std"] is None and summary["mean_ci95"] is None
    assert summary["median_ci95"] is None
    empty = stats.summarise([np.nan])
    assert empty["n"] == 0 and empty["n_missing"] == 1
    assert all(empty[k] is None for k in ("mean", "std", "median", "p5", "p95", "mean_ci95"))


def test_summary_values_and_a_seeded_ci_that_covers_the_mean():
    data = np.random.default_rng(2).normal(5.0, 1.0, 200)
    summary = stats.summarise(data, **FAST)
    assert summary["mean"] == pytest.approx(np.mean(data))
    assert summary["std"] == pytest.approx(np.std(data, ddof=1))
    assert summary["p5"] == pytest.approx(np.percentile(data, 5))
    low, high = summary["mean_ci95"]
    assert low < summary["mean"] < high
    assert high - low == pytest.approx(2 * 1.96 / math.sqrt(200), rel=0.25)
    assert stats.summarise(data, **FAST) == summary  # seeded: the same CI every time


def test_holm_matches_a_hand_computation():
    # sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, max(0.06, 0.04·1) = 0.06
    adjusted = stats.holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert stats.holm([None, 0.2, 0.6]) == [None, pytest.approx(0.4), pytest.approx(0.6)]
    assert stats.holm([0.9, 0.8]) == [1.0, 1.0]
    assert stats.holm([]) == []


def _paired_rows():
    """b = a + 0.004 on figure8 at both delays, c = a on hover; a failed flight of b."""
    rng = np.random.default_rng(3)
    rows = []
    for scenario in ("figure8", "hover"):
        for delay in (0.0, 2.0):
            base = rng.uniform(0.01, 0.02, 16)
            for sample in range(16):
                for controller, offset in (("a", 0.0), ("b", 0.004), ("c", 0.0)):
                    value = base[sample] + (offset if scenario == "figure8" else 0.0)
                    row = {
                        "scenario": scenario,
                        "controller": controller,
                        "sample": sample,
                        "link.delay_steps": delay,
                        "rmse_m": value,
                        "max_error_m": 2 * value,
                    }
                    if (scenario, controller, delay, sample) == ("hover", "b", 2.0, 5):
                        row |= {"status": "failed", "rmse_m": math.nan, "max_error_m": math.nan}
                    rows.append(row)
    return rows


def test_campaign_stats_groups_pairs_and_holm_families():
    table = flights_table(_paired_rows())
    document = stats.campaign_stats(
        table, campaign(("a", "b", "c"), ("figure8", "hover"), [DELAY]), **FAST
    )
    assert document["grid_factors"] == ["link.delay_steps"]
    assert document["flights"] == {
        "total": 192,
        "completed": 191,
        "aborted": 0,
        "diverged": 0,
        "failed": 1,
    }
    assert len(document["groups"]) == 2 * 2 * 3
    first = document["groups"][0]
    assert (first["scenario"], first["controller"], first["levels"]) == (
        "figure8",
        "a",
        {"link.delay_steps": 0.0},
    )
    failed = next(
        g
        for g in document["groups"]
        if (g["scenario"], g["controller"], g["levels"]["link.delay_steps"]) == ("hover", "b", 2.0)
    )
    assert failed["n_failed"] == 1 and failed["flights"] == 16
    assert failed["metrics"]["rmse_m"]["n"] == 15 and failed["metrics"]["rmse_m"]["n_missing"] == 1
    assert set(first["metrics"]) == set(METRIC_NAMES)

    paired = document["paired"]
    assert {r["metric"] for r in paired} == set(FLIGHT_METRICS)
    rmse = [r for r in paired if r["metric"] == "rmse_m"]
    assert len(rmse) == 2 * 2 * 3  # scenarios × levels × pairs (a-b, a-c, b-c)
    ab = next(r for r in rmse if (r["scenario"], r["a"], r["b"]) == ("figure8", "a", "b"))
    assert ab["median_diff"] == pytest.approx(-0.004) and ab["n"] == 16
    assert ab["p"] < 1e-3 and ab["p_holm"] < 0.05
    hover_b = [r for r in rmse if r["scenario"] == "hover" and r["levels"]["link.delay_steps"] == 2]
    assert {r["n"] for r in hover_b if "b" in (r["a"], r["b"])} == {15}
    assert [r["p_holm"] for r in rmse] == pytest.approx(stats.holm([r["p"] for r in rmse]))
    assert all(r["p"] is None and r["p_holm"] is None for r in paired if r["metric"] == "rmse_x_m")


def test_stats_json_is_strict_json(tmp_path):
    table = flights_table(_paired_rows())
    folder = tmp_path / "campaign"
    (folder / "flights.parquet").mkdir(parents=True)
    pq.write_table(table.slice(0, 100), folder / "flights.parquet" / "part-0000.parquet")
    pq.write_table(table.slice(100), folder / "flights.parquet" / "part-0001.parquet")
    (folder / "campaign.json").write_text(
        json.dumps(campaign(("a", "b", "c"), ("figure8", "hover"), [DELAY]))
    )
    path = stats.write_stats(folder)

    def refuse(constant):
        raise AssertionError(f"{constant} in stats.json")

    document = json.loads(path.read_text(), parse_constant=refuse)
    assert document["flights"]["total"] == 192
    assert "sobol" not in document
    assert document["groups"][0]["metrics"]["peak_deviation_m"]["mean"] is None


def test_reading_a_folder_that_is_not_a_campaign_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no flights table"):
        stats.write_stats(tmp_path)
    (tmp_path / "flights.parquet").mkdir()
    with pytest.raises(InputError, match="no campaign file"):
        stats.read_campaign(tmp_path)
    (tmp_path / "campaign.json").write_text(json.dumps(campaign()))
    with pytest.raises(InputError, match="no flight yet"):
        stats.write_stats(tmp_path)


def test_a_sample_flown_twice_is_an_input_error():
    rows = [{"scenario": "s", "controller": c, "sample": 0, "rmse_m": 1.0} for c in "aab"]
    with pytest.raises(InputError, match="more than once"):
        stats.campaign_stats(flights_table(rows), campaign())


def test_diverges_at_is_the_smallest_level_with_a_diverged_flight():
    rows = []
    for delay in (0.0, 1.0, 2.0, 4.0):
        for controller in ("a", "b"):
            status = "diverged" if controller == "a" and delay >= 2 else "completed"
            rows.append(
                {
                    "scenario": "s",
                    "controller": controller,
                    "link.delay_steps": delay,
                    "status": status,
                }
            )
    columns = stats.columns_of(flights_table(rows))
    records = stats.diverges_at(
        columns, scenarios=["s"], controllers=["a", "b"], grid_factors=["link.delay_steps"]
    )
    assert [(r["controller"], r["level"], r["max_level"], r["diverged"]) for r in records] == [
        ("a", 2.0, 4.0, 2),
        ("b", None, 4.0, 0),
    ]


def test_median_ci_width_per_scenario_and_controller():
    rows = [
        {"scenario": "s", "controller": "a", "sample": i, "rmse_m": 0.01 + 0.001 * i}
        for i in range(10)
    ]
    rows += [{"scenario": "s", "controller": "b", "sample": i, "rmse_m": 0.02} for i in range(10)]
    rows += [{"scenario": "s", "controller": "c", "sample": 0, "rmse_m": 0.02}]
    widths = stats.median_ci_width(flights_table(rows), "rmse_m", **FAST)
    assert set(widths) == {("s", "a"), ("s", "b"), ("s", "c")}
    assert 0.0 < widths[("s", "a")] < 0.009
    assert widths[("s", "b")] == 0.0
    assert widths[("s", "c")] == math.inf
    with pytest.raises(InputError, match="no metric"):
        stats.median_ci_width(flights_table(rows), "rmse")


def test_binned_medians_follow_a_line():
    x = np.linspace(0.0, 1.0, 100)
    centres, medians, lows, highs = stats.binned_median_ci(x, 2.0 * x, 5, **FAST)
    assert len(centres) == 5
    assert medians == pytest.approx(2.0 * centres)
    assert np.all(lows <= medians) and np.all(medians <= highs)
    one = stats.binned_median_ci(np.ones(3), [1.0, 2.0, np.nan], 5)
    assert len(one[0]) == 1 and one[1][0] == 1.5
    assert all(len(part) == 0 for part in stats.binned_median_ci([], [], 5))


@pytest.mark.parametrize(
    "differences",
    [
        [0.5, 0.5, 1.0, -0.25, 2.0, 0.5, -1.0, 3.0],  # ties
        [0.0, 0.1, 0.2, -0.3, 0.4, 0.0, 0.6, 0.7, 0.8, 0.9],  # zeros
        [0.0, 0.0, 1.0],
        [1.0, -2.0, 3.0, 4.0, 5.0, 6.0, -7.0, 8.0],  # no ties: scipy's exact test
        np.round(np.random.default_rng(4).normal(0.3, 1.0, 30), 1),  # ties, n > 13: asymptotic
    ],
)
def test_signed_rank_p_is_scipys_wilcoxon_p(differences):
    import scipy.stats

    expected = scipy.stats.wilcoxon(differences).pvalue
    assert stats.signed_rank_p(differences) == pytest.approx(expected, rel=1e-12)
