"""Benchmark: Betaflight SITL in the loop, lockstep and real time — accuracy, reproducibility,
wall time, the real-time link's misses and latency.

Run: python bench/firmware.py [--rounds R] (needs `quadcosim firmware build betaflight`, both
variants). Each round flies, interleaved so load on the machine hits them alike:
betaflight-pid on a 10 s hover and on the paper's 20 s figure-8, betaflight-mpc on the
figure-8, the in-process PID on the figure-8 for the speed it is measured against, and
betaflight-pid on the figure-8 in real time (the firmware free-running). The firmware's wall
time includes its start, configuration and arming. Whether every round's trajectory is the same
bit for bit is a column (not asked of real time). Prints the tables and the goals (the issue's),
writes bench/results/firmware.json. Real time shares the machine: the load average is recorded.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import time

import numpy as np
from bench_results import goal, print_report, spread, spread_text, write_results

from quadcosim.registry import INPROC, LOCKSTEP, REALTIME
from quadcosim.scenarios.executor.flight_worker import run_flight
from quadcosim.scenarios.spec.scenario import load_scenario

CASES = (
    ("hover", 10.0, "betaflight-pid", LOCKSTEP),
    ("figure8", 20.0, "betaflight-pid", LOCKSTEP),
    ("figure8", 20.0, "betaflight-mpc", LOCKSTEP),
    ("figure8", 20.0, "pid", INPROC),
    ("figure8", 20.0, "betaflight-pid", REALTIME),
)
"""(scenario, duration [s], controller, transport), in the order of a round."""
SETTLE_S = 2.0
HOVER_BOUND_M = 0.05
FIGURE8_RMSE_M = 0.15
PERCENTS = ("p50", "p95", "p99", "max")
REALTIME_RMSE_RATIO = 2.0
"""The issue's goal: real time's RMSE within 2x of lockstep's."""


def fly(scenario: str, duration_s: float, controller: str, transport: str) -> dict:
    flown = load_scenario(scenario).with_duration(duration_s)
    started = time.perf_counter()
    result = run_flight(flown, controller, transport=transport)
    wall_s = time.perf_counter() - started
    record = result.record
    steps = record.completed_steps
    position = np.asarray(record.position_m)[:steps]
    error = np.linalg.norm(position - np.asarray(record.reference_m)[:steps], axis=1)
    settled = error[np.asarray(record.time_s)[:steps] >= SETTLE_S]
    timing = result.timing or {}
    return {
        "status": result.status,
        "rmse_m": result.metrics["rmse_m"],
        "rmse_settled_m": result.metrics["rmse_settled_m"],
        "norm_rmse_m": float(np.sqrt(np.mean(error**2))),
        "settled_max_m": float(settled.max()),
        "wall_s": wall_s,
        "answer_ms_median": timing.get("answer_ms_median", float("nan")),
        "timing": timing,
        "position": position,
    }


