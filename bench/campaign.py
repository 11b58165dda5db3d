"""Benchmark: a campaign of 20 s parallel-controller flights in continuous wind, on local workers.

Run: python bench/campaign.py [--flights N] [--scaling-flights M] [--rounds R]. Part one flies
N flights (default 1,000, one wind seed each) on every core through `run_campaign`, as
`quadcosim campaign run` does, and reports the wall time. Part two measures the speed-up from 1
to 2 local workers in the same run: R interleaved rounds of M flights with 1 worker (flown in
this process, as `--workers 1` does) and 2 (a pool of two spawned processes, their start-up
counted); the ratio of the medians. Prints the tables and the goals, writes
bench/results/campaign.json.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

from bench_results import goal, print_report, spread_text, write_results

from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign

CAMPAIGN = """[campaign]
description = "benchmark: parallel controller, continuous wind, one seed per sample"
scenarios = ["continuous-wind"]
controllers = ["parallel"]
samples = {samples}
sampling = "random"
duration_s = {duration_s}
"""
FLIGHTS_GOAL_S = 60.0
SPEEDUP_GOAL = 1.8


def fly(folder: Path, samples: int, workers: int | None) -> tuple[float, int]:
    """Wall time [s] of a fresh campaign of `samples` flights, and the flights completed."""
    file = folder / f"bench-{samples}.toml"
    file.write_text(CAMPAIGN.format(samples=samples, duration_s=20.0), encoding="utf-8")
    out = Path(tempfile.mkdtemp(dir=folder, prefix="run-"))
    start = time.perf_counter()
    request = CampaignRequest(file, out, workers=workers, report=False)
    outcome = run_campaign(request, stream=io.StringIO())
    return time.perf_counter() - start, outcome.statuses.get("completed", 0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flights", type=int, default=1000)
    parser.add_argument("--scaling-flights", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadcosim-bench-campaign-") as name:
        folder = Path(name)
        fly(folder, 2, 1)  # warm-up: FMU, fuzzy table
        big_s, completed = fly(folder, args.flights, None)
        times: dict[int, list[float]] = {1: [], 2: []}
        for _ in range(args.rounds):
            for workers in (1, 2):
                times[workers].append(fly(folder, args.scaling_flights, workers)[0])
    one, two = statistics.median(times[1]), statistics.median(times[2])
    speedup = one / two
    per_flight_s = big_s / args.flights
    tables = [
        {
            "title": f"{args.flights} × 20 s flights, parallel controller, continuous wind, "
            "every core",
            "columns": ["flights", "completed", "wall", "flights/s", "× real time"],
            "rows": [
                [
                    args.flights,
                    completed,
                    f"{big_s:.1f} s",
                    f"{1 / per_flight_s:.1f}",
                    f"{20.0 / per_flight_s:.0f}",
                ]
            ],  # fmt: skip
        },
        {
            "title": f"{args.scaling_flights} flights, 1 vs 2 local workers, {args.rounds} "
            "interleaved rounds: median (min–max)",
            "columns": ["workers", "wall", "speed-up"],
            "rows": [
                [1, spread_text(times[1], 2, "s"), "1.00"],
                [2, spread_text(times[2], 2, "s"), f"{speedup:.2f}"],
            ],
        },
    ]
    goals = [
        goal("flights that completed", completed, args.flights, f"{completed}", lower=False),
        goal(
            f"{args.flights} × 20 s parallel flights, wall [s]",
            big_s,
            FLIGHTS_GOAL_S,
            f"{big_s:.1f} s",
        ),  # fmt: skip
        goal(
            "speed-up from 1 to 2 local workers",
            speedup,
            SPEEDUP_GOAL,
            f"{speedup:.2f}",
            lower=False,
        ),  # fmt: skip
    ]
    print_report(tables, goals)
    write_results(
        "campaign",
        {
            "rounds": args.rounds,
            "tables": tables,
            "goals": goals,
            "times_s": times,
            "big_campaign_s": big_s,
        },  # fmt: skip
    )


if __name__ == "__main__":
    main()
