"""`quadcosim controller --gcs-listen`: the controller process seen by a ground station of any
system id (MAVSDK's 245 here) on a socket of its own, serving its gains as parameters."""

import dataclasses
import subprocess
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.controller.config import ControllerConfig
from quadcosim.link.flight_controller.process_options import READY_PREFIX
from quadcosim.link.simulator.spawn import controller_command
from quadcosim.link.wire.parameters import vehicle_parameters
from quadcosim.link.wire.udp import UdpSocket

WAIT_S = 10.0
"""How long an answer may take: the loop polls the socket at least every 50 ms; generous for a
loaded machine, and only a failure waits it out."""


@pytest.fixture(scope="module")
def controller():
    with UdpSocket(("127.0.0.1", 0)) as probe:
        port = probe.address[1]
    process = subprocess.Popen(
        controller_command(
            ["--controller", "pid", "--listen", "127.0.0.1:0", "--gcs-listen", f"127.0.0.1:{port}"]
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        line = process.stdout.readline()
        assert line.startswith(READY_PREFIX), line
        control = line[len(READY_PREFIX) :].strip()
        yield ("127.0.0.1", port), control
    finally:
        process.terminate()
        process.communicate(timeout=20)


def _exchange(address, messages, done):
    """Send messages from system 245 to address; collect replies until done(replies)."""
    link = mav.MAVLink(None, 245, mav.MAV_COMP_ID_MISSIONPLANNER)
    link.robust_parsing = True
    replies = []
    with UdpSocket(("127.0.0.1", 0), learn_peer=False) as station:
        for msg in messages:
            station.send_to(msg.pack(link), address)
        deadline = time.monotonic() + WAIT_S
        while time.monotonic() < deadline and not done(replies):
            received = station.recv_from(0.1)
            if received is not None:
                replies += link.parse_buffer(received[0]) or []
    return replies


GCS_HEARTBEAT = mav.MAVLink_heartbeat_message(
    mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
)


def test_any_ground_station_gets_the_controllers_heartbeat(controller):
    gcs, _ = controller
    replies = _exchange(gcs, [GCS_HEARTBEAT], lambda r: any(m.get_type() == "HEARTBEAT" for m in r))
    (heartbeat, *_) = [m for m in replies if m.get_type() == "HEARTBEAT"]
    assert (heartbeat.get_srcSystem(), heartbeat.get_srcComponent()) == (1, 191)
    assert heartbeat.type == mav.MAV_TYPE_ONBOARD_CONTROLLER


def test_the_controllers_gains_are_its_parameters(controller):
    gcs, _ = controller
    expected = vehicle_parameters(ControllerConfig(), None)
    replies = _exchange(
        gcs,
        [
            GCS_HEARTBEAT,
            mav.MAVLink_param_request_list_message(1, 191),
            mav.MAVLink_param_set_message(1, 191, b"PID_KP", 9.0, mav.MAV_PARAM_TYPE_REAL32),
        ],
        lambda r: (
            sum(m.get_type() == "PARAM_VALUE" for m in r) > len(expected)
            and any(m.get_type() == "STATUSTEXT" for m in r)
        ),
    )
    values = [m for m in replies if m.get_type() == "PARAM_VALUE"]
    listed = {v.param_id: v.param_value for v in values[: len(expected)]}
    assert {v.param_count for v in values} == {len(expected)}
    assert listed == pytest.approx({p.name: p.value for p in expected}, rel=1e-7)
    assert values[-1].param_id == "PID_KP" and values[-1].param_value == 4.5  # unchanged
    (text,) = [m.text for m in replies if m.get_type() == "STATUSTEXT"]
    assert text.startswith("PARAM_SET PID_KP refused")
    assert not any(p.name.startswith(("SIM_DURATION", "HOME_")) for p in expected)


def test_the_station_serves_the_gains_in_effect():
    """Following the controller's gains (as the controller process has it follow its
    session's), a parameter read after an in-flight change gives the new value."""
    from quadcosim.link.ground_station.controller_station import ControllerStation

    config = [ControllerConfig()]
    station = ControllerStation(("127.0.0.1", 0), vehicle_parameters(config[0], None))
    station.follow_gains(lambda: config[0])
    station.open()
    try:
        read = mav.MAVLink_param_request_read_message(1, 191, b"ATT_WN_3", -1)

        def ask():
            replies = []
            link = mav.MAVLink(None, 245, mav.MAV_COMP_ID_MISSIONPLANNER)
            with UdpSocket(("127.0.0.1", 0), learn_peer=False) as gcs:
                gcs.send_to(read.pack(link), station.address)
                deadline = time.monotonic() + WAIT_S
                while time.monotonic() < deadline and not replies:
                    station.poll()
                    received = gcs.recv_from(0.05)
                    if received is not None:
                        replies += link.parse_buffer(received[0]) or []
            return [(m.param_id, m.param_value) for m in replies if m.get_type() == "PARAM_VALUE"]

        assert ask() == [("ATT_WN_3", 10.0)]
        attitude = dataclasses.replace(config[0].attitude, natural_frequency_rad_s=(25, 25, 50))
        config[0] = dataclasses.replace(config[0], attitude=attitude)
        assert ask() == [("ATT_WN_3", 50.0)]
    finally:
        station.close()
