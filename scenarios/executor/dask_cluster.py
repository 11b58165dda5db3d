"""Flights on an existing Dask distributed cluster (`--scheduler tcp://HOST:PORT`).

The client ships the WorkerKit once per worker in a worker plugin; each worker thread keeps its
own FlightWorker (FMU instance, controllers) between flights, as a local worker does, and runs
the caller's finish there. Workers need only the same quadcosim installed (the `cluster`
extra). Before anything is submitted, the scheduler must answer Dask's handshake and an
`identity` call as a scheduler within the connect timeout (Dask's own timeout covers only the
TCP connect: a listener that is not Dask held the client for ever). Dask reschedules the
flights of a worker that dies; a flight whose workers died
`distributed.scheduler.allowed-failures` times (Dask's KilledWorker), or that the cluster
cancelled (a lost scheduler), is a FlightLost. A KeyboardInterrupt in the client cancels the
flights (FlightsInterrupted, nothing under way kept). Only this module imports Dask: it is
loaded for --scheduler alone.
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable, Sequence
from typing import Any

from distributed import Client, WorkerPlugin, as_completed, get_worker
from distributed.client import FutureCancelledError
from distributed.comm import connect
from distributed.comm.addressing import parse_address, parse_host_port
from distributed.scheduler import KilledWorker

from quadcosim.errors import SetupError
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.flight_worker import FlightWorker
from quadcosim.scenarios.executor.landed import (
    LOST_WORKER,
    Finish,
    FlightLost,
    FlightsInterrupted,
    Landed,
    LandedCallback,
)
from quadcosim.scenarios.executor.scheduler_address import (
    SCHEDULER_TIMEOUT_S,
    scheduler_address,
)
from quadcosim.scenarios.executor.worker_kit import WorkerKit

PLUGIN_NAME = "quadcosim-flight-worker"


class FlightWorkerPlugin(WorkerPlugin):
    """A worker plugin holding the kit and one FlightWorker per worker thread."""

    name = PLUGIN_NAME

    def __init__(self, kit: WorkerKit) -> None:
        self.kit = kit
        self._local = threading.local()
        self._workers: list[FlightWorker] = []
        self._lock = threading.Lock()

    def __getstate__(self) -> dict[str, Any]:
        return {"kit": self.kit}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["kit"])

    def setup(self, worker: Any) -> None:
        self.address = worker.address

    def teardown(self, worker: Any) -> None:
        with self._lock:
            for flight_worker in self._workers:
                flight_worker.close()
            self._workers.clear()

    def flight_worker(self) -> FlightWorker:
        """This thread's FlightWorker (built on its first flight)."""
        current = getattr(self._local, "worker", None)
        if current is None:
            name = f"{self.address}/{threading.get_ident()}"
            current = FlightWorker.from_kit(self.kit, name=name)
            self._local.worker = current
            with self._lock:
                self._workers.append(current)
        return current


def fly_on_worker(spec: FlightSpec, finish: Finish[Any]) -> Any:
    """The task each flight is: fly it with this worker thread's FlightWorker, finish it."""
    plugin = get_worker().plugins[PLUGIN_NAME]
    value, _ = plugin.flight_worker().fly_for(spec, finish)
    return value


def check_scheduler(address: str, timeout_s: float) -> None:
    """SetupError naming `address` unless a Dask scheduler answers there within timeout_s:
    the TCP connect, Dask's handshake and an `identity` call, all under one deadline."""
    # In a thread of its own, so its event loop is whatever the caller runs, and a daemon, so
    # a Ctrl-C does not wait for it.
    answers: list[Any] = []
    ask = lambda: answers.append(_identity_or_error(address, timeout_s))  # noqa: E731
    thread = threading.Thread(target=ask, name="quadcosim-scheduler-check", daemon=True)
    thread.start()
    thread.join()
    identity = answers[0]
    if isinstance(identity, TimeoutError):
        raise SetupError(
            f"{address} did not answer as a Dask scheduler within {timeout_s:g} s "
            f"(is it one? --scheduler-timeout sets the wait)"
        )
    if isinstance(identity, OSError):
        raise SetupError(f"no Dask scheduler at {address}: {identity}")
    if isinstance(identity, Exception):
        raise SetupError(f"{address} is not a Dask scheduler ({identity!r:.200})")
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        raise SetupError(f"{address} is a Dask {kind or 'server'}, not a scheduler")


