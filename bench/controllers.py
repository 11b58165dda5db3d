"""Benchmark: the 20 s figure-8 with each controller in-process — accuracy, MPC cost, speed.

Run: python bench/controllers.py [--rounds R] [--scenario NAME]. Prints a table and writes
bench/results/controllers.json. Each round flies every controller once (interleaved, so load
on the machine hits them alike); timing columns are medians over rounds, accuracy is identical
in every round (the flights are deterministic).
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_results import write_results

from quadcosim.registry import CONTROLLER_NAMES
from quadcosim.scenarios.config import load_scenario
from quadcosim.scenarios.run import run_flight

COLUMNS = (
    ("rmse_m", "RMSE m", "{:.4f}"),
    ("rmse_settled_m", "settled m", "{:.4f}"),
    ("mpc_trigger_rate", "trigger", "{:.3f}"),
    ("mpc_solve_ms_mean", "solve mean ms", "{:.4f}"),
    ("mpc_solve_ms_p99", "solve p99 ms", "{:.4f}"),
    ("mpc_solve_ms_max", "solve max ms", "{:.3f}"),
    ("controller_ms_per_step", "ctrl ms/step", "{:.4f}"),
    ("wall_s", "wall s", "{:.3f}"),
    ("realtime_factor", "x real time", "{:.0f}"),
)


def fly(scenario_name: str, controller: str) -> dict[str, float]:
    result = run_flight(load_scenario(scenario_name), controller)
    metrics = dict(result.metrics)
    record = result.record
    solves = record.mpc_solve_ms[record.mpc_triggered]
    metrics["mpc_solve_ms_p99"] = float(np.percentile(solves, 99)) if solves.size else float("nan")
    return metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    args = parser.parse_args()
    for name in CONTROLLER_NAMES:  # warm-up: fuzzy table load, FMU build, imports
        fly(args.scenario, name)
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in CONTROLLER_NAMES}
    for _ in range(args.rounds):
        for name in CONTROLLER_NAMES:
            runs[name].append(fly(args.scenario, name))
    table = {
        name: {key: float(np.median([r[key] for r in rounds])) for key in rounds[0]}
        for name, rounds in runs.items()
    }
    print(f"{args.scenario}, {args.rounds} rounds, medians")
    print(f"{'controller':10s} " + " ".join(f"{label:>13s}" for _, label, _ in COLUMNS))
    for name, row in table.items():
        print(f"{name:10s} " + " ".join(f"{fmt.format(row[key]):>13s}" for key, _, fmt in COLUMNS))
    write_results(
        "controllers", {"scenario": args.scenario, "rounds": args.rounds, "controllers": table}
    )


if __name__ == "__main__":
    main()
