"""Flights as sessions, with real processes: one listening controller serves many flights, a
forged time cannot lock it, a replayed signed tlog is refused, the peer stays pinned."""

import json
import math
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.cli import main
from quadcosim.contract import VehicleState
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire import codec, housekeeping, session_messages, setpoints
from quadcosim.link.wire.endpoint import CONTRACT_MESSAGE_TYPES, MavlinkEndpoint
from quadcosim.link.wire.signing import SIGNING_TICKS_PER_S, SigningConfig, signing_timestamp_now
from quadcosim.link.wire.udp import format_address, parse_address
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

INTRUDER = Path(__file__).with_name("intruder.py")
SERIES_FLIGHTS = int(os.environ.get("QUADCOSIM_SERIES_FLIGHTS", "5"))
SERIES_S = float(os.environ.get("QUADCOSIM_SERIES_SECONDS", "1.0"))
"""The issue's series is 20 flights of 3 s (QUADCOSIM_SERIES_FLIGHTS=20
QUADCOSIM_SERIES_SECONDS=3, or bench/link.py --series); CI flies a shorter one."""
REALTIME_SERIES_FLIGHTS = int(os.environ.get("QUADCOSIM_REALTIME_SERIES_FLIGHTS", "3"))
KEY = bytes(range(32))
PERIOD_US = 10_000


def _transport(kind="lockstep", duration_s=SERIES_S, **options):
    scenario = load_scenario("figure8").with_duration(duration_s)
    transport = make_transport(
        kind, "pid", controller_config(scenario), TransportOptions(**options)
    )
    return scenario, transport


def _fly(kind="lockstep", duration_s=SERIES_S, progress=None, **options):
    scenario, transport = _transport(kind, duration_s, **options)
    return simulate(scenario, transport, progress=progress), transport


def test_one_listening_controller_flies_a_series_each_as_a_fresh_run(
    listen_controller, stop_controller
):
    """Before sessions the second flight aborted at step 0 (stale_odometry: 99)."""
    process, endpoint = listen_controller()
    fresh, _ = _fly()  # a spawned controller of its own: a fresh run
    for flight in range(SERIES_FLIGHTS):
        record, transport = _fly(controller_endpoint=endpoint)
        assert record.status == "completed", (flight, record.message)
        np.testing.assert_array_equal(record.position_m, fresh.position_m)
        np.testing.assert_array_equal(record.rotor_thrusts_n, fresh.rotor_thrusts_n)
        report = transport.report()
        assert report["session"]["result"] == "MAV_RESULT_ACCEPTED"
        assert report["session"]["ended"] and report["packets"]["lost"] == 0
    time.sleep(0.8)  # longer than the state timeout: a flight that ended has no failsafe
    stderr, summary = stop_controller(process)
    flights = summary["session"]
    assert flights["flights"] == flights["flights_ended"] == SERIES_FLIGHTS
    assert flights["failsafes"] == 0 and flights["stale_odometry"] == 0
    assert "failsafe:" not in stderr


@pytest.mark.realtime
def test_one_listening_controller_flies_a_realtime_series(listen_controller, stop_controller):
    process, endpoint = listen_controller()
    for flight in range(REALTIME_SERIES_FLIGHTS):
        record, transport = _fly("realtime", controller_endpoint=endpoint)
        assert record.status == "completed", (flight, record.message)
        report = transport.report()
        assert report["session"]["mode"] == "realtime"
        after_hold = record.completed_steps - 1
        answered = report["state_to_actuator_latency_ms"]["count"]
        assert answered + report["packets"]["lost"] == after_hold
        # with both cores busy a controller may answer only the newest of several states
        # (85 % answered measured so); the flight still completes, and most are answered
        assert answered >= after_hold // 2
    _, summary = stop_controller(process)
    assert summary["session"]["flights"] == summary["session"]["flights_ended"]
    assert summary["session"]["flights"] == REALTIME_SERIES_FLIGHTS


