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
hangs the pool. A worker is handed its next flights before it finishes the one it flies, as many
as its expected work ahead (AHEAD_STEPS control steps, sized from each flight's steps) calls for,
never more than its share of what is left: it never waits for the parent between two flights,
and the last flights still spread over every worker. With `fly_here` the calling process is one
of the workers, flying a flight between two looks at the others' answers: it starts flying at
once while the others spawn (each spawn costs a worker's imports, about a second of CPU here),
at the price of that share of the flights not being isolated from a crash in native code.
A worker that dies (killed, out of memory, a crash in native code) is replaced;
the flight it was flying goes back to the queue, up to `max_attempts` times, then is a
FlightLost. Stopping (landed.py, stop_flag.py): the parent's KeyboardInterrupt (Ctrl-C, the
command's SIGTERM handler) or a worker's flight ended by a SIGTERM raises the shared stop flag,
and every flight under way ends at its next step. Every worker has ended when `run` returns or
raises.
"""

from __future__ import annotations

import multiprocessing
import os
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from quadcosim.errors import picklable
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

WORKER_MODULES = [
    "quadcosim.scenarios.executor.flight_worker",
    "quadcosim.scenarios.flight.compiled_timed",
]
"""What the fork server imports before it forks any worker (the first pool of a process starts
it; later pools reuse it): the flight worker, and every controller's modules (compiled_timed
imports them all; the flight worker alone imports no MPC: a PID flight does without OSQP)."""
DEFAULT_MAX_ATTEMPTS = 3
STOP_TIMEOUT_S = 5.0
AHEAD_STEPS = 1000
"""Control steps of flights a worker is handed beyond the one it flies, at least one flight
(two 5 s flights, or one 20 s flight, about 0.1–0.2 s of a parallel-controller flight here):
enough that it does not idle while the parent, busy with a row or a flight of its own (with
fly_here: one of the same kind), has not yet answered, and little enough that the flights
waiting in its pipe when the queue runs out keep the others idle for at most about one flight."""
MAX_AHEAD = 8
"""At most this many flights wait in a worker's pipe (each a few kB: the pipe never blocks)."""
LANDED, NOT_FLOWN, RAISED = "landed", "not flown", "raised"
"""What a worker answers a flight with: (LANDED, value, interruption or None), (NOT_FLOWN,)
when it was stopped before the flight started, (RAISED, error) when finish raised."""


class ProcessPool:
    """An executor of `workers` spawned processes on this machine (None: one per usable core).

    kit: what every worker flies with; max_attempts: how many
    worker deaths a flight may cost before it is a FlightLost (1: the first); fly_here: this
    process is one of the `workers` (workers − 1 are spawned; see the module docstring).
    """

    def __init__(
        self,
        kit: WorkerKit,
        workers: int | None = None,
        max_attempts: int = DEFAULT_MAX_ATTEMPTS,
        *,
        fly_here: bool = False,
    ) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        if max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {max_attempts!r}")
        self.kit = kit
        self.workers = workers or usable_cores()
        self.max_attempts = max_attempts
        self.fly_here = fly_here

    def run(
        self, specs: Sequence[FlightSpec], finish: Finish[Any], on_landed: LandedCallback
    ) -> None:
        """Fly every spec, handed out in the order given; on_landed(landed) as they finish."""
        _Flights(self, specs, finish, on_landed).fly()


@dataclass
class _Slot:
    process: multiprocessing.process.BaseProcess
    connection: Connection
    flying: deque[int] = field(default_factory=deque)
    """The flights this worker was handed and has not answered, in the order sent: the first
    is the one it flies (empty while it is idle)."""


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
        self.here: Any = None
        """With fly_here: this process's FlightWorker, built at its first flight."""

    def fly(self) -> None:
        try:
            spawned = self.pool.workers - (1 if self.pool.fly_here else 0)
            for _ in range(min(spawned, len(self.queue))):
                self.slots.append(self._start())
            for slot in self.slots:
                self._feed(slot)
            while True:
                busy = [slot for slot in self.slots if slot.flying]
                if self.pool.fly_here and self.queue:
                    self._fly_here()
                    answers = _answers(busy, timeout_s=0.0) if busy else iter(())
                elif busy:
                    answers = _answers(busy)
                else:
                    break
                for slot, message in answers:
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
            if self.here is not None:
                self.here.close()

    def _fly_here(self) -> None:
        """Fly the next queued flight in this process (fly_here), as a worker would."""
        if self.here is None:
            from quadcosim.scenarios.executor.flight_worker import FlightWorker

            self.here = FlightWorker.from_kit(self.pool.kit)
        index = self.queue.popleft()
        spec = self.specs[index]
        value, interruption = self.here.fly_for(spec, self.finish, progress=self._check_stop)
        landed = Landed(index, spec, value, interruption is not None)
        if landed.interrupted:
            self.stopped.append(landed)
            raise KeyboardInterrupt(interruption)
        self.on_landed(landed)

    def _check_stop(self, step: int, steps: int) -> None:
        """This process's flight's progress callback: end it once a worker raised the stop."""
        reason = self.stop.reason()
        if reason is not None:
            raise KeyboardInterrupt(reason)

    def _land(self, slot: _Slot, message: tuple[Any, ...]) -> None:
        index = slot.flying.popleft()
        spec = self.specs[index]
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
        index = dead.flying.popleft()  # the one it flew; those waiting in its pipe never began
        self.queue.extendleft(reversed(dead.flying))
        dead.flying.clear()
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
        while busy := [slot for slot in self.slots if slot.flying]:
            for slot, message in _answers(busy):
                if message is None:  # it died: nothing more comes from it
                    slot.flying.clear()
                    continue
                index = slot.flying.popleft()
                if message[0] == LANDED:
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
        """Hand the worker flights until it has AHEAD_STEPS steps beyond the one it flies, at
        most MAX_AHEAD waiting, and no more than its share of the flights left."""
        share = -(-(len(self.queue) + sum(len(s.flying) for s in self.slots)) // self.pool.workers)
        ahead = sum(self.specs[i].scenario.steps for i in list(slot.flying)[1:])
        while self.queue and len(slot.flying) < min(share, MAX_AHEAD + 1):
            if len(slot.flying) > 1 and ahead >= AHEAD_STEPS:
                break
            index = self.queue.popleft()
            slot.flying.append(index)
            if len(slot.flying) > 1:
                ahead += self.specs[index].scenario.steps
            try:
                slot.connection.send((index, self.specs[index]))
            except OSError:
                return  # it died: its sentinel says so, and its flights are retried


def _worker_context() -> multiprocessing.context.BaseContext:
    """The fork server's context, preloading WORKER_MODULES; spawn where there is none."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(WORKER_MODULES)
    return context


def _answers(
    busy: list[_Slot], timeout_s: float | None = None
) -> Iterator[tuple[_Slot, tuple[Any, ...] | None]]:
    """Wait until a busy worker answers or dies (at most timeout_s [s]; None: for as long as
    it takes); then (slot, its answer, None if it died) for each, each answer read only when
    the loop asks for it (one that raises leaves the rest in their pipes, for _collect)."""
    ready = wait([s.connection for s in busy] + [s.process.sentinel for s in busy], timeout_s)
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
        return (RAISED, picklable(error))
    return (LANDED, value, interruption)
