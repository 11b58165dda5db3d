"""Benchmark: what flying on a modelled flight computer costs an in-process flight.

Run: python bench/flight_computer.py [--rounds R] [--scenario NAME]. Each round flies every
controller three ways, interleaved: ideal (today's loop), the zero-cost target through the
executive (the same flight bit for bit, so the same controller work: what is added is the
timing machinery alone) and stm32f405. The overhead of the machinery is split into the plant
stepped on the 1 ms grid (ten FMU steps a period instead of one) and the timing model proper
(the executive: releases, the scheduler, the cost model, the stats), timed by wrapping the
loop's grid stepping, the executive's period and the ideal loop's plant step; the timing
model's share is also given on stm32f405, where the cost model prices every activation (that
flight differs from ideal's, so its total is not compared). The goal is on the latter. Prints
the table and the goal, writes bench/results/flight_computer.json.
"""

from __future__ import annotations

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import time

from bench_results import goal, print_report, spread, spread_text, write_results

import quadcosim.scenarios.flight.simulate as simulate_module
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.fmu.plant import Plant
from quadcosim.registry import CONTROLLER_NAMES, IDEAL_FLIGHT_COMPUTER
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.executive import Executive

US_PER_S = 1e6
MODEL_GOAL = 0.20
"""The issue's goal: the model costs <= 20 % of an in-process flight's time."""


class Clock:
    """Time spent in the wrapped functions [s], reset per flight."""

    def __init__(self) -> None:
        self.spent_s = {"grid": 0.0, "period": 0.0, "plant": 0.0}

    def wrap(self, function, key):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.spent_s[key] += time.perf_counter() - start

        return timed


def fly_one(scenario, controller: str, target: str | None, clock: Clock) -> dict[str, float]:
    """One flight: ideal (target None), or through the executive on `target`."""
    config = controller_config(scenario)
    clock.spent_s = dict.fromkeys(clock.spent_s, 0.0)
    if target is None:
        transport = make_transport("inproc", controller, config)
    else:
        transport = TimedInProcessTransport(
            make_controller(controller, config),
            Mixer(config.vehicle),
            Deployment(target),
            config.control_period_s,
            config.vehicle,
        )
    result = fly(scenario, transport, controller)
    steps = result.steps
    record = result.record
    controller_s = float(record.controller_ms[:steps].sum()) / 1e3
    return {
        "us_per_step": result.metrics["wall_s"] / steps * US_PER_S,
        "grid_us": clock.spent_s["grid"] / steps * US_PER_S,
        "plant_us": clock.spent_s["plant"] / steps * US_PER_S,
        "model_us": (clock.spent_s["period"] - controller_s) / steps * US_PER_S,
        "rmse_m": result.metrics["rmse_m"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    clock = Clock()
    simulate_module._step_grid = clock.wrap(simulate_module._step_grid, "grid")
    Executive.period = clock.wrap(Executive.period, "period")
    Plant.step = clock.wrap(Plant.step, "plant")
    ways = {"ideal": None, "executive": IDEAL_FLIGHT_COMPUTER, "stm32f405": "stm32f405"}
    runs = {(c, w): [] for c in CONTROLLER_NAMES for w in ways}
    for controller in CONTROLLER_NAMES:  # warm-up: fuzzy table, FMU build, imports
        fly_one(scenario.with_duration(1.0), controller, None, clock)
    for _ in range(args.rounds):
        for controller in CONTROLLER_NAMES:
            for way, target in ways.items():
                runs[controller, way].append(fly_one(scenario, controller, target, clock))
    rows, overheads = [], {}
    for controller in CONTROLLER_NAMES:
        ideal = runs[controller, "ideal"]
        tasked = runs[controller, "executive"]
        assert tasked[0]["rmse_m"] == ideal[0]["rmse_m"], "the zero-cost flight must be ideal's"
        pairs = list(zip(ideal, tasked, strict=True))
        total = [t["us_per_step"] / i["us_per_step"] - 1.0 for i, t in pairs]
        grid = [(t["grid_us"] - i["plant_us"]) / i["us_per_step"] for i, t in pairs]
        model = [t["model_us"] / i["us_per_step"] for i, t in pairs]
        priced = [
            t["model_us"] / i["us_per_step"]
            for i, t in zip(ideal, runs[controller, "stm32f405"], strict=True)
        ]
        overheads[controller] = priced
        rows.append(
            [
                controller,
                spread_text([r["us_per_step"] for r in ideal], 1),
                spread_text([r["us_per_step"] for r in tasked], 1),
                spread_text([r["us_per_step"] for r in runs[controller, "stm32f405"]], 1),
                spread_text([100.0 * v for v in total], 0),
                spread_text([100.0 * v for v in grid], 0),
                spread_text([100.0 * v for v in model], 0),
                spread_text([100.0 * v for v in priced], 0),
            ]
        )
    columns = ["controller", "ideal µs/step", "zero-cost executive µs/step",
               "stm32f405 µs/step", "overhead %", "of it the 1 ms grid %",
               "of it the timing model %", "timing model on stm32f405 %"]  # fmt: skip
    tables = [
        {
            "title": f"{args.scenario} in-process, {args.rounds} interleaved rounds: median "
            "(min–max); overheads against the same round's ideal flight",
            "columns": columns,
            "rows": rows,
        }
    ]
    worst = max(CONTROLLER_NAMES, key=lambda c: spread(overheads[c])["median"])
    goals = [
        goal(
            f"the timing model's cost, share of an in-process flight's time (worst: {worst})",
            spread(overheads[worst])["median"],
            MODEL_GOAL,
            spread_text([100.0 * v for v in overheads[worst]], 0, "%"),
        )
    ]
    print_report(tables, goals)
    write_results(
        "flight_computer",
        {"scenario": args.scenario, "rounds": args.rounds, "tables": tables, "goals": goals},
    )


if __name__ == "__main__":
    main()
