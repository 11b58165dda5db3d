"""Benchmark: the link's per-step message work, the Python codec against the compiled one.

Run: python bench/step_codec.py [--rounds R]. Prints two tables and writes
bench/results/step_codec.json.

1. Each of the six pieces of a lockstep step's link work (the
simulator builds and frames ODOMETRY and the next setpoint row, the controller reads both
datagrams and builds and frames its answer, the simulator reads the answer) is timed in this one
process, each round best of 7 repeats of 2,000 calls, the Python codec and the compiled one
(link/wire/step_codec.py) interleaved round by round. In-process and CPU-bound, so a loaded
machine moves it far less than a lockstep flight, whose wall time waits on the scheduler.
2. The CPU time per step each process of a lockstep figure-8 flight (parallel controller) spends,
   both sides blocking in recvfrom (no busy-poll, so CPU time is work, not waiting), with either
   codec on both sides, interleaved: the simulator's from its process clock, the controller's
   from its /proc/PID/schedstat, first to last step.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import os
import time
import timeit
from pathlib import Path

import numpy as np
from bench_results import print_report, spread, spread_text, write_results

from quadcosim.contract import Command, VehicleState
from quadcosim.link.flight_controller.controller_process import CONTROLLER_ACCEPTS
from quadcosim.link.simulator.sim_link import SIMULATOR_ACCEPTS
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.wire import codec, setpoints, step_codec
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

CALLS, REPEATS = 2000, 7
CODECS = ("python", "compiled")
BLOCKING = LinkTiming(spin_s=0.0, controller_spin_s=0.0)


def _cpu_ns(pid: int) -> int:
    """CPU time a process's main thread has run [ns] (/proc/PID/schedstat's first field)."""
    return int(Path(f"/proc/{pid}/schedstat").read_text().split()[0])


def flight_cpu(compiled: bool) -> tuple[float, float]:
    """(simulator, controller) CPU µs per step of one blocking lockstep flight, both sides
    with the compiled codec or both with the Python one (QUADCOSIM_LINK_CODEC)."""
    if not compiled:
        os.environ[step_codec.CODEC_ENV_VAR] = step_codec.PYTHON_CODEC
    step_codec.load_library.cache_clear()
    try:
        scenario = load_scenario("figure8")
        options = TransportOptions(timing=BLOCKING)
        transport = make_transport("lockstep", "parallel", controller_config(scenario), options)
        marks: list[tuple[int, float, int]] = []

        def progress(k: int, n: int) -> None:
            marks.append((k, time.process_time(), _cpu_ns(transport.child.pid)))

        simulate(scenario, transport, progress=progress)
    finally:
        os.environ.pop(step_codec.CODEC_ENV_VAR, None)
        step_codec.load_library.cache_clear()
    (k0, sim0, ctl0), (k1, sim1, ctl1) = marks[1], marks[-1]
    return (sim1 - sim0) / (k1 - k0) * 1e6, (ctl1 - ctl0) / (k1 - k0) / 1e3


def pieces(compiled: bool) -> dict:
    """Name -> the call that does that piece of a step's link work with this codec."""
    rng = np.random.default_rng(1)
    state = VehicleState(*(rng.normal(size=3) for _ in range(4)))
    row = setpoints.Setpoint(0.02, np.ones(3), np.ones(3), np.ones(3), 0.3, 0.1)
    command = Command(np.array([10.0, 0.1, 0.1, 0.01]), 0.5, True, 1.2, (1.0, 2.0, 3.0))
    controls = codec.ActuatorControls(10_000, np.full(4, 0.5), True)
    internals = codec.ControllerInternals(10_000, command, 0.02)
    sim = MavlinkEndpoint(
        codec.SIMULATOR, codec.CONTROLLER.system_id, accept_types=SIMULATOR_ACCEPTS,
        compiled=compiled,
    )  # fmt: skip
    ctl = MavlinkEndpoint(
        codec.CONTROLLER, codec.SIMULATOR.system_id, accept_types=CONTROLLER_ACCEPTS,
        compiled=compiled,
    )  # fmt: skip
    odometry = sim.encode(codec.odometry_wire(10_000, state))
    setpoint = sim.encode(setpoints.setpoint_wire(row, codec.CONTROLLER))

    def answer() -> bytes:
        return b"".join(
            ctl.encode(m)
            for m in (
                codec.actuator_wire(controls, compiled=compiled),
                codec.internals_wire(internals, compiled=compiled),
            )
        )

    answered = answer()
    return {
        "simulator: ODOMETRY built and framed": lambda: sim.encode(
            codec.odometry_wire(10_000, state, compiled=compiled)
        ),
        "simulator: setpoint row built and framed": lambda: sim.encode(
            setpoints.setpoint_wire(row, codec.CONTROLLER, compiled=compiled)
        ),
        "controller: ODOMETRY datagram read": lambda: ctl.decode(odometry),
        "controller: setpoint datagram read": lambda: ctl.decode(setpoint),
        "controller: answer built and framed": answer,
        "simulator: answer datagram read": lambda: sim.decode(answered),
    }


