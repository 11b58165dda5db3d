"""One experiment run: fly a scenario with a controller, compute its metrics, write its files.

`run_flight` never loses a flight: if the flight aborts (transport or plant failure) the result
holds what was flown, its status is the abort reason and its metrics are those of the flown
steps (all NaN if not one step completed). `write_run` writes result.json, trajectory.csv and the
plots into a folder; for UDP transports the link writes DIR/run.tlog itself (TransportOptions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcosim import __version__
from quadcosim.controller.config import ControllerConfig
from quadcosim.link.factory import TransportOptions, make_transport
from quadcosim.scenarios.config import Scenario, load_scenario
from quadcosim.scenarios.flight import FlightRecord
from quadcosim.scenarios.metrics import METRIC_NAMES, compute_metrics
from quadcosim.scenarios.outputs import (
    RESULT_FILE,
    TRAJECTORY_FILE,
    result_document,
    write_json,
    write_trajectory_csv,
)
from quadcosim.scenarios.progress import StepCallback
from quadcosim.scenarios.simulate import FlightAborted, simulate

COMPLETED = "completed"
INPROC = "inproc"
TLOG_FILE = "run.tlog"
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


@dataclass(frozen=True)
class RunResult:
    """What one flight gave: identification, status, metrics (METRIC_NAMES) and the record."""

    scenario: str
    controller: str
    transport: str
    seed: int
    version: str
    status: str
    """"completed", or why the flight ended early."""
    metrics: dict[str, float]
    record: FlightRecord
    control_period_s: float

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
        """The result.json object (see outputs.py)."""
        return result_document(
            scenario=self.scenario,
            controller=self.controller,
            transport=self.transport,
            metrics=self.metrics,
            version=self.version,
            seed=self.seed,
            status=self.status,
            duration_s=self.duration_s,
            steps=self.steps,
        )


def prepare_scenario(
    name_or_path: str | Path, *, duration_s: float | None = None, seed: int | None = None
) -> Scenario:
    """load_scenario, then shortened/lengthened to duration_s [s] and re-seeded if given."""
    scenario = load_scenario(name_or_path)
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
        raise ValueError(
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


def run_flight(
    scenario: Scenario,
    controller_name: str,
    *,
    transport: str = INPROC,
    options: TransportOptions | None = None,
    config: ControllerConfig | None = None,
    fmu_path: Path | None = None,
    progress: StepCallback | None = None,
) -> RunResult:
    """Fly `scenario` with controller `controller_name` over `transport`; never raises on abort.

    config: the controllers' settings (default: the scenario's period, nominal vehicle);
    options: signing key and tlog path of the UDP transports (the tlog's folder is created).
    Unknown controller or transport names raise ValueError before anything flies.
    """
    config = controller_config(scenario, config)
    link = make_transport(transport, controller_name, config, options)
    if options is not None and options.tlog_path is not None:
        Path(options.tlog_path).parent.mkdir(parents=True, exist_ok=True)
    try:
        record = simulate(scenario, link, fmu_path=fmu_path, progress=progress)
    except FlightAborted as aborted:
        record = aborted.record
    metrics = flight_metrics(record, scenario.control_period_s, scenario.pulse_onset_s)
    return RunResult(
        scenario=scenario.name,
        controller=controller_name,
        transport=transport,
        seed=scenario.seed,
        version=__version__,
        status=record.status,
        metrics=metrics,
        record=record,
        control_period_s=scenario.control_period_s,
    )


def write_run(result: RunResult, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write result.json, trajectory.csv and (if plots) the run's PNGs into out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [
        write_json(result.document(), out_dir / RESULT_FILE),
        write_trajectory_csv(result.record, out_dir / TRAJECTORY_FILE),
    ]
    if plots and result.steps > 1:
        from quadcosim.scenarios.plots import plot_run

        written += plot_run(result.record, out_dir, f"{result.scenario} / {result.controller}")
    return written


def transport_options(transport: str, out_dir: Path, signing_key: Path | None) -> TransportOptions:
    """Options for a run writing into out_dir: UDP transports record DIR/run.tlog.

    A signing key makes sense only over MAVLink: with "inproc" it is rejected (ValueError).
    """
    if transport == INPROC:
        if signing_key is not None:
            raise ValueError(
                f"--signing-key {signing_key} applies to the UDP transports "
                "(lockstep, realtime), not to inproc"
            )
        return TransportOptions()
    return TransportOptions(signing_key=signing_key, tlog_path=Path(out_dir) / TLOG_FILE)


def format_value(value: float, unit: str = "") -> str:
    """A metric for a table: 4 significant decimals, "n/a" for NaN, the rate as percent."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if unit == "":
        return f"{100.0 * value:.1f} %"
    if unit == "x":
        return f"{value:.1f} x"
    return f"{value:.4f} {unit}"


def format_run(result: RunResult, files: list[Path]) -> str:
    """The end-of-run text: what flew, its status, the metrics table and where the files are."""
    lines = [
        f"{result.scenario} / {result.controller} over {result.transport}, seed "
        f"{result.seed}: {result.status} ({result.steps} steps, {result.duration_s:.2f} s)"
    ]
    width = max(len(name) for name in METRIC_NAMES)
    lines += [
        f"  {name:<{width}}  {format_value(result.metrics[name], METRIC_UNITS[name])}"
        for name in METRIC_NAMES
    ]
    folders = sorted({str(path.parent) for path in files})
    lines.append(
        f"wrote {len(files)} files to {', '.join(folders)}: "
        f"{', '.join(path.name for path in files)}"
    )
    return "\n".join(lines)
