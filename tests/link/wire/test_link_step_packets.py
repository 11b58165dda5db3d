"""step_packets and the compiled codec (step_codec): the four step messages packed and read
without pymavlink, byte for byte as pymavlink packs and reads them (unsigned and signed), by the
Python reference and by the C alike, and every other packet left to pymavlink."""

import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.wire import codec, setpoints, step_codec, step_packets
from quadcosim.link.wire.endpoint import MavlinkEndpoint, decode_message
from quadcosim.link.wire.signing import SigningConfig

KEY = bytes(range(32))


def _pairs(rng, count=30, compiled=True):
    """(pymavlink message, the same message packed by step_packets) of each step type;
    compiled: by the compiled codec (else by the Python reference)."""
    for k in range(count):
        state = VehicleState(
            rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.5, rng.normal(size=3)
        )
        yield (
            codec.odometry_message(k * 10_000, state),
            codec.odometry_wire(k * 10_000, state, compiled=compiled),
        )
        row = setpoints.Setpoint(
            k * 0.01, *(rng.normal(size=3) for _ in range(3)), *rng.normal(size=2).tolist()
        )
        yield (
            setpoints.setpoint_message(row, codec.CONTROLLER),
            setpoints.setpoint_wire(row, codec.CONTROLLER, compiled=compiled),
        )
        controls = codec.ActuatorControls(
            k * 10_000, rng.uniform(0, 1, 4), bool(k % 2), bool(k % 3)
        )
        yield codec.actuator_message(controls), codec.actuator_wire(controls, compiled=compiled)
        internals = codec.ControllerInternals(
            k * 10_000,
            Command(
                rng.normal(size=4),
                alpha=math.nan if k % 2 else 0.4,
                mpc_triggered=bool(k % 2),
                gains=(1.0, 2.0, 3.0),
            ),
            0.1 * k,
        )
        yield codec.internals_message(internals), codec.internals_wire(internals, compiled=compiled)


def _endpoint(signing=None):
    return MavlinkEndpoint(codec.SIMULATOR, None, signing=signing)


def _same_fields(a, b):
    for name in b.get_fieldnames():
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, bytes | str):
            assert x == y, name
        else:
            assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True), name


@pytest.fixture(scope="module")
def library():
    """The compiled codec, built (this machine has a C compiler: the C path is the one tested)."""
    library = step_codec.load_library()
    assert library is not None
    return library


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("signed", [False, True])
def test_our_bytes_are_pymavlinks_bytes(signed, compiled, library):
    signing = SigningConfig(KEY, link_id=3, initial_timestamp=10**9) if signed else None
    theirs, ours = _endpoint(signing), _endpoint(signing)
    reader = mav.MAVLink(None)
    if signed:
        reader.signing.secret_key = KEY
    count = 0
    for message, wire in _pairs(np.random.default_rng(1), compiled=compiled):
        packet = ours.encode(wire)
        assert packet == theirs.encode(message), message.get_type()
        parsed = reader.decode(bytearray(packet))  # pymavlink reads ours (signature checked)
        assert parsed.get_type() == message.get_type() and parsed.get_signed() == signed
        assert parsed.time_usec == message.time_usec if hasattr(message, "time_usec") else True
        count += 1
    assert count == 120 and ours.signing_timestamp == theirs.signing_timestamp


@pytest.mark.parametrize("compiled", [False, True])
def test_we_read_pymavlinks_bytes_as_pymavlinks_decode_does(compiled, library):
    sender = mav.MAVLink(None, codec.SIMULATOR.system_id, codec.SIMULATOR.component_id)
    fast = MavlinkEndpoint(codec.CONTROLLER, compiled=compiled)
    slow = MavlinkEndpoint(codec.CONTROLLER)
    for message, _ in _pairs(np.random.default_rng(2)):
        packet = message.pack(sender)
        sender.seq = (sender.seq + 1) % 256
        layout, system_id, view = step_packets.read_packet(packet, 0, len(packet))
        assert layout.name == message.get_type() and system_id == codec.SIMULATOR.system_id
        _same_fields(view, mav.MAVLink(None).decode(bytearray(packet)))
        assert step_codec.read(packet) is not None  # the C reads every one of them
        (item,) = fast.decode(packet)
        (reference,) = [decode_message(m) for m in slow.parse(packet)]
        assert repr(item) == repr(reference)  # the same dataclass, NaN fields included
    assert fast.counters.as_dict() == slow.counters.as_dict()
    assert fast.counters.packets_accepted == 120


