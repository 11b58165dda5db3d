"""Errors that say why: each wrong answer, wrong id, framing, key and spawn failure is quoted
with its first offending values (before, all ended as "no HIL_ACTUATOR_CONTROLS ..." or "no
HEARTBEAT ... within N s", the reason only in link.json). Real processes, real UDP."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from quadcosim.cli import main
from quadcosim.link.simulator import transport as transport_module
from quadcosim.link.simulator.link_errors import ControllerConnectError
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import FlightAborted, simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

FAULTY = Path(__file__).with_name("faulty_controller.py")
QUICK = LinkTiming(
    connect_timeout_s=1.0,
    first_answer_timeout_s=0.6,
    answer_timeout_s=0.05,
    max_resends=2,
    session_ack_timeout_s=0.3,
)


@pytest.fixture()
def faulty():
    """start(mode, *args): tests/link/faulty_controller.py MODE; returns its HOST:PORT."""
    started = []

    def start(mode, *args):
        process = subprocess.Popen(
            [sys.executable, str(FAULTY), mode, *args], stdout=subprocess.PIPE, text=True
        )
        started.append(process)
        line = process.stdout.readline()
        assert line.startswith("listening on "), line
        return line.split()[-1]

    yield start
    for process in started:
        process.kill()
        process.wait()
        process.stdout.close()


def _fly(endpoint, duration_s=1.0, timing=QUICK, **options):
    scenario = load_scenario("hover").with_duration(duration_s)
    transport = make_transport(
        "lockstep",
        "pid",
        controller_config(scenario),
        TransportOptions(controller_endpoint=endpoint, timing=timing, **options),
    )
    return simulate(scenario, transport), transport


@pytest.mark.parametrize(
    ("mode", "says"),
    [
        (
            "echo-off",
            "HIL_ACTUATOR_CONTROLS arrived and were rejected: time_usec 1000 echoes no "
            "ODOMETRY sent (expected 0)",
        ),
        ("newtons", "HIL_ACTUATOR_CONTROLS arrived and were rejected: controls[0] = 3.43 outside"),
        ("nan", "HIL_ACTUATOR_CONTROLS arrived and were rejected: controls[0] = nan outside"),
    ],
)
def test_a_wrong_answer_is_quoted_in_the_abort(faulty, mode, says):
    endpoint = faulty(mode)
    with pytest.raises(FlightAborted) as aborted:
        _fly(endpoint)
    message = str(aborted.value)
    assert "no HIL_ACTUATOR_CONTROLS for step 0" in message and says in message, message
    assert aborted.value.record.completed_steps == 0


@pytest.mark.parametrize(
    ("mode", "says"),
    [
        ("sysid2", "packets were rejected: system id 2, expected 1"),
        ("mavlink1", "HEARTBEAT arrived and were rejected: MAVLink 1 framing"),
    ],
)
def test_a_wrong_identity_or_framing_is_quoted_in_the_connect_error(
    faulty, mode, says, tmp_path, capsys
):
    endpoint = faulty(mode)
    code = main(
        [
            *"sim --scenario hover --duration 0.5 --controller-endpoint".split(),
            endpoint,
            "--connect-timeout-s",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and f"no HEARTBEAT from the controller ({endpoint}) within 1 s" in err
    assert says in err, err


def test_a_key_mismatch_is_quoted(listen_controller, tmp_path, capsys):
    ours, theirs = tmp_path / "ours.key", tmp_path / "theirs.key"
    ours.write_bytes(bytes(range(32)))
    theirs.write_bytes(bytes(range(1, 33)))
    _, endpoint = listen_controller("--signing-key", theirs)
    code = main(
        [
            *"sim --scenario hover --duration 0.5 --controller-endpoint".split(),
            endpoint,
            "--signing-key",
            str(ours),
            "--connect-timeout-s",
            "1",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    err = capsys.readouterr().err
    # a listening controller with another key drops our packets and says nothing
    assert code == 2 and "nothing came back at all" in err and "keys differ?" in err


def test_a_key_mismatch_of_a_connecting_controller_is_quoted(monkeypatch, tmp_path):
    ours, theirs = tmp_path / "ours.key", tmp_path / "theirs.key"
    ours.write_bytes(bytes(range(32)))
    theirs.write_bytes(bytes(range(1, 33)))
    spawn_command = transport_module.controller_command

    def with_their_key(arguments):  # the real controller process, given another key
        return spawn_command([str(theirs) if a == str(ours) else a for a in arguments])

    monkeypatch.setattr(transport_module, "controller_command", with_their_key)
    scenario = load_scenario("hover").with_duration(0.2)
    transport = make_transport(
        "lockstep",
        "pid",
        controller_config(scenario),
        # long enough for the controller process to start on a loaded machine (~3 s seen) and
        # announce itself: its HEARTBEATs are what get rejected
        TransportOptions(signing_key=ours, timing=LinkTiming(connect_timeout_s=6.0)),
    )
    with pytest.raises(ControllerConnectError) as failed:
        transport.start()
    message = str(failed.value)
    assert "rejected: bad signature" in message and "keys differ?" in message


def test_a_controller_that_disarms_is_logged_at_once_and_the_flight_diverges(faulty, tmp_path):
    """Before, its motors were zeroed without a word and the flight 'completed' (free fall)."""
    endpoint = faulty("disarm", "--disarm-at-step", "50")
    out = tmp_path / "run"
    code = main(
        [
            *"sim --scenario hover --duration 4 --no-plots --controller-endpoint".split(),
            endpoint,
            "--out",
            str(out),
        ]
    )
    assert code == 3
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "diverged", result
    link = json.loads((out / "link.json").read_text())
    disarmed = [e for e in link["events"] if e["kind"] == "disarmed"]
    assert len(disarmed) == 1 and disarmed[0]["step"] == 50
    assert "armed bit cleared" in disarmed[0]["message"]
    # free fall from step 50 until the 10 m divergence bound: sqrt(2 * 10 / g) = 1.43 s
    assert link["disarmed_steps"] == result["steps"] - 50
    assert 120 <= link["disarmed_steps"] <= 160
    recorded = [(e["kind"], e["step"]) for e in result["events"]]
    assert ("disarmed", 50) in recorded and recorded[-1] == ("diverged", result["steps"])


def test_a_controller_without_sessions_still_flies(faulty):
    record, transport = _fly(faulty("good"), timing=LinkTiming(session_ack_timeout_s=0.3))
    assert record.status == "completed"
    session = [e for e in transport.stats.events if e.kind == "session"]
    assert session and "MAV_RESULT_UNSUPPORTED" in session[0].message
    assert transport.report()["session"]["result"] == "MAV_RESULT_UNSUPPORTED"


def test_a_controller_that_cannot_start_is_quoted_with_its_log(monkeypatch, tmp_path):
    def failing(arguments):
        return [sys.executable, "-c", "print('cannot build the cache: disk full'); exit(3)"]

    monkeypatch.setattr(transport_module, "controller_command", failing)
    scenario = load_scenario("hover").with_duration(0.2)
    transport = make_transport(
        "lockstep", "pid", controller_config(scenario), TransportOptions(tlog_path=tmp_path / "t")
    )
    with pytest.raises(ControllerConnectError) as failed:
        transport.start()
    message = str(failed.value)
    assert "exited with code 3" in message and "disk full" in message
    assert str(tmp_path / "controller.log") in message
    assert "disk full" in (tmp_path / "controller.log").read_text()


def test_a_controller_that_never_announces_itself_is_quoted(monkeypatch, tmp_path):
    def silent(arguments):
        return [
            sys.executable,
            "-c",
            "import time; print('building the fuzzy table', flush=True); time.sleep(30)",
        ]

    monkeypatch.setattr(transport_module, "controller_command", silent)
    scenario = load_scenario("hover").with_duration(0.2)
    transport = make_transport(
        "lockstep",
        "pid",
        controller_config(scenario),
        TransportOptions(tlog_path=tmp_path / "t", timing=LinkTiming(connect_timeout_s=1.5)),
    )
    with pytest.raises(ControllerConnectError) as failed:
        transport.start()
    message = str(failed.value)
    assert "no HEARTBEAT from the controller" in message and "within 1.5 s" in message
    assert "building the fuzzy table" in message and "controller.log" in message


def test_run_takes_connect_timeout_s():
    from quadcosim.cli import build_parser

    args = build_parser().parse_args(
        [
            *"run --scenario hover --controller pid --out x --connect-timeout-s 90".split(),
        ]
    )
    assert args.connect_timeout_s == 90.0
