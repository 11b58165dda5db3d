"""Checking a flights table read back: every part's columns and values against rows.py's
row_columns, and no flight stored twice.

A results folder may be damaged (a disk, a copy cut short) or edited by hand; what reads it
back (`campaign report`, `--resume`, `--until-ci`) checks it here first, so no statistic is
computed over an impossible value and no flight is flown or counted twice. Every failure is one
InputError naming the part file, the row (0-based, as pandas and pyarrow number them) and the
column, with the value and the rule it breaks.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.rows import (
    DEPLOYMENT_COLUMNS,
    FLOAT64,
    INT64,
    STRING,
    RowColumn,
)

if TYPE_CHECKING:
    import pyarrow as pa

Part = tuple[Path, "pa.Table"]
"""A part file and its rows."""


def checked_part(path: Path, table: pa.Table, columns: Sequence[RowColumn]) -> pa.Table:
    """`table` (the rows of part file `path`) with its columns in row_columns' order, once it
    holds exactly `columns`, of their types, and only values they allow; InputError if not."""
    names = [column.name for column in columns]
    extra = [name for name in table.column_names if name not in names]
    if extra:
        raise InputError(f"{path}: column {extra[0]!r} is not a column of this flights table")
    if len(set(table.column_names)) != len(table.column_names):
        raise InputError(f"{path}: a column appears twice ({', '.join(table.column_names)})")
    table = _with_deployment_columns(table)
    for column in columns:
        if column.name not in table.column_names:
            raise InputError(f"{path}: no column {column.name!r}")
        _check_column(path, column, table.column(column.name))
    return table.select(names)


def _with_deployment_columns(table: pa.Table) -> pa.Table:
    """A part written before the deployment columns existed (none of them) with them as NaN."""
    import pyarrow as pa  # here: a command that stops at a bad input never loads pyarrow

    names = [column.name for column in DEPLOYMENT_COLUMNS]
    if any(name in table.column_names for name in names):
        return table
    for name in names:
        table = table.append_column(name, pa.array(np.full(table.num_rows, np.nan)))
    return table


def check_unique(parts: Sequence[Part], names: Sequence[str], what: str) -> None:
    """InputError naming both places when two rows of the parts agree in every column of
    `names` (what: those columns in words, e.g. "flight key")."""
    seen: dict[tuple, tuple[Path, int]] = {}
    for path, table in parts:
        values = zip(*(table.column(name).to_pylist() for name in names), strict=True)
        for row, value in enumerate(values):
            if value in seen:
                first, first_row = seen[value]
                shown = ", ".join(f"{n} {v!r}" for n, v in zip(names, value, strict=True))
                raise InputError(
                    f"{path}: row {row}: {what} stored twice ({shown}), first in {first} "
                    f"row {first_row}"
                )
            seen[value] = (path, row)


def _check_column(path: Path, column: RowColumn, values: pa.ChunkedArray) -> None:
    import pyarrow as pa

    expected = pa.type_for_alias(column.dtype)
    if values.type != expected:
        raise InputError(
            f"{path}: column {column.name!r} holds {values.type}, not {expected} "
            f"(docs/campaigns.md, 'Columns of flights.parquet')"
        )
    if values.null_count:
        row = int(np.flatnonzero(values.is_null().to_numpy(zero_copy_only=False))[0])
        raise InputError(f"{path}: row {row}: {column.name} is missing (null)")
    bad = _breaks(column, values)
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0])
        value = values[row].as_py()
        raise InputError(f"{path}: row {row}: {column.name} = {value!r}: {_rule(column, value)}")


def _breaks(column: RowColumn, values: pa.ChunkedArray) -> np.ndarray:
    """Which values break the column's rule (a boolean mask)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    if column.dtype == STRING:
        allowed = np.ones(len(values), dtype=bool)
        if column.choices:
            allowed &= _mask(pc.is_in(values, value_set=pa.array(column.choices, pa.string())))
        if column.pattern is not None:
            allowed &= _mask(pc.match_substring_regex(values, column.pattern))
        return ~allowed
    assert column.dtype in (INT64, FLOAT64) and column.limit is not None
    numbers = values.to_numpy().astype(float)
    allowed = column.limit.admits(numbers)
    if column.whole:
        allowed &= numbers == np.round(numbers)
    if column.missing:
        allowed |= np.isnan(numbers)
    return ~allowed


def _mask(values: pa.ChunkedArray) -> np.ndarray:
    return values.to_numpy(zero_copy_only=False).astype(bool)


def _rule(column: RowColumn, value: object) -> str:
    """The rule a value breaks, in words."""
    if column.choices and value not in column.choices:
        return f"must be one of {', '.join(column.choices)}"
    if column.pattern is not None and column.dtype == STRING:
        return f"must match the regular expression {column.pattern}"
    assert column.limit is not None and isinstance(value, int | float)
    rule = column.limit.violation(float(value))
    return rule if rule is not None else "must be a whole number"
