"""Benchmark: the 20 s figure-8 with each controller in-process — accuracy, MPC cost, speed.

Run: python bench/controllers.py [--rounds R] [--scenario NAME]. Each round flies every
controller once (interleaved, so load on the machine hits them alike); timing columns are the
median (min–max) over rounds, accuracy is the same in every round (the flights are
deterministic). Prints the table and the goals, writes bench/results/controllers.json.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse

import numpy as np
from bench_results import goal, print_report, spread, spread_text, write_results

from quadcosim.registry import CONTROLLER_NAMES
from quadcosim.scenarios.experiments.run import run_flight
from quadcosim.scenarios.spec.scenario import load_scenario

US_PER_MS = 1000.0
GOALS = (
    ("parallel in-process, 20 s figure-8", "parallel", "realtime_factor", 250.0, False),
    ("MPC in-process", "mpc", "realtime_factor", 200.0, False),
    ("OSQP mean solve in the parallel flight [ms]", "parallel", "mpc_solve_ms_mean", 0.05, True),
    ("OSQP max solve in the parallel flight [ms]", "parallel", "mpc_solve_ms_max", 1.0, True),
)
"""(what, controller, metric, limit, lower is better)."""


def fly(scenario_name: str, controller: str) -> dict[str, float]:
    result = run_flight(load_scenario(scenario_name), controller)
    metrics = dict(result.metrics)
    metrics["us_per_step"] = metrics["wall_s"] / result.steps * 1e6
    solves = result.record.mpc_solve_ms[result.record.mpc_triggered]
    metrics["mpc_solve_ms_p99"] = float(np.percentile(solves, 99)) if solves.size else np.nan
    return metrics


def _cell(values: list[float], digits: int) -> str:
    return "–" if np.isnan(values).all() else spread_text(values, digits)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    for name in CONTROLLER_NAMES:  # warm-up: fuzzy table, FMU build, imports
        fly(args.scenario, name)
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in CONTROLLER_NAMES}
    for _ in range(args.rounds):
        for name in CONTROLLER_NAMES:
            runs[name].append(fly(args.scenario, name))

    def values(name: str, key: str) -> list[float]:
        return [r[key] for r in runs[name]]

    rows = []
    for name in CONTROLLER_NAMES:
        first = runs[name][0]
        rows.append(
            [
                name,
                f"{first['rmse_m']:.4f}",
                f"{first['rmse_settled_m']:.4f}",
                f"{first['mpc_trigger_rate']:.3f}",
                _cell(values(name, "mpc_solve_ms_mean"), 4),
                _cell(values(name, "mpc_solve_ms_max"), 3),
                _cell(values(name, "us_per_step"), 1),
                _cell(values(name, "realtime_factor"), 0),
            ]
        )
    columns = ["controller", "RMSE m", "settled m", "trigger", "solve mean ms",
               "solve max ms", "µs/step", "× real time"]  # fmt: skip
    tables = [
        {
            "title": f"{args.scenario} in-process, {args.rounds} interleaved rounds: "
            "median (min–max)",
            "columns": columns,
            "rows": rows,
        }
    ]
    goals = [
        goal(
            what,
            spread(values(name, key))["median"],
            limit,
            _cell(values(name, key), 3),
            lower=lower,
        )  # fmt: skip
        for what, name, key, limit, lower in GOALS
    ]
    print_report(tables, goals)
    write_results(
        "controllers",
        {"scenario": args.scenario, "rounds": args.rounds, "tables": tables, "goals": goals},
    )


if __name__ == "__main__":
    main()
