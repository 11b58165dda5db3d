"""Per-step record schemas: a record class declares its fields once; arrays and writer derive.

A per-step record (FlightRecord) subclasses PerStepRecord and declares each per-step field as
one class attribute, `position_m = RecordField(("x_m", "y_m", "z_m"), "m", "position")`, in
the order of its CSV columns. That class body is the only place a field is written:
PerStepRecord derives from it the class's FIELDS (declaration order), the arrays (one per field,
(steps,) for one column, (steps, width) for more; floats views of one table, bools their own
arrays), the step writer `record_step(step, *, <one keyword per field>)`, and, through
FIELDS, the CSV header (outputs.py) and the docs table (markdown_table).

Why class attributes, not a separate tuple: a field is then a real attribute of the class, so
`record.position_m` is visible to IDEs and type checkers (RecordField.__get__ types it as an
ndarray), while the list exists once. RecordField is a non-data descriptor: a record's own
array, set in its __dict__ at allocation, is found first, so reading it costs no more than a
plain attribute; on the class, `FlightRecord.position_m` is the RecordField itself.

Why the step writer is generated (as dataclasses generates __init__): simulate records 2000
steps a flight, and a writer written once for any fields (a loop over FIELDS, or itemgetters
on a **values dict) measured 2-4 µs a step slower than one list display assigned to the table
row, on a step of 50-150 µs. The generated writer is that list display, in declaration order,
with keyword-only parameters, so a missing or unknown field is Python's own TypeError naming
it; its 15-keyword call costs about 0.3 µs a step more than a row built in a hand-kept order.
"""

from __future__ import annotations

import keyword
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, overload

import numpy as np

FIELD_DTYPES = (float, bool)
RESERVED_NAMES = ("self", "step")
"""The step writer's own parameters: no field may take their names."""


@dataclass(frozen=True)
class RecordField:
    """One per-step field of a record: its CSV column names (one per array column, units in
    the names), its unit and meaning (for the docs), its dtype (float, filled with NaN, or
    bool, filled with False). `name` is the attribute it is declared as (set by Python)."""

    csv_columns: tuple[str, ...]
    unit: str
    meaning: str
    dtype: type = float
    name: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if not self.csv_columns:
            raise ValueError(f"a record field needs at least one CSV column ({self.meaning})")
        if self.dtype not in FIELD_DTYPES:
            raise ValueError(f"record field dtype must be float or bool, got {self.dtype!r}")

    @property
    def width(self) -> int:
        """Columns per step: 1 is an array of shape (steps,), more (steps, width)."""
        return len(self.csv_columns)

    def __set_name__(self, owner: type, name: str) -> None:
        object.__setattr__(self, "name", name)

    @overload
    def __get__(self, record: None, owner: type | None = None) -> RecordField: ...
    @overload
    def __get__(self, record: object, owner: type | None = None) -> np.ndarray: ...
    def __get__(self, record: object | None, owner: type | None = None) -> Any:
        if record is None:
            return self
        raise AttributeError(f"{type(record).__name__}.{self.name} is not allocated")


class PerStepRecord:
    """Base of a record whose per-step fields are RecordField class attributes (see module).

    Every subclass gets FIELDS (its fields, declaration order, a base's first) and record_step
    (the writer generated from them); call _allocate_arrays(steps) to make its arrays.
    """

    FIELDS: ClassVar[tuple[RecordField, ...]] = ()
    record_step: ClassVar[Callable[..., None]]
    _table: np.ndarray

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        fields: dict[str, RecordField] = {}  # a base's first; an override keeps its place
        for klass in reversed(cls.__mro__):
            fields.update((k, v) for k, v in vars(klass).items() if isinstance(v, RecordField))
        cls.FIELDS = tuple(fields.values())
        bad = [item.name for item in cls.FIELDS if not _usable_name(item.name)]
        if bad:
            raise ValueError(f"{cls.__name__}.{bad[0]}: not usable as a record field name")
        cls.record_step = _step_writer(cls.FIELDS)
        cls.record_step.__qualname__ = f"{cls.__qualname__}.record_step"

    def _allocate_arrays(self, steps: int) -> None:
        """Every field's array for `steps` steps: NaN (floats, views of one table) or False."""
        self._table = np.full((steps, _float_width(self.FIELDS)), np.nan)
        start = 0
        for item in self.FIELDS:
            if item.dtype is bool:
                array = np.zeros((steps, item.width) if item.width > 1 else steps, dtype=bool)
            else:
                stop = start + item.width
                array = self._table[:, start] if item.width == 1 else self._table[:, start:stop]
                start = stop
            setattr(self, item.name, array)

    def float_table(self) -> tuple[np.ndarray, dict[str, int]]:
        """The (steps, width) table every float field's array is a view of, and the column
        each float field starts at (for compiled code that writes whole rows)."""
        offsets, start = {}, 0
        for item in self.FIELDS:
            if item.dtype is not bool:
                offsets[item.name] = start
                start += item.width
        return self._table, offsets

    def _copy_rows_into(self, other: PerStepRecord, rows: slice) -> None:
        """Copy this record's rows `rows` of every field into `other`'s arrays (same fields)."""
        for item in self.FIELDS:
            getattr(other, item.name)[...] = getattr(self, item.name)[rows]


def _usable_name(name: str) -> bool:
    """A name the generated writer can take as a keyword parameter."""
    return name.isidentifier() and not keyword.iskeyword(name) and name not in RESERVED_NAMES


def _float_width(fields: tuple[RecordField, ...]) -> int:
    """Float columns per step: the width of the table the float arrays are views of."""
    return sum(item.width for item in fields if item.dtype is float)


def _step_writer(fields: tuple[RecordField, ...]) -> Callable[..., None]:
    """record_step(self, step, *, <one keyword per field>): the floats as one table row in
    declaration order, each bool into its array. A float field of one column takes a number,
    of more any sequence of floats (a list, e.g. ndarray.tolist(), is fastest); a bool field a
    bool (or a sequence of them)."""
    floats = [
        item.name if item.width == 1 else f"*{item.name}" for item in fields if item.dtype is float
    ]
    lines = [f"    self._table[step] = [{', '.join(floats)}]"]
    lines += [f"    self.{item.name}[step] = {item.name}" for item in fields if item.dtype is bool]
    keywords = "".join(f", {item.name}" for item in fields)
    signature = f"def record_step(self, step{', *' if fields else ''}{keywords}):"
    namespace: dict[str, Any] = {}
    exec("\n".join([signature, *lines]), namespace)  # names checked: _usable_name
    writer = namespace["record_step"]
    writer.__doc__ = _step_writer.__doc__
    return writer


def markdown_table(fields: tuple[RecordField, ...]) -> str:
    """The fields as a docs table: CSV columns, unit, meaning (docs/experiments.md)."""
    lines = ["| columns | unit | meaning |", "| --- | --- | --- |"]
    lines += [f"| `{', '.join(f.csv_columns)}` | {f.unit} | {f.meaning} |" for f in fields]
    return "\n".join(lines)
