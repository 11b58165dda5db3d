"""Benchmark: what flying on a modelled flight computer costs an in-process flight.

Run: python bench/flight_computer.py [--rounds R] [--scenario NAME]. Each round flies every
controller, interleaved: ideal (today's loop, no flight computer), the zero-cost target through
the executive (the same flight bit for bit, so the same controller work: what it adds is the
timing machinery alone) and stm32f405 (a real target; where the MPC overruns its period its
releases are skipped, so that flight's controller work differs from ideal's). A flight that
does not complete (the pure MPC diverges on stm32f405's figure-8) gets no ratio: its fixed
costs are shared by fewer steps.

The goal's ratio (docs/benchmarks.md, "Flight computer"): the CPU time of a flight on a
target (the whole fly(), its timing report included; CPU time, as the machine is shared: the
time a flight waits for a core is not its cost) over that of the same scenario and
controller flown ideal, minus 1, in the same round; everything the target adds counts (the
1 ms grid, the executive, the scheduler, the cost model, the controller split into tasks).
Its verdict is on the worst median of the four controllers, on either target. These flights
run uninstrumented; a second, timed flight of each (its grid stepping, the executive's period
and the ideal loop's plant step wrapped in a timer) splits the stm32f405 overhead into the
grid and the executive. Prints the tables and the goal, writes
bench/results/flight_computer.json.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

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
"""The issue's goal: a flight on a flight computer takes at most 20 % longer than ideal's."""
WAYS = {"ideal": None, "zero-cost": IDEAL_FLIGHT_COMPUTER, "stm32f405": "stm32f405"}
"""How each controller flies: no flight computer, and the two targets."""
TIMED = {"grid": (simulate_module, "_step_grid"), "period": (Executive, "period")}
TIMED_IDEAL = {"plant": (Plant, "step")}


class Clock:
    """Time spent in the wrapped functions [s] while `timing(...)` is entered."""

    def __init__(self) -> None:
        self.spent_s: dict[str, float] = {}

    def timing(self, functions: dict[str, tuple[object, str]]) -> Clock:
        self.spent_s = dict.fromkeys(functions, 0.0)
        self._originals = [
            (owner, name, getattr(owner, name)) for owner, name in functions.values()
        ]
        for key, (owner, name) in functions.items():
            setattr(owner, name, self._wrap(getattr(owner, name), key))
        return self

    def __enter__(self) -> Clock:
        return self

    def __exit__(self, *exc: object) -> None:
        for owner, name, original in self._originals:
            setattr(owner, name, original)

    def _wrap(self, function, key):
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.spent_s[key] += time.perf_counter() - start

        return timed


def fly_one(scenario, controller: str, target: str | None):
    """One flight: ideal (target None), or through the executive on `target`; the result and
    the CPU time [s] of the whole fly() (timing report and timeline included)."""
    config = controller_config(scenario)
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
    start = time.thread_time()
    result = fly(scenario, transport, controller)
    return result, time.thread_time() - start


def timed_flight(scenario, controller: str, target: str | None, clock: Clock) -> dict[str, float]:
    """A flight with its pieces timed: µs per step in each, and the controller's own compute."""
    with clock.timing(TIMED_IDEAL if target is None else TIMED):
        result, _ = fly_one(scenario, controller, target)
    steps = result.steps
    spent = {key: s / steps * US_PER_S for key, s in clock.spent_s.items()}
    spent["controller"] = float(result.record.controller_ms[:steps].sum()) * 1e3 / steps
    spent["flight"] = result.metrics["wall_s"] / steps * US_PER_S
    return spent


