"""The ground-station port (--gcs): a pymavlink ground station process, and MAVProxy where it is
installed, watch real flights over every transport; the flight does not notice."""

import json
import math
import os
import select
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ActuatorOutput, Command, VehicleState
from quadcosim.link.ground_station.geodetic import Geodetic
from quadcosim.link.ground_station.mission import MAX_WAYPOINTS
from quadcosim.link.ground_station.station_requests import VehicleData
from quadcosim.link.ground_station.stream import GroundStationStream
from quadcosim.link.ground_station.vehicle_messages import (
    HOLD_MODE,
    OFFBOARD_MODE,
    Snapshot,
    attitude_message,
    local_position_message,
    sys_status_message,
)
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.parameters import vehicle_parameters
from quadcosim.link.wire.udp import UdpSocket, format_address
from quadcosim.scenarios.experiments.run import RunInterrupted, run_flight
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.spec.scenario import load_scenario

GROUND_STATION = Path(__file__).with_name("ground_station.py")
FINISH_S = 30.0
MAVPROXY_START_S = 60.0


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


HOME = Geodetic(47.397742, 8.545594, 488.0)


def test_telemetry_is_in_the_link_frames():
    state = VehicleState(
        np.array([1.0, 2.0, 3.0]),
        np.array([0.1, 0.2, 0.3]),
        np.array([0.1, 0.2, 0.0]),
        np.array([0.01, 0.02, 0.03]),
    )
    snap = Snapshot(1.25, state, HOME, armed=True)
    attitude, position = attitude_message(snap), local_position_message(snap)
    assert attitude.time_boot_ms == position.time_boot_ms == 1250
    assert (position.x, position.y, position.z) == (2.0, 1.0, -3.0)  # ENU -> NED
    assert (position.vx, position.vy, position.vz) == (0.2, 0.1, -0.3)
    # psi = 0 faces East: NED yaw +90 deg; pitch about y-left flips sign; rates FLU -> FRD
    assert math.isclose(attitude.yaw, math.pi / 2) and attitude.pitch == -0.2
    assert (attitude.rollspeed, attitude.pitchspeed, attitude.yawspeed) == (0.01, -0.02, -0.03)
    status = sys_status_message(snap)
    assert status.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    disarmed = sys_status_message(Snapshot(0.0, state, HOME))
    assert not disarmed.onboard_control_sensors_health & mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS


def test_the_stream_paces_itself_by_the_wall_clock_and_follows_the_events():
    """A real socket pair; a fake clock decides what is due."""
    with UdpSocket(("127.0.0.1", 0)) as station:
        clock = FakeClock()
        stream = GroundStationStream(
            station.address, mode="lockstep", data=VehicleData(HOME), clock=clock
        )
        stream.open()
        output = ActuatorOutput(np.zeros(4), Command(np.zeros(4)), 0.1)
        state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
        stream.event("started", 0, 0.0, "figure8: 100 steps")
        assert stream.heartbeat_message().custom_mode == OFFBOARD_MODE
        for k in range(100):  # 100 steps within one wall second: 4 telemetry rounds at 4 Hz
            clock.now = k * 0.01
            stream.step(k, k * 0.01, state, output)
        stream.event("disarmed", 100, 1.0, "armed bit cleared")
        heartbeat = stream.heartbeat_message()
        assert not heartbeat.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
        assert heartbeat.custom_mode == HOLD_MODE
        assert heartbeat.autopilot == mav.MAV_AUTOPILOT_PX4
        assert heartbeat.system_status == mav.MAV_STATE_CRITICAL
        stream.close()
        sent = stream.counters
        # the first step's, 3 more due at 4 Hz (0.25, 0.5, 0.75 s), the event's, the goodbye's
        assert sent.telemetry_sent == 1 + 3 + 1 + 1
        assert sent.statustexts_sent >= 2  # one per event, or its 50-character chunks
        assert station.drain(64)  # what was sent arrived


