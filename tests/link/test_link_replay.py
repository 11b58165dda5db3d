"""Replays and restarts, with real processes over real UDP (docs/mavlink.md §5, what identifies
a session and a restarted controller).

Before: a recorded session replayed at an idle controller began a flight there and kept the
genuine simulator waiting for as long as the replay lasted; the genuine simulator then took the
controller's STANDBY at the start of its own session for a restart and started over; replayed
controller HEARTBEATs moved a spawned controller's peer. A real restart is still detected."""

import socket
import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire import codec, housekeeping, session_messages, setpoints
from quadcosim.link.wire.endpoint import SESSION_EXEMPT_TYPES, MavlinkEndpoint
from quadcosim.link.wire.udp import parse_address
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

FLIGHT_S = 1.0
REPLAY_S = 2.0
"""One pass of a replay; it goes on, pass after pass, until the test stops it."""
RESTART_STEP = 40
KEY = bytes(range(32))


def _transport(duration_s=FLIGHT_S, **options):
    scenario = load_scenario("figure8").with_duration(duration_s)
    transport = make_transport(
        "lockstep", "pid", controller_config(scenario), TransportOptions(**options)
    )
    return scenario, transport


def _fly(progress=None, duration_s=FLIGHT_S, **options):
    scenario, transport = _transport(duration_s, **options)
    return simulate(scenario, transport, progress=progress), transport


def _recorded(tlog, system_id):
    """The raw packets a side sent (system_id) in a tlog, read with pymavlink, in order."""
    log = mavutil.mavlink_connection(str(tlog))
    packets = []
    while (msg := log.recv_match()) is not None:
        if msg.get_srcSystem() == system_id:
            packets.append((msg, bytes(msg.get_msgbuf())))
    log.close()
    return packets


def _until_session_end(packets):
    """The packets before the first session end: a flight replayed while it flew."""
    out = []
    for msg, raw in packets:
        if msg.get_type() == "COMMAND_LONG" and msg.command == session_messages.SESSION_END:
            break
        out.append(raw)
    return out


class Replay(threading.Thread):
    """Sends recorded packets to `target` from a socket of its own, spread over REPLAY_S, pass
    after pass until stop(); `under_way` is set once a tenth of the first pass went out (the
    session start among them)."""

    def __init__(self, packets, target):
        super().__init__(daemon=True)
        self.packets, self.target = packets, target
        self.under_way = threading.Event()
        self._halt = threading.Event()

    def run(self):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        gap_s = REPLAY_S / len(self.packets)
        while not self._halt.is_set():
            for i, packet in enumerate(self.packets):
                sock.sendto(packet, self.target)
                if i == len(self.packets) // 10:
                    self.under_way.set()
                if self._halt.wait(gap_s):
                    break
        sock.close()

    def stop(self):
        self._halt.set()
        self.join()


def _peer_and_session_events(transport):
    return [(e.kind, e.message) for e in transport.stats.events if e.kind in ("peer", "session")]


def _assert_one_session_no_restart(transport):
    """One session, accepted at once; at most the one peer event of learning a spawned
    controller's address (a fixed endpoint needs none)."""
    events = _peer_and_session_events(transport)
    peers = [message for kind, message in events if kind == "peer"]
    sessions = [message for kind, message in events if kind == "session"]
    assert len(peers) <= 1 and not any("restarted" in m or "was" in m for m in peers), events
    assert len(sessions) == 1 and "accepted" in sessions[0], events


