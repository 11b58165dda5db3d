"""QCS_TIME (DEBUG_FLOAT_ARRAY): a period's grid changes and response time over the wire, split
into parts when they do not fit one message; a malformed part is refused, never raised out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.link.simulator.timings import PeerTimings
from quadcosim.link.wire import codec, timing_message
from quadcosim.link.wire.endpoint import MavlinkEndpoint


def _endpoints():
    return (
        MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id),
        MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id),
    )


def _changes(count: int) -> list[tuple[int, np.ndarray]]:
    return [(i, np.array([0.1, 0.2, 0.3, 0.4]) + i / 100) for i in range(count)]


@pytest.mark.parametrize("count", [1, timing_message.CHANGES_PER_PART, 23])
def test_a_periods_changes_cross_the_wire_whole_in_as_many_parts_as_they_need(count) -> None:
    ctl, sim = _endpoints()
    sent = _changes(count)
    messages = timing_message.timing_messages(30_000, 4.5, 8, sent)
    assert len(messages) == math.ceil(count / timing_message.CHANGES_PER_PART)
    timings = PeerTimings()
    for item in sim.decode(b"".join(ctl.encode(m) for m in reversed(messages))):
        assert isinstance(item, timing_message.ControllerTiming)
        assert timings.complete(30_000) is None  # not before the last part is in
        timings.keep(item)
    period = timings.complete(30_000)
    assert period.response_ms == 4.5 and period.sample_at == 8
    assert [c[0] for c in period.changes] == list(range(count))
    for (_, got), (_, want) in zip(period.changes, sent, strict=True):
        np.testing.assert_array_equal(got, want.astype(np.float32))
    assert timings.held_steps == {30_000: count - 1}


def test_the_response_time_before_the_first_command_is_nan() -> None:
    ctl, sim = _endpoints()
    (message,) = timing_message.timing_messages(0, math.nan, 10, _changes(1))
    (item,) = sim.decode(ctl.encode(message))
    assert math.isnan(item.response_ms)


def test_qcs_ctrl_still_decodes_as_the_internals() -> None:
    ctl, sim = _endpoints()
    sent = codec.ControllerInternals(10_000, codec.Command(np.ones(4)), 0.5)
    (item,) = sim.decode(ctl.encode(codec.internals_message(sent)))
    assert isinstance(item, codec.ControllerInternals) and item.controller_ms == 0.5


@pytest.mark.parametrize(
    ("data", "problem"),
    [
        ([0.0, 10.0, 1.0, 1.0, 1.0, 0.0, 0.5, 0.5, 0.5, 0.5], "part 1 of 1"),
        ([0.0, 10.0, 0.0, 1.0, 0.0], "with 0 changes"),
        ([-1.0, 10.0, 0.0, 1.0, 1.0, 0.0, 0.5, 0.5, 0.5, 0.5], "response_ms -1"),
        ([0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.5, 0.5, 0.5, 0.5], "sample_at 0"),
        ([0.0, 10.0, 0.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5], "grid offset 0.5"),
        ([0.0, 10.0, 0.0, 1.0, 1.0, 2.0, 0.5, 1.5, 0.5, 0.5], "within \\[0, 1\\]"),
    ],
)
def test_a_malformed_part_is_refused_and_counted(data, problem) -> None:
    values = data + [0.0] * (codec.DEBUG_ARRAY_LEN - len(data))
    message = mav.MAVLink_debug_float_array_message(
        10_000, timing_message.TIMING_NAME.encode(), timing_message.TIMING_ARRAY_ID, values
    )
    ctl, sim = _endpoints()
    with pytest.raises(codec.LinkDecodeError, match=problem):
        timing_message.timing_from_message(message)
    assert sim.decode(ctl.encode(message)) == []
    assert sim.counters.invalid_content == 1


def test_no_changes_is_refused_when_sending() -> None:
    with pytest.raises(ValueError, match="at least one change"):
        timing_message.timing_messages(0, 1.0, 10, [])
