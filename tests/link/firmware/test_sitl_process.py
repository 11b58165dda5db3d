"""The SITL's process: under the lockstep clock it still quotes its arming-disable flags when
the bench asks (the CLI runs in the firmware's main loop, which the clock stops between packets;
SIGUSR1 lets it run on the real clock), and its CLI takes every line it is sent."""

from __future__ import annotations

import socket

from quadcosim.link.firmware.lockstep_clock import clock_library
from quadcosim.link.firmware.motors import EscModel
from quadcosim.link.firmware.sitl_config import cli_script
from quadcosim.link.firmware.sitl_process import (
    CLI_UNBOUND,
    SitlProcess,
    _enter_cli,
    _read_until,
)
from quadcosim.link.firmware.sitl_wire import HOST, PORT_CLI
from quadcosim.vehicle import VehicleParams

EXTRA_HASHES = 3
"""`#`s the bench sends again before it sees the CLI's prompt (the firmware reads them in its
CLI: its first `#` entered it)."""


def _configured(firmware, folder, preload=None) -> SitlProcess:
    vehicle = VehicleParams()
    sitl = SitlProcess(firmware, folder, preload=preload)
    sitl.start()
    sitl.configure(cli_script(vehicle, EscModel(vehicle.max_rotor_thrust_n)))
    return sitl


def test_a_stopped_lockstep_firmware_still_quotes_its_arming_flags(firmware, tmp_path) -> None:
    sitl = _configured(firmware, tmp_path, preload=clock_library())
    try:
        # no state packet yet: the clock holds the main loop at its first motor packet
        flags = sitl.quote_arming_flags()  # raises saying why, with the log's tail
    finally:
        sitl.close()
    assert flags.startswith("Arming disable flags:"), flags


class _LateSocket:
    """A real CLI socket whose reader sees what came only once `count` `#`s went out: a
    prompt that reached the bench late, after it sent `#` again (on a busy machine)."""

    def __init__(self, cli, count: int) -> None:
        self.cli, self.count, self.held = cli, count, b""

    def fileno(self) -> int:
        return self.cli.fileno()

    def sendall(self, data: bytes) -> None:
        self.cli.sendall(data)
        self.count -= data.count(b"#")

    def recv(self, size: int) -> bytes:
        self.held += self.cli.recv(size)
        if self.count > 0:
            return b""
        held, self.held = self.held, b""
        return held


def _status(cli, sitl) -> str:
    cli.sendall(b"status\r\n")
    return _read_until(cli, b"\r\n# ", sitl).decode(errors="replace")


def test_the_first_command_survives_a_prompt_that_came_late(firmware, tmp_path) -> None:
    sitl = _configured(firmware, tmp_path)
    try:
        with sitl._cli() as cli:
            _enter_cli(_LateSocket(cli, 1 + EXTRA_HASHES), sitl)
            late = _status(cli, sitl)
            cli.sendall(b"#" * EXTRA_HASHES)  # negative control: `#`s left on the line
            commented = _status(cli, sitl)
    finally:
        sitl.close()
    assert "Arming disable flags:" in late, late
    assert "Arming disable flags:" not in commented, commented


UNSERVED_WAIT_S = 0.5
"""How long the check waits on a port nobody will ever serve (any wait: the answer is the same)."""


def test_a_cli_port_nobody_accepts_on_is_not_served(firmware, tmp_path) -> None:
    # what a start that lost Betaflight's race leaves: the port listens, nobody accepts
    sitl = SitlProcess(firmware, tmp_path)
    sitl._take_ports()
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as listener:
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind((HOST, PORT_CLI))
            listener.listen(1)
            unserved = sitl._cli_served(UNSERVED_WAIT_S)
    finally:  # the ports freed only once the listener is closed: a firmware flight of the
        sitl.close()  # other worker, let in at once, failed to bind it ("bind port 5761 failed")
    served = _configured(firmware, tmp_path)  # control: a real start's CLI is served
    try:
        assert served._cli_served()
    finally:
        served.close()
    assert not unserved


def test_a_start_whose_cli_never_bound_is_told_from_its_own_log(tmp_path) -> None:
    """Betaflight's start race can free the CLI's stream before its bind: that start prints
    CLI_UNBOUND and never listens, and is started again. Only the running start's lines count:
    the same line from a start before it (the log is appended to) is not this start's."""
    sitl = SitlProcess(None, tmp_path)
    sitl.log_path.write_text(f"[system]Init...\n{CLI_UNBOUND}!!\nunusedPinsInit\n")
    sitl._log_start = 0
    assert sitl._cli_unbound()
    sitl._log_start = sitl.log_path.stat().st_size  # a new start, nothing printed yet
    assert not sitl._cli_unbound()
    with sitl.log_path.open("a") as log:
        log.write("[system]Init...\nbind port 5761 for UART1\n")
    assert not sitl._cli_unbound()
