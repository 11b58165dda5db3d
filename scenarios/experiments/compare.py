"""`quadcosim compare`: every controller on every paper scenario, in-process, and its files.

A small campaign with the paper's tables on top: the flights (scenario-major) are FlightSpecs
flown by the flight executor (compare_flights.py: on every core, or one after another in this
process), and the comparison, in the plan's order, is the same either way. Each flight's folder
is written as soon as it lands and each figure as soon as its flights are in, while the others
still fly.

DIR/summary.json, DIR/summary.md   the summary (compare_summary.py)
DIR/fig3_trajectories_3d.png, fig4_altitude_wind.png, fig5_triggers.png, alpha.png
                                   the paper's figures (compare_figures.py)
DIR/runs/<scenario>/<controller>/result.json and trajectory.csv, one folder per flight
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from quadcosim.errors import InputError
from quadcosim.link.firmware.sitl_build import require_built
from quadcosim.registry import ALL_CONTROLLER_NAMES, FIRMWARE_CONTROLLER_NAMES, PAPER_SCENARIOS
from quadcosim.scenarios.executor.flight_spec import FlightSpec, transport_for
from quadcosim.scenarios.experiments.compare_figures import FIGURES
from quadcosim.scenarios.experiments.compare_flights import PlanInterrupted, fly_plan, pair
from quadcosim.scenarios.experiments.compare_summary import (
    RUNS_DIR,
    SUMMARY_JSON,
    SUMMARY_MD,
    format_main_table,
    machine_info,
    summary_document,
    summary_markdown,
)
from quadcosim.scenarios.experiments.comparison import Comparison
from quadcosim.scenarios.flight.simulate import check_memory
from quadcosim.scenarios.output.outputs import write_json
from quadcosim.scenarios.output.result_folder import ResultFolder
from quadcosim.scenarios.spec.scenario import Scenario, load_scenario
from quadcosim.threads import usable_cores

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult

__all__ = [
    "RUNS_DIR",
    "CompareInterrupted",
    "Comparison",
    "format_main_table",
    "parse_names",
    "run_compare",
    "summary_markdown",
    "write_compare",
]


def parse_names(
    text: str | Sequence[str], known: Sequence[str] | None, what: str
) -> tuple[str, ...]:
    """A comma-separated list (or a sequence) of names; ValueError on unknown or repeated ones."""
    names = tuple(n.strip() for n in (text.split(",") if isinstance(text, str) else text))
    if not names or any(not n for n in names):
        raise InputError(f"{what} must be a comma-separated list of names, got {text!r}")
    for name in names:
        if known is not None and name not in known:
            raise InputError(f"unknown {what[:-1]} {name!r}; choose from {', '.join(known)}")
        if names.count(name) > 1:
            raise InputError(f"{what} lists {name!r} twice")
    return names


COMPARABLE_CONTROLLER_NAMES = ALL_CONTROLLER_NAMES + FIRMWARE_CONTROLLER_NAMES
"""What `--controllers` may name: ours (the default set) and, opt-in, firmware in the loop
(flown in lockstep, one firmware flight at a time: its ports are fixed at compile time)."""


class CompareInterrupted(KeyboardInterrupt):
    """The user stopped the comparison; `comparison` holds every flight finished before, the
    interrupted one (status interrupted) and the list of those not flown."""

    def __init__(self, comparison: Comparison) -> None:
        super().__init__(f"{len(comparison.missing)} flights not flown")
        self.comparison = comparison


def run_compare(
    scenarios: Sequence[str] = PAPER_SCENARIOS,
    controllers: Sequence[str] = ALL_CONTROLLER_NAMES,
    *,
    duration_s: float | None = None,
    fmu_path: Path | None = None,
    stream: TextIO | None = None,
    out_dir: Path | None = None,
    plots: bool = True,
    workers: int | None = 1,
    plant_fmu: Path | None = None,
    flight_computer: str | None = None,
    step: str | None = None,
) -> Comparison:
    """Fly every controller on every scenario in-process, with progress on `stream`.

    Controllers: COMPARABLE_CONTROLLER_NAMES; firmware in the loop flies in lockstep (a
    FirmwareBuildError naming the build command before the first flight when it is not built),
    one firmware flight at a time however many workers (the others wait for its ports).

    Scenarios are names or .toml paths; all are loaded (and shortened to duration_s) before the
    first flight, so a bad one fails at once. workers: processes flying at once (None: one per
    core, as `quadcosim compare` does; capped at the number of flights); 1 (the default, so a
    script needs no `if __name__ == "__main__"` guard) flies them one after another in this
    process, with a progress bar per control step; more print one line per flight as it lands.
    Aborted flights are kept with their status; an interrupt raises CompareInterrupted with
    what was flown. With out_dir, the folder is owned (ResultFolder) before the first flight and
    the comparison written into it as it is flown (see write_compare), an interrupted one too.
    plant_fmu: a plant FMU of the plant interface every scenario flies (--plant-fmu), mapped
    by each scenario's [plant.variables]; flight_computer: the flight computer every scenario
    flies on (--flight-computer; a shipped name or a target file), None: each one's own;
    step: how in-process steps run (--step, registry.STEP_IMPLEMENTATIONS), None: each one's
    `step`.
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"workers must be a whole number >= 1 or None, got {workers!r}")
    controllers = parse_names(controllers, COMPARABLE_CONTROLLER_NAMES, "controllers")
    require_built(controllers)
    loaded = tuple(
        _load(s, duration_s)
        .with_plant_fmu(plant_fmu)
        .with_flight_computer(flight_computer)
        .with_step(step)
        for s in parse_names(scenarios, None, "scenarios")
    )
    parse_names([s.name for s in loaded], None, "scenarios")
    for scenario in loaded:
        check_memory(scenario)
    empty = Comparison((), loaded, controllers, duration_s)
    plan = [
        FlightSpec(f"{s.name}/{c}", s, c, transport=transport_for(c))
        for s in loaded
        for c in controllers
    ]
    workers = min(workers or usable_cores(), len(plan))
    fly = functools.partial(fly_plan, plan, workers=workers, fmu_path=fmu_path, stream=stream)
    if out_dir is None:
        return _compared(empty, plan, fly)
    with ResultFolder(out_dir) as folder:
        writer = _CompareWriter(folder, loaded, controllers, plots)
        hooks = {"on_run": writer.add, "first": writer.drawn_from()}
        try:
            comparison = _compared(empty, plan, functools.partial(fly, **hooks))
        except CompareInterrupted as stopped:
            writer.finish(stopped.comparison)
            raise
        writer.finish(comparison)
    return comparison


