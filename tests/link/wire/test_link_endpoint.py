"""MavlinkEndpoint on hostile input: counted and dropped, never raised; MAVLink 2 signing (its
key files: test_link_signing.py)."""

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, housekeeping, setpoints
from quadcosim.link.wire.codec import Identity
from quadcosim.link.wire.endpoint import MAX_DATAGRAM_BYTES, MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig, signing_timestamp_now

N_RANDOM_DATAGRAMS = 10_000
KEY = bytes(range(32))
OTHER_KEY = bytes(range(100, 132))


class ListRecorder:
    def __init__(self):
        self.packets = []

    def record(self, packet):
        self.packets.append(bytes(packet))


def _sim(**kwargs):
    return MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id, **kwargs)


def _ctl(**kwargs):
    return MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id, **kwargs)


def _heartbeat():
    return housekeeping.heartbeat_message(codec.SIMULATOR)


def _odometry(k=0):
    return codec.odometry_message(k * 10_000, VehicleState.hover_at(np.array([0.0, 0.0, 1.0])))


def _assert_parser_alive(ctl, sim):
    before = ctl.counters.packets_accepted
    assert len(ctl.parse(sim.encode(_heartbeat()))) == 1
    assert ctl.counters.packets_accepted == before + 1


def test_random_datagrams_are_counted_never_raised():
    rng = np.random.default_rng(2024)
    ctl, sim = _ctl(), _sim()
    for _ in range(N_RANDOM_DATAGRAMS):
        size = int(rng.integers(0, 300))
        ctl.parse(rng.integers(0, 256, size, dtype=np.uint8).tobytes())
    c = ctl.counters
    assert c.packets_accepted == 0
    assert c.malformed > N_RANDOM_DATAGRAMS // 2
    assert c.dropped == c.malformed + c.bad_crc + c.truncated + c.unknown_message
    _assert_parser_alive(ctl, sim)


def test_random_datagrams_starting_with_the_v2_marker():
    rng = np.random.default_rng(7)
    ctl, sim = _ctl(), _sim()
    for _ in range(N_RANDOM_DATAGRAMS):
        data = bytearray(rng.integers(0, 256, int(rng.integers(3, 300)), dtype=np.uint8))
        data[0] = mav.PROTOCOL_MARKER_V2
        data[2] &= 0x01  # only the signed flag may be set: reaches deeper into the decoder
        if rng.random() < 0.5:  # a length byte that matches the datagram
            data[1] = max(len(data) - 12 - 13 * (data[2] & 1), 0) & 0xFF
        ctl.decode(bytes(data))
    assert ctl.counters.packets_accepted == 0
    assert ctl.counters.bad_crc > 0 and ctl.counters.truncated > 0
    _assert_parser_alive(ctl, sim)


def test_every_single_byte_corruption_is_dropped():
    ctl, sim = _ctl(), _sim()
    packet = sim.encode(_odometry(3))
    rng = np.random.default_rng(5)
    for i in range(len(packet)):
        corrupt = bytearray(packet)
        corrupt[i] ^= int(rng.integers(1, 256))
        assert ctl.decode(bytes(corrupt)) == []
    assert ctl.counters.packets_accepted == 0
    _assert_parser_alive(ctl, sim)


def test_truncated_packets_are_counted_and_do_not_swallow_the_next():
    ctl, sim = _ctl(), _sim()
    packet = sim.encode(_odometry(1))
    for n in range(1, len(packet)):
        assert ctl.parse(packet[:n]) == []
        _assert_parser_alive(ctl, sim)
    assert ctl.counters.truncated == len(packet) - 1


def test_bad_crc_is_counted():
    ctl, sim = _ctl(), _sim()
    packet = bytearray(sim.encode(_heartbeat()))
    packet[-1] ^= 0xFF
    assert ctl.parse(bytes(packet)) == []
    assert ctl.counters.bad_crc == 1 and ctl.counters.dropped == 1


def test_several_packets_and_junk_in_one_datagram():
    ctl, sim = _ctl(), _sim()
    datagram = sim.encode(_heartbeat()) + b"\x00junk\x01" + sim.encode(_odometry(2))
    messages = ctl.parse(datagram)
    assert [m.get_type() for m in messages] == ["HEARTBEAT", "ODOMETRY"]
    assert ctl.counters.malformed == 1


def test_mavlink1_packet_is_dropped():
    ctl, sim = _ctl(), _sim()
    packet = _heartbeat().pack(sim._mav, force_mavlink1=True)
    assert packet[0] == mav.PROTOCOL_MARKER_V1
    assert ctl.parse(packet) == []
    assert ctl.counters.mavlink1 == 1


def test_foreign_system_is_dropped():
    ctl = _ctl()
    stranger = MavlinkEndpoint(Identity(42, 1, mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID))
    assert ctl.parse(stranger.encode(_heartbeat())) == []
    assert ctl.counters.foreign_system == 1
    anyone = MavlinkEndpoint(codec.CONTROLLER, peer_system_id=None)
    assert len(anyone.parse(stranger.encode(_heartbeat()))) == 1


def test_setpoint_for_another_system_is_dropped():
    ctl, sim = _ctl(), _sim()
    row = setpoints.Setpoint(0.0, np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0)
    other = Identity(7, 1, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC)
    assert ctl.parse(sim.encode(setpoints.setpoint_message(row, other))) == []
    assert ctl.counters.wrong_target == 1
    assert len(ctl.parse(sim.encode(setpoints.setpoint_message(row, codec.CONTROLLER)))) == 1


