"""The session handshake on the wire: COMMAND_LONG / COMMAND_ACK / STATUSTEXT, the session
filter of a signing endpoint, and the rejection reasons errors quote."""

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, housekeeping, session_messages
from quadcosim.link.wire.codec import LinkDecodeError
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.rejections import Rejections
from quadcosim.link.wire.signing import SigningConfig, packet_signature

KEY = bytes(range(32))
T0 = 2**47 + 12_345  # a 48-bit signing timestamp: needs both 24-bit halves


def _through(sender, receiver, msg):
    return receiver.decode(sender.encode(msg))


def test_a_session_start_survives_the_float32_parameters_exactly():
    start = session_messages.SessionStart(2**24 - 1, "realtime", 4_000, 123_456, 200, T0)
    sim, ctl = MavlinkEndpoint(codec.SIMULATOR), MavlinkEndpoint(codec.CONTROLLER)
    (got,) = _through(sim, ctl, session_messages.session_start_message(start, codec.CONTROLLER))
    assert got == start  # unsigned: signature None, as start's
    assert got.control_period_s == 0.004


def test_a_signed_session_start_carries_its_packets_signature():
    sim = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY, 42, T0))
    ctl = MavlinkEndpoint(codec.CONTROLLER, signing=SigningConfig(KEY, 0, T0))
    start = session_messages.SessionStart(7, "lockstep", 10_000, 0, 42, T0)
    (got,) = _through(sim, ctl, session_messages.session_start_message(start, codec.CONTROLLER))
    assert got.signature == (42, T0)


@pytest.mark.parametrize(
    ("field", "value", "says"),
    [("param2", 3.0, "mode"), ("param1", 1.5, "whole number"), ("param5", 300.0, "link id")],
)
def test_a_broken_session_start_is_refused_with_its_reason(field, value, says):
    msg = session_messages.session_start_message(
        session_messages.SessionStart(7, "lockstep", 10_000), codec.CONTROLLER
    )
    setattr(msg, field, value)
    with pytest.raises(LinkDecodeError, match=says):
        session_messages.command_from_message(msg)


def test_other_commands_and_acks_decode():
    msg = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_DO_SET_SERVO, 0, 1, 0, 0, 0, 0, 0, 0)
    assert session_messages.command_from_message(msg) == session_messages.OtherCommand(
        mav.MAV_CMD_DO_SET_SERVO
    )
    ack = session_messages.ack_message(
        session_messages.SESSION_START, mav.MAV_RESULT_DENIED, 99, codec.SIMULATOR
    )
    got = session_messages.ack_from_message(ack)
    assert (got.command, got.result, got.session_id) == (31010, mav.MAV_RESULT_DENIED, 99)
    assert got.result_name == "MAV_RESULT_DENIED"
    end = session_messages.session_end_message(session_messages.SessionEnd(99), codec.CONTROLLER)
    assert session_messages.command_from_message(end) == session_messages.SessionEnd(99)


@pytest.mark.parametrize("length", [10, 50, 100, 120, 199])
def test_long_statustext_is_chunked_and_joined(length):
    text = "".join(chr(ord("a") + i % 26) for i in range(length))
    messages = session_messages.statustext_messages(mav.MAV_SEVERITY_WARNING, text)
    assert all(len(m.text) <= session_messages.STATUSTEXT_CHARS for m in messages)
    joiner = session_messages.StatusTextJoiner()
    sim, ctl = MavlinkEndpoint(codec.SIMULATOR), MavlinkEndpoint(codec.CONTROLLER)
    joined = [joiner.add(_through(ctl, sim, m)[0]) for m in messages]
    assert joined[:-1] == [None] * (len(messages) - 1) and joined[-1] == text


def test_the_session_filter_drops_another_sessions_packets():
    ctl = MavlinkEndpoint(codec.CONTROLLER, signing=SigningConfig(KEY))
    now = ctl.signing_timestamp
    ctl.use_session_link(5, now)
    ours = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY, 5, now + 10))
    replay = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY, 7, now - 1000))
    older = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY, 5, now - 1000))
    state = codec.odometry_message(0, VehicleState.hover_at(np.zeros(3)))
    for other in (replay, older):
        assert _through(other, ctl, state) == []
        # HEARTBEAT and COMMAND_LONG pass: a newcomer gets a HEARTBEAT back, a session start
        # is judged by the session logic
        assert len(_through(other, ctl, housekeeping.heartbeat_message(codec.SIMULATOR))) == 1
    assert len(_through(ours, ctl, state)) == 1
    assert ctl.counters.other_session == 2
    detail = ctl.rejections.total["other_session"].detail
    assert "link id 7" in detail and "a replay?" in detail


def test_signing_with_the_session_link_id():
    sim = MavlinkEndpoint(codec.SIMULATOR, signing=SigningConfig(KEY, 0, T0))
    sim.use_session_link(9, T0 + 500, accept_only=False)
    packet = sim.encode(housekeeping.heartbeat_message(codec.SIMULATOR))
    link_id, stamp = packet_signature(packet)
    assert link_id == 9 and stamp >= T0 + 500 and sim.session_link is None
    assert (
        packet_signature(
            MavlinkEndpoint(codec.SIMULATOR).encode(housekeeping.heartbeat_message(codec.SIMULATOR))
        )
        is None
    )


def test_rejections_name_the_dominant_reason_of_the_window():
    rejections = Rejections()
    assert rejections.describe() == ""
    rejections.note("foreign_system", None, "system id 2, expected 1")
    for t in (1000, 2000, 3000):
        rejections.note("unexpected_answers", "HIL_ACTUATOR_CONTROLS", f"time_usec {t} ...")
    assert rejections.describe() == (
        "; 3 HIL_ACTUATOR_CONTROLS arrived and were rejected: time_usec 1000 ..."
    )
    rejections.clear_window()
    rejections.note("foreign_system", None, "system id 3, expected 1")
    assert rejections.describe() == "; 1 packet was rejected: system id 3, expected 1"
    rejections.clear_window()  # nothing since: the flight's dominant reason
    assert rejections.describe().startswith("; 3 HIL_ACTUATOR_CONTROLS arrived")
    assert rejections.total["foreign_system"].count == 2


def test_endpoint_rejections_quote_the_first_offending_values():
    sim = MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id)
    other = MavlinkEndpoint(codec.Identity(2, 1, mav.MAV_TYPE_QUADROTOR, 0))
    sim.decode(other.encode(housekeeping.heartbeat_message(other.identity)))
    assert sim.rejections.describe() == "; 1 packet was rejected: system id 2, expected 1"
    ctl = MavlinkEndpoint(codec.CONTROLLER)
    bad = mav.MAVLink_hil_actuator_controls_message(0, [3.4] * 4 + [0.0] * 12, 0, 0)
    sim.rejections.clear_window()
    sim.decode(ctl.encode(bad))
    assert "controls[0] = 3.4 outside [0, 1]" in sim.rejections.describe()
