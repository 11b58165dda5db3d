"""One experiment run: fly a scenario with a controller, compute its metrics, write its files.

The flight is the flight executor's `run_flight` (scenarios/executor/flight_worker.py; its
RunResult and `fly` are in scenarios/flight/fly.py), which never loses a flight: if it aborts
(transport or plant failure) the result holds what was flown, its status is the abort reason
and its metrics are those of the flown steps (all NaN if not one step completed). `write_run`
writes result.json, trajectory.csv and the plots into a folder; for UDP transports the link
writes DIR/run.tlog and DIR/link.json itself (TransportOptions). `run_and_write` is the one
function behind `quadcosim run` and `quadcosim sim`.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TextIO

from quadcosim import __version__
from quadcosim.errors import InputError, QuadcosimError
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.simulator.transport_options import CONTROLLER_LOG_FILE, TransportOptions
from quadcosim.registry import INPROC, UDP_TRANSPORT_NAMES
from quadcosim.scenarios.executor.flight_worker import run_flight
from quadcosim.scenarios.flight.flight_record import FAILED, INTERRUPTED, RUNNING
from quadcosim.scenarios.flight.flown_plant import plant_identity
from quadcosim.scenarios.flight.fly import RunInterrupted, RunResult
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.scenarios.flight.simulate import check_memory
from quadcosim.scenarios.flight.transports import check_computer_reaches
from quadcosim.scenarios.output.figure_drawer import FigureDrawer
from quadcosim.scenarios.output.outputs import (
    RESULT_FILE,
    TRAJECTORY_FILE,
    result_document,
    run_document,
    write_json,
    write_trajectory_csv,
)
from quadcosim.scenarios.output.progress_bar import ProgressBar
from quadcosim.scenarios.output.result_folder import ResultFolder
from quadcosim.scenarios.spec.scenario import Scenario, load_scenario

TLOG_FILE = "run.tlog"
LINK_REPORT_FILE = "link.json"
"""Written beside the tlog by a spawned controller (link/simulator/transport.py)."""


def prepare_scenario(
    name_or_path: str | Path,
    *,
    duration_s: float | None = None,
    seed: int | None = None,
    plant_fmu: Path | None = None,
    flight_computer: str | None = None,
    home: tuple[float, float, float] | None = None,
    step: str | None = None,
) -> Scenario:
    """load_scenario, then shortened/lengthened to duration_s [s], re-seeded, flown on the
    plant FMU `plant_fmu` (checked against the plant interface) and on the flight computer
    `flight_computer` (a shipped name or a target file) and from `home` (latitude [deg],
    longitude [deg], altitude [m]) if given, its in-process steps run `step` (--step)."""
    scenario = (
        load_scenario(name_or_path)
        .with_plant_fmu(plant_fmu)
        .with_flight_computer(flight_computer)
        .with_home(home)
        .with_step(step)
    )
    if duration_s is not None:
        scenario = scenario.with_duration(duration_s)
    if seed is not None:
        scenario = scenario.with_seed(seed)
    return scenario


def write_run(
    result: RunResult,
    folder: ResultFolder | Path,
    *,
    plots: bool = True,
    prefix: str = "",
    drawer: FigureDrawer | None = None,
) -> list[Path]:
    """Write trajectory.csv, the run's PNGs (if plots) and, last, result.json, each atomically,
    into `folder` (under `prefix` in it). A plain path is opened as a ResultFolder for this.
    drawer: draws the figures beside this process (figure_drawer.py); None: drawn here. Returns
    once every file is written."""
    if not isinstance(folder, ResultFolder):
        with ResultFolder(folder) as opened:
            return write_run(result, opened, plots=plots, prefix=prefix, drawer=drawer)

    def claim(name: str) -> Path:
        return folder.claim(f"{prefix}/{name}" if prefix else name)

    jobs = []
    if plots and result.steps > 1:
        from quadcosim.scenarios.output import plots as run_plots

        title = f"{result.scenario} / {result.controller}"
        jobs += run_plots.run_figures(result.record, claim, title)
        if result.timeline is not None:
            from quadcosim.scenarios.output.timing_plots import timing_figures

            jobs += timing_figures(result.timeline, result.record, claim, title)
    # The drawing processes start on their figures first; this process writes the CSV, then
    # draws its share (without a drawer: every figure).
    drawn = drawer.draw_later(jobs) if drawer is not None else lambda: [j.draw() for j in jobs]
    written = [write_trajectory_csv(result.record, claim(TRAJECTORY_FILE))]
    written += drawn()
    return [write_json(run_document(result), claim(RESULT_FILE)), *written]


def write_running(request: RunRequest, scenario: Scenario, folder: ResultFolder) -> Path:
    """result.json of a flight under way: status running, no metrics yet."""
    started = f"started at {datetime.now(UTC).isoformat(timespec='seconds')}"
    return _write_unflown(request, scenario, folder, RUNNING, started)


def write_unflown(
    request: RunRequest, scenario: Scenario, folder: ResultFolder, error: BaseException
) -> Path:
    """result.json of a run that raised before its flight gave a result (a plant FMU that would
    not load, a bug): status failed, or interrupted for Ctrl-C / SIGTERM; no step flown; the
    error's first line as the message, and as the one event."""
    lines = str(error).strip().splitlines()
    said = lines[0] if lines else ""
    if isinstance(error, KeyboardInterrupt):
        status, message = INTERRUPTED, f"before the first step: {said or 'by the user'}"
    elif isinstance(error, QuadcosimError):
        status, message = FAILED, said or type(error).__name__
    else:
        status, message = FAILED, f"{type(error).__name__}: {said}".removesuffix(": ")
    event = {"kind": status, "step": 0, "t_s": 0.0, "message": message}
    return _write_unflown(request, scenario, folder, status, message, (event,))


