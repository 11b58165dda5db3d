"""`quadcosim campaign run`: plan a campaign's flights, fly the missing ones, keep every row.

    run_campaign(CampaignRequest("paper-monte-carlo", Path("mc")))

The folder holds campaign.json (what was asked), flights.parquet/ (one row per flight, written
as flights finish), stats.json, report.md and report.html. A folder that already holds flights
is continued only with `resume` (same campaign: every flight whose key is stored is skipped),
once its files read back are valid (campaign_folder.py: what `campaign report` reads). With
`until_ci`, further batches of samples fly until the 95 % CI of every scenario × controller
(× grid level) median of the metric is narrower than the width, or `max_samples` is reached.
A flight the machinery lost (rows.NOT_FLOWN) is counted, not stored: the campaign then stops
after its batch without a report, and `resume` flies it.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from quadcosim import __version__
from quadcosim.errors import InputError, SetupError
from quadcosim.link.firmware.sitl_build import require_built
from quadcosim.registry import CAMPAIGN_MAX_SAMPLES
from quadcosim.scenarios.campaign.campaign_folder import CAMPAIGN_FILE, read_campaign, read_flights
from quadcosim.scenarios.campaign.journal import FlightTable, part_paths, read_table
from quadcosim.scenarios.campaign.plan import PlannedFlight, plan_flights, source_hash
from quadcosim.scenarios.campaign.progress import CampaignProgress
from quadcosim.scenarios.campaign.rows import NOT_FLOWN, finish_row, row_columns
from quadcosim.scenarios.campaign.sampling import draw_samples, salib_problem
from quadcosim.scenarios.campaign.spec import CampaignSpec, load_campaign
from quadcosim.scenarios.executor.landed import Executor, FlightsInterrupted, Landed
from quadcosim.scenarios.executor.process_pool import ProcessPool
from quadcosim.scenarios.executor.scheduler_address import SCHEDULER_TIMEOUT_S
from quadcosim.scenarios.executor.worker_kit import WorkerKit
from quadcosim.scenarios.flight.flight_record import COMPLETED
from quadcosim.scenarios.output.result_folder import ResultFolder


@dataclass(frozen=True)
class CampaignRequest:
    """What `quadcosim campaign run` was asked (each field is the flag of the same name).

    workers: local worker processes (None: one per core; 1: fly in this process);
    scheduler: tcp://HOST:PORT of a Dask scheduler (then `workers` is unused);
    scheduler_timeout: s to wait for it to connect and answer as a scheduler;
    until_ci: (metric, width) of the stopping rule; max_samples: its cap.
    """

    campaign: str | Path
    out: Path
    workers: int | None = None
    scheduler: str | None = None
    scheduler_timeout: float = SCHEDULER_TIMEOUT_S
    resume: bool = False
    until_ci: tuple[str, float] | None = None
    max_samples: int = CAMPAIGN_MAX_SAMPLES
    report: bool = True
    plant_fmu: Path | None = None
    """A foreign plant FMU every scenario flies (docs/plant-interface.md); None: their own."""
    flight_computer: str | None = None
    """The flight computer every scenario flies on (--flight-computer); None: their own."""
    step: str | None = None
    """How in-process steps run in every scenario (--step); None: their own `step`."""


@dataclass
class CampaignOutcome:
    """What a campaign run did: flights flown now (stored), by status; skipped (stored
    before); not flown (lost by the machinery, not stored), by reason."""

    folder: Path
    samples: int = 0
    flown: int = 0
    skipped: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    not_flown: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    dashboard: str | None = None
    files: list[Path] = field(default_factory=list)

    @property
    def not_completed(self) -> int:
        return sum(n for status, n in self.statuses.items() if status != COMPLETED)

    @property
    def flights_not_flown(self) -> int:
        return sum(self.not_flown.values())


class CampaignInterrupted(KeyboardInterrupt):
    """The user stopped the campaign; every finished flight is stored (`outcome`)."""

    def __init__(self, outcome: CampaignOutcome, remaining: int) -> None:
        super().__init__(
            f"campaign interrupted: {outcome.flown} flights stored now, {remaining} still to fly; "
            f"`quadcosim campaign run ... --out {outcome.folder} --resume` flies them"
        )
        self.outcome = outcome


def _check_plants(spec: CampaignSpec) -> None:
    """Open each plant FMU given to the campaign's scenarios once, before anything is written
    or flown: one that will not load or instantiate is the campaign's bad input (PlantLoadError,
    exit code 2), not a failed row for every flight (which --resume would keep)."""
    from quadcosim.scenarios.flight.simulate import new_plant  # here, as InProcess: see _executor

    for name in spec.scenarios:
        scenario = spec.load_scenario(name)
        if scenario.plant_fmu is not None:
            with new_plant(scenario, None):
                pass


def run_campaign(request: CampaignRequest, stream: TextIO | None = None) -> CampaignOutcome:
    """Fly the campaign into request.out (see the module docstring); returns what it did.

    Raises InputError for a bad campaign file or a folder holding another campaign,
    SetupError when the cluster or the folder cannot be used, CampaignInterrupted on Ctrl-C
    (after storing every finished flight)."""
    stream = stream if stream is not None else sys.stderr
    spec = (
        load_campaign(request.campaign)
        .with_plant_fmu(request.plant_fmu)
        .with_flight_computer(request.flight_computer)
        .with_step(request.step)
    )
    if request.until_ci is not None and spec.sampling != "random":
        raise InputError(
            f"{spec.source}: --until-ci draws further random samples; the campaign's sampling "
            f'is {spec.sampling!r} (use sampling = "random")'
        )
    _check_plants(spec)
    require_built(spec.controllers)
    started = time.perf_counter()
    outcome = CampaignOutcome(Path(request.out))
    with ResultFolder(request.out, keep_earlier=True) as folder:
        columns = row_columns([f.key for f in spec.factors], spec.scenarios, spec.controllers)
        table = FlightTable(folder.path, columns)
        before = _check_folder(folder.path, spec, request.resume)
        folder.write_json(CAMPAIGN_FILE, campaign_document(spec))
        kit = WorkerKit.build()
        stored, samples = set(before), spec.samples
        while samples is not None:
            flights = plan_flights(spec, draw_samples(spec, 0, samples))
            outcome.samples = samples
            outcome.skipped = sum(flight.key in before for flight in flights)
            todo = [flight for flight in flights if flight.key not in stored]
            _fly(request, kit, todo, table, outcome, stream, stored)
            lost = outcome.flights_not_flown > 0
            samples = None if lost else _next_sample_count(request, spec, folder.path, samples)
        outcome.wall_s = time.perf_counter() - started
        if request.report and not outcome.flights_not_flown:
            outcome.files = write_analysis(folder.path)
    return outcome


def campaign_document(spec: CampaignSpec) -> dict[str, Any]:
    """campaign.json: the spec, the SALib problem (sobol), the version and its source hash."""
    return {
        "campaign": spec.to_json(),
        "salib_problem": salib_problem(spec),
        "version": __version__,
        "source_hash": source_hash(),
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def write_analysis(folder: Path) -> list[Path]:
    """stats.json, report.md and report.html from the stored rows (nothing flies)."""
    from quadcosim.scenarios.campaign.report import write_report
    from quadcosim.scenarios.campaign.stats_document import folder_stats, write_stats

    stats = folder_stats(folder)
    return [write_stats(folder, stats), *write_report(folder, stats)]


def stored_keys(folder: Path, spec: CampaignSpec) -> set[str]:
    """The keys of the flights DIR holds, for --resume: its campaign.json and flights table
    read back and checked as `campaign report` reads them (campaign_folder.py). InputError
    naming the file when one is damaged, when the folder holds another campaign, or when a
    stored flight is not one the campaign plans now (_check_same_flights)."""
    document = read_campaign(folder)
    table = read_flights(folder, document)
    if document["campaign"] != spec.to_json():
        raise InputError(
            f"{folder} holds another campaign than {spec.source} (its {CAMPAIGN_FILE} "
            f"differs): --resume continues only the same campaign"
        )
    keys, indices = table.column("key").to_pylist(), table.column("sample").to_pylist()
    samples = dict(zip(keys, indices, strict=True))
    _check_same_flights(folder, spec, samples)
    return set(samples)


def _check_same_flights(folder: Path, spec: CampaignSpec, stored: dict[str, int]) -> None:
    """InputError unless every stored flight (key: sample) is one the campaign plans now, under
    that sample. One that is not was flown from other inputs (another quadcosim, a changed
    scenario file or plant FMU: the keys hash them all), or its row was edited; flying its
    sample again would store it twice."""
    if spec.sampling == "random":  # each sample drawn on its own: --until-ci's batches too
        drawn = [s for i in sorted(set(stored.values())) for s in draw_samples(spec, i, i + 1)]
    else:
        drawn = draw_samples(spec, 0, spec.samples)
    planned = {flight.key: flight.sample for flight in plan_flights(spec, drawn)}
    foreign = sorted((sample, key) for key, sample in stored.items() if planned.get(key) != sample)
    if foreign:
        sample, key = foreign[0]
        raise InputError(
            f"{folder}: {len(foreign)} of its {len(stored)} flights (the first: sample "
            f"{sample}, key {key}) are not flights {spec.source} plans now (flown from other "
            f"inputs: another quadcosim, a changed scenario file or plant FMU; or edited): "
            f"--resume continues only the same flights; fly into another --out"
        )


def _check_folder(folder: Path, spec: CampaignSpec, resume: bool) -> set[str]:
    """The keys already stored; InputError if the folder holds flights that resume may not
    continue (no --resume, another campaign, a damaged file)."""
    if not part_paths(folder):
        return set()
    if not resume:
        raise InputError(
            f"{folder} already holds {read_table(folder).num_rows} flights of a campaign: pass "
            f"--resume to fly the missing ones, or choose another --out"
        )
    return stored_keys(folder, spec)


def _fly(
    request: CampaignRequest,
    kit: WorkerKit,
    flights: Sequence[PlannedFlight],
    table: FlightTable,
    outcome: CampaignOutcome,
    stream: TextIO,
    stored: set[str],
) -> None:
    """Fly `flights` on the chosen executor, storing each row as it comes (after a stop, those
    of the flights that completed meanwhile; an interrupted flight is not stored, nor is a
    `not flown` one, which is counted in outcome.not_flown) and its key in `stored`."""
    if not flights:
        return
    progress = CampaignProgress(len(flights), stream)
    kept = len(stored)

    def store(landed: Landed) -> None:
        row = landed.value
        if row["status"] == NOT_FLOWN:
            outcome.not_flown[row["message"]] = outcome.not_flown.get(row["message"], 0) + 1
        else:
            table.append([row])
            stored.add(row["key"])
            outcome.flown += 1
            outcome.statuses[row["status"]] = outcome.statuses.get(row["status"], 0) + 1
        # shown once kept: a Ctrl-C at the line saying a flight landed does not lose that flight
        progress.row(row)

    try:
        _executor(request, kit, progress, outcome).run(flights, finish_row, store)
    except KeyboardInterrupt as stopped:
        for landed in stopped.landed if isinstance(stopped, FlightsInterrupted) else ():
            if not landed.interrupted:
                store(landed)
        raise CampaignInterrupted(outcome, len(flights) - (len(stored) - kept)) from None
    finally:
        table.flush()
        progress.close()


def _executor(
    request: CampaignRequest, kit: WorkerKit, progress: CampaignProgress, outcome: CampaignOutcome
) -> Executor:
    if request.scheduler is not None:
        try:
            from quadcosim.scenarios.executor.dask_cluster import DaskCluster
        except ImportError as error:
            raise SetupError(
                f"--scheduler needs dask distributed ({error}); pip install 'quadcosim[cluster]'"
            ) from None

        def connected(cluster: DaskCluster) -> None:
            outcome.dashboard = cluster.dashboard
            progress.note(f"Dask cluster {cluster.address}, dashboard {cluster.dashboard}")

        return DaskCluster(request.scheduler, kit, request.scheduler_timeout, on_connect=connected)
    if request.workers == 1:
        # Imported here: the plant and flight modules (fmpy among them) load when flights are
        # about to fly, not before a bad campaign file is reported.
        from quadcosim.scenarios.executor.in_process import InProcess

        return InProcess(kit)
    return ProcessPool(kit, request.workers, fly_here=True)


def _next_sample_count(
    request: CampaignRequest, spec: CampaignSpec, folder: Path, samples: int
) -> int | None:
    """The sample count of the next batch under --until-ci, None when done."""
    if request.until_ci is None or samples >= request.max_samples:
        return None
    from quadcosim.scenarios.campaign.until_ci import median_ci_width

    metric, width = request.until_ci
    grid = [factor.key for factor in spec.grid_factors]
    widths = median_ci_width(read_flights(folder), metric, grid_factors=grid)
    if widths and all(math.isfinite(w) and w < width for w in widths.values()):
        return None
    return min(samples + spec.samples, request.max_samples)
