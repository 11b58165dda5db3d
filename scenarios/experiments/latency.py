"""The `quadcosim latency` command: real-time flights over UDP, measured, optionally impaired.

One flight at the scenario's rate (or --rate-hz) with the controller in its own process and,
when any impairment is asked for, the seeded UdpRelay between the two sides. Writes
DIR/latency.json (the link report of that flight plus its tracking metrics and its timing
block: on a flight computer the controller holds each answer until its modelled completion,
so the latencies include the modelled compute) and
DIR/latency_histogram.png; with a delay sweep, one more flight per delay, the "sweep" list in
latency.json and DIR/latency_sweep.png (tracking RMSE against injected delay).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.errors import InputError
from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.simulator.link_stats import json_ready
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.registry import REALTIME
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.transports import check_computer_reaches, make_transport
from quadcosim.scenarios.output.outputs import write_json
from quadcosim.scenarios.output.progress_bar import ProgressBar
from quadcosim.scenarios.spec.scenario import Scenario
from quadcosim.units import MS_PER_S, NS_PER_MS

LATENCY_FILE = "latency.json"
HISTOGRAM_FILE = "latency_histogram.png"
SWEEP_FILE = "latency_sweep.png"
PERIOD_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LatencyRequest:
    """What to fly and measure. rate_hz None: the scenario's rate; seed: of the relay's
    decisions and of the scenario's random disturbances; sweep_delay_ms: extra flights."""

    scenario: str
    controller: str
    out_dir: Path
    rate_hz: float | None = None
    duration_s: float | None = None
    impairment: Impairment = field(default_factory=Impairment)
    seed: int = 0
    sweep_delay_ms: tuple[float, ...] | None = None
    signing_key: Path | None = None
    timing: LinkTiming = field(default_factory=LinkTiming)
    flight_computer: str | None = None
    """The flight computer to fly on (--flight-computer): the controller process holds each
    answer until its modelled completion, so the latencies include the modelled compute."""


@dataclass
class LatencyFlight:
    """One measured flight: its impairment, status, metrics, link report (with the timing
    block), raw latencies; its RunResult and the (closed) transport that flew it."""

    impairment: Impairment
    status: str
    metrics: dict[str, float]
    report: dict
    latency_ms: np.ndarray
    result: Any = None
    transport: Any = None


def scenario_at_rate(scenario: Scenario, rate_hz: float | None) -> Scenario:
    """The scenario with control period 1 / rate_hz [s] (a whole number of milliseconds)."""
    if rate_hz is None:
        return scenario
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise InputError(f"--rate-hz must be > 0, got {rate_hz!r}")
    period_ms = MS_PER_S / rate_hz
    if abs(period_ms - round(period_ms)) > PERIOD_TOLERANCE * period_ms or round(period_ms) < 1:
        raise InputError(
            f"--rate-hz {rate_hz:g} gives a period of {period_ms:g} ms; the "
            "setpoint stream (time_boot_ms) needs a whole number of milliseconds"
        )
    return replace(scenario, control_period_s=round(period_ms) / MS_PER_S)


def is_impaired(impairment: Impairment) -> bool:
    return any(
        (
            impairment.delay_ms,
            impairment.jitter_ms,
            impairment.loss,
            impairment.duplicate,
            impairment.reorder,
        )
    )


def fly_realtime(
    scenario: Scenario,
    controller: str,
    impairment: Impairment,
    *,
    seed: int = 0,
    signing_key: Path | None = None,
    timing: LinkTiming | None = None,
    progress=None,
) -> LatencyFlight:
    """Fly scenario in real time with a spawned controller (through the relay if impaired), on
    the scenario's flight computer."""
    options = TransportOptions(
        signing_key=signing_key,
        impairment=impairment if is_impaired(impairment) else None,
        impairment_seed=seed,
        timing=timing or LinkTiming(),
    )
    transport = make_transport(
        REALTIME,
        controller,
        controller_config(scenario),
        options,
        computer=scenario.flight_computer,
    )
    result = fly(scenario, transport, controller, progress=progress)
    latency_ms = np.asarray(transport.stats.latency_ns, dtype=float) / NS_PER_MS
    report = {**transport.report(), "timing": result.timing}
    return LatencyFlight(
        impairment, result.status, result.metrics, report, latency_ms, result, transport
    )


