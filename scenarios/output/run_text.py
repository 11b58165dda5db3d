"""The end-of-run text `quadcosim run` and `quadcosim sim` print: what flew and its metrics."""

from __future__ import annotations

import math
from pathlib import Path

from quadcosim.scenarios.flight.fly import RunResult
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.scenarios.output.plots import has_mpc
from quadcosim.timing.task_stats import summary_lines

METRIC_UNITS = {
    "rmse_x_m": "m",
    "rmse_y_m": "m",
    "rmse_z_m": "m",
    "rmse_m": "m",
    "max_error_m": "m",
    "peak_deviation_m": "m",
    "recovery_time_s": "s",
    "steady_state_error_m": "m",
    "rmse_settled_m": "m",
    "mpc_trigger_rate": "",
    "mpc_solve_ms_mean": "ms",
    "mpc_solve_ms_max": "ms",
    "controller_ms_per_step": "ms",
    "wall_s": "s",
    "realtime_factor": "x",
}


def format_value(value: float, unit: str = "") -> str:
    """A metric for a table: 4 significant decimals, "n/a" for NaN, the rate as percent."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if unit == "":
        return f"{100.0 * value:.1f} %"
    if unit == "x":
        return f"{value:.1f} x"
    return f"{value:.4f} {unit}"


def shown_metrics(result: RunResult) -> dict[str, float]:
    """The metrics as the text shows them: the trigger rate (0 by its definition when no MPC
    solved) NaN, "n/a", for a flight without one MPC solve (a PID, or an external controller
    that reports none), as its solve times are; result.json keeps the number."""
    shown = {name: result.metrics[name] for name in METRIC_NAMES}
    if not has_mpc(result.record):
        shown["mpc_trigger_rate"] = math.nan
    return shown


def format_run(result: RunResult, files: list[Path]) -> str:
    """The end-of-run text: what flew, its status, the metrics table and where the files are."""
    lines = [
        f"{result.scenario} / {result.controller} over {result.transport}, seed "
        f"{result.seed}: {result.status} ({result.steps} steps, {result.duration_s:.2f} s)"
    ]
    width = max(len(name) for name in METRIC_NAMES)
    lines += [
        f"  {name:<{width}}  {format_value(value, METRIC_UNITS[name])}"
        for name, value in shown_metrics(result).items()
    ]
    lines += summary_lines(result.timing)
    folders = sorted({str(path.parent) for path in files})
    lines.append(
        f"wrote {len(files)} files to {', '.join(folders)}: "
        f"{', '.join(path.name for path in files)}"
    )
    return "\n".join(lines)
