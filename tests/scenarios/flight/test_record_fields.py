"""Record fields: declaring one more field is all a record needs; bad declarations are refused."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from quadcosim.scenarios.flight.flight_record import RECORD_FIELDS, FlightRecord
from quadcosim.scenarios.flight.record_fields import PerStepRecord, RecordField, markdown_table


class BatteryRecord(FlightRecord):
    """A FlightRecord with one more per-step field, declared the one way there is."""

    battery_v = RecordField(("battery_v",), "V", "battery voltage")
    rotor_stalled = RecordField(("s1", "s2", "s3", "s4"), "0 or 1", "rotor stalled", bool)


def test_one_declared_field_gives_the_array_the_writer_the_copies_and_the_docs_row() -> None:
    new_fields = (BatteryRecord.battery_v, BatteryRecord.rotor_stalled)
    assert BatteryRecord.FIELDS == (*RECORD_FIELDS, *new_fields)
    assert [f.name for f in new_fields] == ["battery_v", "rotor_stalled"]
    keywords = list(inspect.signature(BatteryRecord.record_step).parameters)[2:]
    assert keywords == [f.name for f in BatteryRecord.FIELDS]

    record = BatteryRecord(3)
    assert record.battery_v.shape == (3,) and np.isnan(record.battery_v).all()
    assert record.rotor_stalled.shape == (3, 4) and not record.rotor_stalled.any()
    values = {f.name: [0.0] * f.width if f.width > 1 else 0.0 for f in RECORD_FIELDS}
    values["mpc_triggered"] = False
    record.record_step(1, **values, battery_v=11.1, rotor_stalled=[True, False, False, True])
    assert record.battery_v[1] == 11.1 and np.isnan(record.battery_v[[0, 2]]).all()
    assert record.rotor_stalled[1].tolist() == [True, False, False, True]
    with pytest.raises(TypeError, match="battery_v"):
        record.record_step(2, **values, rotor_stalled=[False] * 4)

    record.completed_steps = 2
    short = record.truncated()
    assert type(short) is BatteryRecord and short.battery_v[1] == 11.1
    assert short.rotor_stalled[1].tolist() == [True, False, False, True]
    assert markdown_table(BatteryRecord.FIELDS).endswith(
        "| `s1, s2, s3, s4` | 0 or 1 | rotor stalled |"
    )
    assert BatteryRecord.array_names()[-2:] == ("battery_v", "rotor_stalled")


def test_every_flight_record_field_is_a_class_attribute_and_an_array() -> None:
    record = FlightRecord(5)
    for field in RECORD_FIELDS:
        assert getattr(FlightRecord, field.name) is field
        array = getattr(record, field.name)
        assert array.shape == ((5,) if field.width == 1 else (5, field.width)), field.name
        assert array.dtype == np.dtype(field.dtype), field.name


@pytest.mark.parametrize("name", ["step", "self", "not a name"])
def test_a_field_name_the_writer_cannot_take_is_refused_with_the_class(name) -> None:
    with pytest.raises(ValueError, match=f"Bad.{name}: not usable"):
        type("Bad", (PerStepRecord,), {name: RecordField(("x",), "1", "x")})


def test_a_field_without_columns_or_of_another_dtype_is_refused() -> None:
    with pytest.raises(ValueError, match="at least one CSV column"):
        RecordField((), "1", "nothing")
    with pytest.raises(ValueError, match="dtype must be float or bool, got <class 'int'>"):
        RecordField(("gear",), "1", "gear", int)
