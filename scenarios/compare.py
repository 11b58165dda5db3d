"""`quadcosim compare`: every controller on every paper scenario, in-process, and its files.

DIR/summary.json  {"runs": [result.json objects, scenario-major], "paper": paper_document(),
                   "machine": machine_info(), "goals": [...], "duration_s": override or null,
                   "missing": [{"scenario", "controller"} not flown: interrupted]}
DIR/summary.md    the paper's tables (paper.TABLES) with our numbers beside the paper's, goals
DIR/fig3_trajectories_3d.png, fig4_altitude_wind.png, fig5_triggers.png, alpha.png
DIR/runs/<scenario>/<controller>/result.json and trajectory.csv, one folder per flight

The command's flights fly on every core (compare_pool.py; from Python with workers=None or
N > 1); either way the comparison,
in the plan's order (scenario-major), is the same. Each flight's folder is written as soon as
it lands and each figure as soon as its flights are in, while the others still fly. run.py
(and with it every controller and scipy) loads only once the pool's workers have started,
which load the same meanwhile: on 2 cores that takes about 0.2 s off the comparison.
"""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from quadcosim import __version__
from quadcosim.errors import InputError
from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS
from quadcosim.scenarios import paper, plots
from quadcosim.scenarios.compare_pool import PoolInterrupted, fly_on_pool
from quadcosim.scenarios.config import Scenario, load_scenario
from quadcosim.scenarios.controller_looks import CONTROLLER_LABELS
from quadcosim.scenarios.flight import FlightRecord
from quadcosim.scenarios.outputs import write_json
from quadcosim.scenarios.progress import ProgressBar
from quadcosim.scenarios.result_folder import ResultFolder
from quadcosim.scenarios.simulate import check_memory
from quadcosim.scenarios.wind import PulseForce
from quadcosim.threads import usable_cores

if TYPE_CHECKING:
    from quadcosim.scenarios.run import RunResult

SUMMARY_JSON, SUMMARY_MD, RUNS_DIR = "summary.json", "summary.md", "runs"
FIGURE_FILES = {
    "fig3": "fig3_trajectories_3d.png",
    "fig4": "fig4_altitude_wind.png",
    "fig5": "fig5_triggers.png",
    "alpha": "alpha.png",
}
VERSIONED_PACKAGES = ("numpy", "scipy", "osqp", "fmpy", "scikit-fuzzy", "matplotlib")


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


