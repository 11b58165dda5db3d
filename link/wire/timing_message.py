"""The controller's modelled timing of one answer: DEBUG_FLOAT_ARRAY `QCS_TIME` (docs/mavlink.md).

A controller flown on a modelled flight computer (docs/scheduling.md) answers each state with
HIL_ACTUATOR_CONTROLS (the command in effect at the control period's end), QCS_CTRL and one or
more QCS_TIME parts: where on the flight computer's grid the rotor thrusts change within the
period (grid offset, f1..f4 as fractions of f_max, as HIL_ACTUATOR_CONTROLS carries them) and
the response time of the command in effect at its end. A period with more changes than one
message holds is split into parts, each naming its index and their number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire import codec

TIMING_NAME = "QCS_TIME"
TIMING_ARRAY_ID = 2
TIMING_HEADER = ("response_ms", "sample_at", "part", "parts", "changes")
"""data[0..4]; then `changes` times (grid_offset, f1, f2, f3, f4) from data[5] on."""
CHANGE_VALUES = 1 + codec.ROTOR_COUNT
CHANGES_PER_PART = (codec.DEBUG_ARRAY_LEN - len(TIMING_HEADER)) // CHANGE_VALUES
_TIMING_NAME_BYTES = TIMING_NAME.encode()


@dataclass(frozen=True, slots=True)
class ControllerTiming:
    """One QCS_TIME part: the answer to ODOMETRY(time_us)'s period changes (grid offset,
    rotor fractions (4,)) numbered part of parts, response_ms [ms] of the command in effect at
    the period's end (NaN before the first), and sample_at: the grid offset up to which the
    changes are known (the period's grid steps, or where the controller needs the state
    within the period: a fast attitude task's next release)."""

    time_us: int
    response_ms: float
    sample_at: int
    part: int
    parts: int
    changes: tuple[tuple[int, np.ndarray], ...]


def timing_messages(
    time_us: int, response_ms: float, sample_at: int, changes: list[tuple[int, np.ndarray]]
) -> list[mav.MAVLink_debug_float_array_message]:
    """The QCS_TIME parts of one answer: changes (grid offset, rotor fractions (4,)), at least
    one (the thrusts at offset 0); ValueError for a fraction outside [0, 1] or no change."""
    if not changes:
        raise ValueError("a period's timing needs at least one change (the thrusts at its start)")
    chunks = [changes[i : i + CHANGES_PER_PART] for i in range(0, len(changes), CHANGES_PER_PART)]
    time_us = codec.uint_field("time_us", time_us, 2**64 - 1)
    messages = []
    for part, chunk in enumerate(chunks):
        values = [float(response_ms), float(sample_at), float(part), float(len(chunks))]
        values.append(float(len(chunk)))
        for offset, fractions in chunk:
            values.append(float(offset))
            values.extend(np.asarray(fractions, dtype=float).tolist())
        codec.check_float32_fields(TIMING_NAME, values[1:])
        values.extend([0.0] * (codec.DEBUG_ARRAY_LEN - len(values)))
        messages.append(
            mav.MAVLink_debug_float_array_message(
                time_us, _TIMING_NAME_BYTES, TIMING_ARRAY_ID, values
            )
        )
    return messages


def timing_from_message(msg: mav.MAVLink_debug_float_array_message) -> ControllerTiming:
    """ControllerTiming from a QCS_TIME part; LinkDecodeError for a malformed one."""
    data = [float(x) for x in msg.data]
    response_ms, sample_at, part, parts, count = data[: len(TIMING_HEADER)]
    if not (
        sample_at >= 1
        and sample_at == int(sample_at)
        and 0 <= part < parts
        and 1 <= count <= CHANGES_PER_PART
        and part == int(part)
        and parts == int(parts)
        and count == int(count)
        and (math.isnan(response_ms) or response_ms >= 0.0)
    ):
        raise codec.LinkDecodeError(
            f"{TIMING_NAME}: part {part:g} of {parts:g} with {count:g} changes (at most "
            f"{CHANGES_PER_PART}), response_ms {response_ms:g}, sample_at {sample_at:g} is "
            "not a timing part"
        )
    changes = []
    for i in range(int(count)):
        start = len(TIMING_HEADER) + i * CHANGE_VALUES
        offset, *fractions = data[start : start + CHANGE_VALUES]
        if not (offset >= 0 and offset == int(offset) and all(0.0 <= f <= 1.0 for f in fractions)):
            raise codec.LinkDecodeError(
                f"{TIMING_NAME}: change {i} at grid offset {offset:g} with rotor fractions "
                f"{fractions} (offsets are whole, fractions within [0, 1])"
            )
        changes.append((int(offset), np.array(fractions)))
    return ControllerTiming(
        int(msg.time_usec), response_ms, int(sample_at), int(part), int(parts), tuple(changes)
    )


def debug_array_from_message(
    msg: mav.MAVLink_debug_float_array_message,
) -> codec.ControllerInternals | ControllerTiming:
    """A DEBUG_FLOAT_ARRAY of ours by its name: QCS_CTRL internals or a QCS_TIME part."""
    name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else str(msg.name)
    if name.rstrip("\0") == TIMING_NAME and msg.array_id == TIMING_ARRAY_ID:
        return timing_from_message(msg)
    return codec.internals_from_message(msg)