class InterruptAt:
    """A FlightObserver that interrupts the flight after step `step`, as Ctrl-C would."""

    def __init__(self, step: int) -> None:
        self.at = step

    def step(self, step, t_s, state, output) -> None:
        if step == self.at:
            raise KeyboardInterrupt

    def event(self, kind, step, t_s, message) -> None:
        """Events need no answer."""


def _statustexts(datagrams: list[bytes]) -> list[str]:
    """The STATUSTEXT lines in the datagrams, chunks joined."""
    parser, joiner, texts = mav.MAVLink(None), session_messages.StatusTextJoiner(), []
    for datagram in datagrams:
        for msg in parser.parse_buffer(datagram) or []:
            if msg.get_type() == "STATUSTEXT":
                part = session_messages.StatusText(msg.severity, msg.text, msg.id, msg.chunk_seq)
                texts += [text] if (text := joiner.add(part)) is not None else []
    return texts


def test_an_interrupted_flight_says_its_step_once():
    """The interrupt's STATUSTEXT names the step it ended at once (it used to repeat "at step":
    the event's message held the step the stream prefixes anyway)."""
    with UdpSocket(("127.0.0.1", 0)) as station:
        scenario = load_scenario("figure8").with_duration(1.0)
        with pytest.raises(RunInterrupted) as stopped:
            run_flight(
                scenario, "pid", gcs=format_address(station.address), observers=[InterruptAt(29)]
            )
        texts = _statustexts(station.drain(1024))
    result = stopped.value.result
    k, t_s = result.steps, result.duration_s  # step 29 flown: it ended at step 30
    assert k == 30 and result.message == f"at step {k} (t = {t_s:.2f} s): by the user"
    (said,) = [text for text in texts if text.startswith("interrupted")]
    assert said == f"interrupted at step {k} (t = {t_s:.2f} s): by the user", texts
    assert result.events[-1] == {
        "kind": "interrupted",
        "step": k,
        "t_s": t_s,
        "message": "by the user",
    }


def _station(flood=0):
    process = subprocess.Popen(
        [sys.executable, str(GROUND_STATION), str(FINISH_S), str(flood)],
        stdout=subprocess.PIPE,
        text=True,
    )
    line = process.stdout.readline()
    assert line.startswith("listening on "), line
    return process, line.split()[-1]


def _seen(process):
    out, _ = process.communicate(timeout=FINISH_S + 10)
    return json.loads(out.strip().splitlines()[-1])


def _fly(transport, duration_s, gcs=None, gcs_wait_s=0.0, scenario="figure8"):
    scenario = load_scenario(scenario).with_duration(duration_s)
    return run_flight(scenario, "pid", transport=transport, gcs=gcs, gcs_wait_s=gcs_wait_s)


def _check_station_saw_the_flight(seen, mode, result):
    vehicle = [h for h in seen["heartbeats"] if h[0] == 1]
    assert vehicle and all(h[1] == mav.MAV_TYPE_QUADROTOR for h in vehicle)
    assert any(h[2] and h[3] == OFFBOARD_MODE for h in vehicle)  # armed, flown by its controller
    assert not vehicle[-1][2] and vehicle[-1][4] == mav.MAV_STATE_STANDBY  # disarmed at the end
    assert vehicle[-1][3] == HOLD_MODE
    assert seen["positions"] and seen["attitudes"] and seen["sys_status"] >= 1
    positions = result.record.position_m
    compared = 0
    for time_ms, north, east, down in seen["positions"]:  # each one a state of the flight
        k = round(time_ms / 10)  # the state of step k (step 0's says t_0: no period known yet)
        if k >= len(positions):
            continue  # the state after the last step, which the record does not hold
        nearest = np.min(np.linalg.norm(positions[k : k + 2] - [east, north, -down], axis=1))
        assert nearest < 1e-5, (time_ms, north, east, down)  # float32 on the wire
        compared += 1
    assert compared >= 1
    texts = " ".join(seen["statustexts"])
    assert "started at step 0" in texts and "completed at step" in texts


