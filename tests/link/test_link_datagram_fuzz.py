"""Fuzz of the UDP datagram boundary at both ends (hypothesis; mavlink_fuzz.py draws datagrams no
receiver may accept): random and mutated MAVLink 2 datagrams, from the peer and from another
address, never crash a receive path, are counted as dropped, and leave the session as it was.

The controller's receive path (ControllerProcess.handle_datagrams) and the simulator's
(SimulatorLink.handle_datagram) are fuzzed in this process; then once more each over real UDP
with signing on: one `quadcosim controller` process (the file's only one), and a
SimulatorLink's own socket. Derandomized, bounded, no deadline."""

import socket
import time

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mavlink_fuzz import KEY, invalid_datagram
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.flight_controller.controller_process import ControllerProcess
from quadcosim.link.flight_controller.process_options import ControllerProcessOptions
from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.wire import codec, housekeeping, session_messages, setpoints
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.udp import parse_address

PERIOD_US = 10_000
PREVIEW_ROWS = 21
LOOPBACK = ("127.0.0.1", 0)
ANSWER_TIMEOUT_S = 10.0
"""How long a real-socket run waits for the genuine answer after a fuzz example (a bound on a
loaded machine, not a speed claim)."""
FUZZ = dict(deadline=None, derandomize=True, database=None)
IN_PROCESS = settings(max_examples=200, **FUZZ)
OVER_UDP = settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow], **FUZZ)


def _row(k):
    row = setpoints.Setpoint(k * PERIOD_US / 1e6, np.ones(3), np.zeros(3), np.zeros(3), 0.0, 0.0)
    return setpoints.setpoint_message(row, codec.CONTROLLER)


def _odometry(k):
    return codec.odometry_message(k * PERIOD_US, VehicleState.hover_at(np.ones(3)))


def _answer(time_us):
    controls = codec.ActuatorControls(time_us, np.full(4, 0.5), lockstep=True, armed=True)
    return codec.actuator_message(controls)


def _udp_socket():
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(LOOPBACK)
    sock.setblocking(False)
    return sock


def _drain(sock):
    while True:
        try:
            sock.recv(65536)
        except BlockingIOError:
            return


# -- the controller, in this process ---------------------------------------------------------
def test_the_controller_receive_path_drops_every_fuzzed_datagram_and_flies_on():
    process = ControllerProcess(
        ControllerProcessOptions("pid", listen=LOOPBACK, state_timeout_s=600.0)
    )
    process.start()
    peer_sock, stranger_sock = _udp_socket(), _udp_socket()
    peer, stranger = peer_sock.getsockname(), stranger_sock.getsockname()
    sim = MavlinkEndpoint(codec.SIMULATOR)
    start = session_messages.SessionStart(99, "lockstep", PERIOD_US)
    handshake = [session_messages.session_start_message(start, codec.CONTROLLER)]
    handshake += [_row(k) for k in range(PREVIEW_ROWS)]
    process.handle_datagrams([(sim.encode(m), peer) for m in handshake])
    steps = []

    @IN_PROCESS
    @given(datagram=invalid_datagram("controller", signed_receiver=False))
    def one(datagram):
        counters, screen = process.endpoint.counters, process.screen.counters
        accepted, dropped = counters.packets_accepted, counters.dropped
        process.handle_datagrams([(datagram, peer)])
        assert counters.packets_accepted == accepted and counters.dropped > dropped
        screened = screen.bad_header + screen.over_budget + counters.dropped
        process.handle_datagrams([(datagram, stranger)])
        assert counters.packets_accepted == accepted
        assert screen.bad_header + screen.over_budget + counters.dropped > screened
        # the session as it was: the next genuine step is answered
        k = len(steps)
        answered = process.session.counters.steps_answered
        process.handle_datagrams(
            [(sim.encode(m), peer) for m in (_row(k + PREVIEW_ROWS), _odometry(k))]
        )
        assert process.session.counters.steps_answered == answered + 1
        steps.append(k)
        _drain(peer_sock)
        _drain(stranger_sock)

    try:
        one()
        assert process.socket.peer == peer and process.handler_errors == 0
        assert process.gate.counters.peer_changes == 0
        assert process.session.counters.flights == 1
    finally:
        process.close()
        peer_sock.close()
        stranger_sock.close()


# -- the simulator, in this process ----------------------------------------------------------
def test_the_simulator_receive_path_drops_every_fuzzed_datagram_and_flies_on():
    answers = []
    link = SimulatorLink(None, LinkStats(), lambda controls, arrival_ns: answers.append(controls))
    peer, stranger = ("127.0.0.1", 41001), ("127.0.0.1", 41002)
    ctl = MavlinkEndpoint(codec.CONTROLLER)
    link.handle_datagram(ctl.encode(housekeeping.heartbeat_message(codec.CONTROLLER)), peer)
    events = list(link.stats.events)

    @IN_PROCESS
    @given(datagram=invalid_datagram("simulator", signed_receiver=False))
    def one(datagram):
        counters, screen = link.endpoint.counters, link.screen.counters
        accepted, dropped = counters.packets_accepted, counters.dropped
        link.handle_datagram(datagram, peer)
        assert counters.packets_accepted == accepted and counters.dropped > dropped
        screened = screen.bad_header + screen.over_budget + counters.dropped
        foreign = link.foreign_address
        link.handle_datagram(datagram, stranger)
        assert counters.packets_accepted == accepted
        assert (
            screen.bad_header + screen.over_budget + counters.dropped + link.foreign_address
            > screened + foreign
        )
        time_us = (len(answers) + 1) * PERIOD_US
        link.handle_datagram(ctl.encode(_answer(time_us)), peer)
        assert answers[-1].time_us == time_us  # the genuine answer still reaches the flight

    one()
    assert link.peer == peer and link.stats.events == events  # no peer change, no restart


