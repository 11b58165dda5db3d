"""The campaign's results table, DIR/flights.parquet: a dataset folder of part files.

Rows are buffered and written as a new part file every `flush_rows` rows or `flush_s` seconds,
each part written to a temporary name and renamed into place, so a campaign killed at any moment
leaves only whole, readable parts: every flight it finished before the last flush is kept, and
`--resume` flies the rest. Parts are never rewritten; a flight appears in exactly one part
(resume skips the keys already stored).
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.rows import (
    IDENTITY_COLUMNS,
    OUTCOME_COLUMNS,
    WORKER_COLUMN,
)
from quadcosim.scenarios.flight.metrics import METRIC_NAMES

TABLE_FOLDER = "flights.parquet"
PART_GLOB = "part-*.parquet"
DEFAULT_FLUSH_ROWS = 64
DEFAULT_FLUSH_S = 2.0


def row_schema(factor_keys: Sequence[str]) -> pa.Schema:
    """The columns of flights.parquet for a campaign with these factors (docs/campaigns.md)."""
    fields = [
        pa.field("key", pa.string()),
        pa.field("scenario", pa.string()),
        pa.field("controller", pa.string()),
        pa.field("sample", pa.int64()),
        pa.field("seed", pa.int64()),
        *(pa.field(key, pa.float64()) for key in factor_keys),
        *(pa.field(name, pa.string()) for name in OUTCOME_COLUMNS),
        *(pa.field(name, pa.float64()) for name in METRIC_NAMES),
        pa.field(WORKER_COLUMN, pa.string()),
    ]
    assert [f.name for f in fields[: len(IDENTITY_COLUMNS)]] == list(IDENTITY_COLUMNS)
    return pa.schema(fields)


def read_table(folder: Path) -> pa.Table:
    """Every stored row of DIR/flights.parquet (an empty table if there are none).

    Raises InputError naming the part file that is not a readable part of this table."""
    parts = sorted((Path(folder) / TABLE_FOLDER).glob(PART_GLOB))
    tables = []
    for part in parts:
        try:
            tables.append(pq.read_table(part))
        except (OSError, pa.ArrowInvalid) as error:
            raise InputError(f"{part}: not a readable results part ({error})") from None
    if not tables:
        return pa.table({})
    try:
        return pa.concat_tables(tables, promote_options="default")
    except pa.ArrowInvalid as error:
        raise InputError(
            f"{folder / TABLE_FOLDER}: parts with different columns ({error})"
        ) from None


class FlightTable:
    """Appends rows to DIR/flights.parquet in whole part files (see the module docstring)."""

    def __init__(
        self,
        folder: Path,
        schema: pa.Schema,
        *,
        flush_rows: int = DEFAULT_FLUSH_ROWS,
        flush_s: float = DEFAULT_FLUSH_S,
    ) -> None:
        self.path = Path(folder) / TABLE_FOLDER
        self.schema = schema
        self.flush_rows, self.flush_s = flush_rows, flush_s
        self._pending: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self.rows_written = 0

    def stored_keys(self) -> set[str]:
        """The keys of the flights already in the table (what --resume skips)."""
        table = read_table(self.path.parent)
        return set(table.column("key").to_pylist()) if table.num_rows else set()

    def append(self, rows: Iterable[dict[str, Any]]) -> None:
        """Buffer rows; write a part when enough rows or time have gathered."""
        self._pending.extend(rows)
        due = time.monotonic() - self._last_flush >= self.flush_s
        if len(self._pending) >= self.flush_rows or (due and self._pending):
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one new part file (atomically: temporary name, rename)."""
        self._last_flush = time.monotonic()
        if not self._pending:
            return
        table = pa.Table.from_pylist(self._pending, schema=self.schema)
        self.path.mkdir(parents=True, exist_ok=True)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path / name)
        self.rows_written += len(self._pending)
        self._pending.clear()
