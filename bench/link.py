"""Benchmark: the MAVLink/UDP loop-in against in-process, and real-time latency by rate.

Run: python bench/link.py [--rounds R] [--controller NAME] [--steps N]. Prints a table and
writes bench/results/link.json. python bench/link.py --series 20 [--series-seconds 3] runs only
part 3 and writes bench/results/link_series.json.

1. Speed: the 20 s figure-8 in-process (the default compiled step, and the Python step) and
   in lockstep (controller in its own process, real UDP on loopback), lockstep with both sides
   busy-polling (the default) with the compiled codec and with the Python one, and with both
   blocking in recvfrom; and a bare UDP ping-pong between two Python processes
   (udp_pingpong.py), both ways. The real-time factor is taken over the flight loop (first to
   last step), so the one-off cost of spawning the controller process (reported apart) is left
   out. The lockstep floor of a round is its in-process step plus its ping-pong round trip;
   floor ÷ lockstep step is the share of a lockstep step the link cannot remove. Medians over
   rounds, everything interleaved round by round so machine load hits all alike.
2. Latency: real-time flights of N steps (default 2,000) at 100, 250 and 1000 Hz:
   state->actuator latency percentiles, deadline misses, tick jitter, TIMESYNC RTT.
3. Series (--series N): N lockstep then N real-time figure-8 flights of --series-seconds in a
   row against one `quadcosim controller --listen` process (each flight a session); every one
   must complete, the lockstep ones bit-identical to a fresh run (its own spawned controller).
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import json
import os
import select
import subprocess
import time
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
from bench_results import goal, print_report, spread, spread_text, write_results
from udp_pingpong import WAITS, round_trip_us

from quadcosim.link.flight_controller.process_options import READY_PREFIX, SUMMARY_PREFIX
from quadcosim.link.simulator.spawn import controller_command
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire.step_codec import CODEC_ENV_VAR, PYTHON_CODEC
from quadcosim.link.wire.step_codec import load_library as load_codec
from quadcosim.registry import PYTHON_STEP
from quadcosim.scenarios.experiments.latency import scenario_at_rate
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.metrics import rmse_composite_m
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

RATES_HZ = (100.0, 250.0, 1000.0)
BLOCKING = LinkTiming(spin_s=0.0, controller_spin_s=0.0)
"""Both sides block in recvfrom instead of busy-polling first."""
SPEED_KINDS = {"inproc": ("inproc", None), "inproc-python": ("inproc", None),
               "lockstep": ("lockstep", None), "lockstep-python-step": ("lockstep", None),
               "lockstep-python-codec": ("lockstep", None),
               "lockstep-block": ("lockstep", BLOCKING)}  # fmt: skip
"""Name -> (transport, timing). inproc flies the default (compiled) step, inproc-python the
Python reference step; lockstep's controller process the compiled controllers (pid, parallel:
controller/compiled_stepper.py), lockstep-python-step its Python controllers (--step python);
lockstep-python-codec both link sides with the Python codec (QUADCOSIM_LINK_CODEC=python), the
others with the compiled one (link/wire/step_codec.py)."""


@contextmanager
def variant(name: str, scenario):
    """The scenario and environment of SPEED_KINDS' name, for the flight inside the block."""
    if name in ("inproc-python", "lockstep-python-step"):
        yield scenario.with_step(PYTHON_STEP)
        return
    if name != "lockstep-python-codec":
        yield scenario
        return
    os.environ[CODEC_ENV_VAR] = PYTHON_CODEC  # this process and the controller it spawns
    load_codec.cache_clear()
    try:
        yield scenario
    finally:
        del os.environ[CODEC_ENV_VAR]
        load_codec.cache_clear()


def fly(kind: str, controller: str, scenario, endpoint: str | None = None, timing=None) -> dict:
    """One flight (against the controller at endpoint, else a spawned one); loop wall time from
    the first to the last step callback. timing: the link's LinkTiming (None: the default)."""
    marks: list[tuple[int, float]] = []
    options = TransportOptions(controller_endpoint=endpoint, controller_step=scenario.step)
    if timing is not None:
        options = replace(options, timing=timing)
    transport = make_transport(kind, controller, controller_config(scenario), options)
    start = time.perf_counter()
    record = simulate(
        scenario, transport, progress=lambda k, n: marks.append((k, time.perf_counter()))
    )
    # steps between the first and the last report: the compiled step reports once a chunk
    steps = marks[-1][0] - marks[0][0]
    loop_s = marks[-1][1] - marks[0][1]
    flown_s = steps * scenario.control_period_s
    out = {
        "kind": kind,
        "status": record.status,
        "steps": record.completed_steps,
        "rmse_m": rmse_composite_m(record.position_m - record.reference_m),
        "loop_s": loop_s,
        "realtime_factor": flown_s / loop_s,
        "step_us": loop_s / steps * 1e6,
        "startup_s": marks[0][1] - start,
        "position_m": record.position_m,
        "controller_ms_per_step": float(np.nanmean(record.controller_ms)),
        "controller_ms_p99": float(np.nanpercentile(record.controller_ms, 99)),
    }
    if kind != "inproc":
        report = transport.report()
        out["report"] = {
            key: report[key]
            for key in (
                "state_to_actuator_latency_ms",
                "tick_jitter_ms",
                "timesync_rtt_ms",
                "clock_offset_ms",
                "deadline_misses",
                "packets",
                "internals_missing",
                "session",
            )
        }
    return out