def _identity_or_error(address: str, timeout_s: float) -> Any:
    """What the server at `address` answers an `identity` call, or the error instead."""
    try:
        return asyncio.run(_identity(address, timeout_s))
    except Exception as error:  # noqa: BLE001 - whatever answered, the caller says what it is
        return error


async def _identity(address: str, timeout_s: float) -> Any:
    async def ask() -> Any:
        # One plain TCP connect first: Dask's own connect retries a refused connection until
        # its timeout, which then reads as "did not answer" or "refused" by a race of timers.
        _, writer = await asyncio.open_connection(*parse_host_port(parse_address(address)[1]))
        writer.close()
        comm = await connect(address, timeout=timeout_s)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    return await asyncio.wait_for(ask(), timeout_s)


class DaskCluster:
    """An executor running flights on the cluster whose scheduler listens at `address`
    (tcp://HOST:PORT; InputError for anything else); connect_timeout_s bounds the connect and
    the handshake; on_connect(self) once connected (the dashboard address is then known)."""

    def __init__(
        self,
        address: str,
        kit: WorkerKit,
        connect_timeout_s: float = SCHEDULER_TIMEOUT_S,
        on_connect: Callable[[DaskCluster], None] | None = None,
    ) -> None:
        self.address = scheduler_address(address)
        self.kit = kit
        self.connect_timeout_s = connect_timeout_s
        self.on_connect = on_connect
        self.dashboard: str | None = None

    def run(
        self, specs: Sequence[FlightSpec], finish: Finish[Any], on_landed: LandedCallback
    ) -> None:
        """Fly every spec; on_landed(landed) as they finish."""
        check_scheduler(self.address, self.connect_timeout_s)
        try:
            client = Client(self.address, timeout=self.connect_timeout_s)
        except OSError as error:
            raise SetupError(f"no Dask scheduler at {self.address}: {error}") from None
        try:
            self.dashboard = client.dashboard_link
            if self.on_connect is not None:
                self.on_connect(self)
            client.register_plugin(FlightWorkerPlugin(self.kit), name=PLUGIN_NAME)
            futures = {
                client.submit(fly_on_worker, spec, finish, key=f"flight-{spec.key}", pure=False): i
                for i, spec in enumerate(specs)
            }
            try:
                for future in as_completed(futures):
                    on_landed(self._landed(future, futures[future], specs, finish))
            except KeyboardInterrupt as stopped:
                raise FlightsInterrupted(str(stopped)) from None
        finally:
            _close(client)

    @staticmethod
    def _landed(future: Any, index: int, specs: Sequence[FlightSpec], finish: Finish[Any]):
        spec = specs[index]
        try:
            return Landed(index, spec, future.result())
        except (KilledWorker, FutureCancelledError) as error:
            lost = FlightLost(spec, _why_lost(error))
            return Landed(index, spec, finish(spec, lost, LOST_WORKER))


def _close(client: Client) -> None:
    """Close the client. After it lost the scheduler, closing cancels its attempts to reconnect,
    which Dask logs as an error with a traceback: muted then, since the loss is already said
    once (the flights not flown)."""
    logger = logging.getLogger("distributed.client")
    level = logger.level
    if client.status != "running":
        logger.setLevel(logging.CRITICAL)
    try:
        client.close()
    finally:
        logger.setLevel(level)


def _why_lost(error: Exception) -> str:
    """Why the cluster gave a flight up, in the same words for every flight it gave up so."""
    if isinstance(error, KilledWorker):
        return "its Dask workers kept dying (KilledWorker: distributed.scheduler.allowed-failures)"
    return f"cancelled by the Dask cluster ({getattr(error, 'reason', 'unknown reason')})"
