"""Hypothesis strategies for the fuzz tests of the link's receive paths: datagrams no receiver
may accept, made from real MAVLink 2 packets of the contract (docs/mavlink.md §4, §5).

Kinds: random bytes, the v2 magic followed by junk, MAVLink 1 framing, a real packet truncated,
with one byte flipped where its CRC covers it, or with a valid header and a garbage payload (its
CRC kept wrong); for a receiver with the key also unsigned packets, packets signed with another
key and packets whose signature is damaged; and datagrams batching several of these. Every one
is invalid for the receiver it is drawn for: a test may assert that nothing is accepted.
"""

from functools import cache

import numpy as np
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.wire import codec, housekeeping, session_messages, setpoints
from quadcosim.link.wire.endpoint import MAX_DATAGRAM_BYTES, MavlinkEndpoint
from quadcosim.link.wire.signing import SIGNATURE_BYTES, SigningConfig

KEY = bytes(range(32))
WRONG_KEY = bytes(range(100, 132))
_HEADER_BYTES = mav.HEADER_LEN_V2
_CRC_BYTES = 2


def _simulator_messages():
    state = VehicleState.hover_at(np.array([0.5, -0.5, 1.0]))
    row = setpoints.Setpoint(0.01, np.ones(3), np.zeros(3), np.zeros(3), 0.1, 0.0)
    start = session_messages.SessionStart(77, "lockstep", 10_000, 0, 5, 1000)
    return [
        codec.odometry_message(10_000, state),
        setpoints.setpoint_message(row, codec.CONTROLLER),
        housekeeping.heartbeat_message(codec.SIMULATOR),
        housekeeping.timesync_request(123),
        session_messages.session_start_message(start, codec.CONTROLLER),
        session_messages.session_end_message(session_messages.SessionEnd(77), codec.CONTROLLER),
    ]


def _controller_messages():
    controls = codec.ActuatorControls(10_000, np.full(4, 0.5), lockstep=True)
    internals = codec.ControllerInternals(10_000, Command(np.array([13.7, 0.0, 0.0, 0.0])), 0.3)
    return [
        codec.actuator_message(controls),
        codec.internals_message(internals),
        housekeeping.heartbeat_message(codec.CONTROLLER, mav.MAV_STATE_ACTIVE, True, "pid"),
        housekeeping.timesync_request(456),
        session_messages.ack_message(
            session_messages.SESSION_START, mav.MAV_RESULT_ACCEPTED, 77, codec.SIMULATOR
        ),
        *session_messages.statustext_messages(mav.MAV_SEVERITY_INFO, "fuzz"),
    ]


@cache
def packets(to: str, key: bytes | None) -> tuple[bytes, ...]:
    """Real packets of the contract sent to `to` (controller | simulator), signed with key
    (None: unsigned), and the other side's packets too (either may arrive anywhere)."""
    signing = None if key is None else SigningConfig(key, link_id=5)
    sim = MavlinkEndpoint(codec.SIMULATOR, signing=signing)
    ctl = MavlinkEndpoint(codec.CONTROLLER, signing=signing)
    own, other = (sim, ctl) if to == "controller" else (ctl, sim)
    own_messages, other_messages = (
        (_simulator_messages(), _controller_messages())
        if to == "controller"
        else (_controller_messages(), _simulator_messages())
    )
    return tuple(own.encode(m) for m in own_messages) + tuple(
        other.encode(m) for m in other_messages
    )


def _crc_end(packet: bytes) -> int:
    """Where the CRC-covered bytes end (before the signature of a signed packet)."""
    signed = packet[2] & mav.MAVLINK_IFLAG_SIGNED
    return len(packet) - (SIGNATURE_BYTES if signed else 0)


@st.composite
def _truncated(draw, pool):
    """Cut inside the CRC-covered bytes (so nothing batched behind it can complete it)."""
    packet = draw(st.sampled_from(pool))
    return packet[: draw(st.integers(1, _crc_end(packet) - 1))]


@st.composite
def _flipped(draw, pool):
    packet = bytearray(draw(st.sampled_from(pool)))
    index = draw(st.integers(0, _crc_end(packet) - 1))
    packet[index] ^= draw(st.integers(1, 255))
    return bytes(packet)


@st.composite
def _garbage_payload(draw, pool):
    """A real header, a random payload of the length it announces, a CRC that is wrong."""
    packet = draw(st.sampled_from(pool))
    end = _crc_end(packet)
    payload = draw(st.binary(min_size=packet[1], max_size=packet[1]))
    crc = draw(st.integers(0, 2**16 - 1))
    body = packet[:_HEADER_BYTES] + payload
    crc_buffer = bytearray(body[1:])
    crc_buffer.append(mav.mavlink_map[_message_id(packet)].crc_extra)
    if crc == mav.x25crc(crc_buffer).crc:
        crc ^= 1
    return body + crc.to_bytes(_CRC_BYTES, "little") + packet[end:]


@st.composite
def _damaged_signature(draw, pool):
    packet = bytearray(draw(st.sampled_from(pool)))
    index = draw(st.integers(len(packet) - 6, len(packet) - 1))  # the signature's 6 bytes
    packet[index] ^= draw(st.integers(1, 255))
    return bytes(packet)


def _message_id(packet: bytes) -> int:
    return int.from_bytes(packet[7:_HEADER_BYTES], "little")


def invalid_datagram(to: str, signed_receiver: bool) -> st.SearchStrategy[bytes]:
    """One datagram the receiver `to` (controller | simulator) must drop, whole."""
    unsigned, signed = packets(to, None), packets(to, KEY)
    structural = unsigned + signed
    kinds = [
        st.binary(max_size=600),
        st.binary(max_size=300).map(lambda junk: b"\xfd" + junk),
        st.binary(min_size=6, max_size=300).map(lambda junk: b"\xfe" + junk),
        _truncated(structural),
        _flipped(structural),
        _garbage_payload(structural),
    ]
    if signed_receiver:
        kinds += [
            st.sampled_from(unsigned),
            st.sampled_from(packets(to, WRONG_KEY)),
            _damaged_signature(signed),
        ]
    one = st.one_of(kinds)
    batch = st.lists(one, min_size=2, max_size=4).map(b"".join)
    datagram = st.one_of(one, batch)
    return datagram.filter(lambda data: len(data) <= MAX_DATAGRAM_BYTES)
