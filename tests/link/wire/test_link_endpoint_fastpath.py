"""The endpoint's one-packet fast path screens exactly like pymavlink's robust byte parser."""

import random

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, endpoint
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig

KEY, OTHER_KEY = bytes(range(32)), bytes(range(1, 33))


def _datagrams(rng):
    """Whole packets (good, corrupted, wrongly signed, foreign), truncations and junk."""
    signed = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY))
    plain = MavlinkEndpoint(codec.SIMULATOR)
    forged = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(OTHER_KEY))
    foreign = MavlinkEndpoint(codec.Identity(42, 1, 0, 0), signing=SigningConfig(KEY))
    out = []
    for k in range(300):
        sender = rng.choice([signed, signed, plain, forged, foreign])
        packet = bytearray(
            sender.encode(
                codec.odometry_message(
                    k * 10_000, VehicleState.hover_at(np.array([k * 0.01, 0.0, 1.0]))
                )
            )
        )
        kind = rng.randrange(5)
        if kind == 1:
            packet[rng.randrange(len(packet))] ^= 1 << rng.randrange(8)
        elif kind == 2:
            packet = packet[: rng.randrange(1, len(packet))]
        elif kind == 3:
            packet[2] |= 0x04  # an incompat flag nobody knows
        elif kind == 4:
            packet = bytearray(rng.randbytes(len(packet)))
        out.append(bytes(packet))
    return out


def _screen_all(datagrams):
    receiver = MavlinkEndpoint(
        codec.CONTROLLER, codec.SIMULATOR.system_id, signing=SigningConfig(KEY)
    )
    accepted = [[m.time_usec for m in receiver.parse(d)] for d in datagrams]
    return accepted, receiver.counters.as_dict()


def test_fast_path_equals_the_robust_parser(monkeypatch):
    datagrams = _datagrams(random.Random(1))
    fast = _screen_all(datagrams)
    with monkeypatch.context() as patch:
        patch.setattr(endpoint, "packet_bounds", lambda data, max_packets: None)
        robust = _screen_all(datagrams)
    assert fast == robust
    counters = fast[1]
    assert counters["packets_accepted"] > 0 and counters["bad_signature"] > 0
    assert counters["unsigned_rejected"] > 0 and counters["bad_crc"] + counters["malformed"] > 0


def test_batched_datagrams_parse_like_their_packets_one_by_one():
    """A datagram of several whole packets (as the controller batches its answer) gives the same
    messages and counters as those packets sent one per datagram (valid, bad CRC, forged)."""
    packets = [p for p in _datagrams(random.Random(2)) if endpoint.packet_bounds(p, 1)]
    assert len(packets) > 30
    batched = [b"".join(packets[i : i + 3]) for i in range(0, len(packets), 3)]
    one_by_one = _screen_all(packets)
    flat = [sum(_screen_all(batched)[0], []), _screen_all(batched)[1]]
    assert flat == [sum(one_by_one[0], []), one_by_one[1]]
