"""SimulatorLink without sockets: peer learning and changes, answers, internals, the event step,
and what tells a restarted controller from an echo of an earlier flight (PeerWatch)."""

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command
from quadcosim.link.simulator.internals import InternalsSupply
from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.simulator.peer_watch import PEER_SILENCE_S
from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.units import NS_PER_S

FIRST = ("127.0.0.1", 40001)
SECOND = ("127.0.0.1", 40002)
SILENT_NS = round(PEER_SILENCE_S * NS_PER_S)


def _link():
    answers = []
    link = SimulatorLink(None, LinkStats(), lambda controls, arrival_ns: answers.append(controls))
    return link, answers


def _heartbeat(status=mav.MAV_STATE_STANDBY):
    controller = MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
    return controller.encode(housekeeping.heartbeat_message(codec.CONTROLLER, status, False, "pid"))


def _answer_and_internals(time_us):
    controller = MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
    actuator = codec.actuator_message(codec.ActuatorControls(time_us, np.full(4, 0.5), True))
    internals = codec.internals_message(
        codec.ControllerInternals(time_us, Command(np.zeros(4)), 0.2)
    )
    return controller.encode(actuator) + controller.encode(internals)


def test_the_peer_is_learned_from_a_heartbeat_and_reported_once():
    link, _ = _link()
    link.at_step(7, 0.07)
    link.handle_datagram(_heartbeat(), FIRST)
    assert link.peer == FIRST and link.peer_status == mav.MAV_STATE_STANDBY
    assert link.peer_changed
    assert link.take_peer_changed() and not link.take_peer_changed()
    (event,) = link.stats.events
    assert (event.kind, event.step, event.t_s) == ("peer", 7, 0.07)


def test_packets_from_elsewhere_are_dropped_until_a_heartbeat_comes_from_there_later():
    link, answers = _link()
    link.handle_datagram(_heartbeat(), FIRST, 0)
    link.handle_datagram(_answer_and_internals(0), SECOND, 1)
    assert answers == [] and link.peer == FIRST
    assert link.screen.counters.bad_header == 1  # not a HEARTBEAT: dropped unparsed
    # a HEARTBEAT from elsewhere while the controller still talks: a replay, or an intruder
    link.handle_datagram(_heartbeat(), FIRST, SILENT_NS - 1)
    link.handle_datagram(_heartbeat(), SECOND, SILENT_NS)
    assert link.peer == FIRST and link.foreign_address == 1
    # once it has been silent for PEER_SILENCE_S: a restarted controller on a new socket
    link.handle_datagram(_heartbeat(), SECOND, 2 * SILENT_NS - 1)
    assert link.peer == SECOND and "was 127.0.0.1:40001" in link.stats.events[-1].message


def test_answers_go_to_the_handler_and_internals_make_the_peer_send():
    link, answers = _link()
    link.handle_datagram(_heartbeat(), FIRST, 0)
    link.handle_datagram(_answer_and_internals(10_000), FIRST, 0)
    assert [a.time_us for a in answers] == [10_000]
    assert link.internals.supply is InternalsSupply.SENDS
    assert link.internals.get(10_000).controller_ms == pytest.approx(0.2, rel=1e-6)
    link.handle_datagram(_heartbeat(), SECOND, SILENT_NS)  # another controller: unknown again
    assert link.internals.supply is InternalsSupply.UNKNOWN


def test_a_standby_heartbeat_after_flying_this_session_is_a_restarted_controller():
    link, _ = _link()
    link.handle_datagram(_heartbeat(mav.MAV_STATE_ACTIVE), FIRST)
    link.take_peer_changed()
    link.handle_datagram(_heartbeat(mav.MAV_STATE_CRITICAL), FIRST)
    link.handle_datagram(_heartbeat(mav.MAV_STATE_STANDBY), FIRST)
    # before this flight's session was answered and a step of it: another flight's states
    assert not link.peer_changed and [e.kind for e in link.stats.events] == ["peer"]
    link.watch.session_settled()  # as the session's COMMAND_ACK does
    link.handle_datagram(_heartbeat(mav.MAV_STATE_ACTIVE), FIRST)
    link.handle_datagram(_heartbeat(mav.MAV_STATE_STANDBY), FIRST)
    assert not link.peer_changed  # no step answered yet: the STANDBY of a session's start
    link.handle_datagram(_answer_and_internals(0), FIRST)
    link.handle_datagram(_heartbeat(mav.MAV_STATE_ACTIVE), FIRST)
    assert not link.peer_changed
    link.handle_datagram(_heartbeat(mav.MAV_STATE_STANDBY), FIRST)
    assert link.take_peer_changed()
    assert "restarted" in link.stats.events[-1].message


def test_the_counters_report_adds_foreign_addresses_to_the_rejected():
    link, _ = _link()
    link.handle_datagram(_heartbeat(), FIRST, 0)
    link.handle_datagram(_answer_and_internals(0), SECOND, 0)  # screened: one datagram
    link.handle_datagram(_heartbeat(), SECOND, 0)  # decoded, from elsewhere: one packet
    report = link.counters_report(lost_steps=3)
    assert report["packets"]["rejected"] == 2 and report["packets"]["lost"] == 3
    assert report["foreign_address"] == 1 and report["screen_counters"]["bad_header"] == 1
    assert report["packets"]["accepted"] == 2
