"""Bad input from a ground station: whatever it sends (random bytes, requests with random ids,
indices, sequence numbers and payloads, floods) gets the protocols' error answers or nothing,
never an exception; the stream keeps streaming."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ActuatorOutput, Command, VehicleState
from quadcosim.link.ground_station import station_requests
from quadcosim.link.ground_station.geodetic import Geodetic
from quadcosim.link.ground_station.parameters import Parameter
from quadcosim.link.ground_station.station_requests import VehicleData, answer
from quadcosim.link.ground_station.stream import GroundStationStream
from quadcosim.link.ground_station.vehicle_messages import Snapshot
from quadcosim.link.wire.udp import UdpSocket

HOME = Geodetic(47.397742, 8.545594, 488.0)
FUZZ = settings(max_examples=200, deadline=None, derandomize=True)
floats = st.floats(allow_nan=True, allow_infinity=True, width=32)


def _data():
    return VehicleData(
        HOME,
        parameters=(Parameter("PID_KP", 4.5, "x"), Parameter("PID_KI", 0.8, "y")),
        waypoints=(HOME, Geodetic(47.3978, 8.5456, 489.0)),
    )


def _snap():
    return Snapshot(1.0, VehicleState.hover_at(np.array([0.0, 0.0, 1.0])), HOME, armed=True)


def _encoded(msg):
    """As it arrives: packed by a station (255, 190) and parsed back."""
    link = mav.MAVLink(None, 255, 190)
    return link.parse_char(msg.pack(link))


@FUZZ
@given(st.integers(0, 2**16 - 1), floats, floats)
def test_any_command_gets_one_ack(command, p1, p2):
    msg = _encoded(mav.MAVLink_command_long_message(1, 1, command, 0, p1, p2, 0, 0, 0, 0, 0))
    replies = answer(msg, _data(), _snap, 0.0)
    acks = [r for r in replies if r.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1 and acks[0].command == command
    assert acks[0].result in (
        mav.MAV_RESULT_ACCEPTED,
        mav.MAV_RESULT_DENIED,
        mav.MAV_RESULT_UNSUPPORTED,
        mav.MAV_RESULT_TEMPORARILY_REJECTED,
    )


@FUZZ
@given(st.binary(max_size=16), st.integers(-(2**15), 2**15 - 1), st.integers(0, 2**16 - 1))
def test_any_parameter_or_mission_request_is_answered_or_ignored(name, index, seq):
    data = _data()
    read = _encoded(mav.MAVLink_param_request_read_message(1, 1, name, index))
    values = answer(read, data, _snap, 0.0)
    assert len(values) <= 1 and all(v.param_index < 2 for v in values)
    setting = _encoded(mav.MAVLink_param_set_message(1, 1, name, 1.0, 9))
    replies = answer(setting, data, _snap, 0.0)
    assert [r.param_value for r in replies if r.get_type() == "PARAM_VALUE"] in ([], [4.5], [0.8])
    item = answer(_encoded(mav.MAVLink_mission_request_int_message(1, 1, seq, 0)), data, _snap, 0.0)
    assert len(item) == 1 and item[0].get_type() == (
        "MISSION_ITEM_INT" if seq < 2 else "MISSION_ACK"
    )


@FUZZ
@given(st.binary(min_size=251, max_size=251))
def test_any_ftp_payload_gets_a_nak(payload):
    msg = _encoded(mav.MAVLink_file_transfer_protocol_message(0, 1, 1, list(payload)))
    (nak,) = answer(msg, _data(), _snap, 0.0)
    assert nak.payload[3] == station_requests.FTP_NAK and nak.payload[5] == payload[3]


def test_a_flood_of_parameter_lists_is_answered_once_a_second():
    data, request = _data(), _encoded(mav.MAVLink_param_request_list_message(1, 1))
    sent = [len(answer(request, data, _snap, k * 0.01)) for k in range(300)]  # 3 s, 100 Hz
    assert sum(sent) == 3 * len(data.parameters) and sent[0] == len(data.parameters)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(st.binary(min_size=1, max_size=300), min_size=1, max_size=20))
def test_garbage_datagrams_never_stop_the_stream(datagrams):
    with UdpSocket(("127.0.0.1", 0)) as station:
        clock = [0.0]
        stream = GroundStationStream(
            station.address, mode="lockstep", data=_data(), clock=lambda: clock[0]
        )
        stream.open()
        vehicle = station.poll_from()[1]
        for datagram in datagrams:
            station.send_to(b"\xfd" + datagram, vehicle)
        output = ActuatorOutput(np.zeros(4), Command(np.zeros(4)), 0.1)
        for k in range(5):
            clock[0] += 0.3
            stream.step(k, k * 0.01, _snap().state, output)
        stream.close()
        assert stream.counters.telemetry_sent >= 5
