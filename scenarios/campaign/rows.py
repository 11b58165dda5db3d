"""A campaign's rows: one per flight, made where it flew (finish_row), and their columns.

finish_row is the finish the campaign hands to the flight executor (scenarios/executor/): a
flight that completed, aborted or diverged is a row with that status, its message and its
metrics; a flight that raised is a `failed` row saying why. A flight the machinery lost (its
worker processes kept dying, the Dask cluster gave up on it or lost its scheduler) is a
`not flown` row, which the campaign counts but never stores: `--resume` flies it again.

row_columns is the one declaration of flights.parquet's columns: each column's name, type and
the values it may hold. The table's parquet schema (journal.py), the checks of every part read
back (row_check.py) and the docs' column list all come from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from quadcosim.limits import Limit
from quadcosim.registry import ALL_CONTROLLER_NAMES
from quadcosim.scenarios.campaign.factors import FACTOR_TARGETS
from quadcosim.scenarios.campaign.plan import PlannedFlight
from quadcosim.scenarios.executor.landed import FlightLost
from quadcosim.scenarios.flight.flight_record import ABORTED, COMPLETED, DIVERGED, FAILED
from quadcosim.scenarios.flight.metrics import METRIC_LIMITS, METRIC_NAMES, TIMING_METRICS
from quadcosim.timing.task_stats import DEPLOYMENT_METRICS, deployment_metrics

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult

NOT_FLOWN = "not flown"
"""A row's status when the machinery lost the flight (FlightLost): never stored."""
STORED_STATUSES = (COMPLETED, ABORTED, DIVERGED, FAILED)
"""The statuses of the rows flights.parquet holds, in the order stats.json counts them."""
WORKER_COLUMN = "worker"
VARYING_COLUMNS = (WORKER_COLUMN, *TIMING_METRICS)
"""Columns that differ from run to run of the same flight (who flew it and how fast)."""
KEY_PATTERN = "^[0-9a-f]{64}$"
"""A flight's key: the hex SHA-256 plan.py makes."""
STRING, INT64, FLOAT64 = "string", "int64", "double"
"""The column types (pyarrow's names for them)."""
INDEX = Limit(0.0, math.inf)
"""A sample's index or seed: a whole number >= 0."""


@dataclass(frozen=True)
class RowColumn:
    """One column of flights.parquet: its name, its type (STRING, INT64, FLOAT64) and the
    values it may hold. Every value is present (no null). A string column holds one of
    `choices` (empty: any string) matching `pattern` (None: any); a number column a value
    `limit` admits, a whole number if `whole`, or NaN where `missing` (a metric that does not
    apply, or a failed flight's)."""

    name: str
    dtype: str
    choices: tuple[str, ...] = ()
    pattern: str | None = None
    limit: Limit | None = None
    whole: bool = False
    missing: bool = False


DEPLOYMENT_COLUMNS = tuple(
    RowColumn(name, FLOAT64, limit=Limit(0.0, math.inf), missing=True)
    for name in DEPLOYMENT_METRICS
)
"""The flight's timing on its flight computer (task_stats.DEPLOYMENT_METRICS; NaN for a failed
flight). A table written before they existed reads them back as NaN (row_check)."""


def row_columns(
    factor_keys: Sequence[str],
    scenarios: Sequence[str] = (),
    controllers: Sequence[str] = ALL_CONTROLLER_NAMES,
) -> tuple[RowColumn, ...]:
    """The columns of flights.parquet for a campaign with these factors (docs/campaigns.md,
    "Columns of flights.parquet"), in order; scenarios and controllers: the names its rows may
    hold (scenarios empty: any)."""
    return (
        RowColumn("key", STRING, pattern=KEY_PATTERN),
        RowColumn("scenario", STRING, choices=tuple(scenarios)),
        RowColumn("controller", STRING, choices=tuple(controllers)),
        RowColumn("sample", INT64, limit=INDEX),
        RowColumn("seed", INT64, limit=INDEX),
        *(factor_column(key) for key in factor_keys),
        RowColumn("status", STRING, choices=STORED_STATUSES),
        RowColumn("message", STRING),
        *(
            RowColumn(name, FLOAT64, limit=METRIC_LIMITS[name], missing=True)
            for name in METRIC_NAMES
        ),
        *DEPLOYMENT_COLUMNS,
        RowColumn(WORKER_COLUMN, STRING),
    )


def factor_column(key: str) -> RowColumn:
    """A factor's column: its value as flown, within the key's range (docs/campaigns.md,
    "Factor keys")."""
    target = FACTOR_TARGETS[key]
    return RowColumn(key, FLOAT64, limit=target.limit, whole=target.integer)


def factor_keys_of(names: Sequence[str]) -> tuple[str, ...]:
    """The factor columns among a table's column names (those named by a factor key)."""
    return tuple(name for name in names if name in FACTOR_TARGETS)


def finish_row(flight: PlannedFlight, flown: RunResult | Exception, worker: str) -> dict[str, Any]:
    """The row of a flight flown by `worker`: its result's, a `failed` row for an error, a
    `not flown` row for a flight the machinery lost."""
    if isinstance(flown, FlightLost):
        return flight_row(flight, NOT_FLOWN, str(flown), {}, worker)
    if isinstance(flown, Exception):
        return flight_row(flight, FAILED, f"{type(flown).__name__}: {flown}", {}, worker)
    metrics = flown.metrics | deployment_metrics(flown.timing)
    return flight_row(flight, flown.status, flown.message, metrics, worker)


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
    for name in (*METRIC_NAMES, *DEPLOYMENT_METRICS):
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
