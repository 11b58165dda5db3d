"""Benchmark: what flying on a modelled flight computer costs an in-process flight.

Run: python bench/flight_computer.py [--rounds R] [--scenario NAME]. Each round flies every
controller with each step implementation (--step compiled, the default, and python, the
reference), interleaved: ideal (the loop without a flight computer), the zero-cost target
through the executive (the same flight bit for bit, so the same controller work: what it adds
is the timing machinery alone), and stm32f405, stm32h743 and paper (real targets; where the
MPC overruns its period its releases are skipped, so those flights' controller work differs
from ideal's). A flight that does not complete (the pure MPC diverges on stm32f405's
figure-8) gets no ratio: its fixed costs are shared by fewer steps. A compiled flight on a
target is asserted to have flown compiled (scenarios/flight/compiled_timed.py), not the
executive's Python fallback.

The goal's ratio (docs/benchmarks.md, "Flight computer"): the CPU time of a flight on a
target (the whole fly(), its timing report included; CPU time, as the machine is shared: the
time a flight waits for a core is not its cost) over that of the same scenario and
controller flown ideal with the same step implementation, minus 1, in the same round;
everything the target adds counts (the 1 ms grid, the executive, the scheduler, the cost
model, the controller split into tasks). Its verdict is on the compiled step's worst median
of the four controllers on the four targets; the Python step's is reported beside it. These
flights run uninstrumented; for the Python step a second, timed flight of each (its grid
stepping, the executive's period and the ideal loop's plant step wrapped in a timer) splits
the stm32f405 overhead into the grid and the executive. Prints the tables and the goals,
writes bench/results/flight_computer.json.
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
from quadcosim.registry import (
    COMPILED_STEP,
    CONTROLLER_NAMES,
    IDEAL_FLIGHT_COMPUTER,
    PYTHON_STEP,
)
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.executive import Executive

US_PER_S = 1e6
MODEL_GOAL = 0.20
"""The issue's goal: a flight on a flight computer takes at most 20 % longer than ideal's."""
WAYS = {
    "ideal": None,
    "zero-cost": IDEAL_FLIGHT_COMPUTER,
    "stm32f405": "stm32f405",
    "stm32h743": "stm32h743",
    "paper": "paper",
}
"""How each controller flies: no flight computer, and the targets."""
TARGETS = tuple(way for way in WAYS if way != "ideal")
STEPS = (COMPILED_STEP, PYTHON_STEP)
"""The step implementations (--step), each compared with its own ideal flight."""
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


def fly_one(scenario, controller: str, target: str | None, step: str = PYTHON_STEP):
    """One flight of the `step` implementation: ideal (target None), or on `target`; the result
    and the CPU time [s] of the whole fly() (timing report and timeline included). A compiled
    flight on a target is asserted compiled (not the executive's Python fallback)."""
    scenario = scenario.with_step(step)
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
    cpu_s = time.thread_time() - start
    assert target is None or step == PYTHON_STEP or transport.compiled is not None
    return result, cpu_s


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
    """Per step implementation, controller and way, each round's CPU µs per step (plain
    flights); the Python step's timed pieces. Interleaved: each round flies every controller
    with each step on every way, in turn."""
    clock = Clock()
    runs = {
        (s, c, w): {"us": [], "timed": [], "ended": None}
        for s in STEPS
        for c in CONTROLLER_NAMES
        for w in WAYS
    }
    for controller in CONTROLLER_NAMES:  # warm-up: fuzzy table, FMU and C builds, imports
        for step in STEPS:
            fly_one(scenario.with_duration(1.0), controller, "stm32f405", step)
    for _ in range(rounds):
        for controller in CONTROLLER_NAMES:
            for step in STEPS:
                results = {w: fly_one(scenario, controller, t, step) for w, t in WAYS.items()}
                zero_cost, ideal = results["zero-cost"][0], results["ideal"][0]
                assert zero_cost.metrics["rmse_m"] == ideal.metrics["rmse_m"]
                for way, (result, cpu_s) in results.items():
                    runs[step, controller, way]["us"].append(cpu_s / result.steps * US_PER_S)
                    if not result.completed:  # fewer steps share the flight's fixed costs
                        runs[step, controller, way]["ended"] = f"{result.status} {result.message}"
            for way in ("ideal", "stm32f405"):
                runs[PYTHON_STEP, controller, way]["timed"].append(
                    timed_flight(scenario, controller, WAYS[way], clock)
                )
    return runs


def overheads(runs: dict, step: str, controller: str, way: str) -> list[float]:
    """Each round's CPU time on `way` over the same round's ideal flight's with the same step
    implementation, minus 1."""
    ideal = runs[step, controller, "ideal"]["us"]
    return [t / i - 1.0 for i, t in zip(ideal, runs[step, controller, way]["us"], strict=True)]


def breakdown(runs: dict, controller: str) -> tuple[list[float], list[float]]:
    """Of stm32f405's overhead, each round's share of the timed ideal flight (wall times of the
    timed flights): the grid stepping beyond ideal's plant steps, and the executive beyond the
    controller's own compute."""
    python = PYTHON_STEP
    ideal = runs[python, controller, "ideal"]["timed"]
    target = runs[python, controller, "stm32f405"]["timed"]
    pairs = list(zip(ideal, target, strict=True))
    grid = [(t["grid"] - i["plant"]) / i["flight"] for i, t in pairs]
    executive = [(t["period"] - t["controller"]) / i["flight"] for i, t in pairs]
    return grid, executive


def step_table(runs: dict, step: str, scenario: str, rounds: int) -> tuple[dict, dict]:
    """The table of one step implementation, and its goal (the worst median overhead of the
    controllers on the targets)."""
    rows, worst = [], ("", "", -1.0, [])
    for controller in CONTROLLER_NAMES:
        cells = [spread_text(runs[step, controller, w]["us"], 1) for w in WAYS]
        for way in TARGETS:
            ended = runs[step, controller, way]["ended"]
            if ended is not None:  # not the same flight's length: no ratio
                cells.append(f"— ({ended.split(':')[0]})")
                continue
            ratios = overheads(runs, step, controller, way)
            cells.append(spread_text([100.0 * v for v in ratios], 0))
            if spread(ratios)["median"] > worst[2]:
                worst = (controller, way, spread(ratios)["median"], ratios)
        if step == PYTHON_STEP:
            if runs[step, controller, "stm32f405"]["ended"] is None:
                cells += [
                    spread_text([100.0 * v for v in p], 0) for p in breakdown(runs, controller)
                ]
            else:
                cells += ["—", "—"]
        rows.append([controller, *cells])
    columns = [
        "controller",
        *(f"{way} CPU µs/step" for way in WAYS),
        *(f"{way} overhead %" for way in TARGETS),
    ]
    if step == PYTHON_STEP:
        columns += ["of stm32f405's: the 1 ms grid %", "of stm32f405's: the executive %"]
    breakdown_text = "; the breakdown from timed flights (wall time)" if step == PYTHON_STEP else ""
    table = {
        "title": f"--step {step}: {scenario} in-process, {rounds} interleaved rounds: median "
        "(min–max); overhead = the flight's CPU time over the same round's ideal flight's with "
        f"the same step, minus 1{breakdown_text}",
        "columns": columns,
        "rows": rows,
    }
    controller, way, median, ratios = worst
    reference = "" if step == COMPILED_STEP else " (the Python reference, for comparison)"
    verdict = goal(
        f"--step {step}{reference}: a flight on a flight computer over the same flight on "
        f"ideal, minus 1 (worst of four controllers x {len(TARGETS)} targets: {controller} on "
        f"{way})",
        median,
        MODEL_GOAL,
        spread_text([100.0 * v for v in ratios], 0, "%"),
    )
    return table, verdict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    runs = rounds_of(load_scenario(args.scenario), args.rounds)
    tables, goals = [], []
    for step in STEPS:
        table, verdict = step_table(runs, step, args.scenario, args.rounds)
        tables.append(table)
        goals.append(verdict)
    print_report(tables, goals)
    write_results(
        "flight_computer",
        {"scenario": args.scenario, "rounds": args.rounds, "tables": tables, "goals": goals},
    )


if __name__ == "__main__":
    main()
