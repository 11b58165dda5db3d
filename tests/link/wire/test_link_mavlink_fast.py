"""mavlink_fast.fast_decode builds exactly the message pymavlink's decode builds."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.wire import codec, housekeeping, setpoints
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.mavlink_fast import fast_decode
from quadcosim.link.wire.signing import SigningConfig


def _messages(rng):
    for k in range(40):
        state = VehicleState(
            rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.5, rng.normal(size=3)
        )
        yield codec.odometry_message(k * 10_000, state)
        yield setpoints.setpoint_message(
            setpoints.Setpoint(
                k * 0.01,
                rng.normal(size=3),
                rng.normal(size=3),
                rng.normal(size=3),
                float(rng.normal()),
                float(rng.normal()),
            ),
            codec.CONTROLLER,
        )
        yield codec.actuator_message(
            codec.ActuatorControls(k * 10_000, rng.uniform(0, 1, 4), bool(k % 2), bool(k % 3))
        )
        yield codec.internals_message(
            codec.ControllerInternals(
                k * 10_000,
                Command(
                    rng.normal(size=4),
                    alpha=math.nan if k % 2 else 0.4,
                    mpc_triggered=bool(k % 2),
                    gains=(1.0, 2.0, 3.0),
                ),
                0.1 * k,
            )
        )
        yield housekeeping.heartbeat_message(codec.CONTROLLER, armed=True, controller_kind="mpc")
        yield housekeeping.timesync_request(10**9 + k)
        yield mav.MAVLink_statustext_message(4, f"text {k}".encode())  # char array + no arrays


def _same(fast, slow):
    assert type(fast) is type(slow)
    for name in slow.get_fieldnames():
        a, b = getattr(fast, name), getattr(slow, name)
        assert a == b or (a != a and b != b) or np.array_equal(a, b, equal_nan=True), name
    assert vars(fast.get_header()) == vars(slow.get_header())
    assert fast.get_msgbuf() == slow.get_msgbuf() and fast.get_payload() == slow.get_payload()
    assert fast.get_crc() == slow.get_crc() and fast.get_signed() == slow.get_signed()


def test_fast_decode_equals_pymavlink_for_every_contract_message():
    sender = MavlinkEndpoint(codec.SIMULATOR)
    reference = mav.MAVLink(None, 1, 1)
    count = 0
    for msg in _messages(np.random.default_rng(4)):
        packet = sender.encode(msg)
        fast = fast_decode(bytearray(packet))
        assert fast is not None
        _same(fast, reference.decode(bytearray(packet)))
        count += 1
    assert count == 280


@pytest.mark.parametrize("damage", ["crc", "length", "signed", "mavlink1", "unknown"])
def test_fast_decode_defers_everything_else_to_pymavlink(damage):
    msg = codec.actuator_message(codec.ActuatorControls(5, np.full(4, 0.5), True))
    signing = SigningConfig(bytes(32)) if damage == "signed" else None
    packet = bytearray(MavlinkEndpoint(codec.CONTROLLER, signing=signing).encode(msg))
    if damage == "crc":
        packet[-1] ^= 0xFF
    elif damage == "length":
        packet = packet[:-3]
    elif damage == "mavlink1":
        packet[0] = mav.PROTOCOL_MARKER_V1
    elif damage == "unknown":
        packet[7:10] = bytes([0xFF, 0xFF, 0x0F])
    assert fast_decode(packet) is None
