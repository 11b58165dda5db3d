"""FlightRecord: a step recorded in one row lands in the right named arrays."""

from __future__ import annotations

import numpy as np

from quadcosim.scenarios.flight import ARRAY_LAYOUT, FLOAT_COLUMNS, FLOAT_SLICES, FlightRecord


def test_a_row_fills_every_float_array_in_layout_order() -> None:
    record = FlightRecord(3)
    values = list(np.arange(FLOAT_COLUMNS, dtype=float) + 0.5)
    record.record_step(1, values, True)
    start = 0
    for name, (columns, fill) in ARRAY_LAYOUT.items():
        if fill is False:
            continue
        got = np.atleast_1d(getattr(record, name)[1])
        np.testing.assert_array_equal(got, values[start : start + columns])
        assert FLOAT_SLICES[name] == (start, columns)
        start += columns
    assert start == FLOAT_COLUMNS
    assert record.mpc_triggered.tolist() == [False, True, False]
    assert np.isnan(record.position_m[0]).all() and np.isnan(record.gains[2]).all()


def test_truncated_and_every_copy_the_steps() -> None:
    record = FlightRecord(4)
    for k in range(4):
        record.record_step(k, [float(k)] * FLOAT_COLUMNS, k % 2 == 0)
    record.completed_steps = 3
    short = record.truncated()
    assert short.steps == 3 and short.time_s.tolist() == [0.0, 1.0, 2.0]
    short.time_s[0] = 9.0
    assert record.time_s[0] == 0.0  # a copy, not a view
    sparse = record.every(2)
    assert sparse.time_s.tolist() == [0.0, 2.0] and sparse.mpc_triggered.tolist() == [True, True]
