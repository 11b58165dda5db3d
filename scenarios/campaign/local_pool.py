"""Flights on every local core: worker processes, each a FlightWorker fed one flight at a time.

Workers are spawned (a fresh interpreter each, nothing inherited but the kit), so the pool is
the same on every platform and a worker's state is only what its flights leave, which `fly`
resets. A worker that dies (killed, out of memory, a crash in native code) is replaced; the
flight it was flying goes back to the queue, up to `max_attempts` times, then becomes a
`failed` row naming the exit code. Nothing is started by hand and nothing outlives `run`.
"""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from quadcosim.scenarios.campaign.plan import PlannedFlight
from quadcosim.scenarios.campaign.worker import (
    FAILED,
    FlightWorker,
    RowCallback,
    WorkerKit,
    flight_row,
)
from quadcosim.threads import usable_cores

DEFAULT_MAX_ATTEMPTS = 3
STOP_TIMEOUT_S = 5.0


def _serve(connection: Connection, kit: WorkerKit) -> None:
    """A worker process: fly each flight received, send its row; None ends it."""
    worker = FlightWorker(kit)
    try:
        while (flight := connection.recv()) is not None:
            connection.send(worker.fly(flight))
    except (EOFError, KeyboardInterrupt):
        pass  # the client went away or the user stopped the campaign
    finally:
        worker.close()


@dataclass
class _Slot:
    process: Any
    connection: Connection
    flight: PlannedFlight | None = None


class LocalPool:
    """`workers` processes on this machine; `run(flights, on_row)` flies them all."""

    def __init__(
        self, kit: WorkerKit, workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS
    ) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        self.kit = kit
        self.workers = workers or usable_cores()
        self.max_attempts = max_attempts
        self._context = multiprocessing.get_context("spawn")

    def run(self, flights: Sequence[PlannedFlight], on_row: RowCallback) -> None:
        """Fly every flight; on_row(row) in the order they finish. Workers end before it returns
        (or raises, e.g. KeyboardInterrupt)."""
        queue = deque(flights)
        attempts: dict[str, int] = {}
        slots = [self._start() for _ in range(min(self.workers, len(queue)))]
        try:
            for slot in slots:
                self._feed(slot, queue)
            while any(slot.flight is not None for slot in slots):
                busy = [slot for slot in slots if slot.flight is not None]
                ready = wait([s.connection for s in busy] + [s.process.sentinel for s in busy])
                for index, slot in enumerate(slots):
                    if slot.flight is None:
                        continue
                    if slot.connection in ready and slot.connection.poll():
                        try:
                            row = slot.connection.recv()
                        except (EOFError, OSError):  # it died while sending
                            row = None
                        if row is not None:
                            on_row(row)
                            self._feed(slot, queue)
                            continue
                    if slot.process.sentinel in ready or not slot.process.is_alive():
                        slots[index] = self._replace(slot, queue, attempts, on_row)
        finally:
            for slot in slots:
                self._stop(slot)

    # ---- workers ---------------------------------------------------------------------------
    def _start(self) -> _Slot:
        parent, child = self._context.Pipe()
        process = self._context.Process(
            target=_serve, args=(child, self.kit), name="quadcosim-campaign-worker", daemon=True
        )
        process.start()
        child.close()
        return _Slot(process, parent)

    def _feed(self, slot: _Slot, queue: deque[PlannedFlight]) -> None:
        slot.flight = queue.popleft() if queue else None
        if slot.flight is not None:
            try:
                slot.connection.send(slot.flight)
            except OSError:
                pass  # it died: its sentinel says so, and the flight is retried

    def _replace(
        self,
        dead: _Slot,
        queue: deque[PlannedFlight],
        attempts: dict[str, int],
        on_row: RowCallback,
    ) -> _Slot:
        """A worker died while flying: retry its flight (or record it failed), start another."""
        dead.process.join(STOP_TIMEOUT_S)
        code = dead.process.exitcode
        flight = dead.flight
        assert flight is not None
        attempts[flight.key] = attempts.get(flight.key, 0) + 1
        if attempts[flight.key] < self.max_attempts:
            queue.appendleft(flight)
        else:
            message = f"its worker process died {attempts[flight.key]} times (exit code {code})"
            on_row(flight_row(flight, FAILED, message, {}, "-"))
        if not queue:
            dead.flight = None
            return dead
        dead.connection.close()
        slot = self._start()
        self._feed(slot, queue)
        return slot

    def _stop(self, slot: _Slot) -> None:
        try:
            if slot.process.is_alive():
                slot.connection.send(None)
        except (BrokenPipeError, OSError):
            pass
        slot.process.join(STOP_TIMEOUT_S)
        if slot.process.is_alive():
            slot.process.kill()
            slot.process.join()
        slot.connection.close()