def test_a_replayed_session_neither_holds_an_idle_controller_nor_fakes_a_restart(
    listen_controller, stop_controller, tmp_path
):
    process, endpoint = listen_controller()
    tlog = tmp_path / "earlier.tlog"
    reference, _ = _fly(controller_endpoint=endpoint, tlog_path=tlog)
    replay = Replay(_until_session_end(_recorded(tlog, 255)), parse_address(endpoint))
    replay.start()
    assert replay.under_way.wait(10.0)
    try:  # the genuine flight, while the replay goes on
        record, transport = _fly(
            controller_endpoint=endpoint, timing=LinkTiming(connect_timeout_s=10.0)
        )
    finally:
        replay.stop()
    assert record.status == "completed", record.message
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    np.testing.assert_array_equal(record.rotor_thrusts_n, reference.rotor_thrusts_n)
    _assert_one_session_no_restart(transport)  # no "busy", no "controller restarted"
    _, summary = stop_controller(process)
    gate, flights = summary["gate"], summary["session"]
    assert flights["flights"] == gate["sessions_accepted"] == 2  # nothing flew on the replay
    assert gate["sessions_refused"] >= 1 and gate["sessions_busy"] == 0
    assert gate["other_address"] > 0 and flights["outside_flight"] == 0


def test_a_simulator_after_one_that_died_flies_one_session(listen_controller, stop_controller):
    """A simulator that died mid-flight leaves the controller in its failsafe (CRITICAL); the
    next simulator hears that, then STANDBY at the start of its own session: no restart."""
    process, endpoint = listen_controller()
    reference, _ = _fly(controller_endpoint=endpoint)
    _die_mid_flight(parse_address(endpoint))
    record, transport = _fly(controller_endpoint=endpoint)
    assert record.status == "completed", record.message
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    _assert_one_session_no_restart(transport)
    _, summary = stop_controller(process)
    assert summary["session"]["failsafes"] >= 1 and summary["gate"]["sessions_accepted"] == 3


def _die_mid_flight(target):
    """A simulator written here: a session, its first step answered, then silence until the
    controller reports its failsafe."""
    sim = MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.05)
    start = session_messages.SessionStart(session_messages.new_session_id(), "lockstep", 10_000)
    hover = VehicleState.hover_at(np.array([0.0, 0.0, 1.0]))
    rows = [
        setpoints.setpoint_message(
            setpoints.Setpoint(k * 0.01, hover.position_m, np.zeros(3), np.zeros(3), 0.0, 0.0),
            codec.CONTROLLER,
        )
        for k in range(30)
    ]
    messages = [session_messages.session_start_message(start, codec.CONTROLLER), *rows]
    messages.append(codec.odometry_message(0, hover))
    for msg in messages:
        sock.sendto(sim.encode(msg), target)
    deadline = time.monotonic() + 10.0
    status = None
    while status != mav.MAV_STATE_CRITICAL and time.monotonic() < deadline:
        try:
            data = sock.recv(4096)
        except TimeoutError:
            continue
        for item in sim.decode(data):
            if isinstance(item, housekeeping.Heartbeat):
                status = item.status
    sock.close()
    assert status == mav.MAV_STATE_CRITICAL


def test_replayed_controller_packets_do_not_move_a_spawned_controllers_peer(tmp_path):
    tlog = tmp_path / "earlier.tlog"
    reference, _ = _fly(tlog_path=tlog)
    recorded = [raw for _, raw in _recorded(tlog, codec.CONTROLLER.system_id)]
    replays = []

    def replay_at_20(step, steps):
        if step == 20:
            replays.append(Replay(recorded, transport.link.address))
            replays[0].start()
            assert replays[0].under_way.wait(10.0)

    scenario = load_scenario("figure8").with_duration(FLIGHT_S)
    transport = make_transport("lockstep", "pid", controller_config(scenario), TransportOptions())
    try:
        record = simulate(scenario, transport, progress=replay_at_20)
    finally:
        for replay in replays:
            replay.stop()
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    _assert_one_session_no_restart(transport)
    report = transport.report()
    # the answers dropped unparsed, the HEARTBEATs decoded (within the budget) and ignored
    assert report["screen_counters"]["bad_header"] > 0 and report["foreign_address"] > 0


def _restart_on_same_port(listen_controller, *flags):
    first, endpoint = listen_controller(*flags)
    restarted = []

    def restart(step, steps):
        if step == RESTART_STEP:
            first.kill()
            first.wait()
            restarted.append(listen_controller(*flags, listen=endpoint)[0])

    # a lockstep step waits max_resends x answer_timeout_s: long enough for any start-up
    record, transport = _fly(
        restart,
        controller_endpoint=endpoint,
        timing=LinkTiming(max_resends=100),
        **({"signing_key": flags[1]} if flags else {}),
    )
    return record, transport, restarted[0]


