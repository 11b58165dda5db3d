"""One Betaflight SITL process and the bench's sockets to it: start in a folder of its own,
configure over its CLI (TCP), exchange packets (UDP), stop (also on SIGINT, and with the
bench: the child gets SIGTERM when its parent dies).

The SITL's ports are fixed at compile time, so one firmware flight runs at a time on a machine:
a lock file in the cache says who holds them, and a second flight waits for it, saying so.
"""

from __future__ import annotations

import logging
import os
import select
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np

from quadcosim.errors import SetupError
from quadcosim.link.firmware.ports_lock import ports_lock_path, take_ports
from quadcosim.link.firmware.sitl_build import SitlBuild
from quadcosim.link.firmware.sitl_launch import die_with_parent, line_buffered
from quadcosim.link.firmware.sitl_wire import (
    FIRMWARE_PORTS,
    HOST,
    PORT_CLI,
    PORT_MOTORS,
    PORT_RC,
    PORT_STATE,
    unpack_motors,
)

START_TIMEOUT_S = 10.0
CLI_TIMEOUT_S = 10.0
ANSWER_TIMEOUT_S = 5.0
"""How long the bench waits for the firmware's motor packet before calling it silent [s]."""
STOP_TIMEOUT_S = 3.0
SILENT_START_RESTARTS = 2
"""A firmware whose CLI nobody serves at start (SitlProcess._cli_served) is started again this
often."""
LOG_TAIL_LINES = 15
CLI_UNBOUND = f"bind port {PORT_CLI} for UART1 failed"  # a start that lost _cli_served's race
LOG = logging.getLogger("quadcosim.link.firmware")


class FirmwareError(SetupError):
    """The firmware would not start, configure or answer; the message names the port and log."""