def _write_unflown(
    request: RunRequest,
    scenario: Scenario,
    folder: ResultFolder,
    status: str,
    message: str,
    events: tuple[dict[str, object], ...] = (),
) -> Path:
    document = result_document(
        scenario=scenario.name,
        controller=request.controller,
        transport=request.transport,
        metrics=dict.fromkeys(METRIC_NAMES, math.nan),
        version=__version__,
        seed=scenario.seed,
        status=status,
        message=message,
        duration_s=0.0,
        steps=0,
        plant=plant_identity(scenario.plant_fmu),
        timing={"flight_computer": scenario.flight_computer.target},
        events=events,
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
    gcs_wait_s: float = 0.0
    """How long [s] the ground-station stream waits for the station to speak before flying."""
    home: tuple[float, float, float] | None = None
    """The world frame's origin (latitude [deg], longitude [deg], altitude [m]) instead of the
    scenario's [home] (--home)."""
    plant_fmu: Path | None = None
    """A plant FMU of the plant interface to fly instead of the scenario's (--plant-fmu)."""
    flight_computer: str | None = None
    """The flight computer to fly on instead of the scenario's (--flight-computer)."""
    step: str | None = None
    """How in-process steps run instead of the scenario's `step` (--step)."""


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
    request: RunRequest, stream: TextIO | None = None, drawer: FigureDrawer | None = None
) -> tuple[RunResult, list[Path]]:
    """Fly the request with a progress bar on `stream` (default stderr) and write its files;
    returns the result and the files written. drawer: the drawing processes of its figures,
    started by the caller (who closes them), e.g. before importing this module; None: started
    here, before the flight.

    Bad input fails before anything is written. The out_dir is then owned (ResultFolder:
    locked, checked writable, our earlier files removed), result.json says "running" while the
    flight is under way, and whatever ends the flight — completion, abort, divergence or an
    interrupt — leaves its files with the final status; a run that raises before its flight
    gives a result (a plant FMU that will not load, a bug) leaves result.json `failed`.
    """
    scenario = prepare_scenario(
        request.scenario,
        duration_s=request.duration_s,
        seed=request.seed,
        plant_fmu=request.plant_fmu,
        flight_computer=request.flight_computer,
        home=request.home,
        step=request.step,
    )
    options = transport_options(request)
    check_computer_reaches(
        scenario.flight_computer,
        request.transport,
        options,
        scenario.control_period_s,
        request.controller,
    )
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
        with contextlib.ExitStack() as stack:
            if drawer is None:
                drawer = stack.enter_context(FigureDrawer(None if request.plots else 0))
            return _fly_and_write(request, scenario, options, folder, drawer, link_files, stream)


def _fly_and_write(
    request: RunRequest,
    scenario: Scenario,
    options: TransportOptions,
    folder: ResultFolder,
    drawer: FigureDrawer,
    link_files: list[Path],
    stream: TextIO | None,
) -> tuple[RunResult, list[Path]]:
    """run_and_write's flight and files, its figures drawn by `drawer` (started before the
    flight, so the drawing processes import the plotting code while it flies)."""
    bar = ProgressBar(1, stream)
    try:
        result = run_flight(
            scenario,
            request.controller,
            transport=request.transport,
            options=options,
            progress=bar.flight(f"{scenario.name}/{request.controller}"),
            gcs=request.gcs,
            gcs_wait_s=request.gcs_wait_s,
        )
    except RunInterrupted as stopped:
        bar.close()
        write_run(stopped.result, folder, plots=False)  # keep what was flown
        raise
    except BaseException as error:  # never left "running": failed (or interrupted)
        write_unflown(request, scenario, folder, error)
        raise
    finally:
        bar.close()
    try:
        written = write_run(result, folder, plots=request.plots, drawer=drawer)
    except BaseException:  # a plot or file that failed: result.json keeps the flight's end
        write_json(run_document(result), folder.claim(RESULT_FILE))
        raise
    return result, written + [path for path in link_files if path.exists()]