def test_a_pymavlink_ground_station_watches_an_inprocess_flight():
    process, address = _station()
    result = _fly("inproc", 5.0, gcs=address)
    seen = _seen(process)
    assert result.status == "completed"
    _check_station_saw_the_flight(seen, "inproc", result)
    acks = [tuple(a) for a in seen["acks"]]
    # ATTITUDE and HOME_POSITION sent, the unknown message 60000 refused
    assert acks.count((mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_RESULT_ACCEPTED)) == 2, acks
    assert (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_RESULT_UNSUPPORTED) in acks
    assert (mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_RESULT_DENIED) in acks
    assert (mav.MAV_CMD_DO_SET_SERVO, mav.MAV_RESULT_UNSUPPORTED) in acks
    assert seen["homes"] >= 1 and seen["timesync_responses"] == 1
    assert seen["mission_counts"] == [MAX_WAYPOINTS]  # the figure-8 sampled
    values = seen["param_values"]
    count = values[0][2]
    assert sorted(v[3] for v in values[:count]) == list(range(count))  # the list, each once
    kp = [v for v in values if v[0] == "PID_KP"]
    assert len(kp) == 2 and kp[0][1] == kp[1][1] == 4.5  # listed, then PARAM_SET: unchanged
    assert len(values) == count + 1  # nothing for index 9999
    assert any("PARAM_SET PID_KP refused" in t for t in seen["statustexts"])
    assert seen["ftp"] == [[8, 0, 0, 129, 1, 4]]  # seq + 1, session, NAK, size 1, its opcode
    reference = load_scenario("figure8").trajectory
    assert seen["targets"]
    for time_ms, north, east, down in seen["targets"]:  # the setpoint beside the state
        x, y, z = reference.sample(time_ms / 1000).position_m
        assert np.allclose([east, north, -down], [x, y, z], atol=1e-6)  # float32 on the wire


FLOOD = 3000
"""Datagrams a misbehaving station floods a flight with (requests that do not exist, halves of
packets, junk): far more than the stream reads in the flight (64 per poll)."""


@pytest.fixture(scope="module")
def without():
    """A lockstep flight with no ground station, for the ones with one to equal (one flight for
    the file's tests)."""
    return _fly("lockstep", 3.0)


def test_a_ground_station_flooding_a_lockstep_flight_changes_nothing(without):
    process, address = _station(FLOOD)
    with_station = _fly("lockstep", 3.0, gcs=address)
    seen = _seen(process)
    np.testing.assert_array_equal(with_station.record.position_m, without.record.position_m)
    np.testing.assert_array_equal(
        with_station.record.rotor_thrusts_n, without.record.rotor_thrusts_n
    )
    _check_station_saw_the_flight(seen, "lockstep", with_station)


@pytest.mark.realtime
def test_a_ground_station_sees_a_realtime_flight_at_a_few_hz():
    """With a flooding station too: the real-time flight completes."""
    process, address = _station(FLOOD)
    result = _fly("realtime", 2.0, gcs=address)
    seen = _seen(process)
    assert result.status == "completed"
    _check_station_saw_the_flight(seen, "realtime", result)
    # 4 Hz over the 2 s flight: 8 rounds due, plus the first step's and the events'; a loaded
    # machine may stretch the flight (more) but not starve the stream below half
    assert len(seen["positions"]) >= 4


def _mavproxy() -> str:
    path = shutil.which("mavproxy.py")
    if path is None:
        why = "MAVProxy is not installed (.ci/run installs it with --no-deps)"
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)
    return path