class RawSimulator:
    """A simulator written in the test: one socket, our endpoint, messages sent by hand."""

    def __init__(self, endpoint: str, signing=None):
        self.target = parse_address(endpoint)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.mav = MavlinkEndpoint(
            codec.SIMULATOR, accept_types=CONTRACT_MESSAGE_TYPES, signing=signing
        )

    def send(self, *messages):
        self.sock.sendto(b"".join(self.mav.encode(m) for m in messages), self.target)

    def receive(self, timeout_s, until=lambda item: False):
        items, deadline = [], time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data, _ = self.sock.recvfrom(4096)
            except TimeoutError:
                continue
            for item in self.mav.decode(data):
                items.append(item)
                if until(item):
                    return items
        return items

    def answers(self, items):
        return [i.time_us for i in items if isinstance(i, codec.ActuatorControls)]

    def close(self):
        self.sock.close()


def _row(k):
    return setpoints.setpoint_message(
        setpoints.Setpoint(k * 0.01, np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3), 0.0, 0.0),
        codec.CONTROLLER,
    )


def _odometry(time_us):
    return codec.odometry_message(time_us, VehicleState.hover_at(np.array([0.0, 0.0, 1.0])))


def test_an_odometry_from_the_far_future_is_dropped_not_obeyed(listen_controller, stop_controller):
    """Before, one ODOMETRY with time_usec = 10**12 made every later state 'stale'."""
    process, endpoint = listen_controller()
    sim = RawSimulator(endpoint)
    try:
        sim.send(housekeeping.heartbeat_message(codec.SIMULATOR))
        start = session_messages.SessionStart(4242, "lockstep", PERIOD_US)
        sim.send(session_messages.session_start_message(start, codec.CONTROLLER))
        acks = sim.receive(5.0, lambda i: isinstance(i, session_messages.CommandAck))
        assert acks[-1].result == mav.MAV_RESULT_ACCEPTED and acks[-1].session_id == 4242
        sim.send(*(_row(k) for k in range(22)), _odometry(0))
        assert 0 in sim.answers(sim.receive(5.0, lambda i: isinstance(i, codec.ActuatorControls)))
        sim.send(_odometry(10**12))
        assert sim.answers(sim.receive(0.3)) == []  # not answered: not a state of this flight
        sim.send(_odometry(PERIOD_US))
        got = sim.receive(5.0, lambda i: isinstance(i, codec.ActuatorControls))
        assert sim.answers(got) == [PERIOD_US]  # the genuine next step is answered
    finally:
        sim.close()
    stderr, summary = stop_controller(process)
    assert summary["session"]["implausible_time"] == 1
    assert "outside this flight's plausible window" in stderr


def _tlog_packets(path: Path) -> list[bytes]:
    """The raw MAVLink 2 packets of a .tlog (8-byte timestamp, then the packet), in order."""
    data, packets, i = path.read_bytes(), [], 0
    while i + 8 < len(data):
        i += 8
        size = mav.HEADER_LEN_V2 + data[i + 1] + 2
        if data[i + 2] & mav.MAVLINK_IFLAG_SIGNED:
            size += mav.MAVLINK_SIGNATURE_BLOCK_LEN
        packets.append(data[i : i + size])
        i += size
    return packets


def _sim(endpoint, out, *flags, plots=False):
    """`quadcosim sim` of a 1 s figure-8 against endpoint; with plots, its figures too (their
    drawing keeps the command running, and a flood sent meanwhile going, ~2 s longer)."""
    return main(
        [
            *"sim --scenario figure8 --duration 1 --controller-endpoint".split(),
            endpoint,
            "--controller",
            "pid",
            "--out",
            str(out),
            *([] if plots else ["--no-plots"]),
            *map(str, flags),
        ]
    )


