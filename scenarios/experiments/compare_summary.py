"""A comparison's summary: summary.md (the paper's tables with ours beside), summary.json and
the terminal table.

DIR/summary.json  {"runs": [result.json objects, scenario-major], "paper": paper_document(),
                   "machine": machine_info(), "goals": [...], "duration_s": override or null,
                   "missing": [{"scenario", "controller"} not flown: interrupted]}
DIR/summary.md    goals, the paper's tables (paper.TABLES) with our numbers beside the paper's,
                  every flight, the machine, the figures
"""

from __future__ import annotations

import math
import os
import platform
from collections.abc import Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadcosim import __version__
from quadcosim.registry import PAPER_SCENARIOS
from quadcosim.scenarios.experiments import paper
from quadcosim.scenarios.output.controller_looks import CONTROLLER_LABELS
from quadcosim.scenarios.output.outputs import run_document

if TYPE_CHECKING:
    from quadcosim.scenarios.experiments.comparison import Comparison

SUMMARY_JSON, SUMMARY_MD, RUNS_DIR = "summary.json", "summary.md", "runs"
VERSIONED_PACKAGES = ("numpy", "scipy", "osqp", "fmpy", "scikit-fuzzy", "matplotlib")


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
        "runs": [run_document(r) for r in comparison.runs],
        "paper": paper.paper_document(),
        "machine": machine,
        "duration_s": comparison.duration_s,
        "missing": [{"scenario": s, "controller": c} for s, c in comparison.missing],
        "goals": [
            {"goal": g.text, "target": g.target, "met": g.met, "measured": g.measured}
            for g in goals
        ],
    }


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
    lines += timing_warnings(comparison)
    return "\n".join(lines)


def timing_warnings(comparison: Comparison) -> list[str]:
    """The flight computer's warnings of every run, "scenario/controller: mpc missed 63 % of
    its deadlines ..." (none on ideal), under a heading."""
    found = [
        f"  {run.scenario}/{run.controller}: {warning}"
        for run in comparison.runs
        for warning in (run.timing or {}).get("warnings", ())
    ]
    return ["", "Flight computer:", *found] if found else []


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
