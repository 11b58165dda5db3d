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
from typing import TYPE_CHECKING, Any

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.row_check import Part, check_unique, checked_part
from quadcosim.scenarios.campaign.rows import RowColumn, factor_keys_of, row_columns

if TYPE_CHECKING:
    import pyarrow as pa

TABLE_FOLDER = "flights.parquet"
PART_GLOB = "part-*.parquet"
DEFAULT_FLUSH_ROWS = 64
DEFAULT_FLUSH_S = 2.0


def arrow_schema(columns: Sequence[RowColumn]) -> pa.Schema:
    """The parquet schema of flights.parquet with these columns (rows.row_columns)."""
    import pyarrow as pa  # here: a command that stops at a bad input never loads pyarrow

    return pa.schema([pa.field(c.name, pa.type_for_alias(c.dtype)) for c in columns])


def part_paths(folder: Path) -> list[Path]:
    """DIR/flights.parquet's part files, oldest first (a part being written is not one)."""
    return sorted((Path(folder) / TABLE_FOLDER).glob(PART_GLOB))


def read_parts(folder: Path, columns: Sequence[RowColumn] | None = None) -> list[Part]:
    """Every part of DIR/flights.parquet with its rows, each checked (row_check.py) against
    `columns`; None: the columns of a flights table with the factors the part holds, and
    every part the same factors.

    Raises InputError naming the part file that is not a readable, valid part of the table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = []
    for path in part_paths(folder):
        try:
            table = pq.read_table(path)
            table.validate(full=True)  # e.g. text that is not UTF-8: parquet has no checksum
        except (OSError, pa.ArrowException) as error:
            raise InputError(f"{path}: not a readable results part ({error})") from None
        expected = columns or row_columns(factor_keys_of(table.column_names))
        rows = checked_part(path, table, expected).cast(arrow_schema(expected))
        parts.append((path, rows))
        if not parts[0][1].schema.equals(rows.schema):
            raise InputError(
                f"{path}: its columns are not those of {parts[0][0]} "
                f"({', '.join(parts[-1][1].column_names)})"
            )
    check_unique(parts, ("key",), "flight key")
    return parts


def read_table(folder: Path, columns: Sequence[RowColumn] | None = None) -> pa.Table:
    """Every stored row of DIR/flights.parquet as one table (read_parts)."""
    return joined(read_parts(folder, columns), columns)


def joined(parts: Sequence[Part], columns: Sequence[RowColumn] | None = None) -> pa.Table:
    """The rows of the parts as one table (no parts: an empty table of `columns`)."""
    if not parts:
        return arrow_schema(columns or row_columns(())).empty_table()
    import pyarrow as pa

    return pa.concat_tables([table for _, table in parts])


class FlightTable:
    """Appends rows to DIR/flights.parquet in whole part files (see the module docstring)."""

    def __init__(
        self,
        folder: Path,
        columns: Sequence[RowColumn],
        *,
        flush_rows: int = DEFAULT_FLUSH_ROWS,
        flush_s: float = DEFAULT_FLUSH_S,
    ) -> None:
        self.path = Path(folder) / TABLE_FOLDER
        self.schema = arrow_schema(columns)
        self.flush_rows, self.flush_s = flush_rows, flush_s
        self._pending: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self.rows_written = 0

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
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(self._pending, schema=self.schema)
        self.path.mkdir(parents=True, exist_ok=True)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.path / f".{name}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path / name)
        self.rows_written += len(self._pending)
        self._pending.clear()