@pytest.mark.realtime
def test_mavproxy_watches_flights_and_fetches_the_parameters(tmp_path, without):
    """MAVProxy with its default modules (as a user starts it): a lockstep flight it watches is
    bit-identical to one without it; in a real-time flight it fetches every parameter, names
    the modes (PX4's OFFBOARD, LOITER), and warns of no fence breach and no timeout."""
    mavproxy = _mavproxy()
    with UdpSocket(("127.0.0.1", 0)) as probe:  # a free port for MAVProxy to listen on
        port = probe.address[1]
    address = f"127.0.0.1:{port}"
    tlog = tmp_path / "mavproxy.tlog"
    process = subprocess.Popen(
        [
            sys.executable,
            mavproxy,
            f"--master=udpin:{address}",
            "--non-interactive",
            "--nowait",
            f"--logfile={tlog}",
            f"--state-basedir={tmp_path}",
            "--source-system=250",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        text=True,
        cwd=tmp_path,
    )
    started = []
    try:
        deadline = time.monotonic() + MAVPROXY_START_S
        while time.monotonic() < deadline:  # its port is bound once it says where it logs
            ready, _, _ = select.select([process.stdout], [], [], 1.0)
            line = process.stdout.readline() if ready else ""
            started.append(line)
            if line.startswith("Telemetry log:"):
                break
        else:
            pytest.fail(f"MAVProxy did not start within {MAVPROXY_START_S} s: {started}")
        result = _fly("lockstep", 3.0, gcs=address)
        # it fetches once it has heard the vehicle: < 1 s on loopback, within the 4 s flight
        # (a hover: on a loaded machine a real-time figure-8 may diverge before its end)
        _fly("realtime", 4.0, gcs=address, gcs_wait_s=MAVPROXY_START_S, scenario="hover")
        time.sleep(1.0)  # MAVProxy writes what it heard
    finally:
        process.terminate()
        try:
            output, _ = process.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
    output = "".join(started) + output
    np.testing.assert_array_equal(result.record.position_m, without.record.position_m)
    assert "ARMED" in output, output[-2000:]
    flown = load_scenario("hover").with_duration(4.0)
    count = len(vehicle_parameters(controller_config(flown, None), flown))
    assert f"Received {count} parameters" in output, output[-2000:]
    assert "Mode OFFBOARD" in output and "Mode LOITER" in output and "AUTO" not in output
    assert "fence breach" not in output and "timeout" not in output.lower(), output[-2000:]
    log = mavutil.mavlink_connection(str(tlog))
    armed_modes, positions = set(), []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 1:
            armed_modes.add((bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED), msg.custom_mode))
        elif msg.get_type() == "LOCAL_POSITION_NED":
            positions.append((msg.x, msg.y, msg.z))
    log.close()
    assert (True, OFFBOARD_MODE) in armed_modes  # it saw the vehicle armed, its mode
    assert positions and all(abs(z + 1.0) < 0.5 for _, _, z in positions)  # and where it was
    assert format_address(("127.0.0.1", port)) == address


def test_run_and_sim_take_gcs(tmp_path, capsys):
    from quadcosim.cli import main

    process, address = _station()
    out = tmp_path / "run"
    code = main(
        [
            *"run --scenario hover --controller pid --duration 1 --no-plots --gcs".split(),
            address,
            "--out",
            str(out),
        ]
    )
    seen = _seen(process)
    assert code == 0 and json.loads((out / "result.json").read_text())["status"] == "completed"
    assert any(h[0] == 1 and h[2] for h in seen["heartbeats"])
    capsys.readouterr()  # the flight's progress bar
    with pytest.raises(SystemExit) as bad:
        main(
            [
                *"sim --scenario hover --controller-endpoint 127.0.0.1:9".split(),
                *"--gcs nowhere --out".split(),
                str(tmp_path / "x"),
            ]
        )
    err = capsys.readouterr().err
    assert bad.value.code == 2 and "--gcs" in err and "HOST:PORT" in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("flag", "says"),
    [
        ("--home=100,0,0", "latitude_deg must be <= 90 deg, got 100.0"),
        ("--home=1,2", "expected LAT,LON,ALT_M"),
        ("--home=47,8,inf", "altitude_m must be a finite number"),
        ("--gcs-wait-s=-1", "expected a number of seconds >= 0"),
    ],
)
def test_bad_home_or_wait_is_a_usage_error_naming_the_flag(tmp_path, capsys, flag, says):
    from quadcosim.cli import main

    with pytest.raises(SystemExit) as bad:
        main([*"run --scenario hover --controller pid".split(), flag, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert bad.value.code == 2 and flag.split("=")[0] in err and says in err, err