@dataclass(frozen=True)
class Comparison:
    """The flights of one comparison, scenario-major, and what they were flown on."""

    runs: tuple[RunResult, ...]
    scenarios: tuple[Scenario, ...]
    controllers: tuple[str, ...]
    duration_s: float | None
    """The --duration override [s], None for the scenarios' own durations."""
    missing: tuple[tuple[str, str], ...] = ()
    """(scenario, controller) of the flights not flown, because the comparison was interrupted."""

    def find(self, scenario: str, controller: str) -> RunResult | None:
        return next(
            (r for r in self.runs if (r.scenario, r.controller) == (scenario, controller)), None
        )

    def records(
        self, scenario: str, controllers: Sequence[str] | None = None
    ) -> dict[str, FlightRecord]:
        """controller -> record of the flights on `scenario` that have more than one step."""
        found = (self.find(scenario, c) for c in controllers or self.controllers)
        return {r.controller: r.record for r in found if r is not None and r.steps > 1}

    def aborted(self) -> list[RunResult]:
        return [r for r in self.runs if not r.completed]

    def metrics_lookup(self) -> dict[tuple[str, str], dict[str, float]]:
        """(scenario, controller) -> metrics of the completed flights, plus degradation_pct."""
        lookup = {(r.scenario, r.controller): dict(r.metrics) for r in self.runs if r.completed}
        for (scenario, controller), metrics in lookup.items():
            if scenario == "mismatch":
                metrics["degradation_pct"] = paper.degradation_pct(lookup, controller)
        return lookup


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
) -> Comparison:
    """Fly every controller on every scenario in-process, with progress on `stream`.

    Scenarios are names or .toml paths; all are loaded (and shortened to duration_s) before the
    first flight, so a bad one fails at once. workers: processes flying at once (None: one per
    core, as `quadcosim compare` does; capped at the number of flights); 1 (the default, so a
    script needs no `if __name__ == "__main__"` guard) flies them one after another in this
    process, with a progress bar per control step; more print one line per flight as it lands.
    Aborted flights are kept with their status; an interrupt raises CompareInterrupted with
    what was flown. With out_dir, the folder is owned (ResultFolder) before the first flight and
    the comparison written into it as it is flown (see write_compare), an interrupted one too.
    plant_fmu: a plant FMU of the plant interface every scenario flies (--plant-fmu), mapped
    by each scenario's [plant.variables].
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"workers must be a whole number >= 1 or None, got {workers!r}")
    controllers = parse_names(controllers, ALL_CONTROLLER_NAMES, "controllers")
    loaded = tuple(
        _load(s, duration_s).with_plant_fmu(plant_fmu)
        for s in parse_names(scenarios, None, "scenarios")
    )
    parse_names([s.name for s in loaded], None, "scenarios")
    for scenario in loaded:
        check_memory(scenario)
    flights = _Flights(loaded, controllers, duration_s, fmu_path, workers)
    if out_dir is None:
        return flights.fly(stream)
    with ResultFolder(out_dir) as folder:
        writer = _CompareWriter(folder, loaded, controllers, plots)
        try:
            comparison = flights.fly(stream, writer.add, first=writer.drawn_from())
        except CompareInterrupted as stopped:
            writer.finish(stopped.comparison)
            raise
        writer.finish(comparison)
    return comparison


def _names(planned: tuple[Scenario, str]) -> tuple[str, str]:
    return planned[0].name, planned[1]


def _load(name_or_path: str, duration_s: float | None) -> Scenario:
    """run.prepare_scenario(name_or_path, duration_s=...), without loading run.py yet."""
    scenario = load_scenario(name_or_path)
    return scenario if duration_s is None else scenario.with_duration(duration_s)


@dataclass(frozen=True)
class _Flights:
    """The flights of a comparison and how to fly them (serial, or on a pool)."""

    loaded: tuple[Scenario, ...]
    controllers: tuple[str, ...]
    duration_s: float | None
    fmu_path: Path | None
    workers: int | None

    @property
    def plan(self) -> list[tuple[Scenario, str]]:
        """(scenario, controller), scenario-major: the order of Comparison.runs."""
        return [
            (scenario, controller) for scenario in self.loaded for controller in self.controllers
        ]

    def fly(
        self,
        stream: TextIO | None,
        on_run: Callable[[RunResult], None] | None = None,
        first: Collection[tuple[str, str]] = (),
    ) -> Comparison:
        """Every flight, on_run(result) after each (in the parent, as it lands). A pool starts
        the (scenario, controller) pairs in `first` first (the figures' flights, so that every
        figure is drawn while the others still fly)."""
        plan = self.plan
        workers = min(self.workers or usable_cores(), len(plan))
        bar = ProgressBar(len(plan), stream)
        try:
            if workers == 1:
                runs = self._fly_here(plan, bar, on_run)
            else:
                order = sorted(range(len(plan)), key=lambda i: _names(plan[i]) not in first)
                runs = self._fly_on_pool(plan, workers, bar, on_run, order)
        finally:
            bar.close()
        return self._comparison(runs)

    def _comparison(
        self, runs: Sequence[RunResult], missing: Sequence[tuple[str, str]] = ()
    ) -> Comparison:
        return Comparison(
            tuple(runs), self.loaded, self.controllers, self.duration_s, tuple(missing)
        )

    def _fly_here(
        self,
        plan: list[tuple[Scenario, str]],
        bar: ProgressBar,
        on_run: Callable[[RunResult], None] | None,
    ) -> list[RunResult]:
        """One after another in this process, a progress bar per control step."""
        from quadcosim.scenarios.run import RunInterrupted, run_flight

        runs: list[RunResult] = []
        try:
            for scenario, controller in plan:
                progress = bar.flight(f"{scenario.name}/{controller}")
                try:
                    run = run_flight(
                        scenario, controller, fmu_path=self.fmu_path, progress=progress
                    )
                except RunInterrupted as stopped:
                    runs.append(stopped.result)
                    raise
                runs.append(run)
                if on_run is not None:
                    on_run(run)
        except KeyboardInterrupt:  # in a flight (RunInterrupted) or while writing one's files
            missing = [(s.name, c) for s, c in plan[len(runs) :]]
            raise CompareInterrupted(self._comparison(runs, missing)) from None
        return runs

    def _fly_on_pool(
        self,
        plan: list[tuple[Scenario, str]],
        workers: int,
        bar: ProgressBar,
        on_run: Callable[[RunResult], None] | None,
        order: Sequence[int],
    ) -> list[RunResult]:
        """On `workers` processes; one progress line per flight, in the order they land."""

        def landed(index: int, run: RunResult) -> None:
            bar.flight(f"{run.scenario}/{run.controller}")(run.steps, plan[index][0].steps)
            if on_run is not None:
                on_run(run)

        try:
            return fly_on_pool(
                plan, workers=workers, fmu_path=self.fmu_path, on_result=landed, order=order
            )
        except PoolInterrupted as stopped:
            runs = [r for r in stopped.results if r is not None]
            missing = [
                (s.name, c) for (s, c), r in zip(plan, stopped.results, strict=True) if r is None
            ]
            raise CompareInterrupted(self._comparison(runs, missing)) from None


def machine_info() -> dict[str, Any]:
    """Where the comparison ran: CPU, OS, Python and library versions, UTC time."""
    versions = {}
    for package in VERSIONED_PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "quadcosim": __version__,
        "packages": versions,
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def summary_document(comparison: Comparison, machine: dict[str, Any]) -> dict[str, Any]:
    """The summary.json object (see the module docstring)."""
    goals = paper.evaluate_goals(comparison.metrics_lookup(), PAPER_SCENARIOS)
    return {
        "runs": [r.document() for r in comparison.runs],
        "paper": paper.paper_document(),
        "machine": machine,
        "duration_s": comparison.duration_s,
        "missing": [{"scenario": s, "controller": c} for s, c in comparison.missing],
        "goals": [
            {"goal": g.text, "target": g.target, "met": g.met, "measured": g.measured}
            for g in goals
        ],
    }


def pulse_interval_s(scenario: Scenario) -> tuple[float, float] | None:
    """[start, end) of the scenario's first pulse disturbance [s], None without one."""
    pulses = sorted(
        (d for d in scenario.disturbances if isinstance(d, PulseForce)), key=lambda d: d.start_s
    )
    return (pulses[0].start_s, pulses[0].end_s) if pulses else None


