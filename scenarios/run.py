"""One experiment run: fly a scenario with a controller, compute its metrics, write its files.

`fly` (and `run_flight`, which builds the transport first) never loses a flight: if the flight
aborts (transport or plant failure) the result holds what was flown, its status is the abort
reason and its metrics are those of the flown steps (all NaN if not one step completed).
`write_run` writes result.json, trajectory.csv and the plots into a folder; for UDP transports
the link writes DIR/run.tlog and DIR/link.json itself (TransportOptions). `run_and_write` is
the one function behind `quadcosim run` and `quadcosim sim`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from quadcosim import __version__
from quadcosim.contract import FlightObserver, Transport
from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError
from quadcosim.fmu.plant import Plant
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.registry import INPROC, UDP_TRANSPORT_NAMES
from quadcosim.scenarios.config import Scenario, load_scenario
from quadcosim.scenarios.event_log import EventLog
from quadcosim.scenarios.flight import COMPLETED, RUNNING, FlightRecord
from quadcosim.scenarios.flown_plant import plant_identity
from quadcosim.scenarios.metrics import METRIC_NAMES, compute_metrics
from quadcosim.scenarios.outputs import (
    RESULT_FILE,
    RESULT_KEYS,
    TRAJECTORY_FILE,
    result_document,
    write_json,
    write_trajectory_csv,
)
from quadcosim.scenarios.progress import ProgressBar, StepCallback
from quadcosim.scenarios.result_folder import ResultFolder
from quadcosim.scenarios.simulate import (
    FlightEnded,
    FlightInterrupted,
    check_memory,
    given_plant_fmu,
    simulate,
)
from quadcosim.scenarios.transports import make_transport

TLOG_FILE = "run.tlog"
LINK_REPORT_FILE = "link.json"
CONTROLLER_LOG_FILE = "controller.log"
"""Written beside the tlog by a spawned controller (link/simulator/transport.py)."""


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

    def document(self) -> dict[str, Any]:
        """The result.json object (see outputs.py): RESULT_KEYS are attributes of a result."""
        return result_document(**{key: getattr(self, key) for key in RESULT_KEYS})


def prepare_scenario(
    name_or_path: str | Path,
    *,
    duration_s: float | None = None,
    seed: int | None = None,
    plant_fmu: Path | None = None,
) -> Scenario:
    """load_scenario, then shortened/lengthened to duration_s [s], re-seeded and flown on the
    plant FMU `plant_fmu` (checked against the plant interface) if given."""
    scenario = load_scenario(name_or_path).with_plant_fmu(plant_fmu)
    if duration_s is not None:
        scenario = scenario.with_duration(duration_s)
    if seed is not None:
        scenario = scenario.with_seed(seed)
    return scenario


def controller_config(
    scenario: Scenario, config: ControllerConfig | None = None
) -> ControllerConfig:
    """The controllers' settings for `scenario`: its control period, the nominal vehicle.

    A given `config` must have the scenario's control period (ValueError otherwise).
    """
    if config is None:
        return ControllerConfig(
            control_period_s=scenario.control_period_s, vehicle=scenario.nominal_params()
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
    progress: StepCallback | None = None,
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
    return RunResult(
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


def run_flight(
    scenario: Scenario,
    controller_name: str,
    *,
    transport: str = INPROC,
    options: TransportOptions | None = None,
    config: ControllerConfig | None = None,
    fmu_path: Path | None = None,
    progress: StepCallback | None = None,
    observers: Sequence[FlightObserver] = (),
    gcs: str | None = None,
) -> RunResult:
    """Fly `scenario` with controller `controller_name` over `transport` (see `fly`).

    config: the controllers' settings (default: the scenario's period, nominal vehicle);
    options: signing key and tlog path of the UDP transports (the tlog's folder is created);
    gcs: HOST:PORT of a ground station to stream the flight to (any transport; opened before
    the flight, closed after it). A UDP transport's link events (failsafe, disarmed, ...) reach
    the observers too. Unknown controller or transport names raise InputError before anything
    flies.
    """
    config = controller_config(scenario, config)
    link = make_transport(transport, controller_name, config, options)
    if options is not None and options.tlog_path is not None:
        Path(options.tlog_path).parent.mkdir(parents=True, exist_ok=True)
    station = None
    if gcs is not None:
        from quadcosim.link.ground_station.stream import GroundStationStream
        from quadcosim.link.wire.udp import parse_address

        station = GroundStationStream(parse_address(gcs), mode=transport)
        observers = (*observers, station)
    if station is not None:
        station.open()
    try:
        return fly(
            scenario,
            link,
            controller_name,
            fmu_path=fmu_path,
            progress=progress,
            observers=observers,
        )
    finally:
        if station is not None:
            station.close()


def write_run(
    result: RunResult, folder: ResultFolder | Path, *, plots: bool = True, prefix: str = ""
) -> list[Path]:
    """Write trajectory.csv, the run's PNGs (if plots) and, last, result.json, each atomically,
    into `folder` (under `prefix` in it). A plain path is opened as a ResultFolder for this."""
    if not isinstance(folder, ResultFolder):
        with ResultFolder(folder) as opened:
            return write_run(result, opened, plots=plots, prefix=prefix)

    def claim(name: str) -> Path:
        return folder.claim(f"{prefix}/{name}" if prefix else name)

    written = [write_trajectory_csv(result.record, claim(TRAJECTORY_FILE))]
    if plots and result.steps > 1:
        from quadcosim.scenarios.plots import plot_run

        written += plot_run(result.record, claim, f"{result.scenario} / {result.controller}")
    return [write_json(result.document(), claim(RESULT_FILE)), *written]


def write_running(request: RunRequest, scenario: Scenario, folder: ResultFolder) -> Path:
    """result.json of a flight under way: status running, no metrics yet."""
    document = result_document(
        scenario=scenario.name,
        controller=request.controller,
        transport=request.transport,
        metrics=dict.fromkeys(METRIC_NAMES, math.nan),
        version=__version__,
        seed=scenario.seed,
        status=RUNNING,
        message=f"started at {datetime.now(UTC).isoformat(timespec='seconds')}",
        duration_s=0.0,
        steps=0,
        plant=plant_identity(scenario.plant_fmu),
    )
    return write_json(document, folder.claim(RESULT_FILE))


@dataclass(frozen=True)
class RunRequest:
    """One `quadcosim run` or `quadcosim sim`: what to fly, over what, and where to write it.

    scenario: a shipped name or a .toml path; duration_s, seed: overrides of the scenario's;
    transport: registry.TRANSPORT_NAMES. For the UDP transports: signing_key (32-byte key
    file), controller_endpoint (HOST:PORT of a controller someone else runs; None: spawn ours)
    and timing; the run then also writes out_dir/run.tlog and out_dir/link.json.
    """

    scenario: str | Path
    controller: str
    out_dir: Path
    transport: str = INPROC
    duration_s: float | None = None
    seed: int | None = None
    signing_key: Path | None = None
    controller_endpoint: str | None = None
    timing: LinkTiming = field(default_factory=LinkTiming)
    plots: bool = True
    gcs: str | None = None
    """HOST:PORT of a ground station the flight is streamed to (any transport), or None."""
    plant_fmu: Path | None = None
    """A plant FMU of the plant interface to fly instead of the scenario's (--plant-fmu)."""


def transport_options(request: RunRequest) -> TransportOptions:
    """The UDP transports' options for a request (InputError for link options in-process, or
    for a signing key file that is not a 32-byte key)."""
    if request.transport == INPROC:
        given = [
            flag
            for flag, value in (
                ("--signing-key", request.signing_key),
                ("--controller-endpoint", request.controller_endpoint),
            )
            if value is not None
        ]
        if given:
            raise InputError(
                f"{' and '.join(given)} apply to the UDP transports "
                f"({', '.join(UDP_TRANSPORT_NAMES)}), not to {INPROC}"
            )
        return TransportOptions()
    if request.signing_key is not None:
        from quadcosim.link.wire.signing import load_signing_key

        load_signing_key(request.signing_key)  # a bad key fails before anything is written
    out = Path(request.out_dir)
    return TransportOptions(
        signing_key=request.signing_key,
        tlog_path=out / TLOG_FILE,
        report_path=out / LINK_REPORT_FILE,
        controller_endpoint=request.controller_endpoint,
        timing=request.timing,
    )


def run_and_write(
    request: RunRequest, stream: TextIO | None = None
) -> tuple[RunResult, list[Path]]:
    """Fly the request with a progress bar on `stream` (default stderr) and write its files;
    returns the result and the files written.

    Bad input fails before anything is written. The out_dir is then owned (ResultFolder:
    locked, checked writable, our earlier files removed), result.json says "running" while the
    flight is under way, and whatever ends the flight — completion, abort, divergence or an
    interrupt — leaves its files with the final status.
    """
    scenario = prepare_scenario(
        request.scenario,
        duration_s=request.duration_s,
        seed=request.seed,
        plant_fmu=request.plant_fmu,
    )
    options = transport_options(request)
    check_memory(scenario)
    with ResultFolder(request.out_dir) as folder:
        link_files = [
            folder.claim(name)
            for name, used in (
                (TLOG_FILE, options.tlog_path),
                (LINK_REPORT_FILE, options.report_path),
                (CONTROLLER_LOG_FILE, options.tlog_path),
            )
            if used is not None
        ]
        write_running(request, scenario, folder)
        bar = ProgressBar(1, stream)
        try:
            result = run_flight(
                scenario,
                request.controller,
                transport=request.transport,
                options=options,
                progress=bar.flight(f"{scenario.name}/{request.controller}"),
                gcs=request.gcs,
            )
        except RunInterrupted as stopped:
            bar.close()
            write_run(stopped.result, folder, plots=False)  # keep what was flown
            raise
        finally:
            bar.close()
        written = write_run(result, folder, plots=request.plots)
        return result, written + [path for path in link_files if path.exists()]
