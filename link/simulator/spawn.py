"""Start and stop a controller process of our own: `python -m quadcosim.cli controller ...`.

The child's stdout and stderr go to a temporary file, kept as `log_text` after stop() (and
written to log_path when one is given). stop() asks politely (SIGTERM), then kills after a
grace period, and always reaps the child, so no process outlives the transport.
"""

from __future__ import annotations

import json
import os
import select
import subprocess
import sys
import tempfile
from pathlib import Path

from quadcosim.controller.config import ControllerConfig
from quadcosim.link.flight_controller.config_json import config_to_json, deployment_to_json
from quadcosim.link.flight_controller.process_options import SUMMARY_PREFIX
from quadcosim.link.wire.udp import Address, format_address
from quadcosim.registry import COMPILED_STEP
from quadcosim.timing.deployment import Deployment
from quadcosim.units import US_PER_S

STOP_GRACE_S = 2.0
LOG_TAIL_LINES = 5


def controller_command(arguments: list[str]) -> list[str]:
    """The argv that runs `quadcosim controller` with arguments in this interpreter."""
    return [sys.executable, "-m", "quadcosim.cli", "controller", *arguments]


def controller_arguments(
    controller_name: str,
    connect: Address,
    config: ControllerConfig,
    *,
    state_timeout_s: float,
    spin_s: float,
    lockstep: bool,
    signing_key: Path | None,
    flight_computer: Deployment | None = None,
    step: str = COMPILED_STEP,
) -> list[str]:
    """The flags of a spawned controller: it connects to us, dies with us, gets config as JSON.

    state_timeout_s: its failsafe on state loss [s]; spin_s: its busy-poll before blocking [s];
    lockstep: it sets the LOCKSTEP flag; signing_key: 32-byte key file, or None;
    flight_computer: the modelled flight computer it runs on (None or ideal: none); step: how
    its steps run (registry.STEP_IMPLEMENTATIONS, its --step).
    """
    arguments = [
        "--controller",
        controller_name,
        "--connect",
        format_address(connect),
        "--exit-with-parent",
        "--state-timeout-s",
        repr(state_timeout_s),
        "--spin-us",
        str(round(spin_s * US_PER_S)),
        "--config-json",
        config_to_json(config),
        "--step",
        step,
    ]
    if lockstep:
        arguments.append("--lockstep")
    if signing_key is not None:
        arguments += ["--signing-key", str(signing_key)]
    if flight_computer is not None and not flight_computer.ideal:
        arguments += ["--flight-computer-json", deployment_to_json(flight_computer)]
    return arguments


class ControllerChild:
    """One spawned controller process."""

    def __init__(self, argv: list[str], log_path: Path | None = None) -> None:
        self.argv = argv
        self.log_path = log_path
        self.log_text = ""
        self.process: subprocess.Popen | None = None
        self._log = None

    @property
    def pid(self) -> int | None:
        return None if self.process is None else self.process.pid

    def start(self) -> None:
        if self.process is not None:
            raise RuntimeError("the controller process is already started")
        self._log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            self.argv, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT
        )

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def output(self) -> str:
        """What the child has written so far."""
        if self._log is None:
            return self.log_text
        self._log.flush()
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")

    def tail(self) -> str:
        """Its last lines, for error messages."""
        lines = self.output().strip().splitlines()[-LOG_TAIL_LINES:]
        return " | ".join(lines) if lines else "(no output)"

    def exit_detail(self) -> str:
        """'; the controller process exited with code N' once it has died, else ''."""
        if self.process is not None and not self.alive():
            return f"; the controller process exited with code {self.returncode()}"
        return ""

    def summary(self) -> dict | None:
        """The counters it printed at exit (its `quadcosim controller: summary` line), or None."""
        for line in reversed(self.output().splitlines()):
            if line.startswith(SUMMARY_PREFIX):
                try:
                    return json.loads(line[len(SUMMARY_PREFIX) :])
                except ValueError:
                    return None
        return None

    def stop(self) -> None:
        """SIGTERM, wait STOP_GRACE_S, SIGKILL; reap; keep the log. Safe to call twice."""
        process = self.process
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                wait_for_exit(process, STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self._log is not None:
            self.log_text = self.output()
            self._log.close()
            self._log = None
            if self.log_path is not None and self.log_text:
                self.log_path.parent.mkdir(parents=True, exist_ok=True)
                self.log_path.write_text(self.log_text)


def wait_for_exit(process: subprocess.Popen, timeout_s: float) -> int:
    """process.wait(timeout_s), woken the instant the child exits where the platform has pidfds
    (Linux; Popen.wait polls, sleeping up to 50 ms between looks); its exit code, or
    subprocess.TimeoutExpired as from Popen.wait."""
    try:
        exited = os.pidfd_open(process.pid)
    except (AttributeError, OSError):  # no pidfd here, or it has been reaped: Popen.wait's way
        return process.wait(timeout_s)
    try:
        if not select.select([exited], [], [], timeout_s)[0]:  # readable once it has exited
            raise subprocess.TimeoutExpired(process.args, timeout_s)
    finally:
        os.close(exited)
    return process.wait()
