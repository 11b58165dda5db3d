"""One flight: a scenario flown with a controller behind a transport, and what it gave.

`fly` never loses a flight: if it aborts (transport or plant failure) the result holds what was
flown, its status is the abort reason and its metrics are those of the flown steps (all NaN if
not one step completed); an interrupted flight raises RunInterrupted carrying that result.
`controller_config` gives the controllers' settings for a scenario. The flight executor
(scenarios/executor/) flies specs with these; run, compare, latency and campaigns use them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quadcosim import __version__
from quadcosim.contract import FlightObserver, Transport
from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError
from quadcosim.fmu.plant import Plant
from quadcosim.scenarios.flight.event_log import EventLog
from quadcosim.scenarios.flight.flight_record import COMPLETED, FlightRecord
from quadcosim.scenarios.flight.flown_plant import plant_identity
from quadcosim.scenarios.flight.metrics import METRIC_NAMES, compute_metrics
from quadcosim.scenarios.flight.simulate import (
    FlightEnded,
    FlightInterrupted,
    ProgressCallback,
    given_plant_fmu,
    simulate,
)
from quadcosim.scenarios.spec.scenario import Scenario
from quadcosim.timing.executive import Timeline
from quadcosim.timing.task_stats import ideal_report


@dataclass(frozen=True)
class RunResult:
    """What one flight gave: identification, status, metrics (METRIC_NAMES) and the record."""

    scenario: str
    controller: str
    transport: str
    seed: int
    version: str
    metrics: dict[str, float]
    record: FlightRecord
    control_period_s: float
    events: tuple[dict[str, Any], ...] = ()
    """What the flight reported, in order: {"kind", "step", "t_s", "message"} (started, link
    events such as failsafe or disarmed, and how it ended); EventLog keeps the first of many."""
    plant_fmu: Path | None = None
    """The plant FMU the flight was given (simulate.given_plant_fmu); None: ours."""
    timing: dict[str, Any] = field(default_factory=ideal_report)
    """result.json's timing block: the flight computer and, on any but ideal, each task's
    activations, deadline misses, response and execution times (docs/scheduling.md)."""
    timeline: Timeline | None = None
    """What the flight computer's core did, for the timing figures (None: ideal)."""

    @property
    def plant(self) -> dict[str, Any]:
        """Which plant FMU flew: path, content hash, ours or not (flown_plant.plant_identity)."""
        return plant_identity(self.plant_fmu)

    @property
    def status(self) -> str:
        """How the flight ended: one of flight.FLIGHT_STATUSES."""
        return self.record.status

    @property
    def message(self) -> str:
        """One line: how it ended, with the step and the value where it ended early."""
        return self.record.message

    @property
    def completed(self) -> bool:
        return self.status == COMPLETED

    @property
    def steps(self) -> int:
        """Control steps flown."""
        return self.record.completed_steps

    @property
    def duration_s(self) -> float:
        """Simulated time flown [s]: steps × control period."""
        return self.steps * self.control_period_s


def controller_config(
    scenario: Scenario, config: ControllerConfig | None = None
) -> ControllerConfig:
    """The controllers' settings for `scenario`: its control period, the nominal vehicle, its
    [mpc] settings.

    A given `config` must have the scenario's control period (ValueError otherwise).
    """
    if config is None:
        return ControllerConfig(
            control_period_s=scenario.control_period_s,
            vehicle=scenario.nominal_params(),
            mpc=scenario.mpc,
        )
    if not math.isclose(config.control_period_s, scenario.control_period_s):
        raise InputError(
            f"config.control_period_s = {config.control_period_s!r} differs from "
            f"scenario {scenario.name!r} control_period_s = "
            f"{scenario.control_period_s!r}"
        )
    return config


def flight_metrics(
    record: FlightRecord, control_period_s: float, pulse_onset_s: float | None
) -> dict[str, float]:
    """compute_metrics of the record's completed steps (all NaN when none completed)."""
    n = record.completed_steps
    if n == 0 or not record.wall_s > 0.0:
        return {name: math.nan for name in METRIC_NAMES}
    return compute_metrics(
        record.time_s[:n],
        record.position_m[:n],
        record.reference_m[:n],
        mpc_triggered=record.mpc_triggered[:n],
        mpc_solve_ms=record.mpc_solve_ms[:n],
        controller_ms=record.controller_ms[:n],
        wall_s=record.wall_s,
        duration_s=n * control_period_s,
        pulse_onset_s=pulse_onset_s,
    )


class RunInterrupted(KeyboardInterrupt):
    """The user stopped the flight (SIGINT, SIGTERM); `result` holds what was flown."""

    def __init__(self, result: RunResult) -> None:
        super().__init__(f"flight interrupted {result.message}")
        self.result = result


def fly(
    scenario: Scenario,
    transport: Transport,
    controller_name: str,
    *,
    fmu_path: Path | None = None,
    progress: ProgressCallback | None = None,
    observers: Sequence[FlightObserver] = (),
    plant: Plant | None = None,
) -> RunResult:
    """Fly `scenario` with the controller behind `transport` (not yet started), on `plant` if
    given (an open Plant, see simulate). An aborted or
    diverged flight is a result too (its status says so, its metrics are those of the steps
    flown); an interrupted one raises RunInterrupted carrying that result. The observers, and
    the result's event log, see every step and event, a UDP transport's link events included."""
    log = EventLog()
    given = given_plant_fmu(scenario, fmu_path, plant)
    observers = (*observers, log)
    add_observer = getattr(transport, "add_observer", None)  # the UDP transports' link events
    if add_observer is not None:
        for observer in observers:
            add_observer(observer)
    try:
        record = simulate(
            scenario,
            transport,
            fmu_path=fmu_path,
            progress=progress,
            observers=observers,
            plant=plant,
        )
    except FlightEnded as ended:
        record = ended.record
    except FlightInterrupted as stopped:
        raise RunInterrupted(
            _result(scenario, transport, controller_name, stopped.record, log, given)
        ) from None
    return _result(scenario, transport, controller_name, record, log, given)


def _result(
    scenario: Scenario,
    transport: Transport,
    controller_name: str,
    record: FlightRecord,
    log: EventLog,
    plant_fmu: Path | None,
) -> RunResult:
    report = getattr(transport, "timing_report", None)  # a TimedTransport's
    timeline = getattr(transport, "timeline", None)
    return RunResult(
        timing=ideal_report() if report is None else report(record.completed_steps),
        timeline=None if timeline is None else timeline(),
        plant_fmu=plant_fmu,
        events=log.entries(),
        scenario=scenario.name,
        controller=controller_name,
        transport=transport.name,
        seed=scenario.seed,
        version=__version__,
        metrics=flight_metrics(record, scenario.control_period_s, scenario.pulse_onset_s),
        record=record,
        control_period_s=scenario.control_period_s,
    )
