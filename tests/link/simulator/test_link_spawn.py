"""Ending a spawned process: wait_for_exit wakes when the child exits, and times out on one
that does not; a spawned controller's fast exit keeps everything it wrote."""

import socket
import subprocess
import sys

import pytest
from pymavlink import mavutil

from quadcosim.controller.config import ControllerConfig
from quadcosim.link.flight_controller.process_options import SUMMARY_PREFIX
from quadcosim.link.simulator.spawn import (
    ControllerChild,
    controller_arguments,
    controller_command,
    wait_for_exit,
)

NEVER_S = 60.0
"""Longer than any exit takes here, however busy the machine: the wait must end by the exit."""


def test_the_wait_ends_with_the_exit_and_gives_its_code():
    child = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"])
    assert wait_for_exit(child, NEVER_S) == 3
    assert child.returncode == 3  # reaped, as Popen.wait leaves it


def test_a_child_that_does_not_exit_times_out_and_is_left_running():
    """The control: a child blocked on its stdin never exits by itself, so the wait must time
    out (on any machine), the child alive until its stdin closes."""
    child = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read()"], stdin=subprocess.PIPE
    )
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            wait_for_exit(child, 0.05)
        assert child.poll() is None
    finally:
        child.stdin.close()
    assert wait_for_exit(child, NEVER_S) == 0


def test_a_spawned_controller_ends_at_once_with_its_summary_and_its_files_closed(tmp_path):
    """A spawned controller (--exit-with-parent) skips the interpreter's teardown at its exit;
    what it writes is all there: exit code 0, the summary as its last line, its tlog complete."""
    tlog = tmp_path / "controller.tlog"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as simulator:
        simulator.bind(("127.0.0.1", 0))
        simulator.settimeout(NEVER_S)
        arguments = controller_arguments(
            "pid",
            simulator.getsockname(),
            ControllerConfig(),
            state_timeout_s=0.5,
            spin_s=0.0,
            lockstep=True,
            signing_key=None,
        )
        child = ControllerChild(controller_command([*arguments, "--tlog", str(tlog)]))
        child.start()
        try:
            simulator.recvfrom(4096)  # its HEARTBEAT: it serves
        finally:
            child.stop()
    assert child.returncode() == 0
    assert child.output().strip().splitlines()[-1].startswith(SUMMARY_PREFIX)
    assert child.summary()["udp"]["sent"] >= 1
    log = mavutil.mavlink_connection(str(tlog))
    heartbeats = 0
    while log.recv_match(type="HEARTBEAT") is not None:
        heartbeats += 1
    log.close()
    assert heartbeats >= 1
