"""Benchmark: the compiled step against the Python reference, as ratios to the plant floor.

Run: python bench/compiled_step.py [--rounds R] [--scenario NAME]. In one run, interleaved
round after round so load on the machine hits them alike: the plant floor (our FMU stepped
alone, from C through its own functions, and from Python through fmpy's ctypes functions with
preallocated arrays, as bench/plant.py times them), and each controller's in-process flight
per step with `--step compiled` and `--step python`. Prints the table (medians, min–max over
rounds) and the goals, writes bench/results/compiled_step.json.
"""

from __future__ import annotations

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
    floor_c, floor_py = spread(c_floor)["median"], spread(py_floor)["median"]
    rows = [
        ["plant floor: the FMU alone from C", spread_text(c_floor, 2), "1", "–"],
        ["plant floor: the FMU alone from Python (ctypes)", spread_text(py_floor, 2), "–", "1"],
    ]
    for name, step in paths:
        us = spread(flights[name, step])["median"]
        rows.append(
            [f"{name}, --step {step}", spread_text(flights[name, step], 2),
             f"{floor_c / us:.3f}", f"{floor_py / us:.3f}"]
        )  # fmt: skip
    table = {
        "title": f"{args.scenario} in-process, {args.rounds} interleaved rounds: time per "
        "control step, median (min–max), and the plant floors' medians over it",
        "columns": ["path", "µs per step", "C floor / step", "Python floor / step"],
        "rows": rows,
    }
    goals = []
    for name, least in GOALS:
        us = spread(flights[name, COMPILED_STEP])["median"]
        goals.append(
            goal(
                f"plant floor (Python ctypes, issue 23) / {name} flight's time per step",
                floor_py / us,
                least,
                f"{floor_py / us:.3f} ({floor_py:.2f} / {us:.2f} µs; C floor: {floor_c / us:.3f})",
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
