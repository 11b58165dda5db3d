"""The calibrated targets against whole flights: the `paper` target's scale, and the model
beside the published points (docs/timing.md, "Results").

Each reference flight is the figure-8 in process, every QP solve's work recorded; the model
prices those solves (the desktop's OSQP iterations, the target's figures).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc_export import SolveRecorder
from quadcosim.scenarios.experiments.paper import paper_value
from quadcosim.scenarios.experiments.timing_points import SCENARIO
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.cost_model import FlightComputer, cost_us
from quadcosim.timing.work import QpWork

US_PER_MS = 1000.0
TEENSY_CLOCK_MHZ = 600.0
"""Teensy 4.x: NXP i.MX RT1062, a Cortex-M7 at 600 MHz (PJRC's product page)."""


def flight_solves(controller: str, horizon_steps: int = 20, control_horizon: int = 10) -> list:
    """The work of every QP solve of `controller` flying the figure-8 at these horizons."""
    scenario = load_scenario(SCENARIO)
    config = controller_config(scenario)
    mpc = dataclasses.replace(
        config.mpc, horizon_steps=horizon_steps, control_horizon_steps=control_horizon
    )
    config = dataclasses.replace(config, mpc=mpc)
    built: Any = make_controller(controller, config)
    channel = built.channel if hasattr(built, "channel") else built.mpc
    recorder = SolveRecorder(channel.mpc, limit=scenario_steps(scenario))
    channel.mpc = recorder
    fly(scenario, InProcessTransport(built, Mixer(config.vehicle)), controller)
    return [solve.work for solve in recorder.solves]


def scenario_steps(scenario: Any) -> int:
    return round(scenario.duration_s / scenario.control_period_s)


def solve_costs_us(target: FlightComputer, works: list[QpWork]) -> np.ndarray:
    """The modelled time [µs] of each solve on `target`."""
    return np.array([cost_us(target, work) for work in works])


def paper_scale(base: FlightComputer, parallel_solves: list[QpWork]) -> dict[str, float]:
    """The factor on `base`'s QP figures that makes the parallel controller's mean solve the
    paper's, with the modelled max beside the paper's."""
    costs = solve_costs_us(base, parallel_solves)
    mean_ms = paper_value("figure8", "parallel", "mpc_solve_ms_mean")
    max_ms = paper_value("figure8", "parallel", "mpc_solve_ms_max")
    assert mean_ms is not None and max_ms is not None
    scale = mean_ms * US_PER_MS / float(costs.mean())
    return {
        "scale": scale,
        "solves": len(costs),
        "base_mean_ms": float(costs.mean()) / US_PER_MS,
        "mean_ms": mean_ms,
        "max_ms": float(costs.max()) * scale / US_PER_MS,
        "paper_max_ms": max_ms,
    }


def iteration_us(target: FlightComputer, work: QpWork) -> float:
    """The model's time [µs] of one more iteration of `work`'s QP on `target`."""
    more = dataclasses.replace(work, iterations=work.iterations + 1, factorisations=0)
    less = dataclasses.replace(work, factorisations=0)
    return cost_us(target, more) - cost_us(target, less)


def _beside(
    published: str, published_us: float, model: str, mean_us: float, max_us: float | None
) -> dict[str, Any]:
    """One published point and the model's figure beside it."""
    return {
        "published": published,
        "published_us": published_us,
        "model": model,
        "model_us": mean_us,
        "model_max_us": max_us,
    }


def published_points(
    targets: dict[str, FlightComputer], flights: dict[str, list[QpWork]]
) -> list[dict[str, Any]]:
    """The issue's published points, each with the model's figure for the nearest thing it
    can price (flights: the mpc controller at Np 20 / Nc 10 and at Np 15 / Nc 8)."""
    f405, h743 = targets["stm32f405"], targets["stm32h743"]
    np20, np15 = flights["mpc-np20-nc10"], flights["mpc-np15-nc8"]
    costs20, costs15 = solve_costs_us(f405, np20), solve_costs_us(f405, np15)
    iterations20 = np.mean([w.iterations for w in np20])
    per_iteration_m7 = iteration_us(h743, np20[0]) * h743.clock_mhz / TEENSY_CLOCK_MHZ
    n20, n15 = np20[0].variables, np15[0].variables
    return [
        _beside(
            "OSQP on the STM32F405, horizon-20 quadrotor MPC: about 850 µs per solve (one "
            "write-up, rough)",
            850.0,
            f"stm32f405, the mpc controller's figure-8 solves (Np 20, Nc 10, n = m = {n20}, "
            f"{iterations20:.1f} iterations mean)",
            float(costs20.mean()),
            float(costs20.max()),
        ),
        _beside(
            "DAQP on the STM32F405, 12-state horizon-15 MPC at 500 Hz (arXiv 2603.09342): at "
            "most 2,000 µs per solve",
            2000.0,
            f"stm32f405, OSQP (not DAQP), the mpc controller's figure-8 solves (Np 15, Nc 8, "
            f"n = {n15})",
            float(costs15.mean()),
            float(costs15.max()),
        ),
        _beside(
            "TinyMPC on a Teensy (Cortex-M7, 600 MHz): about 59 µs per ADMM iteration (size "
            "unstated)",
            59.0,
            f"stm32h743's cycles at 600 MHz, one OSQP iteration of the Np 20 / Nc 10 QP "
            f"(n = m = {n20})",
            per_iteration_m7,
            None,
        ),
    ]
