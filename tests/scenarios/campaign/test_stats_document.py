"""stats.json of constructed flights tables (scenarios/campaign/stats_document.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow as pa
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign import stats_document as stats
from quadcosim.scenarios.campaign.paired_tests import holm
from quadcosim.scenarios.campaign.row_groups import Grouping, columns_of
from quadcosim.scenarios.campaign.runner import campaign_document
from quadcosim.scenarios.campaign.spec import campaign_from_toml
from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS, METRIC_NAMES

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
    assert [r["p_holm"] for r in rmse] == pytest.approx(holm([r["p"] for r in rmse]))
    assert all(r["p"] is None and r["p_holm"] is None for r in paired if r["metric"] == "rmse_x_m")


def test_stats_json_is_strict_json(tmp_path):
    table = flights_table(_paired_rows())
    document = stats.campaign_stats(table, campaign(("a", "b", "c"), ("figure8", "hover"), [DELAY]))
    path = stats.write_stats(tmp_path, document)

    def refuse(constant):
        raise AssertionError(f"{constant} in stats.json")

    document = json.loads(path.read_text(), parse_constant=refuse)
    assert document["flights"]["total"] == 192
    assert "sobol" not in document
    assert document["groups"][0]["metrics"]["peak_deviation_m"]["mean"] is None


def test_reading_a_folder_that_is_not_a_campaign_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no campaign file"):
        stats.write_stats(tmp_path)
    spec = campaign_from_toml(
        '[campaign]\nscenarios = ["hover"]\ncontrollers = ["pid"]\nsamples = 1'
    )
    (tmp_path / "campaign.json").write_text(json.dumps(campaign_document(spec)))
    with pytest.raises(InputError, match="no flights table"):
        stats.write_stats(tmp_path)
    (tmp_path / "flights.parquet").mkdir()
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
    columns = columns_of(flights_table(rows))
    records = stats.diverges_at(columns, Grouping(("s",), ("a", "b"), ("link.delay_steps",)))
    assert [(r["controller"], r["level"], r["max_level"], r["diverged"]) for r in records] == [
        ("a", 2.0, 4.0, 2),
        ("b", None, 4.0, 0),
    ]
