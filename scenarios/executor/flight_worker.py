"""The one in-process flyer: a FlightWorker flies FlightSpecs one after another in this process.

It keeps its FMU instances, its fuzzy table and every controller it has built between flights;
each flight starts from their freshly built state (the FMU re-initialised, the controller reset,
its MPC solver set up again, warm start included), so a result never depends on which flights
the worker flew before. In-process flights reuse the controllers; a UDP transport's flight gets a
fresh transport (spawning its controller process) and still flies on the worker's FMU. Every
executor flies with one: in this process (run_flight, InProcess), in each worker process of the
pool, in each Dask worker thread (those built from_kit, a WorkerKit shipped by the client).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import socket
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from quadcosim import __version__
from quadcosim.contract import Controller, FlightObserver, Transport
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mixer import Mixer
from quadcosim.fmu.plant import Plant
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.registry import FIRMWARE_CONTROLLER_NAMES, INPROC
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.landed import Finish
from quadcosim.scenarios.executor.worker_kit import WorkerKit
from quadcosim.scenarios.flight.fly import RunInterrupted, RunResult, controller_config, fly
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.flight.simulate import (
    ProgressCallback,
    given_plant_fmu,
    integration_step_s,
)
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.flight.transports import check_timed_link, make_transport
from quadcosim.scenarios.spec.scenario import Scenario
from quadcosim.threads import limit_blas_threads

T = TypeVar("T")


def worker_name() -> str:
    """host:pid, the name of the worker of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


class FlightWorker:
    """Flies FlightSpecs in this process; `close()` frees the FMUs.

    fmu_path: our plant FMU (default: the cached one); fuzzy: the fuzzy table (default: the
    cached one); a scenario's own FMU (`[plant] fmu`) comes first. `from_kit` builds one from a
    WorkerKit instead (one BLAS thread, the kit's FMU written to a folder of its own).
    """

    def __init__(
        self,
        fmu_path: Path | None = None,
        fuzzy: FuzzyTable | None = None,
        name: str | None = None,
    ) -> None:
        self.fmu_path = Path(fmu_path) if fmu_path is not None else None
        self.fuzzy = fuzzy
        self.name = name or worker_name()
        self._folder: Path | None = None
        self._given_fmu: Path | None = None
        """With a kit: the FMU its client was given, which fmu_path is a copy of."""
        # One open Plant per (control period, plant FMU, mapping): a scenario's foreign FMU
        # (`[plant] fmu`, a path this machine reads) or ours.
        self._plants: dict[tuple[float, str | None, tuple[tuple[str, str], ...]], Plant] = {}
        self._controllers: dict[tuple[str, ControllerConfig], Controller] = {}
        self._mixers: dict[ControllerConfig, Mixer] = {}

    @classmethod
    def from_kit(cls, kit: WorkerKit, name: str | None = None) -> FlightWorker:
        """A worker flying the kit's FMU and table (RuntimeError for another version's kit)."""
        if kit.version != __version__:
            raise RuntimeError(
                f"this worker runs quadcosim {__version__}; its client runs {kit.version}"
            )
        limit_blas_threads()
        folder = Path(tempfile.mkdtemp(prefix="quadcosim-worker-"))
        fmu_path = folder / "Quadrotor.fmu"
        fmu_path.write_bytes(kit.fmu_bytes)
        worker = cls(fmu_path, kit.fuzzy, name)
        worker._folder, worker._given_fmu = folder, kit.given_fmu
        return worker

    def fly(
        self,
        spec: FlightSpec,
        *,
        progress: ProgressCallback | None = None,
        observers: Sequence[FlightObserver] = (),
    ) -> RunResult:
        """Fly `spec` (see fly.fly: an aborted or diverged flight is a result, an interrupted
        one raises RunInterrupted). Unknown controller or transport names raise InputError
        before anything flies."""
        scenario = spec.scenario
        config = controller_config(scenario, spec.config)
        transport = self._transport(spec, config)
        plant = self._plant(scenario, _grid_step_s(transport, config.control_period_s))
        with _ground_station(spec, config, transport, observers) as observers:
            try:
                result = fly(
                    scenario,
                    transport,
                    spec.controller,
                    progress=progress,
                    observers=observers,
                    plant=plant,
                )
            except RunInterrupted as stopped:
                raise RunInterrupted(self._as_given(stopped.result)) from None
        return self._as_given(result)

    def fly_for(
        self, spec: FlightSpec, finish: Finish[T], *, progress: ProgressCallback | None = None
    ) -> tuple[T, str | None]:
        """What finish makes of `spec` flown here (its result, an interrupted flight's partial
        result, or the exception it raised), and why it was interrupted (None: it was not)."""
        interruption = None
        try:
            flown: RunResult | Exception = self.fly(spec, progress=progress)
        except RunInterrupted as stopped:
            flown, interruption = stopped.result, str(stopped)
        except Exception as error:  # noqa: BLE001 - finish decides: a row, or raise it
            flown = error
        return finish(spec, flown, self.name), interruption

    def _as_given(self, result: RunResult) -> RunResult:
        """The result naming the plant FMU the client gave where this worker flew its kit's
        copy (result.json's "plant": ours, or the path the client was given)."""
        if self._folder is None or result.plant_fmu != self.fmu_path:
            return result
        return dataclasses.replace(result, plant_fmu=self._given_fmu)

    def close(self) -> None:
        for plant in self._plants.values():
            plant.close()
        self._plants.clear()
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)

    def _transport(self, spec: FlightSpec, config: ControllerConfig) -> Transport:
        computer = spec.scenario.flight_computer
        if spec.transport != INPROC or spec.controller in FIRMWARE_CONTROLLER_NAMES:
            options = dataclasses.replace(
                spec.options or TransportOptions(), controller_step=spec.scenario.step
            )
            transport = make_transport(
                spec.transport, spec.controller, config, options, spec.link, computer
            )
            if options.tlog_path is not None:
                Path(options.tlog_path).parent.mkdir(parents=True, exist_ok=True)
            return transport
        controller = self._controller(spec.controller, config)
        if computer.ideal:
            return InProcessTransport(controller, self._mixer(config), link=spec.link)
        check_timed_link(spec.link, computer)
        return TimedInProcessTransport(
            controller, self._mixer(config), computer, config.control_period_s, config.vehicle
        )

    def _plant(self, scenario: Scenario, step_s: float) -> Plant:
        """An open plant stepping step_s [s] (the scenario's plant step when within rounding)."""
        if math.isclose(step_s, scenario.plant_step_s):
            step_s = scenario.plant_step_s
        key = (step_s, scenario.plant.fmu, scenario.plant.variables)
        if key not in self._plants:
            self._plants[key] = Plant(
                fmu_path=given_plant_fmu(scenario, self.fmu_path),
                step_s=step_s,
                integration_step_s=integration_step_s(step_s),
                variables=scenario.plant_variables,
            ).open()
        return self._plants[key]

    def _controller(self, name: str, config: ControllerConfig) -> Controller:
        key = (name, config)
        if key not in self._controllers:
            self._controllers[key] = make_controller(name, config, self.fuzzy)
        return self._controllers[key]

    def _mixer(self, config: ControllerConfig) -> Mixer:
        if config not in self._mixers:
            self._mixers[config] = Mixer(config.vehicle)
        return self._mixers[config]