Place = Callable[[str], Path]
"""place(file name) -> the path to write it at (ResultFolder.claim)."""


def _fig3(comparison: Comparison, place: Place) -> Path | None:
    nominal = comparison.records("figure8")
    return plots.plot_fig3(nominal, place(FIGURE_FILES["fig3"])) if nominal else None


def _fig4(comparison: Comparison, place: Place) -> Path | None:
    pulse, continuous = comparison.records("pulse-wind"), comparison.records("continuous-wind")
    if not (pulse or continuous):
        return None
    scenario = next((s for s in comparison.scenarios if s.name == "pulse-wind"), None)
    interval = pulse_interval_s(scenario) if scenario is not None else None
    return plots.plot_fig4(pulse, continuous, place(FIGURE_FILES["fig4"]), interval)


def _fig5(comparison: Comparison, place: Place) -> Path | None:
    nominal = comparison.records("figure8", ["parallel"])
    return plots.plot_fig5(nominal["parallel"], place(FIGURE_FILES["fig5"])) if nominal else None


def _alpha(comparison: Comparison, place: Place) -> Path | None:
    alphas = {
        s.name: r
        for s in comparison.scenarios
        if (r := comparison.records(s.name, ["parallel"]).get("parallel")) is not None
    }
    return plots.plot_alpha_by_scenario(alphas, place(FIGURE_FILES["alpha"])) if alphas else None


@dataclass(frozen=True)
class FigureSpec:
    """One of the paper's figures: its key in FIGURE_FILES, the flights it is drawn from
    (scenario and controller names; None: every one of the comparison's) and how to draw it
    (None when none of its flights is there)."""

    key: str
    scenarios: tuple[str, ...] | None
    controllers: tuple[str, ...] | None
    draw: Callable[[Comparison, Place], Path | None]

    def flights(self, plan: Sequence[tuple[str, str]]) -> set[tuple[str, str]]:
        """The (scenario, controller) pairs of `plan` this figure is drawn from."""
        return {
            (s, c)
            for s, c in plan
            if (self.scenarios is None or s in self.scenarios)
            and (self.controllers is None or c in self.controllers)
        }


