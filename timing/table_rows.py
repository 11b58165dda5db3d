"""A table's rows held as columns and made into tuples only when first read: the timeline of a
flight the compiled step flew (thousands of jobs and segments, timing/executive.py
Executive.adopt) costs nothing until a figure or a document reads it."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np


class TableRows(Sequence):
    """The rows of columns (arrays or lists of equal length) as tuples, in order; `labels`:
    column 0 holds indices into them (a task's index: its name); `absent`: a value of the
    columns at indices `nullable` that reads as None (a time not reached). Equal to any
    sequence of the same rows, hashable as the tuple of them."""

    def __init__(
        self,
        columns: Sequence[Any],
        labels: Sequence[str] | None = None,
        nullable: tuple[int, ...] = (),
        absent: int = -1,
    ) -> None:
        self._columns, self._labels = columns, labels
        self._nullable, self._absent = nullable, absent
        self._rows: tuple[tuple, ...] | None = None

    def rows(self) -> tuple[tuple, ...]:
        """Every row, made once."""
        if self._rows is None:
            columns = []
            for index, column in enumerate(self._columns):
                if index == 0 and self._labels is not None:
                    column = np.array(self._labels, dtype=object)[np.asarray(column)]
                elif index in self._nullable:
                    array = np.asarray(column)
                    column = np.where(array != self._absent, array.astype(object), None)
                columns.append(column.tolist() if isinstance(column, np.ndarray) else column)
            self._rows = tuple(zip(*columns, strict=True))
            self._columns = ()
        return self._rows

    def __len__(self) -> int:
        return len(self._rows) if self._rows is not None else len(self._columns[0])

    def __getitem__(self, index):  # type: ignore[override]
        return self.rows()[index]

    def __iter__(self) -> Iterator[tuple]:
        return iter(self.rows())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence):
            return NotImplemented
        return self.rows() == tuple(other)

    def __hash__(self) -> int:
        return hash(self.rows())

    def __repr__(self) -> str:
        return f"TableRows({len(self)} rows)"