def test_message_outside_the_contract_is_dropped():
    ctl, sim = _ctl(), _sim()
    assert ctl.parse(sim.encode(mav.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))) == []
    assert ctl.counters.unexpected_type == 1


def test_unknown_message_id_is_dropped():
    ctl, sim = _ctl(), _sim()
    packet = bytearray(sim.encode(_heartbeat()))
    packet[7:10] = (0xFFFFFF).to_bytes(3, "little")  # a message id common.xml does not define
    assert ctl.parse(bytes(packet)) == []
    assert ctl.counters.unknown_message == 1


def test_oversized_datagram_is_dropped_unparsed():
    ctl, sim = _ctl(), _sim()
    assert ctl.parse(sim.encode(_heartbeat()) * (MAX_DATAGRAM_BYTES // 10)) == []
    assert ctl.counters.oversized == 1


def test_contract_breaking_content_is_counted_by_decode():
    ctl, sim = _ctl(), _sim()
    bad = mav.MAVLink_odometry_message(
        1,
        mav.MAV_FRAME_LOCAL_FRD,
        mav.MAV_FRAME_BODY_FRD,
        0,
        0,
        0,
        [1, 0, 0, 0],
        0,
        0,
        0,
        0,
        0,
        0,
        [0.0] * 21,
        [0.0] * 21,
    )
    assert ctl.decode(sim.encode(bad)) == []
    assert ctl.counters.invalid_content == 1


def test_sequence_numbers_increase_and_recorder_sees_sent_and_accepted():
    rec_sim, rec_ctl = ListRecorder(), ListRecorder()
    sim, ctl = _sim(recorder=rec_sim), _ctl(recorder=rec_ctl)
    packets = [sim.encode(_heartbeat()) for _ in range(3)]
    assert [p[4] for p in packets] == [0, 1, 2]
    assert rec_sim.packets == packets
    ctl.parse(packets[0])
    ctl.parse(b"garbage")
    assert rec_ctl.packets == [packets[0]]
    assert sim.counters.packets_sent == 3


def test_signed_peers_accept_each_other():
    sim, ctl = _sim(signing=SigningConfig(KEY)), _ctl(signing=SigningConfig(KEY))
    packet = sim.encode(_odometry(4))
    assert packet[2] & mav.MAVLINK_IFLAG_SIGNED
    assert len(ctl.decode(packet)) == 1
    assert len(sim.decode(ctl.encode(housekeeping.heartbeat_message(codec.CONTROLLER)))) == 1


def test_signed_endpoint_rejects_unsigned_and_wrong_key():
    ctl = _ctl(signing=SigningConfig(KEY))
    assert ctl.parse(_sim().encode(_heartbeat())) == []
    assert ctl.counters.unsigned_rejected == 1
    assert ctl.parse(_sim(signing=SigningConfig(OTHER_KEY)).encode(_heartbeat())) == []
    assert ctl.counters.bad_signature == 1
    assert ctl.counters.packets_accepted == 0


def test_signed_endpoint_rejects_replay():
    sim, ctl = _sim(signing=SigningConfig(KEY)), _ctl(signing=SigningConfig(KEY))
    packet = sim.encode(_heartbeat())
    assert len(ctl.parse(packet)) == 1
    assert ctl.parse(packet) == []
    assert ctl.counters.bad_signature == 1


def test_forged_future_timestamp_does_not_lock_out_the_genuine_peer():
    sim, ctl = _sim(signing=SigningConfig(KEY)), _ctl(signing=SigningConfig(KEY))
    future = signing_timestamp_now() + 10**9
    forger = _sim(signing=SigningConfig(OTHER_KEY, initial_timestamp=future))
    assert ctl.parse(forger.encode(_heartbeat())) == []
    assert len(ctl.parse(sim.encode(_heartbeat()))) == 1
    assert ctl.counters.bad_signature == 1


def test_signed_random_datagrams_never_raise():
    rng = np.random.default_rng(9)
    ctl, sim = _ctl(signing=SigningConfig(KEY)), _sim(signing=SigningConfig(KEY))
    for _ in range(2000):
        data = bytearray(rng.integers(0, 256, int(rng.integers(3, 300)), dtype=np.uint8))
        data[0], data[2] = mav.PROTOCOL_MARKER_V2, mav.MAVLINK_IFLAG_SIGNED
        data[1] = max(len(data) - 25, 0) & 0xFF
        ctl.parse(bytes(data))
    genuine = sim.encode(_heartbeat())
    for _ in range(500):  # valid CRC, random link id / timestamp / signature
        forged = bytearray(genuine)
        forged[-13:] = rng.integers(0, 256, 13, dtype=np.uint8).tobytes()
        ctl.parse(bytes(forged))
    assert ctl.counters.bad_signature == 500
    assert ctl.counters.packets_accepted == 0
    _assert_parser_alive(ctl, sim)


def test_unsigned_endpoint_accepts_signed_packets():
    # standard MAVLink behaviour: without a key, signatures are not checked
    assert len(_ctl().parse(_sim(signing=SigningConfig(KEY)).encode(_heartbeat()))) == 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(secret_key=b"short"), "32 bytes"),
        (dict(secret_key=KEY, link_id=256), "link_id"),
    ],
)
def test_signing_config_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SigningConfig(**kwargs)
