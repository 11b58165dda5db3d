"""Flights on every local core: worker processes, each a FlightWorker flying one flight at a time.

Workers are forked from a fork server that has imported the flight worker's modules and nothing
else (multiprocessing's "forkserver": no thread, no flight, no FMU loaded; spawned where a
platform has none), so a worker starts without importing numpy, scipy, OSQP and the FMU wrapper
again (about 0.4 s of CPU each), inherits nothing but those imports, the kit, the caller's
finish, and the caller's environment variables and working directory as they are when the pool
starts (as a spawned process would: the fork server's own are those of its start), and its state
is only what its flights leave, which FlightWorker resets; each runs one BLAS thread (the fork
server inherits the parent's environment, where the limit is set). A flight travels to its
worker as a (index, spec) message on a pipe and comes back as what finish made of it (keep that
small: a row, a file's name), so a worker killed mid-write cannot leave half a message that
hangs the pool. A worker that dies (killed, out of memory, a crash in native code) is replaced;
the flight it was flying goes back to the queue, up to `max_attempts` times, then is a
FlightLost. Stopping (landed.py, stop_flag.py): the parent's KeyboardInterrupt (Ctrl-C, the
command's SIGTERM handler) or a worker's flight ended by a SIGTERM raises the shared stop flag,
and every flight under way ends at its next step. Every worker has ended when `run` returns or
raises.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.landed import (
    LOST_WORKER,
    Finish,
    FlightLost,
    FlightsInterrupted,
    Landed,
    LandedCallback,
)
from quadcosim.scenarios.executor.stop_flag import StopFlag, WorkerStop
from quadcosim.scenarios.executor.worker_kit import WorkerKit
from quadcosim.threads import usable_cores

WORKER_MODULES = ["quadcosim.scenarios.executor.flight_worker"]
"""What the fork server imports before it forks any worker (the first pool of a process starts
it; later pools reuse it)."""
DEFAULT_MAX_ATTEMPTS = 3
STOP_TIMEOUT_S = 5.0
LANDED, NOT_FLOWN, RAISED = "landed", "not flown", "raised"
"""What a worker answers a flight with: (LANDED, value, interruption or None), (NOT_FLOWN,)
when it was stopped before the flight started, (RAISED, error) when finish raised."""


class ProcessPool:
    """An executor of `workers` spawned processes on this machine (None: one per usable core).

    kit: what every worker flies with; max_attempts: how many
    worker deaths a flight may cost before it is a FlightLost (1: the first).
    """

    def __init__(
        self, kit: WorkerKit, workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS
    ) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        if max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {max_attempts!r}")
        self.kit = kit
        self.workers = workers or usable_cores()
        self.max_attempts = max_attempts

    def run(
        self, specs: Sequence[FlightSpec], finish: Finish[Any], on_landed: LandedCallback
    ) -> None:
        """Fly every spec, handed out in the order given; on_landed(landed) as they finish."""
        _Flights(self, specs, finish, on_landed).fly()


@dataclass
class _Slot:
    process: multiprocessing.process.BaseProcess
    connection: Connection
    index: int | None = None
    """The flight this worker was handed, None while it is idle."""


class _Flights:
    """One `ProcessPool.run`: its workers, its queue of spec indices, the attempts so far."""

    def __init__(
        self,
        pool: ProcessPool,
        specs: Sequence[FlightSpec],
        finish: Finish[Any],
        on_landed: LandedCallback,
    ) -> None:
        self.pool, self.specs, self.finish, self.on_landed = pool, specs, finish, on_landed
        self.context = _worker_context()
        self.stop = StopFlag(self.context)
        self.queue: deque[int] = deque(range(len(specs)))
        self.attempts: dict[int, int] = {}
        self.slots: list[_Slot] = []
        self.stopped: list[Landed[Any]] = []
        """An interrupted flight that started the stop."""

    def fly(self) -> None:
        try:
            for _ in range(min(self.pool.workers, len(self.queue))):
                self.slots.append(self._start())
            for slot in self.slots:
                self._feed(slot)
            while busy := [slot for slot in self.slots if slot.index is not None]:
                for slot, message in _answers(busy):
                    if message is None:
                        self._replace(slot)
                    else:
                        self._land(slot, message)
        except KeyboardInterrupt as stopped:
            self.stop.set(str(stopped))
            landed = self.stopped + self._collect()
            raise FlightsInterrupted(str(stopped), landed) from None
        finally:
            self.stop.set("the flights ended")  # a flight still under way (an error) ends now
            for slot in self.slots:
                _end(slot)

    def _land(self, slot: _Slot, message: tuple[Any, ...]) -> None:
        index, spec = slot.index, self.specs[slot.index]
        slot.index = None
        if message[0] == RAISED:
            raise message[1]
        if message[0] == NOT_FLOWN:  # this worker was sent a SIGTERM
            raise KeyboardInterrupt(f"{spec.key} was interrupted")
        _, value, interruption = message
        landed = Landed(index, spec, value, interruption is not None)
        if landed.interrupted:
            self.stopped.append(landed)
            raise KeyboardInterrupt(f"{spec.key} was interrupted")
        self._feed(slot)  # the next flight first: the worker flies while on_landed runs
        self.on_landed(landed)

    def _replace(self, dead: _Slot) -> None:
        """A worker died while flying: retry its flight (or hand finish a FlightLost), and
        start another worker if flights are left."""
        dead.process.join(STOP_TIMEOUT_S)
        index, dead.index = dead.index, None
        attempts = self.attempts[index] = self.attempts.get(index, 0) + 1
        if attempts < self.pool.max_attempts:
            self.queue.appendleft(index)
        else:
            spec = self.specs[index]
            message = (
                f"its worker process died {attempts} times (exit code {dead.process.exitcode})"
            )
            value = self.finish(spec, FlightLost(spec, message), LOST_WORKER)
            self.on_landed(Landed(index, spec, value))
        if self.queue:
            dead.connection.close()
            self.slots[self.slots.index(dead)] = slot = self._start()
            self._feed(slot)

    def _collect(self) -> list[Landed[Any]]:
        """After a stop: what the flights under way give (they end at their next step)."""
        landed = []
        while busy := [slot for slot in self.slots if slot.index is not None]:
            for slot, message in _answers(busy):
                index, slot.index = slot.index, None
                if message is not None and message[0] == LANDED:
                    _, value, interruption = message
                    landed.append(Landed(index, self.specs[index], value, interruption is not None))
        return landed

    def _start(self) -> _Slot:
        parent, child = self.context.Pipe()
        process = self.context.Process(
            target=_serve,
            args=(child, self.pool.kit, self.stop, self.finish, dict(os.environ), os.getcwd()),
            name="quadcosim-flight-worker",
            daemon=True,
        )
        process.start()
        child.close()
        return _Slot(process, parent)

    def _feed(self, slot: _Slot) -> None:
        slot.index = self.queue.popleft() if self.queue else None
        if slot.index is not None:
            try:
                slot.connection.send((slot.index, self.specs[slot.index]))
            except OSError:
                pass  # it died: its sentinel says so, and the flight is retried


def _worker_context() -> multiprocessing.context.BaseContext:
    """The fork server's context, preloading WORKER_MODULES; spawn where there is none."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(WORKER_MODULES)
    return context