def run_latency(request: LatencyRequest) -> dict:
    """Fly, write latency.json and the PNGs into request.out_dir; returns the document."""
    scenario = scenario_at_rate(
        prepare_scenario(
            request.scenario,
            duration_s=request.duration_s,
            seed=request.seed,
            flight_computer=request.flight_computer,
        ),
        request.rate_hz,
    )
    check_computer_reaches(
        scenario.flight_computer, REALTIME, TransportOptions(), scenario.control_period_s
    )
    delays = list(request.sweep_delay_ms or ())
    base_in_sweep = request.impairment.delay_ms in delays
    bar = ProgressBar(len(delays) + (0 if base_in_sweep else 1))
    flights: dict[float, LatencyFlight] = {}
    try:
        for delay in ([] if base_in_sweep else [request.impairment.delay_ms]) + delays:
            impairment = replace(request.impairment, delay_ms=delay)
            flights[delay] = fly_realtime(
                scenario,
                request.controller,
                impairment,
                seed=request.seed,
                signing_key=request.signing_key,
                timing=request.timing,
                progress=bar.flight(f"{scenario.name}/{request.controller} delay {delay:g} ms"),
            )
    finally:
        bar.close()
    base = flights[request.impairment.delay_ms]
    document = _document(request, scenario, base)
    out = Path(request.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from quadcosim.scenarios.output.latency_plots import (
        plot_latency_histogram,
        plot_rmse_against_delay,
    )

    title = f"{scenario.name} / {request.controller}, {1.0 / scenario.control_period_s:g} Hz"
    plot_latency_histogram(base.latency_ms, out / HISTOGRAM_FILE, title)
    if delays:
        rows = [_sweep_row(delay, flights[delay]) for delay in delays]
        document["sweep"] = rows
        plot_rmse_against_delay(
            [r["delay_ms"] for r in rows],
            [r["rmse_m"] for r in rows],
            [r["latency_p99_ms"] for r in rows],
            out / SWEEP_FILE,
            f"{title}: tracking against injected delay",
        )
    write_json(json_ready(document), out / LATENCY_FILE)
    return document


def _document(request: LatencyRequest, scenario: Scenario, flight: LatencyFlight) -> dict:
    document = {
        "scenario": scenario.name,
        "controller": request.controller,
        "transport": "realtime",
        "rate_hz": 1.0 / scenario.control_period_s,
        "status": flight.status,
        "impairment": asdict(flight.impairment),
        "seed": request.seed,
    }
    document.update(flight.report)
    document["metrics"] = flight.metrics
    return document


def _sweep_row(delay_ms: float, flight: LatencyFlight) -> dict:
    latency = flight.report["state_to_actuator_latency_ms"]
    return {
        "delay_ms": delay_ms,
        "status": flight.status,
        "rmse_m": flight.metrics["rmse_m"],
        "rmse_settled_m": flight.metrics["rmse_settled_m"],
        "latency_p50_ms": latency["p50"],
        "latency_p99_ms": latency["p99"],
        "deadline_misses": flight.report["deadline_misses"],
        "lost": flight.report["packets"]["lost"],
    }


def format_latency(document: dict) -> str:
    """The summary table printed by the command."""
    lines = [
        f"{document['scenario']} / {document['controller']} real time at "
        f"{document['rate_hz']:g} Hz: {document['status']} ({document['steps']} steps)"
    ]
    for key in (
        "state_to_actuator_latency_ms",
        "tick_jitter_ms",
        "timesync_rtt_ms",
        "clock_offset_ms",
    ):
        s = document[key]
        lines.append(
            f"  {key:<30} p50 {_ms(s['p50'])}  p95 {_ms(s['p95'])}  "
            f"p99 {_ms(s['p99'])}  max {_ms(s['max'])}"
        )
    packets = document["packets"]
    lines.append(
        f"  deadline misses {document['deadline_misses']}, packets sent "
        f"{packets['sent']}, lost {packets['lost']}, rejected {packets['rejected']}"
    )
    timing = document.get("timing") or {}
    if timing.get("tasks"):
        response = timing["command_response_ms"]
        lines.append(
            f"  on {timing['flight_computer']}: answers held to their modelled completion; "
            f"commands act {response['p50']:.4g} / {response['p99']:.4g} / "
            f"{response['max']:.4g} ms (p50 / p99 / max) after their sample on its grid"
        )
    for row in document.get("sweep", []):
        lines.append(
            f"  delay {row['delay_ms']:6.1f} ms: rmse {row['rmse_m']:.4f} m, p99 "
            f"{_ms(row['latency_p99_ms'])}, misses {row['deadline_misses']}"
        )
    return "\n".join(lines)


def _ms(value: float | None) -> str:
    return "   n/a" if value is None or not math.isfinite(value) else f"{value:6.3f} ms"