def series(controller: str, flights: int, seconds: float) -> dict:
    """Part 3: flights in a row against one listening controller (see module doc)."""
    scenario = load_scenario("figure8").with_duration(seconds)
    fresh = fly("lockstep", controller, scenario)
    process = subprocess.Popen(
        controller_command(["--controller", controller, "--listen", "127.0.0.1:0"]),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    ready, _, _ = select.select([process.stdout], [], [], 60.0)
    line = process.stdout.readline() if ready else ""
    if not line.startswith(READY_PREFIX):
        process.kill()
        raise SystemExit(f"the listening controller did not start: {line!r}")
    endpoint = line[len(READY_PREFIX) :].strip()
    rows = []
    try:
        for kind in ("lockstep", "realtime"):
            for index in range(flights):
                flight = fly(kind, controller, scenario, endpoint)
                report = flight["report"]
                rows.append(
                    {
                        "kind": kind,
                        "flight": index,
                        "status": flight["status"],
                        "steps": flight["steps"],
                        "identical_to_fresh": bool(
                            np.array_equal(flight["position_m"], fresh["position_m"])
                        ),
                        "rmse_m": flight["rmse_m"],
                        "startup_s": flight["startup_s"],
                        "deadline_misses": report["deadline_misses"],
                        "lost": report["packets"]["lost"],
                        "session": report["session"]["result"],
                    }
                )
    finally:
        process.terminate()
        _, stderr = process.communicate(timeout=20)
    summary = next(
        (
            json.loads(x[len(SUMMARY_PREFIX) :])
            for x in stderr.splitlines()
            if x.startswith(SUMMARY_PREFIX)
        ),
        None,
    )
    return {"controller": controller, "seconds": seconds, "flights": rows, "summary": summary}


def print_series(result: dict) -> None:
    rows = result["flights"]
    print(f"series: {len(rows)} flights of {result['seconds']:g} s against one controller")
    print(f"{'kind':9s} {'#':>3s} {'status':10s} {'identical':>9s} {'misses':>7s} {'lost':>5s}")
    for row in rows:
        same = "yes" if row["identical_to_fresh"] else "no"
        print(
            f"{row['kind']:9s} {row['flight']:3d} {row['status']:10s} {same:>9s} "
            f"{row['deadline_misses']:7d} {row['lost']:5d}"
        )
    done = sum(row["status"] == "completed" for row in rows)
    same = sum(row["identical_to_fresh"] for row in rows if row["kind"] == "lockstep")
    lockstep = sum(row["kind"] == "lockstep" for row in rows)
    print(f"completed {done}/{len(rows)}; lockstep identical to a fresh run {same}/{lockstep}")


def speed(controller: str, rounds: int) -> dict[str, list[dict]]:
    """Part 1: the flights of SPEED_KINDS and the ping-pongs, interleaved round by round."""
    scenario = load_scenario("figure8")
    runs: dict[str, list[dict]] = {kind: [] for kind in SPEED_KINDS}
    runs.update({f"ping-pong {wait}": [] for wait in WAITS})
    fly("inproc", controller, scenario)  # warm-up: FMU, fuzzy table, imports
    for _ in range(rounds):
        for name, (kind, timing) in SPEED_KINDS.items():
            with variant(name, scenario) as flown:
                runs[name].append(fly(kind, controller, flown, timing=timing))
        for wait in WAITS:
            runs[f"ping-pong {wait}"].append({"step_us": round_trip_us(scenario.steps, wait)})
    return runs


def speed_table(runs: dict[str, list[dict]], controller: str) -> tuple[dict, list[dict]]:
    step = {kind: [f["step_us"] for f in flights] for kind, flights in runs.items()}
    factors = {kind: [f["realtime_factor"] for f in runs[kind]] for kind in SPEED_KINDS}
    ratios = [
        lock / inproc for lock, inproc in zip(factors["lockstep"], factors["inproc"], strict=True)
    ]
    floor = {  # per round: in-process step + ping-pong, over the lockstep step
        lock: [(inproc + ping) / steps for inproc, ping, steps in
               zip(step["inproc"], step[f"ping-pong {wait}"], step[lock], strict=True)]
        for lock, wait in (("lockstep", "spin"), ("lockstep-python-step", "spin"),
                           ("lockstep-python-codec", "spin"), ("lockstep-block", "block"))
    }  # fmt: skip
    python_floor = [(inproc + ping) / steps for inproc, ping, steps in
                    zip(step["inproc-python"], step["ping-pong spin"], step["lockstep"],
                        strict=True)]  # fmt: skip
    codec_ratio = [c / p for c, p in zip(step["lockstep"], step["lockstep-python-codec"],
                                          strict=True)]  # fmt: skip
    step_ratio = [c / p for c, p in zip(step["lockstep"], step["lockstep-python-step"],
                                         strict=True)]  # fmt: skip
    lockstep, inproc = runs["lockstep"][-1], runs["inproc"][-1]
    difference_m = float(np.max(np.abs(lockstep["position_m"] - inproc["position_m"])))
    rows = []
    for kind, flights in runs.items():
        flown = kind in SPEED_KINDS
        rows.append(
            [kind, spread_text(step[kind], 1),
             spread_text(factors[kind], 1) if flown else "",
             spread_text([f["startup_s"] for f in flights], 2) if flown else "",
             spread_text(floor[kind], 2) if kind in floor else ""]
        )  # fmt: skip
    table = {
        "title": f"figure-8 20 s, {controller}, {len(ratios)} interleaved rounds: median "
        f"(min–max); lockstep ÷ in-process of the same round {spread_text(ratios, 2)}; largest "
        f"position difference lockstep vs in-process {difference_m:.1e} m; lockstep step with "
        f"the compiled codec ÷ with the Python codec, same round {spread_text(codec_ratio, 2)}; "
        "with the compiled controllers ÷ with the Python ones, same round "
        f"{spread_text(step_ratio, 2)}; "
        "floor with the Python in-process step ÷ lockstep step "
        f"{spread_text(python_floor, 2)}; ping-pong: one round trip between two Python "
        "processes (udp_pingpong.py)",
        "columns": [
            "transport",
            "µs per step (round trip)",
            "× real time (flight loop)",
            "start-up s (spawn, connect)",
            "floor ÷ step",
        ],  # fmt: skip
        "rows": rows,
    }
    goals = [
        goal("lockstep floor (in-process step + ping-pong) ÷ lockstep step, same round",
             spread(floor["lockstep"])["median"], 0.7, spread_text(floor["lockstep"], 2),
             lower=False),
        goal("lockstep ÷ in-process, same round", spread(ratios)["median"], 0.35,
             spread_text(ratios, 2), lower=False),
        goal("lockstep × real time", spread(factors["lockstep"])["median"], 60.0,
             spread_text(factors["lockstep"], 1), lower=False),
    ]  # fmt: skip
    return table, goals


def latency_table(rows: list[dict], controller: str, steps: int) -> tuple[dict, list[dict]]:
    cells = []
    for row in rows:
        lat = row["state_to_actuator_latency_ms"]
        cells.append(
            [f"{row['rate_hz']:.0f}", f"{lat['p50']:.3f}", f"{lat['p99']:.3f}", f"{lat['max']:.3f}",
             row["deadline_misses"], f"{row['tick_jitter_ms']['p99']:.3f}",
             f"{row['timesync_rtt_ms']['p50']:.3f}", row["packets"]["lost"]]
        )  # fmt: skip
    table = {
        "title": f"real time, {controller}, {steps} steps per rate (one flight each)",
        "columns": [
            "rate Hz",
            "p50 ms",
            "p99 ms",
            "max ms",
            "misses",
            "jitter p99 ms",
            "RTT p50 ms",
            "lost",
        ],  # fmt: skip
        "rows": cells,
    }
    at_100 = next(row for row in rows if row["rate_hz"] == 100.0)
    p99 = at_100["state_to_actuator_latency_ms"]["p99"]
    goals = [
        goal("real time 100 Hz: state -> actuator p99 [ms]", p99, 1.0, f"{p99:.3f} ms"),
        goal("real time 100 Hz: deadline misses", at_100["deadline_misses"], 0,
             str(at_100["deadline_misses"])),
    ]  # fmt: skip
    return table, goals


def latency(controller: str, steps: int) -> list[dict]:
    rows = []
    for rate in RATES_HZ:
        scenario = scenario_at_rate(load_scenario("figure8").with_duration(steps / rate), rate)
        flight = fly("realtime", controller, scenario)
        rows.append(
            {
                "rate_hz": rate,
                "steps": flight["steps"],
                "status": flight["status"],
                "rmse_m": flight["rmse_m"],
                "controller_ms_p99": flight["controller_ms_p99"],
                **flight["report"],
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--controller", default="parallel")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--series", type=int, default=0, metavar="N", help="run part 3 only")
    parser.add_argument("--series-seconds", type=float, default=3.0)
    parser.add_argument(
        "--speed-only", action="store_true", help="part 1 only; prints, writes nothing"
    )
    args = parser.parse_args()
    if args.series > 0:
        result = series(args.controller, args.series, args.series_seconds)
        print_series(result)
        write_results("link_series", result)
        return
    runs = speed(args.controller, args.rounds)
    if args.speed_only:
        table, goals = speed_table(runs, args.controller)
        print_report([table], goals)
        return
    rows = latency(args.controller, args.steps)
    speed_tab, speed_goals = speed_table(runs, args.controller)
    latency_tab, latency_goals = latency_table(rows, args.controller, args.steps)
    tables, goals = [speed_tab, latency_tab], speed_goals + latency_goals
    print_report(tables, goals)
    meta = {"rounds": args.rounds, "controller": args.controller}
    write_results("link", {"meta": meta, "tables": tables, "goals": goals, "realtime": rows})


if __name__ == "__main__":
    main()
