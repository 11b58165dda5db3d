"""FlightRecord: a step recorded by field name lands in the right named arrays."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.scenarios.flight.flight_record import RECORD_FIELDS, FlightRecord


def step_values(first: float, mpc_triggered: bool) -> dict[str, object]:
    """One keyword per field: consecutive numbers from `first`, in declaration order."""
    values: dict[str, object] = {}
    for field in RECORD_FIELDS:
        if field.dtype is bool:
            values[field.name] = mpc_triggered
            continue
        numbers = [first + i for i in range(field.width)]
        values[field.name] = numbers[0] if field.width == 1 else numbers
        first += field.width
    return values


def test_each_keyword_fills_its_array_and_the_floats_are_one_row_in_field_order() -> None:
    record = FlightRecord(3)
    values = step_values(0.5, True)
    record.record_step(1, **values)
    for field in RECORD_FIELDS:
        if field.dtype is bool:
            continue
        got = np.atleast_1d(getattr(record, field.name)[1])
        np.testing.assert_array_equal(got, np.atleast_1d(values[field.name]), err_msg=field.name)
        assert np.shares_memory(getattr(record, field.name), record._table), field.name
    float_width = sum(field.width for field in RECORD_FIELDS if field.dtype is float)
    np.testing.assert_array_equal(record._table[1], np.arange(float_width) + 0.5)
    assert record.mpc_triggered.tolist() == [False, True, False]
    assert np.isnan(record.position_m[0]).all() and np.isnan(record.gains[2]).all()


def test_a_missing_or_unknown_field_is_a_type_error_naming_it() -> None:
    record = FlightRecord(2)
    values = step_values(0.0, False)
    del values["gains"]
    with pytest.raises(TypeError, match="gains"):
        record.record_step(0, **values)
    with pytest.raises(TypeError, match="battery_v"):
        record.record_step(0, **step_values(0.0, False), battery_v=12.0)


def test_truncated_and_every_copy_the_steps() -> None:
    record = FlightRecord(4)
    for k in range(4):
        record.record_step(k, **step_values(float(k), k % 2 == 0))
    record.completed_steps = 3
    short = record.truncated()
    assert short.steps == 3 and short.time_s.tolist() == [0.0, 1.0, 2.0]
    short.time_s[0] = 9.0
    assert record.time_s[0] == 0.0  # a copy, not a view
    sparse = record.every(2)
    assert sparse.time_s.tolist() == [0.0, 2.0] and sparse.mpc_triggered.tolist() == [True, True]
    np.testing.assert_array_equal(sparse.gains, record.gains[[0, 2]])
