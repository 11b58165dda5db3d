"""Benchmark: the compiled step against the Python reference, as ratios to the plant floor.

Run: python bench/compiled_step.py [--rounds R] [--scenario NAME]. In one run, interleaved
round after round so load on the machine hits them alike: the plant floor (our FMU stepped
alone, from C through its own functions, and from Python through fmpy's ctypes functions with
preallocated arrays, as bench/plant.py times them), and each controller's in-process flight
per step with `--step compiled` and `--step python`. Prints the table (medians, min–max over
rounds) and the goals, writes bench/results/compiled_step.json.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import time

from bench_results import goal, print_report, spread, spread_text, write_results
from plant import FmpySlave, bench_c

from quadcosim.fmu.build import ensure_fmu
from quadcosim.registry import COMPILED_STEP, CONTROLLER_NAMES, INPROC, PYTHON_STEP
from quadcosim.scenarios.flight.compiled_library import load_library
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

FLOOR_STEPS = 5000
C_FLOOR = "C fmi2SetReal/DoStep/GetReal (10 RK4 steps)"
GOALS = (("pid", 0.5), ("parallel", 0.2))
"""(controller, the least plant floor / its compiled flight's time per step) of issue 23."""


def flight_us_per_step(scenario_name: str, controller: str, step: str) -> float:
    """One in-process flight's wall time per control step [µs] (the flight alone)."""
    scenario = load_scenario(scenario_name).with_step(step)
    transport = make_transport(INPROC, controller, controller_config(scenario))
    result = fly(scenario, transport, controller)
    return result.record.wall_s / result.steps * 1e6


def python_floor_us(slave: FmpySlave, steps: int) -> float:
    """The FMU stepped from Python through fmpy's ctypes functions [µs per step]."""
    start = time.perf_counter_ns()
    for _ in range(steps):
        slave.ctypes_step()
    return (time.perf_counter_ns() - start) / steps / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    if load_library() is None:
        raise SystemExit("the compiled step did not build here; nothing to compare")
    fmu = ensure_fmu()
    paths = [(name, step) for name in CONTROLLER_NAMES for step in (COMPILED_STEP, PYTHON_STEP)]
    for name, step in paths:  # warm-up: fuzzy table, imports, the library
        flight_us_per_step(args.scenario, name, step)
    slave = FmpySlave(fmu)
    c_floor: list[float] = []
    py_floor: list[float] = []
    flights: dict[tuple[str, str], list[float]] = {path: [] for path in paths}
    try:
        for _ in range(args.rounds):
            c_floor.append(bench_c(fmu, FLOOR_STEPS)[C_FLOOR]["rounds_us"][0])
            py_floor.append(python_floor_us(slave, FLOOR_STEPS))
            for name, step in paths:
                flights[name, step].append(flight_us_per_step(args.scenario, name, step))
    finally:
        slave.close()

    def ratios(floor: list[float], path: tuple[str, str]) -> list[float]:
        """Each round's floor over the same round's flight per step."""
        return [f / us for f, us in zip(floor, flights[path], strict=True)]

    rows = [
        ["plant floor: the FMU alone from C", spread_text(c_floor, 2), "1", "–"],
        ["plant floor: the FMU alone from Python (ctypes)", spread_text(py_floor, 2), "–", "1"],
    ]
    for path in paths:
        rows.append(
            [f"{path[0]}, --step {path[1]}", spread_text(flights[path], 2),
             spread_text(ratios(c_floor, path), 3), spread_text(ratios(py_floor, path), 3)]
        )  # fmt: skip
    table = {
        "title": f"{args.scenario} in-process, {args.rounds} interleaved rounds: time per "
        "control step and each round's plant floor over it, median (min–max)",
        "columns": ["path", "µs per step", "C floor / step", "Python floor / step"],
        "rows": rows,
    }
    goals = []
    for name, least in GOALS:
        path = (name, COMPILED_STEP)
        python_floor, c_floor_ratio = ratios(py_floor, path), ratios(c_floor, path)
        goals.append(
            goal(
                f"plant floor (Python ctypes, issue 23) / {name} flight's time per step",
                spread(python_floor)["median"],
                least,
                f"{spread_text(python_floor, 3)}; C floor: {spread_text(c_floor_ratio, 3)}",
                lower=False,
            )
        )
    print_report([table], goals)
    write_results(
        "compiled_step",
        {"scenario": args.scenario, "rounds": args.rounds, "tables": [table], "goals": goals},
    )


if __name__ == "__main__":
    main()