def test_the_fast_read_counts_what_it_accepts_and_records_it():
    recorded = []

    class Recorder:
        def record(self, packet):
            recorded.append(packet)

    sender, receiver = _endpoint(), MavlinkEndpoint(codec.CONTROLLER, 255, recorder=Recorder())
    wire = codec.odometry_wire(0, VehicleState.hover_at(np.zeros(3)))
    packets = [sender.encode(wire) for _ in range(3)]
    assert len(receiver.decode(b"".join(packets))) == 3
    assert receiver.counters.packets_accepted == 3 and recorded == packets


def _odometry_packet():
    return _endpoint().encode(codec.odometry_wire(0, VehicleState.hover_at(np.zeros(3))))


@pytest.mark.parametrize(
    ("spoil", "counter"),
    [
        (lambda p: p[:-1] + bytes([p[-1] ^ 0xFF]), "bad_crc"),
        (lambda p: p[:20] + bytes([p[20] ^ 0x01]) + p[21:], "bad_crc"),
        (lambda p: p[:-3], "truncated"),
    ],
)
def test_a_spoiled_step_packet_is_left_to_pymavlink_which_counts_it(spoil, counter):
    packet = spoil(_odometry_packet())
    assert step_packets.read_packet(packet, 0, len(packet)) is None
    receiver = MavlinkEndpoint(codec.CONTROLLER, 255)
    assert receiver.decode(packet) == []
    assert getattr(receiver.counters, counter) == 1 and receiver.counters.packets_accepted == 0


def test_the_screen_still_applies_to_step_messages():
    packet = _odometry_packet()
    foreign = MavlinkEndpoint(codec.CONTROLLER, 7)
    assert foreign.decode(packet) == [] and foreign.counters.foreign_system == 1
    unexpected = MavlinkEndpoint(codec.CONTROLLER, 255, accept_types=("HEARTBEAT",))
    assert unexpected.decode(packet) == [] and unexpected.counters.unexpected_type == 1
    row = setpoints.Setpoint(0.0, np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0)
    aimed = _endpoint().encode(setpoints.setpoint_wire(row, codec.Identity(9, 1, 0, 0)))
    wrong = MavlinkEndpoint(codec.CONTROLLER, 255)
    assert wrong.decode(aimed) == [] and wrong.counters.wrong_target == 1
    assert MavlinkEndpoint(codec.CONTROLLER, 255).decode(packet)  # control: it passes


def test_a_signed_step_packet_is_read_by_pymavlinks_signature_check_only():
    signing = SigningConfig(KEY, initial_timestamp=10**9)
    packet = _endpoint(signing).encode(codec.odometry_wire(0, VehicleState.hover_at(np.zeros(3))))
    assert step_packets.read_packet(packet, 0, len(packet)) is None
    keyed = MavlinkEndpoint(codec.CONTROLLER, 255, signing=signing)
    assert len(keyed.decode(packet)) == 1
    other = MavlinkEndpoint(codec.CONTROLLER, 255, signing=SigningConfig(bytes(range(1, 33))))
    assert other.decode(packet) == [] and other.counters.bad_signature == 1


def test_random_bytes_never_raise_and_the_c_and_python_read_them_alike(library):
    rng = np.random.default_rng(3)
    packet = _odometry_packet()
    receiver = MavlinkEndpoint(codec.CONTROLLER, 255)
    reference = MavlinkEndpoint(codec.CONTROLLER, 255, compiled=False)
    for _ in range(500):
        spoiled = bytearray(packet)
        for index in rng.integers(0, len(packet), size=3):
            spoiled[index] = int(rng.integers(0, 256))
        data = bytes(spoiled)
        read = step_packets.read_packet(data, 0, len(data))
        assert read is None or data == packet or read[0].name in ("ODOMETRY",)
        assert step_codec.read(data) is None or read is not None  # the C is never laxer
        assert repr(receiver.decode(data)) == repr(reference.decode(data))
    assert receiver.counters.dropped > 400
    assert receiver.counters.as_dict() == reference.counters.as_dict()


def test_a_value_that_does_not_fit_its_field_raises():
    with pytest.raises(struct.error):
        step_packets.wire_message(mav.MAVLink_hil_actuator_controls_message, (-1, [0.0] * 16, 0, 0))