FIGURES = (
    FigureSpec("fig3", ("figure8",), None, _fig3),
    FigureSpec("fig4", ("pulse-wind", "continuous-wind"), None, _fig4),
    FigureSpec("fig5", ("figure8",), ("parallel",), _fig5),
    FigureSpec("alpha", None, ("parallel",), _alpha),
)
"""In FIGURE_FILES' order, the order summary.md lists them in."""


def draw_figures(comparison: Comparison, place: Place) -> list[Path]:
    """The paper's figures redrawn from the comparison, each at place(file name); each skipped
    if its flights are missing."""
    return [path for spec in FIGURES if (path := spec.draw(comparison, place)) is not None]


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
        from quadcosim.scenarios.run import write_run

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


MAIN_ROWS = (
    ("figure8", "rmse_m"),
    ("figure8", "max_error_m"),
    ("figure8", "rmse_settled_m"),
    ("pulse-wind", "peak_deviation_m"),
    ("pulse-wind", "recovery_time_s"),
    ("continuous-wind", "steady_state_error_m"),
    ("mismatch", "rmse_m"),
    ("mismatch", "degradation_pct"),
    ("figure8", "mpc_trigger_rate"),
    ("figure8", "controller_ms_per_step"),
)
CELL_WIDTH = 17


def format_number(value: float | None, metric: str, digits: int = 4) -> str:
    """A table cell: "—" for no number, "n/a" for NaN, rates and _pct in %, else `digits`."""
    if value is None:
        return "—"
    if math.isnan(value):
        return "n/a"
    if metric == "mpc_trigger_rate":
        return f"{100.0 * value:.1f} %"
    if metric.endswith("_pct"):
        return f"{value:.1f} %"
    return f"{value:.1f}" if metric == "realtime_factor" else f"{value:.{digits}f}"


def ours_cell(metrics: dict[str, float] | None, metric: str) -> str:
    """Our number for a table ("never" for a pulse with no recovery before the end)."""
    if metrics is None:
        return "—"
    if metric == "recovery_time_s" and paper.recovered_never(metrics):
        return "never"
    return format_number(metrics.get(metric), metric)


def paper_cell(scenario: str, controller: str, metric: str) -> str:
    """The paper's number, at the paper's precision (3 decimals)."""
    return format_number(paper.paper_value(scenario, controller, metric), metric, digits=3)


def format_main_table(comparison: Comparison) -> str:
    """The terminal table: one row per key metric, one column per controller, "ours / paper"."""
    lookup = comparison.metrics_lookup()
    label_width = max(len(f"{s} {m}") for s, m in MAIN_ROWS)
    lines = [
        f"{'ours / paper':<{label_width}}  "
        + "".join(f"{c:<{CELL_WIDTH}}" for c in comparison.controllers)
    ]
    for scenario, metric in MAIN_ROWS:
        cells = []
        for controller in comparison.controllers:
            ours = ours_cell(lookup.get((scenario, controller)), metric)
            cells.append(f"{ours} / {paper_cell(scenario, controller, metric)}")
        if any(lookup.get((scenario, c)) for c in comparison.controllers):
            lines.append(
                f"{scenario + ' ' + metric:<{label_width}}  "
                + "".join(f"{c:<{CELL_WIDTH}}" for c in cells)
            )
    goals = paper.evaluate_goals(lookup, PAPER_SCENARIOS)
    lines += ["", "Goals:"] + [
        f"  {paper.verdict(g):<13} {g.text} {g.target}: {g.measured}" for g in goals
    ]
    return "\n".join(lines)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return [line(header), "|" + "---|" * len(header), *(line(row) for row in rows)]


def _paper_has(column: paper.Column) -> bool:
    return any(
        paper.paper_value(column.scenario, c, column.metric) is not None for c in paper.CONTROLLERS
    )


def _spec_table(
    spec: paper.TableSpec, comparison: Comparison, lookup: dict[tuple[str, str], dict[str, float]]
) -> list[str]:
    header, rows = ["controller"], []
    for column in spec.columns:
        header += [column.header, "paper"] if _paper_has(column) else [column.header]
    for controller in comparison.controllers:
        row = [CONTROLLER_LABELS.get(controller, controller)]
        for column in spec.columns:
            row.append(ours_cell(lookup.get((column.scenario, controller)), column.metric))
            if _paper_has(column):
                row.append(paper_cell(column.scenario, controller, column.metric))
        rows.append(row)
    lines = [f"## {spec.title}", "", *_md_table(header, rows), ""]
    return lines + ([spec.note, ""] if spec.note else [])