class SitlProcess:
    """The SITL executable of `build` run in `folder` (its eeprom.bin and log live there)."""

    def __init__(self, build: SitlBuild, folder: Path, preload: Path | None = None) -> None:
        """preload: a library the configured firmware runs with (LD_PRELOAD; the lockstep
        clock, link/firmware/lockstep_clock.py), not while it is being configured."""
        self.build = build
        self.folder = folder
        self.preload = preload
        self._configured = False
        self.log_path = folder / "firmware.log"
        self._process: subprocess.Popen | None = None
        self._lock: int | None = None
        self._motors: socket.socket | None = None
        self._sender: socket.socket | None = None
        self.silent_starts = 0
        """Starts whose CLI nobody served, made again (SILENT_START_RESTARTS)."""
        self._log_start = 0  # the log's size when the running process started

    @property
    def pid(self) -> int:
        """The running firmware's process id."""
        assert self._process is not None
        return self._process.pid

    def start(self) -> None:
        """Take the ports, bind the motor socket, start the process."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self._take_ports()
        motors = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            motors.bind((HOST, PORT_MOTORS))
        except OSError as error:
            motors.close()
            raise FirmwareError(
                f"UDP {HOST}:{PORT_MOTORS} (the firmware's motor packets) is in use: {error}"
            ) from error
        self._motors = motors
        self._sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._launch()

    def _launch(self) -> None:
        """Start the process; one whose CLI nobody serves (_cli_served) starts again."""
        env, command = None, [*line_buffered(), str(self.build.executable), HOST]
        if self._configured and self.preload is not None:  # it line-buffers stdout itself
            env, command = {**os.environ, "LD_PRELOAD": str(self.preload)}, command[-2:]
        for restarts_left in range(SILENT_START_RESTARTS, -1, -1):
            with open(self.log_path, "ab") as log:
                self._log_start = log.tell()
                self._process = subprocess.Popen(
                    command,
                    cwd=self.folder,
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    preexec_fn=die_with_parent,
                )
            if self._cli_served():  # its UART1 listens once its init is done
                return
            if restarts_left > 0:
                self._stop_process()
                self.silent_starts += 1
        raise FirmwareError(
            f"the firmware's CLI on TCP {HOST}:{PORT_CLI} listened but was never served in "
            f"{SILENT_START_RESTARTS + 1} starts; log: {self.log_path}\n{self.log_tail()}"
        )

    def _cli_served(self, timeout_s: float = CLI_TIMEOUT_S) -> bool:
        """Whether the SITL's TCP thread (real clock, lockstep or not) serves its CLI: closes,
        within timeout_s [s], a connection whose peer closed its side. Betaflight's SITL races
        it at start (dyad is not thread-safe): the main thread adds the CLI's stream to dyad's
        list CLOSED, resolves its address, listens; a dyad_update() in between frees it. The
        kernel takes connections, nobody accepts: the CLI is dead (log ends `unusedPinsInit`)."""
        try:
            cli = self._cli()
        except FirmwareError:  # the race before listen: a dyad_update() freed the stream
            if self._cli_unbound():  # between its socket and its bind (CLI_UNBOUND)
                return False
            raise
        with cli:
            cli.shutdown(socket.SHUT_WR)
            cli.settimeout(timeout_s)
            try:
                served = cli.recv(1) == b""
            except TimeoutError:
                served = False
            except ConnectionError:  # reset: the thread answered, or the process died
                served = True
        self._check_alive()
        return served

    def configure(self, lines: list[str]) -> None:
        """Apply CLI lines over TCP, `save` (the SITL saves eeprom.bin and exits), start it
        again on the saved configuration. FirmwareError naming a line the CLI refused."""
        with self._cli_prompt() as cli:
            for line in lines:
                cli.sendall(line.encode() + b"\r\n")
                answer = _read_until(cli, b"\r\n# ", self)
                if b"###ERROR" in answer or b"Invalid" in answer:
                    raise FirmwareError(
                        f"the firmware's CLI (TCP {HOST}:{PORT_CLI}) refused {line!r}: "
                        f"{answer.decode(errors='replace').strip()} (log: {self.log_path})"
                    )
            cli.sendall(b"save\r\n")
            self._wait_exit(cli)
        self._configured = True
        self._launch()

    def _cli_prompt(self) -> socket.socket:
        """A CLI connection showing its prompt (a connection the SITL resets while its serial
        port comes up is made again)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            cli = self._cli()
            try:
                _enter_cli(cli, self)
                return cli
            except ConnectionError:
                cli.close()
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
            except BaseException:
                cli.close()
                raise

    def arming_flags(self) -> str:
        """quote_arming_flags, or '' when it cannot say."""
        try:
            return self.quote_arming_flags()
        except (OSError, FirmwareError):
            return ""

    def quote_arming_flags(self) -> str:
        """The firmware's `status` line of arming disable flags (entering its CLI adds CLI);
        FirmwareError (with the log's tail) or OSError saying why it cannot. Under the lockstep
        clock its CLI runs only on the real clock: SIGUSR1 ends the lockstep first (for good:
        ask this only of a flight that is over)."""
        process = self._process
        if self._configured and self.preload is not None and process is not None:
            if process.poll() is None:
                process.send_signal(signal.SIGUSR1)
        with self._cli_prompt() as cli:
            cli.sendall(b"status\r\n")
            answer = _read_until(cli, b"\r\n# ", self).decode(errors="replace")
        lines = [line.strip() for line in answer.splitlines() if "Arming disable" in line]
        if not lines:
            raise FirmwareError(f"no arming disable flags in its `status`: {answer.strip()!r}")
        return lines[0]

    def _cli(self) -> socket.socket:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            self._check_alive()
            try:
                return socket.create_connection((HOST, PORT_CLI), timeout=CLI_TIMEOUT_S)
            except OSError as error:
                if time.monotonic() > deadline or self._cli_unbound():
                    raise FirmwareError(
                        f"the firmware's CLI never listened on TCP {HOST}:{PORT_CLI} "
                        f"({error}); log: {self.log_path}\n{self.log_tail()}"
                    ) from error
                time.sleep(0.05)

    def _wait_exit(self, cli: socket.socket) -> None:
        """Wait for the SITL to exit after `save`, reading the CLI meanwhile (it flushes its
        answer before it resets)."""
        process = self._process
        assert process is not None
        deadline = time.monotonic() + CLI_TIMEOUT_S
        while process.poll() is None and time.monotonic() < deadline:
            if select.select([cli], [], [], 0.05)[0] and not cli.recv(4096):
                break
        try:
            process.wait(timeout=max(deadline - time.monotonic(), 0.0))
        except subprocess.TimeoutExpired as error:
            raise FirmwareError(
                f"the firmware did not restart after `save` on TCP {HOST}:{PORT_CLI}; "
                f"log: {self.log_path}"
            ) from error

    def restart(self) -> None:
        """Stop the process and start it again on its saved configuration (the ports and
        sockets stay held)."""
        self._stop_process()
        self._launch()

    def send_rc(self, packet: bytes) -> None:
        assert self._sender is not None
        self._sender.sendto(packet, (HOST, PORT_RC))

    def send_state(self, packet: bytes) -> None:
        assert self._sender is not None
        self._sender.sendto(packet, (HOST, PORT_STATE))

    def exchange(self, packet: bytes, timeout_s: float = ANSWER_TIMEOUT_S) -> np.ndarray:
        """Send a state packet, return the motor packet it answers (Betaflight motors 1..4);
        FirmwareError when the firmware dies or stays silent for timeout_s [s]."""
        self.send_state(packet)
        outputs = self.receive(timeout_s)
        if outputs is None:
            raise FirmwareError(
                f"the firmware sent no motor packet to UDP {HOST}:{PORT_MOTORS} for "
                f"{timeout_s:g} s after a state packet to {PORT_STATE}; log: {self.log_path}"
                f"\n{self.log_tail()}"
            )
        return outputs

    def receive(self, timeout_s: float) -> np.ndarray | None:
        """The next motor packet (Betaflight motors 1..4) within timeout_s [s], else None;
        FirmwareError when the firmware has exited."""
        motors = self._motors
        assert motors is not None
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([motors], [], [], max(left, 0.0))
            if ready:
                values = unpack_motors(motors.recv(64))
                if values is not None:
                    return values
                continue  # a malformed datagram is dropped, never a crash
            self._check_alive()
            if left <= 0.0:
                return None

    def drain(self) -> None:
        """Drop motor packets already queued."""
        motors = self._motors
        assert motors is not None
        while select.select([motors], [], [], 0.0)[0]:
            motors.recv(64)

    def newest_motors(self) -> np.ndarray | None:
        """The newest motor packet already queued, or None (never blocks; FirmwareError when
        the firmware has exited)."""
        motors = self._motors
        assert motors is not None
        newest = None
        while select.select([motors], [], [], 0.0)[0]:
            values = unpack_motors(motors.recv(64))
            newest = values if values is not None else newest
        if newest is None:
            self._check_alive()
        return newest

    def _check_alive(self) -> None:
        process = self._process
        if process is not None and process.poll() is not None:
            raise FirmwareError(
                f"the firmware exited (code {process.returncode}) on UDP {PORT_STATE}/"
                f"{PORT_MOTORS}; log: {self.log_path}\n{self.log_tail()}"
            )

    def _cli_unbound(self) -> bool:
        """Whether the running process printed CLI_UNBOUND."""
        with open(self.log_path, "rb") as log:
            log.seek(self._log_start)
            return CLI_UNBOUND.encode() in log.read()

    def log_tail(self, lines: int = LOG_TAIL_LINES) -> str:
        try:
            text = self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""
        return "\n".join(text.strip().splitlines()[-lines:])

    def close(self) -> None:
        """Stop the process (SIGTERM, then SIGKILL), close the sockets, free the ports; safe
        twice."""
        self._stop_process()
        for sock in (self._motors, self._sender):
            if sock is not None:
                sock.close()
        self._motors = self._sender = None
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def _stop_process(self) -> None:
        """SIGTERM, then SIGKILL after STOP_TIMEOUT_S."""
        process, self._process = self._process, None
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()

    def _take_ports(self) -> None:
        """Hold the SITL's ports (ports_lock.py): firmware flights fly one at a time."""
        self._lock = take_ports(ports_lock_path(), FIRMWARE_PORTS)