def _answers(busy: list[_Slot]) -> Iterator[tuple[_Slot, tuple[Any, ...] | None]]:
    """Wait until a busy worker answers or dies; then (slot, its answer, None if it died) for
    each, each answer read only when the loop asks for it (one that raises leaves the rest in
    their pipes, for _collect)."""
    ready = wait([s.connection for s in busy] + [s.process.sentinel for s in busy])
    for slot in busy:
        if slot.connection in ready and slot.connection.poll():
            try:
                yield slot, slot.connection.recv()
                continue
            except (EOFError, OSError):  # it died while sending
                pass
        if slot.process.sentinel in ready or not slot.process.is_alive():
            yield slot, None


def _end(slot: _Slot) -> None:
    try:
        if slot.process.is_alive():
            slot.connection.send(None)
    except OSError:
        pass
    slot.process.join(STOP_TIMEOUT_S)
    if slot.process.is_alive():
        slot.process.kill()
        slot.process.join()
    slot.connection.close()


# ---- in a worker -----------------------------------------------------------------------------
def _serve(
    connection: Connection,
    kit: WorkerKit,
    flag: StopFlag,
    finish: Finish[Any],
    environment: dict[str, str],
    working_directory: str,
) -> None:
    """A worker process: fly each (index, spec) received and send what finish made of it, until
    None (or the parent going away); in the caller's environment and working directory."""
    stop = WorkerStop(flag)
    stop.install()  # first: a Ctrl-C to the process group may come while this worker imports
    os.environ.clear()
    os.environ.update(environment)
    os.chdir(working_directory)
    from quadcosim.scenarios.executor.flight_worker import FlightWorker

    worker = FlightWorker.from_kit(kit)
    try:
        while (task := connection.recv()) is not None:
            _, spec = task
            connection.send(_answer(worker, spec, finish, stop))
    except EOFError:
        pass  # the parent went away
    finally:
        worker.close()


def _answer(worker: Any, spec: FlightSpec, finish: Finish[Any], stop: WorkerStop) -> tuple:
    if stop.reason() is not None:
        return (NOT_FLOWN,)
    try:
        value, interruption = worker.fly_for(spec, finish, progress=stop.check)
    except Exception as error:  # noqa: BLE001 - finish raised: the parent raises it
        return (RAISED, _picklable(error))
    return (LANDED, value, interruption)


def _picklable(error: Exception) -> Exception:
    """The error itself if it survives pickling, else a RuntimeError saying what it was."""
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:  # noqa: BLE001 - any failure to pickle
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error
