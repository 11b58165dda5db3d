"""`quadcosim compare`'s flights on every core: a pool of spawned processes, one flight a task.

The parent builds the caches (the FMU, the fuzzy table) before the pool starts, so the workers
only read them. Each task flies one (scenario, controller) with `run_flight` in a worker (one
BLAS thread); the parent hands each result over as it lands and returns them all in the
plan's order, so the comparison is the one a serial run gives. A result (its record is about
1 MB) travels as a file in a private spool folder, the pool's pipe carrying only its name: a
worker killed mid-write then cannot leave half a message that hangs the pool, and the parent's
threads do not queue for the GIL over a megabyte of pipe reads while it draws.

Stopping (the parent's Ctrl-C or SIGTERM, or a SIGTERM sent to a worker): the parent raises a
flag the workers read at every control step, so each flight under way ends at its next step as
`interrupted` and comes back with the steps flown; a flight not started by then is not flown.
Workers block SIGINT: a Ctrl-C reaches the whole process group, and OSQP's own SIGINT handler
would otherwise end an MPC solve as "interrupted" (an aborted flight); the parent stops them.
A SIGTERM only ends a worker's flight, so the pool always shuts down cleanly; and a worker
exits when its parent dies, so nothing outlives a killed comparison.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import pickle
import signal
import tempfile
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import wait as connection_wait
from pathlib import Path
from typing import TYPE_CHECKING

from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.errors import SetupError
from quadcosim.fmu.build import ensure_fmu
from quadcosim.scenarios.config import Scenario
from quadcosim.scenarios.flight import INTERRUPTED
from quadcosim.threads import limit_blas_threads

if TYPE_CHECKING:
    from quadcosim.scenarios.run import RunResult

REASON_BYTES = 200
"""Room for the reason of a stop ("signal SIGTERM"; empty for Ctrl-C), in shared memory."""
ResultCallback = Callable[[int, "RunResult"], None]
"""on_result(index in the plan, result), in the parent, as each flight lands."""


class PoolInterrupted(KeyboardInterrupt):
    """The flights were stopped; `results` is in the plan's order, None for a flight not flown
    (an interrupted one holds the steps it flew, status interrupted)."""

    def __init__(self, results: list[RunResult | None]) -> None:
        super().__init__(f"{results.count(None)} flights not flown")
        self.results = results


class _StopFlag:
    """The parent's stop, in memory shared with the workers: set once, read at every step."""

    def __init__(self, context: multiprocessing.context.BaseContext) -> None:
        self.raised = context.Value(ctypes.c_bool, False, lock=False)
        self.reason = context.Array(ctypes.c_char, REASON_BYTES, lock=False)

    def set(self, reason: str) -> None:
        if not self.raised.value:
            self.reason.value = reason.encode("utf-8", "replace")[: REASON_BYTES - 1]
            self.raised.value = True  # after the reason, so a worker never reads half of it


def fly_on_pool(
    plan: Sequence[tuple[Scenario, str]],
    *,
    workers: int,
    fmu_path: Path | None = None,
    on_result: ResultCallback | None = None,
    order: Sequence[int] | None = None,
) -> list[RunResult]:
    """Fly every (scenario, controller) of `plan` on `workers` spawned processes; returns the
    results in the plan's order, calling on_result(index, result) in the parent as each lands.

    fmu_path: the plant FMU (default: the cached one, built here first if need be); the fuzzy
    table is loaded (or built and cached) here too, before the first worker starts. order: the
    plan's indices in the order the flights are handed to the workers (default: the plan's).

    An interrupt (KeyboardInterrupt in the parent, e.g. from the command's SIGTERM handler, or
    a worker's flight ended by a signal) stops every flight at its next step and raises
    PoolInterrupted with what was flown. A worker process that dies (killed, out of memory)
    raises SetupError. Every worker has ended when this returns or raises.
    """
    fmu_path = Path(fmu_path) if fmu_path is not None else ensure_fmu()
    FuzzyTable.load_or_build()
    context = multiprocessing.get_context("spawn")
    stop = _StopFlag(context)
    results: list[RunResult | None] = [None] * len(plan)
    before = set(multiprocessing.active_children())
    with tempfile.TemporaryDirectory(prefix="quadcosim-compare-") as spool:
        pool = ProcessPoolExecutor(
            workers,
            mp_context=context,
            initializer=_start_worker,
            initargs=(stop.raised, stop.reason),
        )
        futures: dict[Future, int] = {}
        started: list[multiprocessing.process.BaseProcess] = []
        try:
            for index in range(len(plan)) if order is None else order:
                scenario, controller = plan[index]
                futures[pool.submit(_fly, scenario, controller, fmu_path, spool, index)] = index
            started = [p for p in multiprocessing.active_children() if p not in before]
            pool.shutdown(wait=False)  # a worker exits once the queue is empty, as we still write
            import quadcosim.scenarios.run  # noqa: F401 - the results' classes, as workers start

            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in sorted(done, key=futures.__getitem__):
                    index = futures[future]
                    result = results[index] = _landed(future, plan[index])
                    if result is None or result.status == INTERRUPTED:
                        raise KeyboardInterrupt(f"{_label(plan[index])} was interrupted")
                    if on_result is not None:
                        on_result(index, result)
        except KeyboardInterrupt as stopped:
            stop.set(str(stopped))
            _collect_stopped(futures, plan, results)
            raise PoolInterrupted(results) from None
        finally:
            stop.set("the comparison ended")  # a flight still under way (an error) ends now
            for future in futures:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)
            for process in started:  # shutdown(wait=True) joins no more once it has returned
                connection_wait([process.sentinel])
    return results  # type: ignore[return-value]  # every flight landed: no None left