def measure(rounds: int) -> dict[str, dict[str, list[float]]]:
    """µs per call of every piece, per codec, one value per round (best of REPEATS)."""
    runs = {name: {"python": [], "compiled": []} for name in pieces(False)}
    calls = {"python": pieces(False), "compiled": pieces(True)}
    for _ in range(rounds):
        for codec_name, named in calls.items():
            for name, call in named.items():
                best = min(timeit.repeat(call, number=CALLS, repeat=REPEATS)) / CALLS
                runs[name][codec_name].append(best * 1e6)
    return runs


def _row(name: str, by_codec: dict[str, list[float]], digits: int) -> list[str]:
    """name, both codecs' spreads and compiled ÷ Python per round."""
    python, compiled = by_codec["python"], by_codec["compiled"]
    ratio = [c / p for c, p in zip(compiled, python, strict=True)]
    return [name, spread_text(python, digits), spread_text(compiled, digits), spread_text(ratio, 2)]


def table(runs: dict[str, dict[str, list[float]]], rounds: int) -> dict:
    rows = []
    totals = {"python": [0.0] * rounds, "compiled": [0.0] * rounds}
    for name, by_codec in runs.items():
        rows.append(_row(name, by_codec, 2))
        for codec_name, total in totals.items():
            total[:] = [t + v for t, v in zip(total, by_codec[codec_name], strict=True)]
    rows.append(_row("a step in all", totals, 1))
    saved = spread([p - c for p, c in zip(totals["python"], totals["compiled"], strict=True)])
    return {
        "title": f"a lockstep step's link work, {rounds} interleaved rounds (each best of "
        f"{REPEATS} × {CALLS:,} calls), µs per call: median (min–max); the compiled codec saves "
        f"{saved['median']:.1f} µs a step",
        "columns": ["piece", "Python codec µs", "compiled codec µs", "compiled ÷ Python"],
        "rows": rows,
    }


def flight_table(rounds: int) -> dict:
    cpu = {side: {name: [] for name in CODECS} for side in ("simulator", "controller")}
    for _ in range(rounds):
        for name in CODECS:
            sim_us, ctl_us = flight_cpu(name == "compiled")
            cpu["simulator"][name].append(sim_us)
            cpu["controller"][name].append(ctl_us)
    rows = [_row(side, by_codec, 1) for side, by_codec in cpu.items()]
    return {
        "title": f"CPU µs per step of each process, lockstep figure-8 20 s, parallel, both sides "
        f"blocking, {rounds} interleaved rounds: median (min–max)",
        "columns": ["process", "Python codec", "compiled codec", "compiled ÷ Python"],
        "rows": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    if step_codec.load_library() is None:
        raise SystemExit("the compiled codec is not available here: nothing to compare")
    tables = [table(measure(args.rounds), args.rounds), flight_table(args.rounds)]
    print_report(tables, [])
    write_results("step_codec", {"meta": {"rounds": args.rounds}, "tables": tables})


if __name__ == "__main__":
    main()
