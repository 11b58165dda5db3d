"""Stopping a pool's flights: a flag in shared memory, read by every worker at every step.

The parent raises the flag once (StopFlag.set, with the reason); each worker's flight under way
then ends at its next control step as `interrupted` (WorkerStop.check, the flight's progress
callback), and a worker handed a flight after that does not fly it. A worker blocks SIGINT: a
Ctrl-C reaches the whole process group, and OSQP's own SIGINT handler would otherwise end an MPC
solve there; the parent stops the workers instead. A SIGTERM sent to a worker only ends its own
flight, the same way, so the pool always shuts down cleanly; and a worker exits when its parent
dies, so nothing outlives a killed parent.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import threading
from multiprocessing.context import BaseContext

REASON_BYTES = 200
"""Room for the reason of a stop ("signal SIGTERM"; empty for Ctrl-C), in shared memory."""


class StopFlag:
    """The parent's stop, in memory shared with the workers (pass it to them as they spawn)."""

    def __init__(self, context: BaseContext) -> None:
        self.raised = context.Value(ctypes.c_bool, False, lock=False)
        self.reason_bytes = context.Array(ctypes.c_char, REASON_BYTES, lock=False)

    def set(self, reason: str) -> None:
        """Raise the flag (once: the first reason stays)."""
        if not self.raised.value:
            self.reason_bytes.value = reason.encode("utf-8", "replace")[: REASON_BYTES - 1]
            self.raised.value = True  # after the reason, so a worker never reads half of it

    def reason(self) -> str | None:
        """Why the flights stop, None while they go on."""
        if not self.raised.value:
            return None
        return self.reason_bytes.value.decode("utf-8", "replace")


class WorkerStop:
    """In a worker process: the parent's StopFlag, or a SIGTERM this worker was sent."""

    def __init__(self, flag: StopFlag) -> None:
        self.flag = flag
        self.signalled: str | None = None
        """The reason a SIGTERM to this worker gave, None without one."""

    def install(self) -> None:
        """SIGINT blocked (in every thread started after, too), a soft SIGTERM, and an exit
        when the parent dies."""
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        signal.signal(signal.SIGTERM, self._on_signal)
        parent = multiprocessing.parent_process()
        if parent is not None:
            threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()

    def reason(self) -> str | None:
        """Why this worker's flights stop, None while they go on."""
        return self.signalled if self.signalled is not None else self.flag.reason()

    def check(self, step: int, steps: int) -> None:
        """A flight's progress callback: raise KeyboardInterrupt once a stop is asked for."""
        reason = self.reason()
        if reason is not None:
            raise KeyboardInterrupt(reason)

    def _on_signal(self, signum: int, _frame: object) -> None:
        """SIGTERM: end this worker's flight at its next step, as the parent's stop does,
        rather than dying mid-flight."""
        self.signalled = f"signal {signal.Signals(signum).name}"


def _exit_with(parent: multiprocessing.process.BaseProcess) -> None:
    parent.join()
    os._exit(1)