@contextmanager
def _ground_station(
    spec: FlightSpec,
    config: ControllerConfig,
    transport: Transport,
    observers: Sequence[FlightObserver],
) -> Iterator[Sequence[FlightObserver]]:
    """The observers, plus the spec's ground-station stream (opened here, closed after); a
    real-time UDP transport forwards its PARAM_SETs of gains to the controller."""
    if spec.gcs is None:
        yield observers
        return
    from quadcosim.link.ground_station.stream import GroundStationStream
    from quadcosim.link.wire.udp import parse_address

    station = GroundStationStream.for_flight(
        parse_address(spec.gcs),
        mode=spec.transport,
        scenario=spec.scenario,
        config=config,
        wait_s=spec.gcs_wait_s,
        forward_gain=getattr(transport, "set_gain", None),
    )
    station.open()
    try:
        yield (*observers, station)
    finally:
        station.close()


def _grid_step_s(transport: Transport, control_period_s: float) -> float:
    """The plant step [s]: a TimedTransport's grid (a flight computer's, the firmware's 1 ms),
    else the control period (a real-time flight on a flight computer applies answers once a
    period)."""
    grid_steps = getattr(transport, "grid_steps", None)
    return control_period_s if grid_steps is None else control_period_s / grid_steps


def run_flight(
    scenario: Scenario,
    controller_name: str,
    *,
    transport: str = INPROC,
    options: TransportOptions | None = None,
    config: ControllerConfig | None = None,
    fmu_path: Path | None = None,
    progress: ProgressCallback | None = None,
    observers: Sequence[FlightObserver] = (),
    gcs: str | None = None,
    gcs_wait_s: float = 0.0,
) -> RunResult:
    """Fly `scenario` with controller `controller_name` over `transport` (see fly.fly), on a
    FlightWorker of its own.

    config: the controllers' settings (default: the scenario's period, nominal vehicle);
    options: signing key and tlog path of the UDP transports (the tlog's folder is created);
    gcs: HOST:PORT of a ground station to stream the flight to (any transport; opened before
    the flight, closed after it; gcs_wait_s: wait up to this long [s] for the ground station to
    speak before flying). A UDP transport's link events (failsafe, disarmed, ...) reach
    the observers too. Unknown controller or transport names raise InputError before anything
    flies.
    """
    spec = FlightSpec(
        f"{scenario.name}/{controller_name}",
        scenario,
        controller_name,
        transport=transport,
        options=options,
        config=config,
        gcs=gcs,
        gcs_wait_s=gcs_wait_s,
    )
    worker = FlightWorker(fmu_path)
    try:
        return worker.fly(spec, progress=progress, observers=observers)
    finally:
        worker.close()
