"""A replay of QGroundControl's connect sequence against the ground-station stream: each
message QGroundControl sends on connecting to a PX4 vehicle, in its order, gets an answer.

The order follows QGroundControl's source (src/Vehicle/InitialConnectStateMachine.cc: request
AUTOPILOT_VERSION, the protocol version, component metadata/information, then ParameterManager's
PARAM_REQUEST_LIST, MissionManager's download of the mission, the geofence and the rally
points; Vehicle.cc asks for HOME_POSITION and sets message intervals; FTPManager opens
@PARAM/param.pck where a vehicle offers FTP). Real UDP sockets and MAVLink bytes; the stream is
stepped with a fixed state and a fake clock, so the replay is quick and machine-independent.
"""

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ActuatorOutput, Command, VehicleState
from quadcosim.link.ground_station.stream import GroundStationStream
from quadcosim.link.ground_station.vehicle_messages import CAPABILITIES
from quadcosim.link.wire.udp import UdpSocket
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.spec.scenario import load_scenario

QGC = (255, mav.MAV_COMP_ID_MISSIONPLANNER)
MAX_STEPS = 50
"""Steps (each a poll: the fake clock advances 20 ms a step) an answer may take."""


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Qgc:
    """The ground station's side: sends, then steps the stream until the answer arrives."""

    def __init__(self, socket, stream, clock):
        self.socket, self.stream, self.clock = socket, stream, clock
        self.link = mav.MAVLink(None, *QGC)
        self.link.robust_parsing = True
        self.vehicle = None
        self.k = 0

    def heard(self):
        out = []
        for data, sender in iter(lambda: self.socket.poll_from(), None):
            self.vehicle = sender
            out += self.link.parse_buffer(data) or []
        return out

    def step(self):
        self.clock.now += 0.02
        state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
        output = ActuatorOutput(np.full(4, 2.0), Command(np.zeros(4)), 0.1)
        self.stream.step(self.k, self.k * 0.01, state, output)
        self.k += 1

    def ask(self, msg, done):
        """Send `msg`; step until `done(replies so far)` holds; return the replies."""
        self.socket.send_to(msg.pack(self.link), self.vehicle)
        replies = []
        for _ in range(MAX_STEPS):
            self.step()
            replies += [r for r in self.heard() if r.get_type() not in ("BAD_DATA",)]
            if done(replies):
                return replies
        pytest.fail(f"no answer to {msg.get_type()} within {MAX_STEPS} steps: {replies}")


def _command(command, p1=0.0, p2=0.0):
    return mav.MAVLink_command_long_message(1, 1, command, 0, p1, p2, 0, 0, 0, 0, 0)


def _ack_of(command):
    def done(replies):
        return any(r.get_type() == "COMMAND_ACK" and r.command == command for r in replies)

    return done


def _has(kind, count=1):
    return lambda replies: sum(r.get_type() == kind for r in replies) >= count


def _result(replies, command):
    (ack,) = [r for r in replies if r.get_type() == "COMMAND_ACK" and r.command == command]
    return ack.result


@pytest.fixture(scope="module")
def qgc():
    scenario = load_scenario("figure8").with_duration(2.0)
    with UdpSocket(("127.0.0.1", 0)) as socket:
        clock = Clock()
        stream = GroundStationStream.for_flight(
            socket.address,
            mode="lockstep",
            scenario=scenario,
            config=controller_config(scenario, None),
        )
        stream.clock = clock
        stream.open()
        station = Qgc(socket, stream, clock)
        assert any(m.get_type() == "HEARTBEAT" for m in station.heard())  # the vehicle speaks
        heartbeat = mav.MAVLink_heartbeat_message(
            mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
        )
        socket.send_to(heartbeat.pack(station.link), station.vehicle)
        yield station
        stream.close()


def test_qgc_connect_sequence_gets_an_answer_to_each(qgc):
    request = mav.MAV_CMD_REQUEST_MESSAGE
    replies = qgc.ask(
        _command(request, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION), _has("AUTOPILOT_VERSION")
    )
    assert _result(replies, request) == mav.MAV_RESULT_ACCEPTED
    (version,) = [r for r in replies if r.get_type() == "AUTOPILOT_VERSION"]
    assert version.capabilities == CAPABILITIES
    assert not version.capabilities & mav.MAV_PROTOCOL_CAPABILITY_FTP  # so QGC asks no FTP
    replies = qgc.ask(_command(mav.MAV_CMD_REQUEST_PROTOCOL_VERSION, 1), _ack_of(519))
    assert _result(replies, 519) == mav.MAV_RESULT_UNSUPPORTED  # QGC: MAVLink 2, it sees
    for metadata in (397, 395):  # COMPONENT_METADATA, then the older COMPONENT_INFORMATION
        replies = qgc.ask(_command(request, metadata), _ack_of(request))
        assert _result(replies, request) == mav.MAV_RESULT_UNSUPPORTED


