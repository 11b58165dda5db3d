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
from quadcosim.link.ground_station.station_requests import VehicleData, answer
from quadcosim.link.ground_station.stream import GroundStationStream
from quadcosim.link.ground_station.vehicle_messages import Snapshot
from quadcosim.link.wire.parameters import Parameter
from quadcosim.link.wire.udp import UdpSocket

HOME = Geodetic(47.397742, 8.545594, 488.0)
FUZZ = settings(max_examples=200, deadline=None, derandomize=True)
floats = st.floats(allow_nan=True, allow_infinity=True, width=32)


def _data():
    return VehicleData(
        HOME,
        parameters=(
            Parameter("PID_KP", 4.5, "config.position_pid.kp_1_s2"),
            Parameter("PID_KI", 0.8, "config.position_pid.ki_1_s3"),
        ),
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


def _gain_exchange(forward_gain, seconds_after):
    """PARAM_SET PID_KP = 6 to a stream that forwards gains; what the station hears once the
    stream has been stepped `seconds_after` later (fake clock)."""
    link = mav.MAVLink(None, 255, 190)
    with UdpSocket(("127.0.0.1", 0)) as station:
        clock = [0.0]
        stream = GroundStationStream(
            station.address,
            mode="realtime",
            data=_data(),
            forward_gain=forward_gain,
            clock=lambda: clock[0],
        )
        stream.open()
        vehicle = station.poll_from()[1]
        station.send_to(mav.MAVLink_param_set_message(1, 1, b"PID_KP", 6.0, 9).pack(link), vehicle)
        output = ActuatorOutput(np.zeros(4), Command(np.zeros(4)), 0.1)
        for k, t in enumerate((0.1, 0.1 + seconds_after)):
            clock[0] = t
            stream.step(k, k * 0.01, _snap().state, output)
        heard = []
        while (received := station.poll_from()) is not None:
            heard += link.parse_buffer(received[0]) or []
        stream.close()
    values = [(m.param_id, m.param_value) for m in heard if m.get_type() == "PARAM_VALUE"]
    texts = [m.text for m in heard if m.get_type() == "STATUSTEXT"]
    return values, texts, stream


def test_a_forwarded_gain_the_controller_takes_is_passed_on():
    asked = []

    def forward(name, old, new, on_value):
        asked.append((name, old, new))
        on_value(name, new)  # the controller's PARAM_VALUE
        return True

    values, _, stream = _gain_exchange(forward, 0.0)
    assert asked == [("PID_KP", 4.5, 6.0)] and values == [("PID_KP", 6.0)]
    assert stream.data.parameters[0].value == 6.0  # a later list says 6 too


def test_a_forwarded_gain_nobody_answers_is_reported_unchanged():
    from quadcosim.link.ground_station.stream import GAIN_ANSWER_TIMEOUT_S

    values, texts, _ = _gain_exchange(lambda *_: True, GAIN_ANSWER_TIMEOUT_S)
    assert values == [("PID_KP", 4.5)]
    assert "PARAM_SET PID_KP: not answered, still 4.5" in texts
    early, _, _ = _gain_exchange(lambda *_: True, GAIN_ANSWER_TIMEOUT_S / 2)
    assert early == []  # still waiting for the controller


def test_a_refusal_says_why_by_transport_and_parameter():
    """In lockstep and in-process flights every PARAM_SET is refused for reproducibility; in real
    time a fixed controller setting says why it is fixed and a scenario value that it is the
    scenario's (a setting that may change is forwarded; refused only when not reachable)."""
    horizon, gain = "config.mpc.horizon_steps", "config.attitude.natural_frequency_rad_s[2]"
    assert station_requests.refusal("lockstep", gain) == "a lockstep flight stays reproducible"
    assert station_requests.refusal("inproc", gain) == "an in-process flight stays reproducible"
    assert station_requests.refusal("realtime", horizon).startswith("the prediction horizon")
    assert (
        station_requests.refusal("realtime", "scenario.seed") == station_requests.SCENARIO_REFUSAL
    )
    assert (
        station_requests.refusal("realtime", gain) == station_requests.PARAM_SET_REFUSAL["realtime"]
    )