def _load(name_or_path: str, duration_s: float | None) -> Scenario:
    """run.prepare_scenario(name_or_path, duration_s=...), without loading run.py yet."""
    scenario = load_scenario(name_or_path)
    return scenario if duration_s is None else scenario.with_duration(duration_s)


def _compared(
    empty: Comparison, plan: Sequence[FlightSpec], fly: Callable[[], list[RunResult]]
) -> Comparison:
    """`empty` with the runs fly() gives; CompareInterrupted with what was flown."""
    try:
        return dataclasses.replace(empty, runs=tuple(fly()))
    except PlanInterrupted as stopped:
        flown = tuple(run for run in stopped.results if run is not None)
        missing = [pair(s) for s, run in zip(plan, stopped.results, strict=True) if run is None]
        raise CompareInterrupted(
            dataclasses.replace(empty, runs=flown, missing=tuple(missing))
        ) from None


class _CompareWriter:
    """Writes a comparison into its folder while it is flown: each flight's folder as it lands
    (`add`), each figure once every flight it is drawn from is in, and at the end (`finish`)
    whatever is left, then summary.md and summary.json."""

    def __init__(
        self,
        folder: ResultFolder,
        scenarios: tuple[Scenario, ...],
        controllers: tuple[str, ...],
        plots: bool,
    ) -> None:
        self.folder, self.plots = folder, plots
        self._scenarios, self._controllers = scenarios, controllers
        self._plan = [(s.name, c) for s in scenarios for c in controllers]
        self._runs: dict[tuple[str, str], RunResult] = {}
        self._written: set[tuple[str, str]] = set()
        self._figures: dict[str, Path | None] = {}
        """key -> its file (None: nothing to draw), for each figure drawn so far."""

    def drawn_from(self) -> set[tuple[str, str]]:
        """The (scenario, controller) pairs some figure is drawn from (none without plots)."""
        if not self.plots:
            return set()
        return set().union(*(spec.flights(self._plan) for spec in FIGURES))

    def add(self, run: RunResult) -> None:
        """Write a flight's folder; draw each figure whose flights are now all in."""
        key = (run.scenario, run.controller)
        self._runs[key] = run
        self._write_run(run)
        if not self.plots:
            return
        for spec in FIGURES:
            if spec.key not in self._figures and spec.flights(self._plan) <= self._runs.keys():
                flown = tuple(self._runs[p] for p in self._plan if p in self._runs)
                so_far = Comparison(flown, self._scenarios, self._controllers, None)
                self._figures[spec.key] = spec.draw(so_far, self.folder.claim)

    def finish(self, comparison: Comparison) -> list[Path]:
        """The flights and figures not written yet, then summary.md and summary.json (last);
        returns the paths of the summary files and figures."""
        for run in comparison.runs:
            if (run.scenario, run.controller) not in self._written:
                self._write_run(run)
        if self.plots:
            for spec in FIGURES:
                if spec.key not in self._figures:
                    self._figures[spec.key] = spec.draw(comparison, self.folder.claim)
        figures = [path for spec in FIGURES if (path := self._figures.get(spec.key)) is not None]
        machine = machine_info()
        markdown = summary_markdown(comparison, machine, [f.name for f in figures])
        summary_md = self.folder.write_text(SUMMARY_MD, markdown)
        document = summary_document(comparison, machine)
        summary = write_json(document, self.folder.claim(SUMMARY_JSON))
        return [summary, summary_md, *figures]

    def _write_run(self, run: RunResult) -> None:
        from quadcosim.scenarios.experiments.run import write_run

        prefix = f"{RUNS_DIR}/{run.scenario}/{run.controller}"
        write_run(run, self.folder, plots=False, prefix=prefix)
        self._written.add((run.scenario, run.controller))


def write_compare(
    comparison: Comparison, folder: ResultFolder | Path, *, plots: bool = True
) -> list[Path]:
    """Write each flight's files, the figures, summary.md and summary.json (last), atomically;
    returns the paths of the summary files and figures (per-flight files go under DIR/runs/).
    A plain path is opened as a ResultFolder for this. plots=False skips the figures."""
    if not isinstance(folder, ResultFolder):
        with ResultFolder(folder) as opened:
            return write_compare(comparison, opened, plots=plots)
    writer = _CompareWriter(folder, comparison.scenarios, comparison.controllers, plots)
    return writer.finish(comparison)