def test_qgc_gets_every_parameter_with_count_and_index(qgc):
    first = qgc.ask(mav.MAVLink_param_request_list_message(1, 1), _has("PARAM_VALUE"))
    count = [r for r in first if r.get_type() == "PARAM_VALUE"][0].param_count
    values = [r for r in first if r.get_type() == "PARAM_VALUE"]
    assert len(values) == count and sorted(v.param_index for v in values) == list(range(count))
    again = qgc.ask(mav.MAVLink_param_request_read_message(1, 1, b"", 3), _has("PARAM_VALUE"))
    assert [v.param_index for v in again if v.get_type() == "PARAM_VALUE"] == [3]
    by_name = qgc.ask(
        mav.MAVLink_param_request_read_message(1, 1, b"PID_KD", -1), _has("PARAM_VALUE")
    )
    (kd,) = [v for v in by_name if v.get_type() == "PARAM_VALUE"]
    assert kd.param_id == "PID_KD" and abs(kd.param_value - 2.1) < 1e-6


def test_qgc_downloads_the_mission_and_empty_fence_and_rally(qgc):
    replies = qgc.ask(mav.MAVLink_mission_request_list_message(1, 1, 0), _has("MISSION_COUNT"))
    (count,) = [r.count for r in replies if r.get_type() == "MISSION_COUNT"]
    assert count > 1
    for seq in range(count):
        items = qgc.ask(
            mav.MAVLink_mission_request_int_message(1, 1, seq, 0), _has("MISSION_ITEM_INT")
        )
        (item,) = [r for r in items if r.get_type() == "MISSION_ITEM_INT"]
        assert item.seq == seq and item.command == mav.MAV_CMD_NAV_WAYPOINT
    wrong = qgc.ask(mav.MAVLink_mission_request_int_message(1, 1, count, 0), _has("MISSION_ACK"))
    assert [r.type for r in wrong if r.get_type() == "MISSION_ACK"] == [
        mav.MAV_MISSION_INVALID_SEQUENCE
    ]
    for kind in (mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY):
        replies = qgc.ask(
            mav.MAVLink_mission_request_list_message(1, 1, kind), _has("MISSION_COUNT")
        )
        assert [r.count for r in replies if r.get_type() == "MISSION_COUNT"] == [0]


def test_qgc_gets_home_message_intervals_and_an_ftp_nak(qgc):
    request = mav.MAV_CMD_REQUEST_MESSAGE
    replies = qgc.ask(_command(request, mav.MAVLINK_MSG_ID_HOME_POSITION), _has("HOME_POSITION"))
    (home,) = [r for r in replies if r.get_type() == "HOME_POSITION"]
    assert (home.latitude, home.longitude, home.altitude) == (473977420, 85455940, 488000)
    interval = mav.MAV_CMD_SET_MESSAGE_INTERVAL
    replies = qgc.ask(_command(interval, mav.MAVLINK_MSG_ID_VFR_HUD, 100_000), _ack_of(interval))
    assert _result(replies, interval) == mav.MAV_RESULT_ACCEPTED
    hud = qgc.ask(
        _command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD),
        _has("MESSAGE_INTERVAL"),
    )
    assert [r.interval_us for r in hud if r.get_type() == "MESSAGE_INTERVAL"] == [100_000]
    before = qgc.stream.counters.messages_sent
    replies = qgc.ask(_command(interval, 60_000, 1000), _ack_of(interval))  # no such message
    assert _result(replies, interval) == mav.MAV_RESULT_DENIED
    assert qgc.stream.counters.messages_sent > before
    opened = b"\x00\x00\x00\x04\x00\x00\x00\x00\x00\x00\x00\x00@PARAM/param.pck"
    ftp = mav.MAVLink_file_transfer_protocol_message(0, 1, 1, list(opened.ljust(251, b"\0")))
    replies = qgc.ask(ftp, _has("FILE_TRANSFER_PROTOCOL"))
    (nak,) = [bytes(r.payload) for r in replies if r.get_type() == "FILE_TRANSFER_PROTOCOL"]
    assert nak[3] == 129 and nak[5] == 4  # NAK of OpenFileRO