def _enter_cli(cli: socket.socket, owner: SitlProcess) -> None:
    """Send `#` until the CLI's prompt answers (the serial port comes up after the accept). The
    first `#` enters the CLI; the CLI takes those after it as a comment line, which would drop
    the next command: one DEL per `#` after the first erases them (a DEL on an empty line does
    nothing)."""
    deadline = time.monotonic() + CLI_TIMEOUT_S
    data, sent = b"", 0
    while time.monotonic() < deadline:
        cli.sendall(b"#")
        sent += 1
        if select.select([cli], [], [], 0.2)[0]:
            data += cli.recv(4096)
            if b"# " in data:
                cli.sendall(b"\x7f" * (sent - 1))
                return
    raise FirmwareError(
        f"the firmware's CLI on TCP {HOST}:{PORT_CLI} never showed its prompt "
        f"(got {data[-200:]!r}); log: {owner.log_path}\n{owner.log_tail()}"
    )


def _read_until(cli: socket.socket, marker: bytes, owner: SitlProcess) -> bytes:
    """Bytes from the CLI up to and including `marker` (FirmwareError after CLI_TIMEOUT_S)."""
    data = b""
    deadline = time.monotonic() + CLI_TIMEOUT_S
    while marker not in data:
        if time.monotonic() > deadline:
            raise FirmwareError(
                f"the firmware's CLI on TCP {HOST}:{PORT_CLI} stopped answering "
                f"(last: {data[-200:]!r}); log: {owner.log_path}\n{owner.log_tail()}"
            )
        ready, _, _ = select.select([cli], [], [], 0.1)
        if ready:
            chunk = cli.recv(4096)
            if not chunk:
                break
            data += chunk
    return data
