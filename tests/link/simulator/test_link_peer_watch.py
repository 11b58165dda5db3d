"""PeerWatch: what identifies a restarted controller, and what is only an echo of an earlier
flight (docs/mavlink.md §5). No sockets; the clock is passed in."""

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.simulator.peer_watch import PEER_SILENCE_S, PeerWatch
from quadcosim.units import NS_PER_S

STANDBY, ACTIVE, CRITICAL = mav.MAV_STATE_STANDBY, mav.MAV_STATE_ACTIVE, mav.MAV_STATE_CRITICAL


def _flown():
    """A watch whose controller flew this session: settled, a step answered, ACTIVE."""
    watch = PeerWatch()
    watch.session_settled()
    watch.answered()
    assert watch.heartbeat(ACTIVE) == (False, False)
    return watch


def test_states_of_an_earlier_flight_are_no_restart_and_no_failsafe():
    watch = PeerWatch()
    for status in (ACTIVE, CRITICAL, STANDBY):  # heard before our session was answered
        assert watch.heartbeat(status) == (False, False)
    watch.answered()  # an answer before the session's ACK is no evidence either
    watch.session_settled()
    assert watch.heartbeat(ACTIVE) == (False, False)
    assert watch.heartbeat(STANDBY) == (False, False)  # the STANDBY of the session's start


def test_standby_after_flying_this_session_is_a_restart_once():
    watch = _flown()
    assert watch.heartbeat(CRITICAL) == (False, True)  # its failsafe, once
    assert watch.heartbeat(CRITICAL) == (False, False)
    assert watch.heartbeat(STANDBY) == (True, False)
    assert watch.heartbeat(STANDBY) == (False, False)  # the same restart, not another


def test_a_new_session_start_clears_what_the_controller_flew():
    watch = _flown()
    watch.session_started()
    assert watch.heartbeat(STANDBY) == (False, False)  # our own new session's STANDBY


def test_a_controller_without_sessions_is_watched_from_each_session_start():
    watch = _flown()
    watch.session_started()
    watch.session_settled()  # what SimulatorLink does when no ACK will come
    watch.answered()
    watch.heartbeat(ACTIVE)
    assert watch.heartbeat(STANDBY) == (True, False)


def test_another_address_takes_over_only_after_the_silence():
    watch = PeerWatch()
    assert watch.may_take_over(0)  # no controller yet
    watch.heard(10**9)
    silence_ns = round(PEER_SILENCE_S * NS_PER_S)
    assert not watch.may_take_over(10**9 + silence_ns - 1)
    assert watch.may_take_over(10**9 + silence_ns)