# -- the controller process, over UDP, signed ------------------------------------------------
def _receive(sock, endpoint, until, timeout_s=ANSWER_TIMEOUT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except BlockingIOError:
            time.sleep(0.0005)
            continue
        for item in endpoint.decode(data):
            if until(item):
                return item
    return None


def test_a_signed_controller_process_drops_fuzz_over_udp_and_flies_on(
    listen_controller, stop_controller, tmp_path
):
    key = tmp_path / "link.key"
    key.write_bytes(KEY)
    process, endpoint = listen_controller("--signing-key", key, "--state-timeout-s", 600)
    target = parse_address(endpoint)
    signing = SigningConfig(KEY, link_id=42)
    sim = MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id, signing=signing)
    start = session_messages.SessionStart(7, "lockstep", PERIOD_US, 0, 42, sim.signing_timestamp)
    sim.use_session_link(42, start.start_timestamp)
    peer_sock, stranger_sock = _udp_socket(), _udp_socket()
    peer_sock.sendto(
        sim.encode(session_messages.session_start_message(start, codec.CONTROLLER)), target
    )
    ack = _receive(peer_sock, sim, lambda i: isinstance(i, session_messages.CommandAck))
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    for k in range(PREVIEW_ROWS):
        peer_sock.sendto(sim.encode(_row(k)), target)
    steps = []

    @OVER_UDP
    @given(datagrams=st.lists(invalid_datagram("controller", signed_receiver=True), max_size=4))
    def one(datagrams):
        for datagram in datagrams:
            peer_sock.sendto(datagram, target)
            stranger_sock.sendto(datagram, target)
        k = len(steps)
        peer_sock.sendto(sim.encode(_row(k + PREVIEW_ROWS)), target)
        peer_sock.sendto(sim.encode(_odometry(k)), target)
        got = _receive(
            peer_sock,
            sim,
            lambda i: isinstance(i, codec.ActuatorControls) and i.time_us == k * PERIOD_US,
        )
        assert got is not None, f"no answer to step {k} after {len(datagrams)} fuzzed datagrams"
        steps.append(k)
        _drain(stranger_sock)

    try:
        one()
    finally:
        peer_sock.close()
        stranger_sock.close()
    _, summary = stop_controller(process)
    assert summary["handler_errors"] == 0 and summary["session"]["flights"] == 1
    assert summary["session"]["steps_answered"] == len(steps)
    assert summary["gate"]["peer_changes"] == 0 and summary["session"]["failsafes"] == 0
    link, screen = summary["link"], summary["screen"]
    assert link["unsigned_rejected"] + link["bad_signature"] > 0 and screen["bad_header"] > 0


# -- the simulator's socket, over UDP, signed ------------------------------------------------
def test_a_signed_simulator_link_drops_fuzz_over_udp_and_flies_on():
    answers = []
    link = SimulatorLink(
        None,
        LinkStats(),
        lambda controls, arrival_ns: answers.append(controls),
        signing=SigningConfig(KEY),
    )
    link.open()
    ctl = MavlinkEndpoint(codec.CONTROLLER, signing=SigningConfig(KEY))
    peer_sock, stranger_sock = _udp_socket(), _udp_socket()
    target = link.address
    peer_sock.sendto(ctl.encode(housekeeping.heartbeat_message(codec.CONTROLLER)), target)
    assert link.pump(ANSWER_TIMEOUT_S, 0.0, lambda: link.peer is not None)
    events = list(link.stats.events)

    @OVER_UDP
    @given(datagrams=st.lists(invalid_datagram("simulator", signed_receiver=True), max_size=4))
    def one(datagrams):
        accepted = link.endpoint.counters.packets_accepted
        for datagram in datagrams:
            peer_sock.sendto(datagram, target)
            stranger_sock.sendto(datagram, target)
        time_us = (len(answers) + 1) * PERIOD_US
        internals = codec.ControllerInternals(time_us, Command(np.zeros(4)), 0.1)
        peer_sock.sendto(ctl.encode(_answer(time_us)), target)
        peer_sock.sendto(ctl.encode(codec.internals_message(internals)), target)
        assert link.pump(ANSWER_TIMEOUT_S, 0.0, lambda: time_us in link.internals)
        assert answers[-1].time_us == time_us
        assert link.endpoint.counters.packets_accepted == accepted + 2  # the genuine ones

    try:
        one()
        assert link.peer == peer_sock.getsockname() and link.stats.events == events
        counters = link.endpoint.counters
        assert counters.unsigned_rejected + counters.bad_signature > 0
        assert link.screen.counters.bad_header > 0
    finally:
        link.close()
        peer_sock.close()
        stranger_sock.close()
