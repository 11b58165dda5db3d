"""The SITL's packets: sizes of its C structs, the motor slots' order, malformed datagrams."""

from __future__ import annotations

import struct

import pytest

from quadcosim.link.firmware.sitl_wire import MOTORS, RC, pack_rc, unpack_motors


def test_struct_sizes_match_the_sitl():
    assert RC.size == 8 + 16 * 2  # double + uint16_t[16]
    assert MOTORS.size == 16


def test_motor_slots_are_reordered_to_betaflight_motors():
    # sitl.c: motor_speed[3] = motor 1, [0] = motor 2, [1] = motor 3, [2] = motor 4
    motors = unpack_motors(struct.pack("<4f", 0.2, 0.3, 0.4, 0.1))
    assert motors.tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4])


def test_malformed_motor_datagrams_are_dropped():
    assert unpack_motors(b"") is None
    assert unpack_motors(b"x" * 17) is None
    assert unpack_motors(struct.pack("<4f", float("nan"), 0, 0, 0)) is None


def test_rc_channels_padded_low():
    channels = RC.unpack(pack_rc(1.5, (1500, 1500, 1000, 1500, 1800)))
    assert channels[0] == 1.5 and channels[1:6] == (1500, 1500, 1000, 1500, 1800)
    assert set(channels[6:]) == {1000}
