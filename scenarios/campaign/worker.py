"""A campaign worker: flies planned flights one after another in one process and returns rows.

It keeps its FMU instance, its fuzzy table and every controller it has built between flights;
each flight starts from their freshly built state (the FMU re-initialised, the controller reset,
its MPC solver set up again, warm start included), so a row never depends on which flights the
worker flew before. What it needs comes in a WorkerKit, built once by the client and shipped to
every worker (a local process or a Dask worker on another machine with the same quadcosim).
"""

from __future__ import annotations

import math
import os
import shutil
import socket
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcosim import __version__
from quadcosim.contract import Controller
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mixer import Mixer
from quadcosim.fmu.build import ensure_fmu
from quadcosim.fmu.plant import Plant
from quadcosim.scenarios.campaign.plan import PlannedFlight
from quadcosim.scenarios.inproc import InProcessTransport
from quadcosim.scenarios.metrics import METRIC_NAMES
from quadcosim.scenarios.run import controller_config, fly
from quadcosim.threads import limit_blas_threads

FAILED = "failed"
"""A row's status when the flight raised (not a flight that aborted or diverged)."""
IDENTITY_COLUMNS = ("key", "scenario", "controller", "sample", "seed")
OUTCOME_COLUMNS = ("status", "message")
WORKER_COLUMN = "worker"
VARYING_COLUMNS = (WORKER_COLUMN, "wall_s", "realtime_factor", "controller_ms_per_step",
                   "mpc_solve_ms_mean", "mpc_solve_ms_max")  # fmt: skip
"""Columns that differ from run to run of the same flight (who flew it and how fast)."""
RowCallback = Callable[[dict[str, Any]], None]
"""on_row(row): what every executor calls as each flight's row arrives."""


@dataclass(frozen=True)
class WorkerKit:
    """What every worker needs, built once: the plant FMU's bytes, the fuzzy table, the version."""

    fmu_bytes: bytes
    fuzzy: FuzzyTable
    version: str = __version__

    @classmethod
    def build(cls, fmu_path: Path | None = None) -> WorkerKit:
        """The kit of this installation (compiles the FMU and builds the table on first use)."""
        path = Path(fmu_path) if fmu_path is not None else ensure_fmu()
        return cls(path.read_bytes(), FuzzyTable.load_or_build())


def worker_name() -> str:
    """host:pid, the `worker` column of the rows this process flies."""
    return f"{socket.gethostname()}:{os.getpid()}"


class FlightWorker:
    """Flies PlannedFlights in this process (one BLAS thread); `close()` frees the FMU."""

    def __init__(self, kit: WorkerKit, name: str | None = None) -> None:
        if kit.version != __version__:
            raise RuntimeError(
                f"this worker runs quadcosim {__version__}; the campaign's client {kit.version}"
            )
        limit_blas_threads()
        self.kit = kit
        self.name = name or worker_name()
        self._folder = Path(tempfile.mkdtemp(prefix="quadcosim-worker-"))
        self.fmu_path = self._folder / "Quadrotor.fmu"
        self.fmu_path.write_bytes(kit.fmu_bytes)
        # One open Plant per (control period, plant FMU, mapping): a scenario's foreign FMU
        # (`[plant] fmu`, a path this machine reads) or the kit's.
        self._plants: dict[tuple[float, str | None, tuple[tuple[str, str], ...]], Plant] = {}
        self._controllers: dict[tuple[str, ControllerConfig], Controller] = {}
        self._mixers: dict[ControllerConfig, Mixer] = {}

    def fly(self, flight: PlannedFlight) -> dict[str, Any]:
        """The row of one flight (flight_row); a flight that raises is a `failed` row."""
        try:
            scenario = flight.scenario
            config = controller_config(scenario)
            transport = InProcessTransport(
                self._controller(flight.controller, config), self._mixer(config), link=flight.link
            )
            result = fly(scenario, transport, flight.controller, plant=self._plant(scenario))
        except Exception as error:  # noqa: BLE001 - a row says what went wrong, the campaign goes on
            return flight_row(flight, FAILED, f"{type(error).__name__}: {error}", {}, self.name)
        return flight_row(flight, result.status, result.message, result.metrics, self.name)

    def close(self) -> None:
        for plant in self._plants.values():
            plant.close()
        self._plants.clear()
        shutil.rmtree(self._folder, ignore_errors=True)

    def _plant(self, scenario) -> Plant:
        step_s = scenario.control_period_s
        key = (step_s, scenario.plant.fmu, scenario.plant.variables)
        if key not in self._plants:
            fmu_path = scenario.plant_fmu or self.fmu_path
            variables = scenario.plant_variables
            self._plants[key] = Plant(fmu_path=fmu_path, step_s=step_s, variables=variables).open()
        return self._plants[key]

    def _controller(self, name: str, config: ControllerConfig) -> Controller:
        key = (name, config)
        if key not in self._controllers:
            self._controllers[key] = make_controller(name, config, self.kit.fuzzy)
        return self._controllers[key]

    def _mixer(self, config: ControllerConfig) -> Mixer:
        if config not in self._mixers:
            self._mixers[config] = Mixer(config.vehicle)
        return self._mixers[config]


def flight_row(
    flight: PlannedFlight,
    status: str,
    message: str,
    metrics: dict[str, float],
    worker: str,
) -> dict[str, Any]:
    """One row of flights.parquet: identity, factor values as flown, outcome, every metric
    (NaN where a metric does not apply or the flight failed), the worker."""
    row: dict[str, Any] = {
        "key": flight.key,
        "scenario": flight.scenario_name,
        "controller": flight.controller,
        "sample": flight.sample,
        "seed": flight.seed,
        **{key: float(value) for key, value in flight.factors.items()},
        "status": status,
        "message": message,
    }
    for name in METRIC_NAMES:
        row[name] = float(metrics.get(name, math.nan))
    row[WORKER_COLUMN] = worker
    return row


def same_outcome(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two rows are the same flight with the same outcome, bit for bit (NaN equal to
    NaN), in every column but VARYING_COLUMNS: the check that serial, pool and cluster agree."""
    keys = a.keys() - set(VARYING_COLUMNS)
    if keys != b.keys() - set(VARYING_COLUMNS):
        return False
    return all(a[k] == b[k] or (_is_nan(a[k]) and _is_nan(b[k])) for k in keys)


def _is_nan(value: object) -> bool:
    return isinstance(value, float) and math.isnan(value)
