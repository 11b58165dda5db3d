"""Fixtures of the loop-in tests with real processes."""

import json
import select
import subprocess

import pytest

from quadcosim.link.flight_controller.process_options import READY_PREFIX, SUMMARY_PREFIX
from quadcosim.link.simulator.spawn import controller_command
from quadcosim.link.wire.udp import format_address

READY_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 20.0


def _stop_controller(process: subprocess.Popen) -> tuple[str, dict]:
    """SIGTERM a `quadcosim controller` process; (its stderr, its exit summary)."""
    if process.poll() is None:
        process.terminate()
    _, stderr = process.communicate(timeout=STOP_TIMEOUT_S)
    lines = [line for line in stderr.splitlines() if line.startswith(SUMMARY_PREFIX)]
    assert lines, f"no summary line in the controller's stderr: {stderr[-2000:]}"
    return stderr, json.loads(lines[-1][len(SUMMARY_PREFIX) :])


@pytest.fixture()
def stop_controller():
    """stop(process): SIGTERM a `quadcosim controller` process; (its stderr, its summary)."""
    return _stop_controller


@pytest.fixture()
def listen_controller():
    """start(*flags, controller="pid", listen="127.0.0.1:0"): a `quadcosim controller --listen
    LISTEN` process; returns (process, "HOST:PORT") once it listens. Stopped at teardown (if
    still running)."""
    started = []

    def start(*flags, controller="pid", listen="127.0.0.1:0"):
        process = subprocess.Popen(
            controller_command(["--controller", controller, "--listen", listen, *map(str, flags)]),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        started.append(process)
        ready, _, _ = select.select([process.stdout], [], [], READY_TIMEOUT_S)
        line = process.stdout.readline() if ready else ""
        assert line.startswith(READY_PREFIX), f"the controller did not start: {line!r}"
        return process, line[len(READY_PREFIX) :].strip()

    yield start
    for process in started:
        if process.poll() is None:
            process.kill()
        process.communicate(timeout=STOP_TIMEOUT_S)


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
