"""Flights on an existing Dask distributed cluster (`--scheduler tcp://HOST:PORT`).

The client ships the WorkerKit once per worker in a worker plugin; each worker thread keeps its
own FlightWorker (FMU instance, controllers) between flights, as a local worker does. Workers
need only the same quadcosim installed (the `cluster` extra). Dask reschedules the flights of a
worker that dies; a flight whose workers died `distributed.scheduler.allowed-failures` times
(Dask's KilledWorker) becomes a `failed` row. Only this module imports Dask: the runner loads
it for --scheduler alone.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any

from distributed import Client, WorkerPlugin, as_completed, get_worker
from distributed.client import FutureCancelledError
from distributed.scheduler import KilledWorker

from quadcosim.errors import SetupError
from quadcosim.scenarios.campaign.plan import PlannedFlight
from quadcosim.scenarios.campaign.worker import (
    FAILED,
    FlightWorker,
    RowCallback,
    WorkerKit,
    flight_row,
)

PLUGIN_NAME = "quadcosim-flight-worker"
CONNECT_TIMEOUT_S = 30.0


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
            current = FlightWorker(self.kit, name=f"{self.address}/{threading.get_ident()}")
            self._local.worker = current
            with self._lock:
                self._workers.append(current)
        return current


def fly_on_worker(flight: PlannedFlight) -> dict[str, Any]:
    """The task each flight is: fly it with this worker thread's FlightWorker."""
    plugin = get_worker().plugins[PLUGIN_NAME]
    return plugin.flight_worker().fly(flight)


class DaskCluster:
    """Runs flights on the cluster whose scheduler listens at `address`."""

    def __init__(
        self, address: str, kit: WorkerKit, connect_timeout_s: float = CONNECT_TIMEOUT_S
    ) -> None:
        self.address = address
        self.kit = kit
        self.connect_timeout_s = connect_timeout_s
        self.dashboard: str | None = None

    def run(
        self,
        flights: Sequence[PlannedFlight],
        on_row: RowCallback,
        on_connect: Callable[[DaskCluster], None] | None = None,
    ) -> None:
        """Fly every flight; on_row(row) as they finish. on_connect(self) once connected (the
        dashboard address is then known)."""
        try:
            client = Client(self.address, timeout=self.connect_timeout_s)
        except OSError as error:
            raise SetupError(f"no Dask scheduler at {self.address}: {error}") from None
        with client:
            self.dashboard = client.dashboard_link
            if on_connect is not None:
                on_connect(self)
            client.register_plugin(FlightWorkerPlugin(self.kit), name=PLUGIN_NAME)
            futures = {
                client.submit(fly_on_worker, flight, key=f"flight-{flight.key}", pure=False): flight
                for flight in flights
            }
            for future in as_completed(futures):
                flight = futures[future]
                try:
                    row = future.result()
                except (KilledWorker, FutureCancelledError) as error:
                    row = flight_row(flight, FAILED, f"{type(error).__name__}: {error}", {}, "-")
                on_row(row)