def test_a_signed_tlog_replayed_into_a_fresh_controller_is_refused(
    listen_controller, stop_controller, tmp_path
):
    """Before, the last 30 packets of a signed flight, replayed into a fresh controller with the
    same key, were all accepted and locked the genuine flight out."""
    key = tmp_path / "link.key"
    key.write_bytes(KEY)
    first, endpoint = listen_controller("--signing-key", key)
    assert _sim(endpoint, tmp_path / "earlier", "--signing-key", key) == 0
    stop_controller(first)
    sent = [p for p in _tlog_packets(tmp_path / "earlier" / "run.tlog") if p[5] == 255]
    assert len(sent) > 100 and all(p[2] & mav.MAVLINK_IFLAG_SIGNED for p in sent)

    fresh, endpoint = listen_controller("--signing-key", key)
    replayer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for packet in sent[-30:]:
        replayer.sendto(packet, parse_address(endpoint))
    replayer.close()
    time.sleep(0.2)
    assert _sim(endpoint, tmp_path / "genuine", "--signing-key", key) == 0
    genuine = json.loads((tmp_path / "genuine" / "result.json").read_text())
    assert genuine["status"] == "completed" and genuine["steps"] == 100
    _, summary = stop_controller(fresh)
    # the replayed states, rows and session end came from no flight's simulator: dropped and
    # counted (30 datagrams over loopback; a margin for the kernel), nothing flew on them; the
    # states and rows unparsed, by the screen (with signing only the handshake comes from
    # elsewhere)
    screen = summary["screen"]
    dropped = summary["gate"]["other_address"] + summary["session"]["outside_flight"]
    assert 25 <= dropped + screen["bad_header"] + screen["over_budget"] <= 30
    assert summary["session"]["flights"] == 1 and summary["session"]["steps_answered"] == 100


def test_a_stale_signed_session_start_is_refused(listen_controller, stop_controller, tmp_path):
    """A session start stamped a minute ago (a replay, or a clock far off) is refused, and says
    why; the start of a newer session then flies."""
    key = tmp_path / "link.key"
    key.write_bytes(KEY)
    process, endpoint = listen_controller("--signing-key", key)
    minute_ago = signing_timestamp_now() - 60 * SIGNING_TICKS_PER_S
    for stamp, expected in ((minute_ago, mav.MAV_RESULT_DENIED), (None, mav.MAV_RESULT_ACCEPTED)):
        sim = RawSimulator(endpoint, signing=SigningConfig(KEY, 9, stamp))
        stamp = sim.mav.signing_timestamp
        try:
            start = session_messages.SessionStart(11, "lockstep", PERIOD_US, 0, 9, stamp)
            sim.send(session_messages.session_start_message(start, codec.CONTROLLER))
            got = sim.receive(5.0, lambda i: isinstance(i, session_messages.CommandAck))
        finally:
            sim.close()
        acks = [i for i in got if isinstance(i, session_messages.CommandAck)]
        assert acks and acks[-1].result == expected
        if expected == mav.MAV_RESULT_DENIED:
            said = " ".join(i.text for i in got if isinstance(i, session_messages.StatusText))
            assert "a replay" in said, said
    _, summary = stop_controller(process)
    assert summary["gate"]["sessions_refused"] == 1 and summary["gate"]["sessions_accepted"] == 1


def test_a_heartbeat_flood_never_moves_the_reply_address(
    listen_controller, tmp_path, stop_controller
):
    """Before, a HEARTBEAT flood made a listening controller switch its reply address 865
    times; MAVProxy attached mid-flight made it lose steps."""
    process, endpoint = listen_controller()
    flood = subprocess.Popen(
        [sys.executable, str(INTRUDER), "heartbeats", endpoint], stdout=subprocess.PIPE, text=True
    )
    try:
        assert flood.stdout.readline().strip() == "intruding"
        flood_started = time.monotonic()
        out = tmp_path / "run"
        assert _sim(endpoint, out, plots=True) == 0  # the flood's length as before
    finally:
        flood.kill()
        flood.wait()
        flood_s = time.monotonic() - flood_started
        flood.stdout.close()
    link = json.loads((out / "link.json").read_text())
    assert link["packets"]["lost"] == 0 and link["answered_steps"] == 100
    _, summary = stop_controller(process)
    gate = summary["gate"]
    assert gate["peer_changes"] == 0 and gate["other_address"] == 0
    # the flood's HEARTBEATs, screened: a few decoded (the budget), the rest dropped unparsed
    screen = summary["screen"]
    assert screen["over_budget"] > screen["admitted"] > 0
    # one HEARTBEAT back per second and address at most (the flood's and the simulator's, both
    # within the flood's wall time, however long a busy machine makes it): no amplifier for the
    # flood's thousands a second
    assert 1 <= gate["heartbeat_replies"] <= 2 * (math.floor(flood_s) + 1), flood_s