def _assert_restart_detected(record, transport):
    assert record.status == "completed", record.message
    events = _peer_and_session_events(transport)
    restarts = [m for kind, m in events if kind == "peer" and "restarted" in m]
    sessions = [m for kind, m in events if kind == "session" and "accepted" in m]
    assert len(restarts) == 1 and len(sessions) == 2, events
    step = next(e.step for e in transport.stats.events if "restarted" in e.message)
    assert RESTART_STEP <= step <= RESTART_STEP + 1


def test_a_controller_restarted_on_its_port_is_detected(listen_controller, stop_controller):
    record, transport, second = _restart_on_same_port(listen_controller)
    _assert_restart_detected(record, transport)
    _, summary = stop_controller(second)
    assert summary["gate"]["sessions_accepted"] == 1  # the new session, from the new step
    assert summary["session"]["steps_answered"] >= record.completed_steps - RESTART_STEP - 1


def test_a_signed_controller_restarted_on_its_port_is_detected(
    listen_controller, stop_controller, tmp_path
):
    key = tmp_path / "link.key"
    key.write_bytes(KEY)
    record, transport, second = _restart_on_same_port(listen_controller, "--signing-key", key)
    _assert_restart_detected(record, transport)
    _, summary = stop_controller(second)
    assert summary["gate"]["sessions_accepted"] == 1


@pytest.fixture(scope="module")
def earlier_signed_flight(tmp_path_factory):
    """A signed flight (its record) and the simulator's last 60 packets of another one."""
    folder = tmp_path_factory.mktemp("earlier")
    key = folder / "link.key"
    key.write_bytes(KEY)
    reference, _ = _fly(signing_key=key)
    tlog = folder / "earlier.tlog"
    _fly(signing_key=key, tlog_path=tlog)
    earlier = [raw for _, raw in _recorded(tlog, 255)][-60:]
    assert earlier, "the earlier flight's tlog holds none of the simulator's packets"
    return key, reference, earlier


@pytest.mark.parametrize("link_id", ["another", "the same"])
def test_replayed_packets_of_an_older_session_are_dropped_mid_flight(
    earlier_signed_flight, link_id, monkeypatch
):
    """With signing, packets of an earlier session (its timestamps) replayed into a flight from
    the simulator's own side change nothing. Under another link id they are other_session; a
    new session draws the earlier's link id 1 time in 255 (it failed this test once), and then
    the signature's stream timestamps reject them first, as bad_signature."""
    key, reference, earlier = earlier_signed_flight
    earlier_link_id = earlier[-1][-mav.MAVLINK_SIGNATURE_BLOCK_LEN]
    drawn = earlier_link_id if link_id == "the same" else earlier_link_id % 255 + 1
    monkeypatch.setattr(session_messages, "new_link_id", lambda: drawn)
    scenario, transport = _transport(signing_key=key)

    def replay(step, steps):  # through the simulator's own socket: the controller's peer
        if step == 20:
            for packet in earlier:
                transport.link.socket.send(packet)

    record = simulate(scenario, transport, progress=replay)
    np.testing.assert_array_equal(record.position_m, reference.position_m)
    counters = transport.report()["controller_process"]["summary"]["link"]
    if link_id == "the same":
        assert counters["bad_signature"] == len(earlier), (len(earlier), counters)
    else:  # a HEARTBEAT or COMMAND_LONG passes the session filter, to be judged by the gate
        exempt_ids = {getattr(mav, f"MAVLINK_MSG_ID_{name}") for name in SESSION_EXEMPT_TYPES}
        exempt = sum(int.from_bytes(p[7:10], "little") in exempt_ids for p in earlier)
        assert counters["other_session"] == len(earlier) - exempt, (len(earlier), counters)
