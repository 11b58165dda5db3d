"""A campaign's rows: one per flight, made where it flew (finish_row) from what it gave.

finish_row is the finish the campaign hands to the flight executor (scenarios/executor/): a
flight that completed, aborted or diverged is a row with that status, its message and its
metrics; a flight that raised, or whose workers kept dying, is a `failed` row saying why.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from quadcosim.scenarios.campaign.plan import PlannedFlight
from quadcosim.scenarios.executor.landed import FlightLost
from quadcosim.scenarios.flight.metrics import METRIC_NAMES, TIMING_METRICS

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult

FAILED = "failed"
"""A row's status when the flight raised (not a flight that aborted or diverged)."""
IDENTITY_COLUMNS = ("key", "scenario", "controller", "sample", "seed")
OUTCOME_COLUMNS = ("status", "message")
WORKER_COLUMN = "worker"
VARYING_COLUMNS = (WORKER_COLUMN, *TIMING_METRICS)
"""Columns that differ from run to run of the same flight (who flew it and how fast)."""


def finish_row(flight: PlannedFlight, flown: RunResult | Exception, worker: str) -> dict[str, Any]:
    """The row of a flight flown by `worker`: its result's, or a `failed` row for an error."""
    if isinstance(flown, FlightLost):
        return flight_row(flight, FAILED, str(flown), {}, worker)
    if isinstance(flown, Exception):
        return flight_row(flight, FAILED, f"{type(flown).__name__}: {flown}", {}, worker)
    return flight_row(flight, flown.status, flown.message, flown.metrics, worker)


def flight_row(
    flight: PlannedFlight,
    status: str,
    message: str,
    metrics: dict[str, float],
    worker: str,
) -> dict[str, Any]:
    """One row of flights.parquet: identity, factor values as flown, outcome, every metric
    (NaN where a metric does not apply or the flight failed), the worker."""
    row: dict[str, Any] = {
        "key": flight.key,
        "scenario": flight.scenario_name,
        "controller": flight.controller,
        "sample": flight.sample,
        "seed": flight.seed,
        **{key: float(value) for key, value in flight.factors.items()},
        "status": status,
        "message": message,
    }
    for name in METRIC_NAMES:
        row[name] = float(metrics.get(name, math.nan))
    row[WORKER_COLUMN] = worker
    return row


def same_outcome(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two rows are the same flight with the same outcome, bit for bit (NaN equal to
    NaN), in every column but VARYING_COLUMNS: the check that serial, pool and cluster agree."""
    keys = a.keys() - set(VARYING_COLUMNS)
    if keys != b.keys() - set(VARYING_COLUMNS):
        return False
    return all(a[k] == b[k] or (_is_nan(a[k]) and _is_nan(b[k])) for k in keys)


def _is_nan(value: object) -> bool:
    return isinstance(value, float) and math.isnan(value)