def _reduction_lines(lookup: dict[tuple[str, str], dict[str, float]]) -> list[str]:
    def pair(controller: str, metric: str, paper_metric: str) -> str:
        ours = paper.reduction_pct(lookup, "figure8", controller, metric)
        theirs = paper_cell("figure8", controller, paper_metric)
        return f"vs {controller}: ours {format_number(ours, paper_metric)}, paper {theirs}"

    rmse = [pair(c, "rmse_m", "parallel_rmse_reduction_pct") for c in ("pid", "mpc", "cascade")]
    compute = pair("mpc", "controller_ms_per_step", "parallel_compute_reduction_pct")
    return [
        "How much lower the parallel controller's number is on the nominal figure-8 "
        "(negative: higher):",
        "",
        "- composite RMSE " + "; ".join(rmse),
        f"- controller time per step {compute}",
        "",
    ]


def _machine_text(value: Any) -> str:
    if isinstance(value, dict):
        return ", ".join(f"{k} {v}" for k, v in value.items())
    return str(value)


def summary_markdown(
    comparison: Comparison, machine: dict[str, Any], figures: Sequence[str] = ()
) -> str:
    """summary.md: goals, the paper's tables with ours beside, every flight, machine, figures."""
    lookup = comparison.metrics_lookup()
    durations = sorted({f"{s.duration_s:g} s" for s in comparison.scenarios})
    lines = [
        "# quadcosim compare: our measurements beside the paper's",
        "",
        f"quadcosim {__version__}; {len(comparison.runs)} flights "
        f"({len(comparison.controllers)} controllers × {len(comparison.scenarios)} "
        f"scenarios), in-process, {', '.join(durations)} each, control period "
        f"{comparison.scenarios[0].control_period_s:g} s. Paper: MATLAB/Simulink, 20 s.",
        "",
    ]
    if comparison.duration_s is not None:
        lines += [
            f"**Flights shortened to {comparison.duration_s:g} s (--duration): the "
            "paper's numbers are for 20 s flights and are not comparable.**",
            "",
        ]
    for run in comparison.aborted():
        lines += [
            f"**{run.status.capitalize()}: {run.scenario}/{run.controller} {run.message}** "
            "(its numbers are left out of the tables below)",
            "",
        ]
    if comparison.missing:
        pairs = ", ".join(f"{s}/{c}" for s, c in comparison.missing)
        lines += [f"**Not flown (the comparison was interrupted): {pairs}**", ""]
    goals = paper.evaluate_goals(lookup, PAPER_SCENARIOS)
    lines += [
        "## Goals",
        "",
        *_md_table(
            ["goal", "target", "measured", "verdict"],
            [[g.text, g.target, g.measured, paper.verdict(g)] for g in goals],
        ),
        "",
    ]
    names = tuple(s.name for s in comparison.scenarios)
    specs = [
        *paper.TABLES,
        *(
            paper.every_scenario_table(title, metric, names)
            for title, metric in paper.EVERY_SCENARIO_TABLES
        ),
    ]
    for spec in specs:
        if any((c.scenario, r) in lookup for c in spec.columns for r in comparison.controllers):
            lines += _spec_table(spec, comparison, lookup)
        if spec is paper.TABLES[0] and ("figure8", "parallel") in lookup:
            lines += _reduction_lines(lookup)
    lines += [
        "## All flights",
        "",
        *_md_table(
            [
                "scenario",
                "controller",
                "status",
                "steps",
                "composite RMSE [m]",
                "max error [m]",
                "wall [s]",
            ],
            [
                [
                    r.scenario,
                    r.controller,
                    r.status,
                    str(r.steps),
                    ours_cell(r.metrics, "rmse_m"),
                    ours_cell(r.metrics, "max_error_m"),
                    ours_cell(r.metrics, "wall_s"),
                ]
                for r in comparison.runs
            ],
        ),
        "",
    ]
    lines += ["## Machine", "", *(f"- {k}: {_machine_text(v)}" for k, v in machine.items()), ""]
    lines += [
        "## Figures",
        "",
        *(f"- `{name}`" for name in figures),
        f"- per flight: `{RUNS_DIR}/<scenario>/<controller>/result.json`, `trajectory.csv`",
        "",
    ]
    return "\n".join(lines)