def rounds_of(scenario, rounds: int) -> dict:
    """Per controller and way, each round's CPU µs per step (plain flights) and timed pieces."""
    clock = Clock()
    runs = {(c, w): {"us": [], "timed": [], "ended": None} for c in CONTROLLER_NAMES for w in WAYS}
    for controller in CONTROLLER_NAMES:  # warm-up: fuzzy table, FMU build, imports
        fly_one(scenario.with_duration(1.0), controller, None)
    for _ in range(rounds):
        for controller in CONTROLLER_NAMES:
            results = {way: fly_one(scenario, controller, t) for way, t in WAYS.items()}
            zero_cost, ideal = results["zero-cost"][0], results["ideal"][0]
            assert zero_cost.metrics["rmse_m"] == ideal.metrics["rmse_m"]
            for way, (result, cpu_s) in results.items():
                runs[controller, way]["us"].append(cpu_s / result.steps * US_PER_S)
                if not result.completed:  # fewer steps share the flight's fixed costs
                    runs[controller, way]["ended"] = f"{result.status} {result.message}"
            for way in ("ideal", "stm32f405"):
                runs[controller, way]["timed"].append(
                    timed_flight(scenario, controller, WAYS[way], clock)
                )
    return runs


def overheads(runs: dict, controller: str, way: str) -> list[float]:
    """Each round's CPU time on `way` over the same round's ideal flight's, minus 1."""
    ideal = runs[controller, "ideal"]["us"]
    return [t / i - 1.0 for i, t in zip(ideal, runs[controller, way]["us"], strict=True)]


def breakdown(runs: dict, controller: str) -> tuple[list[float], list[float]]:
    """Of stm32f405's overhead, each round's share of the timed ideal flight (wall times of the
    timed flights): the grid stepping beyond ideal's plant steps, and the executive beyond the
    controller's own compute."""
    ideal, target = runs[controller, "ideal"]["timed"], runs[controller, "stm32f405"]["timed"]
    pairs = list(zip(ideal, target, strict=True))
    grid = [(t["grid"] - i["plant"]) / i["flight"] for i, t in pairs]
    executive = [(t["period"] - t["controller"]) / i["flight"] for i, t in pairs]
    return grid, executive


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    runs = rounds_of(load_scenario(args.scenario), args.rounds)
    rows, worst = [], ("", "", -1.0, [])
    for controller in CONTROLLER_NAMES:
        cells = [spread_text(runs[controller, w]["us"], 1) for w in WAYS]
        for way in ("zero-cost", "stm32f405"):
            ended = runs[controller, way]["ended"]
            if ended is not None:  # not the same flight's length: no ratio
                cells.append(f"— ({ended.split(':')[0]})")
                continue
            ratios = overheads(runs, controller, way)
            cells.append(spread_text([100.0 * v for v in ratios], 0))
            if spread(ratios)["median"] > worst[2]:
                worst = (controller, way, spread(ratios)["median"], ratios)
        if runs[controller, "stm32f405"]["ended"] is None:
            parts = breakdown(runs, controller)
            cells += [spread_text([100.0 * v for v in part], 0) for part in parts]
        else:
            cells += ["—", "—"]
        rows.append([controller, *cells])
    columns = ["controller", "ideal CPU µs/step", "zero-cost CPU µs/step", "stm32f405 CPU µs/step",
               "zero-cost overhead %", "stm32f405 overhead %", "of stm32f405's: the 1 ms grid %",
               "of stm32f405's: the executive %"]  # fmt: skip
    tables = [
        {
            "title": f"{args.scenario} in-process, {args.rounds} interleaved rounds: median "
            "(min–max); overhead = the flight's CPU time over the same round's ideal flight's, "
            "minus 1; the breakdown from timed flights (wall time)",
            "columns": columns,
            "rows": rows,
        }
    ]
    controller, way, median, ratios = worst
    goals = [
        goal(
            f"a flight on a flight computer over the same flight on ideal, minus 1 (worst of "
            f"four controllers x two targets: {controller} on {way})",
            median,
            MODEL_GOAL,
            spread_text([100.0 * v for v in ratios], 0, "%"),
        )
    ]
    print_report(tables, goals)
    write_results(
        "flight_computer",
        {"scenario": args.scenario, "rounds": args.rounds, "tables": tables, "goals": goals},
    )


if __name__ == "__main__":
    main()
