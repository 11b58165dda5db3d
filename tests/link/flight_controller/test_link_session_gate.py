"""The controller process's admission rules (SessionGate): which session starts it accepts,
refuses or calls busy, and what other addresses get. No sockets: the gate only decides."""

import logging

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.flight_controller.gate import (
    HEARTBEAT_REPLY_BUDGET,
    MAX_LOGGED_SOURCES,
    SessionGate,
)
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.signing import SIGNING_TICKS_PER_S, signing_timestamp_now

A, B = ("127.0.0.1", 5000), ("127.0.0.1", 5001)
PERIOD_US = 10_000


def _gate(signing=False):
    return SessionGate(PERIOD_US, signing=signing, state_timeout_s=0.5)


def _start(session_id=1, period_us=PERIOD_US, link_id=0, stamp=0, signature=None):
    return session_messages.SessionStart(
        session_id, "lockstep", period_us, 0, link_id, stamp, signature=signature
    )


def _decide(gate, start, sender, *, peer=A, live=False, now=0):
    return gate.decide(start, from_peer=sender == peer, peer=peer, live=live, own_timestamp=now)


def test_a_session_with_another_period_is_denied_with_both_periods():
    result, reason = _decide(_gate(), _start(period_us=4_000), A, peer=None)
    assert result == mav.MAV_RESULT_DENIED and "4000 us" in reason and "10000 us" in reason


def test_a_second_simulator_is_told_the_controller_is_busy():
    gate = _gate()
    gate.accept(_start())
    result, reason = _decide(gate, _start(2), B, live=True)
    assert result == mav.MAV_RESULT_TEMPORARILY_REJECTED and "busy with the flight of" in reason
    assert _decide(gate, _start(1), A, live=True) == (mav.MAV_RESULT_ACCEPTED, "")  # a resend
    assert _decide(gate, _start(2), B, live=False)[0] == mav.MAV_RESULT_ACCEPTED  # it is over
    gate.count_result(_start(2), mav.MAV_RESULT_TEMPORARILY_REJECTED, "busy", B)
    assert gate.counters.sessions_busy == gate.counters.sessions_refused == 1


def test_signed_sessions_must_be_fresh_newer_and_signed_with_their_link_id():
    gate, now = _gate(signing=True), signing_timestamp_now()
    good = _start(1, link_id=9, stamp=now, signature=(9, now + 3))
    assert _decide(gate, good, A, peer=None, now=now)[0] == mav.MAV_RESULT_ACCEPTED
    gate.accept(good)
    cases = [
        (_start(2, link_id=9, stamp=now + 10, signature=(8, now + 11)), "link id"),
        (_start(2, link_id=0, stamp=now + 10, signature=(0, now + 11)), "link id 1..255"),
        (_start(2, link_id=9, stamp=now - 5, signature=(9, now - 4)), "a replay?"),
        (_start(2, link_id=9, stamp=now + 10, signature=(9, now + 5)), "before its own start"),
        (_start(2, link_id=9, stamp=now + 10), "packet unsigned"),
    ]
    for start, says in cases:
        result, reason = _decide(gate, start, B, live=True, now=now)
        assert result == mav.MAV_RESULT_DENIED and says in reason, (start, reason)
    ahead = now + 60 * SIGNING_TICKS_PER_S
    stale = _start(3, link_id=9, stamp=ahead, signature=(9, ahead))
    result, reason = _decide(gate, stale, B, live=True, now=now)
    assert result == mav.MAV_RESULT_DENIED and "clocks that differ" in reason
    # a newer signed session from anyone takes over a live one: only key holders can sign it
    newer = _start(4, link_id=11, stamp=now + 100, signature=(11, now + 100))
    assert _decide(gate, newer, B, live=True, now=now)[0] == mav.MAV_RESULT_ACCEPTED


def test_a_session_end_of_another_session_is_denied_and_stragglers_begin_nothing():
    gate = _gate()
    gate.heard_session_start(A)
    gate.accept(_start(5))
    assert gate.end(session_messages.SessionEnd(6), flying=True) == mav.MAV_RESULT_DENIED
    assert gate.end(session_messages.SessionEnd(5), flying=True) == mav.MAV_RESULT_ACCEPTED
    allowed, why = gate.implicit_policy(A)
    assert not allowed and "speaks the session handshake" in why
    assert gate.implicit_policy(B)[0]  # another simulator without the handshake may fly
    assert not _gate(signing=True).implicit_policy(B)[0]


def test_a_session_flown_here_is_refused_when_it_comes_again():
    """A replay of a session start (same id and first timestamp) is refused, from anywhere,
    once the session was accepted; a resend from the simulator served now is not a replay."""
    gate = _gate()
    first = _start(5, stamp=1000)
    gate.accept(first)
    assert _decide(gate, first, A)[0] == mav.MAV_RESULT_ACCEPTED  # a resend
    result, reason = _decide(gate, first, B)
    assert result == mav.MAV_RESULT_DENIED and "flown here already: a replay?" in reason
    gate.end(session_messages.SessionEnd(5), flying=True)
    assert _decide(gate, first, A)[0] == mav.MAV_RESULT_DENIED
    # the same id with another first timestamp is another session (ids are random)
    assert _decide(gate, _start(5, stamp=2000), B)[0] == mav.MAV_RESULT_ACCEPTED
    # a simulator that stamps no sessions (0) is not remembered: nothing tells its sessions apart
    gate.accept(_start(6))
    gate.end(session_messages.SessionEnd(6), flying=True)
    assert _decide(gate, _start(6), B)[0] == mav.MAV_RESULT_ACCEPTED


def test_heartbeat_replies_are_rate_limited_per_address_and_in_all():
    gate = _gate()
    assert gate.may_reply_heartbeat(A, 0.0) and not gate.may_reply_heartbeat(A, 0.5)
    assert gate.may_reply_heartbeat(A, 1.0)
    many = [("127.0.0.1", 6000 + i) for i in range(3 * HEARTBEAT_REPLY_BUDGET)]
    replied = sum(gate.may_reply_heartbeat(address, 2.0) for address in many)
    assert replied == HEARTBEAT_REPLY_BUDGET  # a flood from many addresses is no amplifier


def test_other_addresses_are_logged_once_each_and_bounded(caplog):
    gate = _gate()
    with caplog.at_level(logging.WARNING, logger="quadcosim.link.controller"):
        for _ in range(3):
            gate.count_other(B, A, 0.0)
        for i in range(2 * MAX_LOGGED_SOURCES):
            gate.count_other(("127.0.0.1", 7000 + i), A, 0.0)
    assert gate.counters.other_address == 3 + 2 * MAX_LOGGED_SOURCES
    lines = [r.getMessage() for r in caplog.records]
    assert sum("127.0.0.1:5001" in line for line in lines) == 1
    assert len(lines) == MAX_LOGGED_SOURCES + 1  # then one summary line per period
