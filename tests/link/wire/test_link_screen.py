"""The stranger screen (link/wire/screen.py): the header check and the rate budget a datagram
from another address gets before anything decodes it. No sockets; the clock is passed in."""

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.screen import (
    MAX_PACKETS,
    RateBudget,
    StrangerScreen,
    header_ok,
    message_id,
    packet_bounds,
)
from quadcosim.link.wire.signing import SigningConfig

HEARTBEAT_ID = frozenset({message_id("HEARTBEAT")})
A, B = ("127.0.0.1", 5000), ("127.0.0.1", 5001)


def _heartbeat(signing=None):
    sim = MavlinkEndpoint(codec.SIMULATOR, signing=signing)
    return sim.encode(housekeeping.heartbeat_message(codec.SIMULATOR))


def test_whole_packets_pass_the_header_check_and_their_bounds_are_found():
    unsigned, signed = _heartbeat(), _heartbeat(SigningConfig(bytes(range(32))))
    both = unsigned + signed
    assert packet_bounds(both, MAX_PACKETS) == [
        (0, len(unsigned)),
        (len(unsigned), len(both)),
    ]
    assert header_ok(both, codec.SIMULATOR.system_id, HEARTBEAT_ID)
    assert not header_ok(both, codec.CONTROLLER.system_id, HEARTBEAT_ID)  # another system
    assert not header_ok(both, codec.SIMULATOR.system_id, frozenset({76}))  # another message
    assert not header_ok(both[:-1], codec.SIMULATOR.system_id, HEARTBEAT_ID)  # truncated
    assert not header_ok(both + b"\x00", codec.SIMULATOR.system_id, HEARTBEAT_ID)  # a tail
    assert not header_ok(b"", codec.SIMULATOR.system_id, HEARTBEAT_ID)
    assert not header_ok(unsigned * (MAX_PACKETS + 1), codec.SIMULATOR.system_id, HEARTBEAT_ID)
    flags = bytearray(unsigned)
    flags[2] = 0x02  # an incompat flag MAVLink 2 does not define
    assert not header_ok(bytes(flags), codec.SIMULATOR.system_id, HEARTBEAT_ID)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(data=st.binary(max_size=600))
def test_the_header_check_never_raises_and_passes_only_whole_packets(data):
    if header_ok(data, codec.SIMULATOR.system_id, HEARTBEAT_ID):
        bounds = packet_bounds(data, MAX_PACKETS)
        assert bounds[0][0] == 0 and bounds[-1][1] == len(data)
        assert all(data[start] == 0xFD and data[start + 5] == 255 for start, _ in bounds)


def test_a_budget_gives_its_rate_and_no_more():
    budget = RateBudget(50.0, 0.0)
    taken = sum(budget.take(k * 0.001) for k in range(10_000))  # 10 s, 1000 asks per second
    assert 50 * 10 <= taken <= 50 * 10 + 50  # the rate, plus the one second held at the start
    assert not RateBudget(0.5, 0.0).take(0.0)  # less than one token: nothing


def test_a_flood_from_one_address_exhausts_its_budget_not_another_addresses():
    screen = StrangerScreen(codec.SIMULATOR.system_id, ("HEARTBEAT",))
    packet = _heartbeat()
    rng = random.Random(3)
    for k in range(20_000):  # one second of a 20k/s flood from A: junk and good headers
        data = packet if k % 2 else rng.randbytes(rng.randrange(1, 300))
        screen.admit(data, A, k / 20_000)
    counters = screen.counters
    assert (
        counters.strangers
        == 20_000
        == counters.bad_header + counters.over_budget + (counters.admitted)
    )
    assert counters.admitted <= 2 * screen.per_address_per_s  # held plus refilled
    assert screen.admit(packet, B, 1.0)  # a newcomer's HEARTBEAT still gets through
