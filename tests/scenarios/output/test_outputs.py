"""Result files, the progress bar and the paper's data, on synthetic records (no flight)."""

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from quadcosim.scenarios.experiments import paper
from quadcosim.scenarios.flight.flight_record import RECORD_FIELDS, FlightRecord
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.scenarios.flight.record_fields import markdown_table
from quadcosim.scenarios.output.outputs import (
    RESULT_KEYS,
    TRAJECTORY_COLUMNS,
    json_safe,
    read_result_json,
    read_trajectory_csv,
    result_document,
    write_json,
    write_trajectory_csv,
)
from quadcosim.scenarios.output.progress_bar import ProgressBar, render_bar


def synthetic_record(steps: int, completed: int, seed: int = 7) -> FlightRecord:
    rng = np.random.default_rng(seed)
    record = FlightRecord(steps)
    for name in record.array_names():
        array = getattr(record, name)
        if name == "mpc_triggered":
            array[:] = rng.random(steps) < 0.4
        else:
            array[...] = rng.normal(scale=3.0, size=array.shape)
    record.time_s[:] = np.arange(steps) * 0.01
    record.alpha[::3] = np.nan  # "not applicable" entries survive the round trip
    record.completed_steps, record.status = completed, "completed"
    return record


PLANT = {"fmu": "/plants/My.fmu", "sha256": "ab" * 32, "ours": False}
TIMING = {"flight_computer": "stm32f405", "tasks": {"mpc": {"deadline_misses": 3}}}


def strict_json(text: str) -> object:
    def reject(constant: str) -> None:
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=reject)


def test_result_json_is_strict_json_with_every_key_and_nan_as_null(tmp_path) -> None:
    metrics = {name: float(i) for i, name in enumerate(METRIC_NAMES)}
    metrics["recovery_time_s"] = math.nan
    document = _document(metrics)
    path = write_json(document, tmp_path / "result.json")
    data = strict_json(path.read_text(encoding="utf-8"))
    assert tuple(data) == RESULT_KEYS
    assert tuple(data["metrics"]) == METRIC_NAMES
    assert data["metrics"]["recovery_time_s"] is None
    assert data["metrics"]["rmse_m"] == metrics["rmse_m"]
    back = read_result_json(path)
    assert math.isnan(back["metrics"]["recovery_time_s"])
    assert (back["seed"], back["steps"], back["duration_s"]) == (4, 2000, 20.0)
    assert back["plant"] == PLANT and back["timing"] == TIMING


def test_a_result_json_from_before_the_plant_key_reads_with_plant_none(tmp_path) -> None:
    document = _document({name: 1.0 for name in METRIC_NAMES})
    del document["plant"], document["timing"]
    back = read_result_json(write_json(document, tmp_path / "result.json"))
    assert back["plant"] is None and back["timing"] is None
    del document["steps"]
    with pytest.raises(ValueError, match="missing keys steps"):
        read_result_json(write_json(document, tmp_path / "result.json"))


def test_result_document_rejects_missing_metrics() -> None:
    with pytest.raises(ValueError, match="rmse_m"):
        _document({"rmse_x_m": 1.0})


def _document(metrics: dict[str, float]) -> dict:
    identity = dict(scenario="figure8", controller="pid", transport="inproc", version="1.2.3")
    ending = dict(status="completed", message="after 2000 steps (20 s)")
    return result_document(
        **identity,
        **ending,
        metrics=metrics,
        seed=4,
        duration_s=20.0,
        steps=2000,
        plant=PLANT,
        timing=TIMING,
    )


def test_json_safe_tells_not_applicable_from_not_finite() -> None:
    data = json_safe(
        {
            "a": [math.nan, 1.5, np.float64(math.inf)],
            "b": np.int64(3),
            "c": (np.bool_(True), -math.inf),
        }
    )
    assert data == {"a": [None, 1.5, "inf"], "b": 3, "c": [True, "-inf"]}
    assert float("inf") == math.inf and float("-inf") == -math.inf  # what read_result_json uses


def test_trajectory_csv_round_trips_the_completed_steps(tmp_path) -> None:
    record = synthetic_record(steps=40, completed=25)
    path = write_trajectory_csv(record, tmp_path / "trajectory.csv")
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].split(",") == list(TRAJECTORY_COLUMNS)
    assert len(lines) == 1 + 25
    back = read_trajectory_csv(path)
    assert back.completed_steps == 25
    for name in record.array_names():
        expected, actual = getattr(record, name)[:25], getattr(back, name)
        if name == "mpc_triggered":
            np.testing.assert_array_equal(actual, expected)
        else:
            np.testing.assert_allclose(actual, expected, rtol=1e-9, atol=1e-12, err_msg=name)


def test_trajectory_csv_of_an_empty_flight_has_only_the_header(tmp_path) -> None:
    path = write_trajectory_csv(synthetic_record(steps=5, completed=0), tmp_path / "t.csv")
    assert path.read_text(encoding="utf-8").splitlines() == [",".join(TRAJECTORY_COLUMNS)]
    assert read_trajectory_csv(path).completed_steps == 0