def realtime_table(flown: list[dict]) -> dict:
    """One row per real-time round: status, RMSE, misses, lateness and latency (ms)."""
    rows = []
    for number, run in enumerate(flown, 1):
        timing = run["timing"]
        ticks = max(timing.get("flight_ticks", 0), 1)
        misses, late = timing.get("motor_misses", 0), timing.get("late_packets", 0)
        nan = float("nan")
        latency = [timing.get("state_to_motor_latency_ms", {}).get(k, nan) for k in PERCENTS]
        jitter = [timing.get("tick_jitter_ms", {}).get(k, nan) for k in ("p50", "p99")]
        rows.append(
            [
                str(number),
                run["status"],
                f"{run['rmse_m']:.3f}",
                f"{run['rmse_settled_m']:.3f}",
                str(timing.get("packets_to_arm", "–")),
                f"{misses} ({100 * misses / ticks:.1f} %)",
                f"{late} ({100 * late / ticks:.1f} %)",
                " / ".join(f"{v:.2f}" for v in jitter),
                " / ".join(f"{v:.2f}" for v in latency),
            ]
        )
    return {
        "title": "figure-8 20 s, betaflight-pid, real time (the firmware free-running), each "
        "round: misses are ticks whose state packet got no motor packet by the next tick (the "
        "last outputs kept), late a state packet sent over a period after its tick; latency from "
        "a state packet to the motor packet after it",
        "columns": [
            "round",
            "status",
            "RMSE m",
            "settled m",
            "ticks to arm",
            "misses",
            "late packets",
            "tick lateness ms p50 / p99",
            "latency ms p50 / p95 / p99 / max",
        ],
        "rows": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    fly("hover", 3.0, "pid", INPROC)  # warm-up: FMU build, fuzzy table, imports
    runs: dict[tuple, list[dict]] = {case: [] for case in CASES}
    for _ in range(args.rounds):
        for case in CASES:
            runs[case].append(fly(*case))
    rows = []
    for case, flown in runs.items():
        scenario, duration_s, controller, transport = case
        first = flown[0]
        same = all(np.array_equal(r["position"], first["position"]) for r in flown[1:])
        bit_identical = "–" if transport == REALTIME else ("yes" if same else "**no**")
        walls = [r["wall_s"] for r in flown]
        answers = [r["answer_ms_median"] for r in flown]
        rows.append(
            [
                f"{scenario} {duration_s:g} s",
                f"{controller} ({transport})",
                "/".join(sorted({r["status"] for r in flown})),
                f"{first['rmse_m']:.3f}",
                f"{first['rmse_settled_m']:.3f}",
                f"{first['norm_rmse_m']:.3f}",
                f"{first['settled_max_m']:.3f}",
                bit_identical,
                spread_text(walls, 1),
                spread_text([duration_s / w for w in walls], 2),
                "–" if np.isnan(answers).all() else spread_text(answers, 3),
            ]
        )
    columns = ["flight", "controller", "status", "RMSE m", "settled m", "RMSE of |e| m",
               "max |e| after 2 s m", "rounds bit-identical", "wall s", "× real time",
               "answer ms (median)"]  # fmt: skip
    tables = [
        {
            "title": f"{args.rounds} interleaved rounds: median (min–max). RMSE and settled "
            "(after 2 s): the bench's composite RMSE, as compare's table (the 3-D error norm's "
            "RMS / sqrt 3); RMSE of |e|: the 3-D norm's RMS; the firmware's wall time includes "
            "its start, configuration and arming",
            "columns": columns,
            "rows": rows,
        }
    ]
    realtime = runs[CASES[4]]
    tables.append(realtime_table(realtime))
    hover = runs[CASES[0]]
    figure8 = runs[CASES[1]]
    identical = all(
        np.array_equal(r["position"], flown[0]["position"])
        for case, flown in runs.items()
        if case[3] != REALTIME
        for r in flown[1:]
    )
    realtime_ratio = [r["rmse_m"] / figure8[0]["rmse_m"] for r in realtime]
    goals = [
        goal(
            "hover 10 s, lockstep: max error after 2 s [m]",
            hover[0]["settled_max_m"],
            HOVER_BOUND_M,
            f"{hover[0]['settled_max_m']:.3f}",
        ),
        goal(
            "figure-8 20 s, lockstep, betaflight-pid: RMSE [m] (compare's)",
            figure8[0]["rmse_m"],
            FIGURE8_RMSE_M,
            f"{figure8[0]['rmse_m']:.3f}",
        ),
        goal(
            "figure-8 20 s, real time, betaflight-pid: RMSE / lockstep's (worst round)",
            max(realtime_ratio),
            REALTIME_RMSE_RATIO,
            f"{max(realtime_ratio):.2f} ({', '.join(r['status'] for r in realtime)})",
        ),
        {
            "what": "lockstep flights of the same scenario",
            "target": "identical",
            "measured": "bit-identical" if identical else "differ",
            "met": identical,
        },
    ]
    wall = spread([r["wall_s"] for r in hover])["median"]
    print_report(tables, goals)
    print(f"\n10 s hover in {wall:.1f} s of wall time")
    write_results("firmware", {"rounds": args.rounds, "tables": tables, "goals": goals})


if __name__ == "__main__":
    main()