def test_a_forged_future_odometry_from_elsewhere_is_ignored(
    listen_controller, tmp_path, stop_controller
):
    process, endpoint = listen_controller()
    intruder = subprocess.Popen(
        [sys.executable, str(INTRUDER), "future", endpoint], stdout=subprocess.PIPE, text=True
    )
    try:
        assert intruder.stdout.readline().strip() == "intruding"
        assert _sim(endpoint, tmp_path / "run") == 0
    finally:
        intruder.kill()
        intruder.wait()
        intruder.stdout.close()
    _, summary = stop_controller(process)
    assert summary["gate"]["other_address"] > 0 and summary["session"]["stale_odometry"] == 0


@pytest.mark.realtime
def test_a_second_simulator_waits_until_the_first_flight_ends(listen_controller, stop_controller):
    process, endpoint = listen_controller()
    results = {}

    def first():
        results["first"] = _fly("realtime", 1.5, controller_endpoint=endpoint)

    thread = threading.Thread(target=first)
    thread.start()
    time.sleep(0.8)  # the first flight is under way
    second, transport = _fly(
        controller_endpoint=endpoint, timing=LinkTiming(connect_timeout_s=20.0)
    )
    thread.join()
    first_record, _ = results["first"]
    assert first_record.status == second.status == "completed"
    busy = [e for e in transport.stats.events if e.kind == "session" and "busy" in e.message]
    assert busy, [e.message for e in transport.stats.events]
    _, summary = stop_controller(process)
    assert summary["gate"]["sessions_busy"] >= 1 and summary["session"]["flights"] == 2


def test_a_controller_with_another_period_refuses_the_session(
    listen_controller, tmp_path, capsys, stop_controller
):
    _, endpoint = listen_controller("--control-period-s", "0.02")
    assert _sim(endpoint, tmp_path / "run") == 2
    err = capsys.readouterr().err
    assert "refused the flight session" in err and "10000 us" in err and "20000 us" in err


def test_the_peer_address_is_kept_by_a_raw_simulator_and_others_are_counted(
    listen_controller, stop_controller
):
    process, endpoint = listen_controller()
    sim, other = RawSimulator(endpoint), RawSimulator(endpoint)
    try:
        sim.send(
            session_messages.session_start_message(
                session_messages.SessionStart(7, "lockstep", PERIOD_US), codec.CONTROLLER
            )
        )
        assert sim.receive(5.0, lambda i: isinstance(i, session_messages.CommandAck))
        sim.send(*(_row(k) for k in range(22)), _odometry(0))
        assert sim.answers(sim.receive(5.0, lambda i: isinstance(i, codec.ActuatorControls)))
        # another simulator: its ODOMETRY is not answered, its session start is refused (busy)
        other.send(_odometry(0))
        other.send(
            session_messages.session_start_message(
                session_messages.SessionStart(8, "lockstep", PERIOD_US), codec.CONTROLLER
            )
        )
        got = other.receive(1.0, lambda i: isinstance(i, session_messages.CommandAck))
        assert other.answers(got) == []
        acks = [i for i in got if isinstance(i, session_messages.CommandAck)]
        assert acks and acks[-1].result == mav.MAV_RESULT_TEMPORARILY_REJECTED
        said = [i.text for i in got if isinstance(i, session_messages.StatusText)]
        assert said and "busy with the flight of" in said[0]
        sim.send(_odometry(PERIOD_US))  # and the first one flies on
        got = sim.receive(5.0, lambda i: isinstance(i, codec.ActuatorControls))
        assert sim.answers(got) == [PERIOD_US]
        other_name = format_address(other.sock.getsockname())
    finally:
        sim.close()
        other.close()
    stderr, summary = stop_controller(process)
    assert summary["gate"]["other_address"] == 1 and summary["gate"]["sessions_busy"] == 1
    assert stderr.count("ignoring packets from") == 1 and other_name in stderr
