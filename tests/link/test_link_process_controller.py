"""`quadcosim controller --listen` and `quadcosim sim` as two real processes over loopback."""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from quadcosim.cli import main
from quadcosim.link.flight_controller.process_options import READY_PREFIX, SUMMARY_PREFIX
from quadcosim.link.simulator.spawn import controller_command

INTRUDER = Path(__file__).with_name("intruder.py")
STATE_TIMEOUT_S = 0.3
START_TIMEOUT_S = 20.0


@pytest.fixture()
def listening_controller():
    """A pid controller process on an ephemeral port; yields (process, 'HOST:PORT')."""
    process = subprocess.Popen(
        controller_command(
            [
                *"--controller pid --listen 127.0.0.1:0 --lockstep --state-timeout-s".split(),
                str(STATE_TIMEOUT_S),
            ]
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = process.stdout.readline()
        assert line.startswith(READY_PREFIX), line
        yield process, line[len(READY_PREFIX) :].strip()
    finally:
        if process.poll() is None:
            process.terminate()
        process.communicate(timeout=START_TIMEOUT_S)


def test_sim_serves_an_external_controller_that_survives_a_flood(listening_controller, tmp_path):
    process, endpoint = listening_controller
    flood = subprocess.Popen(
        [sys.executable, str(INTRUDER), "flood", endpoint], stdout=subprocess.PIPE, text=True
    )
    try:
        assert flood.stdout.readline().strip() == "intruding"
        out = tmp_path / "run"
        code = main(
            [
                *"sim --scenario figure8 --duration 1 --no-plots --controller-endpoint".split(),
                endpoint,
                "--controller",
                "pid",
                "--out",
                str(out),
            ]
        )
    finally:
        flood.kill()
        flood.wait()
        flood.stdout.close()
    assert code == 0
    result = json.loads((out / "result.json").read_text())
    assert result["transport"] == "lockstep" and result["status"] == "completed"
    assert result["steps"] == 100 and result["metrics"]["rmse_m"] < 0.5
    assert (out / "trajectory.csv").exists()
    link = json.loads((out / "link.json").read_text())
    assert link["answered_steps"] == 100 and link["packets"]["lost"] == 0
    log = mavutil.mavlink_connection(str(out / "run.tlog"))
    kinds = set()
    while (msg := log.recv_match()) is not None:
        kinds.add(msg.get_type())
    log.close()
    assert {"ODOMETRY", "HIL_ACTUATOR_CONTROLS", "SET_POSITION_TARGET_LOCAL_NED"} <= kinds

    time.sleep(3 * STATE_TIMEOUT_S)  # the flight ended with a session end: no failsafe
    assert process.poll() is None  # the flood and the silence did not take it down
    process.terminate()
    _, stderr = process.communicate(timeout=START_TIMEOUT_S)
    assert "ended by the simulator: disarmed" in stderr and "failsafe:" not in stderr
    summary = json.loads(
        next(
            line[len(SUMMARY_PREFIX) :]
            for line in stderr.splitlines()
            if line.startswith(SUMMARY_PREFIX)
        )
    )
    assert summary["session"]["steps_answered"] == 100
    assert summary["session"]["failsafes"] == 0 and summary["session"]["flights_ended"] == 1
    # the flood came from another address: screened before anything decoded it, the junk
    # dropped unparsed, the plausible-looking (bit-flipped packets) decoded within the budget
    # and dropped for their CRC
    screen = summary["screen"]
    assert screen["bad_header"] > 0 and screen["admitted"] > 0
    assert screen["strangers"] == screen["bad_header"] + screen["over_budget"] + screen["admitted"]
    assert summary["link"]["bad_crc"] > 0 and summary["handler_errors"] == 0


def test_controller_with_a_bad_key_file_fails_in_one_line(tmp_path):
    key = tmp_path / "short.key"
    key.write_bytes(b"too short")
    done = subprocess.run(
        controller_command(
            ["--controller", "pid", "--listen", "127.0.0.1:0", "--signing-key", str(key)]
        ),
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT_S,
    )
    assert done.returncode == 2
    assert "9 bytes" in done.stderr and str(key) in done.stderr


def test_sim_without_a_controller_times_out_clearly(tmp_path, capsys):
    code = main(
        [
            *"sim --scenario hover --duration 0.1 --controller-endpoint 127.0.0.1:9".split(),
            *"--connect-timeout-s 0.3 --out".split(),
            str(tmp_path),
        ]
    )
    assert code == 2
    assert "no HEARTBEAT from the controller (127.0.0.1:9)" in capsys.readouterr().err
