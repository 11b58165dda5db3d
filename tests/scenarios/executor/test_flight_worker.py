"""A FlightWorker: rows that do not depend on what the worker flew before; failures as rows."""

import dataclasses
import math

import pytest

from quadcosim.scenarios.campaign.rows import FAILED, finish_row, same_outcome
from quadcosim.scenarios.executor.flight_worker import FlightWorker
from quadcosim.scenarios.experiments.run import run_flight
from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS

CAMPAIGN = """
[campaign]
scenarios = ["figure8", "mismatch"]
controllers = ["pid", "mpc", "cascade", "parallel"]
samples = 2
duration_s = 1.5
[factors]
"plant.mass_scale" = { uniform = [0.9, 1.1], relative = true }
"""


def row_of(worker: FlightWorker, flight) -> dict:
    """The campaign's row of `flight` flown by `worker`."""
    return worker.fly_for(flight, finish_row)[0]


def test_a_row_does_not_depend_on_the_flights_before(kit, flights) -> None:
    reused = FlightWorker.from_kit(kit)
    try:
        rows_in_order = [row_of(reused, flight) for flight in flights]
        rows_reversed = [row_of(reused, flight) for flight in reversed(flights)][::-1]
    finally:
        reused.close()
    for flight, first, second in zip(flights, rows_in_order, rows_reversed, strict=True):
        fresh = FlightWorker.from_kit(kit)
        try:
            alone = row_of(fresh, flight)
        finally:
            fresh.close()
        assert first["status"] == "completed", first["message"]
        assert same_outcome(first, alone), (flight.scenario_name, flight.controller, flight.sample)
        assert same_outcome(second, alone), (flight.scenario_name, flight.controller, flight.sample)


def test_a_row_equals_the_flight_flown_by_run_flight(kit, flights) -> None:
    flight = next(f for f in flights if f.controller == "parallel")
    worker = FlightWorker.from_kit(kit)
    try:
        row = row_of(worker, flight)
    finally:
        worker.close()
    result = run_flight(flight.scenario, flight.controller)
    assert {m: row[m] for m in FLIGHT_METRICS} == pytest.approx(
        {m: result.metrics[m] for m in FLIGHT_METRICS}, abs=0.0, nan_ok=True
    )
    assert row["worker"] == worker.name
    assert row["plant.mass_scale"] == flight.factors["plant.mass_scale"]
    assert flight.scenario.plant.mass_scale == row["plant.mass_scale"]


def test_a_flight_that_raises_is_a_failed_row(kit, flights) -> None:
    broken = dataclasses.replace(flights[0], controller="no-such-controller")
    worker = FlightWorker.from_kit(kit)
    try:
        row = row_of(worker, broken)
        after = row_of(worker, flights[0])
    finally:
        worker.close()
    assert row["status"] == FAILED
    assert "no-such-controller" in row["message"]
    assert all(math.isnan(row[m]) for m in FLIGHT_METRICS)
    assert after["status"] == "completed"


def test_a_worker_refuses_a_kit_of_another_version(kit) -> None:
    other = dataclasses.replace(kit, version="0.0.0")
    with pytest.raises(RuntimeError, match="0.0.0"):
        FlightWorker.from_kit(other)