def test_the_header_and_the_docs_table_are_the_record_fields() -> None:
    assert TRAJECTORY_COLUMNS == tuple(c for field in RECORD_FIELDS for c in field.csv_columns)
    docs = (Path(__file__).resolve().parents[3] / "docs" / "experiments.md").read_text("utf-8")
    table = docs.split("<!-- trajectory-columns -->\n", 1)[1].split("\n<!-- /trajectory", 1)[0]
    stale = "docs/experiments.md: paste markdown_table(RECORD_FIELDS) between the markers"
    assert table == markdown_table(RECORD_FIELDS), stale


def test_reading_a_foreign_csv_names_the_file(tmp_path) -> None:
    path = tmp_path / "other.csv"
    path.write_text("time_s,x_m,speed\n0,0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"other\.csv.*speed"):
        read_trajectory_csv(path)


def test_progress_bar_off_a_terminal_writes_one_line_per_flight() -> None:
    stream = io.StringIO()
    bar = ProgressBar(3, stream, interactive=False)
    for label in ("figure8/pid", "figure8/mpc", "mismatch/pid"):
        callback = bar.flight(label)
        for step in range(1, 201):
            callback(step, 200)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert [line.split("] ")[1] for line in lines] == [
        "flight 1/3 figure8/pid  step 200/200",
        "flight 2/3 figure8/mpc  step 200/200",
        "flight 3/3 mismatch/pid  step 200/200",
    ]
    with pytest.raises(ValueError, match="already started"):
        bar.flight("one too many")


def test_progress_bar_on_a_terminal_redraws_at_most_once_per_cell() -> None:
    stream = io.StringIO()
    bar = ProgressBar(1, stream, width=10, interactive=True)
    callback = bar.flight("figure8/pid")
    for step in range(1, 1001):
        callback(step, 1000)
    text = stream.getvalue()
    assert text.count("\r") <= 11
    assert text.endswith("[##########] flight 1/1 figure8/pid  step 1000/1000\n")
    assert render_bar(3, 10, width=10) == "[###.......]"


def test_paper_derived_numbers_agree_with_its_raw_numbers() -> None:
    for controller in paper.CONTROLLERS:
        nominal = paper.paper_value("figure8", controller, "rmse_m")
        mismatch = paper.paper_value("mismatch", controller, "rmse_m")
        stated = paper.paper_value("mismatch", controller, "degradation_pct")
        assert paper.relative_change_pct(mismatch, nominal) == pytest.approx(stated, abs=0.06)
    parallel = paper.paper_value("figure8", "parallel", "rmse_m")
    for controller in ("pid", "mpc", "cascade"):
        theirs = paper.paper_value("figure8", controller, "rmse_m")
        stated = paper.paper_value("figure8", controller, "parallel_rmse_reduction_pct")
        assert (theirs - parallel) / theirs * 100.0 == pytest.approx(stated, abs=0.06)
    # (The paper's axes 0.039/0.054/0.033 give an RMS over axes of 0.043, not its 0.047:
    # its composite is not reproducible from its own per-axis numbers; docs/experiments.md.)
    assert paper.paper_value("figure8", "pid", "rmse_x_m") is None


def lookup_with(**parallel_metrics: float) -> dict:
    base = {name: 1.0 for name in METRIC_NAMES}
    lookup = {
        (s, c): dict(base)
        for s in ("figure8", "pulse-wind", "continuous-wind", "mismatch")
        for c in paper.CONTROLLERS
    }
    for (_, controller), metrics in lookup.items():
        if controller == "parallel":
            metrics.update(parallel_metrics)
            metrics["rmse_m"] = parallel_metrics.get("rmse_m", 0.5)
    return lookup


def test_goals_are_met_only_at_or_below_the_limit_and_unrounded() -> None:
    outcomes = paper.evaluate_goals(
        lookup_with(
            rmse_m=0.0471, mpc_trigger_rate=0.40, recovery_time_s=math.nan, peak_deviation_m=0.2
        ),
        ("figure8", "mismatch"),
    )
    by_text = {o.text: o for o in outcomes}
    assert by_text["parallel composite RMSE, nominal figure-8"].met is False
    assert by_text["parallel composite RMSE, model mismatch"].met is True
    assert by_text["parallel MPC trigger rate, nominal figure-8"].met is True
    recovery = by_text["parallel recovery time after the pulse"]
    assert recovery.met is False and "never recovered" in recovery.measured
    assert by_text[paper.BEST_GOAL_TEXT].met is True
    assert paper.verdict(recovery) == "not reached"


def test_best_goal_names_who_beats_parallel_and_missing_flights() -> None:
    lookup = lookup_with(rmse_m=1.5)
    outcome = paper.evaluate_best_goal(lookup, ("figure8",))
    assert outcome.met is False and "figure8: pid 1.0000 m < parallel 1.5000 m" in outcome.measured
    del lookup[("mismatch", "mpc")]
    missing = paper.evaluate_best_goal(lookup, ("mismatch",))
    assert missing.met is None and paper.verdict(missing) == "not evaluated"