def _collect_stopped(
    futures: dict[Future, int],
    plan: Sequence[tuple[Scenario, str]],
    results: list[RunResult | None],
) -> None:
    """After a stop: drop the flights not started, wait for those under way (they end at their
    next step) and put what they flew into `results`."""
    for future in futures:
        future.cancel()
    for future, index in futures.items():
        if results[index] is None and not future.cancelled():  # not landed yet
            try:
                results[index] = _landed(future, plan[index])
            except SetupError:
                pass  # its worker died: not flown


def _landed(future: Future, planned: tuple[Scenario, str]) -> RunResult | None:
    """The result a task left in the spool (None: not flown); SetupError if its worker died."""
    try:
        path = future.result()
    except BrokenProcessPool as error:
        raise SetupError(
            f"a compare worker process died while flying {_label(planned)} ({error}); try "
            "--workers 1 (a script calling run_compare needs if __name__ == '__main__':)"
        ) from None
    if path is None:
        return None
    spooled = Path(path)
    result = pickle.loads(spooled.read_bytes())  # our own worker wrote it, in our own folder
    spooled.unlink()
    return result


def _label(planned: tuple[Scenario, str]) -> str:
    return f"{planned[0].name}/{planned[1]}"


# ---- in a worker -----------------------------------------------------------------------------
_shared: tuple[ctypes.c_bool, ctypes.Array] | None = None
_signalled: str | None = None
"""The reason a SIGTERM to this worker gave, None without one."""


def _start_worker(raised: ctypes.c_bool, reason: ctypes.Array) -> None:
    """The initializer of a worker: one BLAS thread, the stop flag, SIGINT blocked (in every
    thread it starts too), a soft SIGTERM, and an exit when the parent dies."""
    global _shared
    limit_blas_threads()
    _shared = (raised, reason)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    signal.signal(signal.SIGTERM, _on_signal)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()


def _on_signal(signum: int, _frame: object) -> None:
    """SIGTERM: end this worker's flight at its next step, as the parent's stop does, rather
    than dying mid-task (and breaking the pool)."""
    global _signalled
    _signalled = f"signal {signal.Signals(signum).name}"


def _exit_with(parent: multiprocessing.process.BaseProcess) -> None:
    parent.join()
    os._exit(1)


def _stop_reason() -> str | None:
    if _signalled is not None:
        return _signalled
    if _shared is not None and _shared[0].value:
        return _shared[1].value.decode("utf-8", "replace")
    return None


def _check_stop(step: int, steps: int) -> None:
    """The flight's progress callback: raise KeyboardInterrupt once a stop is asked for."""
    reason = _stop_reason()
    if reason is not None:
        raise KeyboardInterrupt(reason)


def _fly(scenario: Scenario, controller: str, fmu_path: Path, spool: str, index: int) -> str | None:
    """One task: fly, and leave the result (status interrupted if stopped) in the spool folder;
    returns its path, None if stopped before it started."""
    from quadcosim.scenarios.run import RunInterrupted, run_flight

    if _stop_reason() is not None:
        return None
    try:
        result = run_flight(scenario, controller, fmu_path=fmu_path, progress=_check_stop)
    except RunInterrupted as stopped:
        result = stopped.result
    path = Path(spool) / f"{index}.pickle"
    partial = path.with_suffix(".partial")
    partial.write_bytes(pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
    partial.replace(path)
    return str(path)
