"""Start and stop a controller process of our own: `python -m quadcosim.cli controller ...`.

The child's stdout and stderr go to a temporary file, kept as `log_text` after stop() (and
written to log_path when one is given). stop() asks politely (SIGTERM), then kills after a
grace period, and always reaps the child, so no process outlives the transport.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

STOP_GRACE_S = 2.0
LOG_TAIL_LINES = 5


def controller_command(arguments: list[str]) -> list[str]:
    """The argv that runs `quadcosim controller` with arguments in this interpreter."""
    return [sys.executable, "-m", "quadcosim.cli", "controller", *arguments]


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

    def stop(self) -> None:
        """SIGTERM, wait STOP_GRACE_S, SIGKILL; reap; keep the log. Safe to call twice."""
        process = self.process
        if process is not None and process.poll() is None:
            process.terminate()
            try:
                process.wait(STOP_GRACE_S)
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
