"""Fixtures of the loop-in tests with real processes."""

import select
import subprocess

import pytest

from quadcosim.link.flight_controller.process_options import READY_PREFIX
from quadcosim.link.simulator.spawn import controller_command
from quadcosim.link.wire.udp import format_address

READY_TIMEOUT_S = 60.0


@pytest.fixture()
def restart_controller():
    """restart(transport, *flags, wait=False): kill the transport's spawned controller and
    start a fresh one of the same kind that connects to the transport's socket; with wait, return
    only once the new one has announced itself (bounded by READY_TIMEOUT_S, however slow a
    loaded machine is to start it). Killed at teardown."""
    started = []

    def restart(transport, *flags, wait=False):
        transport.child.process.kill()
        transport.child.process.wait()
        argv = controller_command(
            [
                "--controller",
                transport.controller_name,
                "--connect",
                format_address(transport.link.address),
                "--exit-with-parent",
                *flags,
            ]
        )
        process = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
        )
        started.append(process)
        if not wait:
            return
        ready, _, _ = select.select([process.stdout], [], [], READY_TIMEOUT_S)
        line = process.stdout.readline() if ready else ""
        assert line.startswith(READY_PREFIX), f"the restarted controller did not start: {line!r}"

    yield restart
    for process in started:
        process.kill()
        process.wait()
        process.stdout.close()
