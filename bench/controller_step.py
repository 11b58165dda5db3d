"""Benchmark: the cost of one controller step, update() alone, per controller, and OSQP's calls.

Run: python bench/controller_step.py [--rounds R] [--scenario NAME] [--baseline DIR]
Prints two tables and writes bench/results/controller_step.json.

Method: each controller flies the scenario once in-process (closed loop, this checkout); then
its recorded states and reference previews are replayed open loop into a fresh controller, and
every update() call is timed (time.perf_counter_ns), without plant, mixer or recording. The
replay is the flight's exact input sequence, so the controller does the flight's work (the same
solves, the same event-trigger decisions); each round checks that it reproduces the flight's
commands bit for bit. The replays run in a worker process (one per controller package). A
round replays every controller once, in a rotating order, so load on the machine hits them
alike; a round's number is its mean µs per update(), and the table gives the median, min and
max over rounds (and the median over rounds of each round's per-step p50, p99).

--baseline DIR: also time the controller package in DIR (e.g. /tmp/old/controller after `git
worktree add /tmp/old HEAD`) on the same recordings, in a second worker: for each controller
in each round the two workers take turns, alternately first, so the before/after numbers come
from one run, interleaved replay by replay.

OSQP table: the QPs of the MPC controller's flight, solved in order by two fresh solvers each
round (alternately first): through the osqp.OSQP wrapper (update(q=...), solve()) and through
its extension solver (update_data_vec, solve, as LinearMpc.solve calls it; both taken from a
LinearMpc's private attributes). The C solve is timed alone inside the second path; each path's
overhead is its time per solve minus the C solve (the wrapper's: minus the median C solve).
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_results import goal, print_report, spread_text, write_results

from quadcosim.registry import CONTROLLER_NAMES

RECORDED_FIELDS = ("time_s", "position_m", "velocity_m_s", "euler_rad", "body_rates_rad_s")
WARMUP_STEPS = 200
"""Untimed replayed steps, into another controller of the same kind, before each timed replay."""
NS_PER_US = 1_000


def record_flights(scenario_name: str, path: Path) -> None:
    """Fly every controller on the scenario; save each flight's states and commands to `path`."""
    from quadcosim.scenarios.experiments.run import run_flight
    from quadcosim.scenarios.spec.scenario import load_scenario

    arrays = {}
    for name in CONTROLLER_NAMES:
        record = run_flight(load_scenario(scenario_name), name).record
        if record.status != "completed":
            raise RuntimeError(f"{name} on {scenario_name}: {record.status}: {record.message}")
        for field in (*RECORDED_FIELDS, "thrust_torque", "mpc_triggered"):
            arrays[f"{name}/{field}"] = getattr(record, field)
    np.savez(path, scenario=np.array(scenario_name), **arrays)


class Replay:
    """One controller's recorded flight: the (t, state, preview) of every step, and what the
    controller commanded at each."""

    def __init__(self, recording: dict[str, np.ndarray], name: str) -> None:
        from quadcosim.contract import VehicleState
        from quadcosim.scenarios.flight.fly import controller_config
        from quadcosim.scenarios.flight.simulate import preview_at, reference_table
        from quadcosim.scenarios.spec.scenario import load_scenario

        scenario = load_scenario(str(recording["scenario"]))
        self.config = controller_config(scenario)
        rows = self.config.preview_steps
        table = reference_table(scenario, rows)
        time_s = recording[f"{name}/time_s"]
        states = [recording[f"{name}/{field}"] for field in RECORDED_FIELDS[1:]]
        self.steps = [
            (float(t), VehicleState(*(s[k] for s in states)), preview_at(table, k, rows))
            for k, t in enumerate(time_s)
        ]
        self.thrust_torque = recording[f"{name}/thrust_torque"]


def time_controller(name: str, replay: Replay) -> dict[str, float]:
    """Replay the flight into a fresh controller; µs per update() (mean, p50, p99)."""
    from quadcosim.controller.factory import make_controller

    warmup = make_controller(name, replay.config)  # warms the code paths, then is dropped
    warmup.reset()
    for t_s, state, preview in replay.steps[:WARMUP_STEPS]:
        warmup.update(t_s, state, preview)
    controller = make_controller(name, replay.config)
    controller.reset()
    clock = time.perf_counter_ns
    elapsed = np.empty(len(replay.steps))
    commands = np.empty(replay.thrust_torque.shape)
    for k, (t_s, state, preview) in enumerate(replay.steps):
        start = clock()
        command = controller.update(t_s, state, preview)
        elapsed[k] = clock() - start
        commands[k] = command.thrust_torque
    if not np.array_equal(commands, replay.thrust_torque):
        raise RuntimeError(f"{name}: the replay did not reproduce the flight's commands")
    us = elapsed / NS_PER_US
    return {
        "mean_us": float(us.mean()),
        "p50_us": float(np.percentile(us, 50)),
        "p99_us": float(np.percentile(us, 99)),
    }


def osqp_paths(replay: Replay, rounds: int) -> dict[str, float]:
    """Median µs per solve of the flight's QPs: the wrapper path, the extension path, C alone."""
    from quadcosim.controller.linear_model import reference_states, state_vector
    from quadcosim.controller.mpc import LinearMpc
    from quadcosim.controller.mpc_controller import MpcChannel

    channel = MpcChannel(replay.config)
    g, ts = replay.config.vehicle.gravity_m_s2, replay.config.control_period_s
    gradients = []
    for t_s, state, preview in replay.steps:
        ref = reference_states(preview, g, ts)
        gradients.append(channel.mpc.qp(state_vector(state), channel.last_input, ref).gradient)
        channel.plan(t_s, state, preview)
    clock = time.perf_counter_ns
    wrapper, extension, c_solve = [], [], []

    def through_wrapper() -> None:
        solver = LinearMpc(channel.mpc.model, replay.config.mpc)._solver  # an osqp.OSQP
        for q in gradients:
            start = clock()
            solver.update(q=q)
            result = solver.solve(raise_error=False)
            _ = result.info.status_val, result.info.iter, result.x
            wrapper.append(clock() - start)

    def through_extension() -> None:
        ext = LinearMpc(channel.mpc.model, replay.config.mpc)._step_solver
        for q in gradients:
            start = clock()
            ext.update_data_vec(q, None, None)
            c_start = clock()
            ext.solve()
            c_end = clock()
            info = ext.info
            _ = info.status_val, info.iter, ext.solution.x
            extension.append(clock() - start)
            c_solve.append(c_end - c_start)

    for k in range(rounds):  # alternately first
        for path in (through_wrapper, through_extension)[:: 1 if k % 2 == 0 else -1]:
            path()
    c_median = float(np.median(c_solve)) / NS_PER_US
    wrapper_us = float(np.median(wrapper)) / NS_PER_US
    extension_us = float(np.median(extension)) / NS_PER_US
    return {
        "qps": len(gradients),
        "c_solve_us": c_median,
        "wrapper_us": wrapper_us,
        "extension_us": extension_us,
        "wrapper_overhead_us": wrapper_us - c_median,
        "extension_overhead_us": float(np.median(np.subtract(extension, c_solve))) / NS_PER_US,
    }


def serve(recording_path: str, source: str) -> None:
    """Worker process: read "<controller>" lines on stdin, answer each with one JSON line of
    `time_controller` on that controller's replay; stop at the end of the input.

    source: a folder holding a controller package to time instead of this checkout's ('' for
    this checkout's); it replaces quadcosim.controller's search path before any of its modules
    is imported, so its modules import each other as usual.
    """
    if source:
        import quadcosim.controller

        quadcosim.controller.__path__[:] = [source]
    with np.load(recording_path) as data:
        recording = dict(data)
    replays = {name: Replay(recording, name) for name in CONTROLLER_NAMES}
    print("ready", flush=True)
    for line in sys.stdin:
        print(json.dumps(time_controller(line.strip(), replays[line.strip()])), flush=True)


class Worker:
    """A `serve` process for one controller package, kept for the whole benchmark."""

    def __init__(self, recording: Path, source: str) -> None:
        command = [sys.executable, __file__, "--serve", str(recording), "--source", source]
        self.label = source or "this checkout"
        self.process = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        self._read_line()  # "ready"

    def _read_line(self) -> str:
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError(f"benchmark worker for {self.label} ended (its stderr says why)")
        return line

    def time(self, name: str) -> dict[str, float]:
        """`time_controller` of controller `name`, in the worker."""
        self.process.stdin.write(name + "\n")
        self.process.stdin.flush()
        return json.loads(self._read_line())

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def run_rounds(workers: list[Worker], rounds: int) -> list[list[dict[str, dict[str, float]]]]:
    """Per worker, per round, per controller: `time_controller`'s numbers. Finely interleaved:
    in each round the controllers take turns in a rotating order, and for each controller the
    workers take turns, alternately first, so load on the machine hits them alike."""
    names = list(CONTROLLER_NAMES)
    results: list[list[dict[str, dict[str, float]]]] = [[] for _ in workers]
    for k in range(rounds):
        for per_worker in results:
            per_worker.append({})
        shift = k % len(names)
        for i, name in enumerate(names[shift:] + names[:shift]):
            order = list(enumerate(workers))
            for w, worker in order if (k + i) % 2 == 0 else order[::-1]:
                results[w][k][name] = worker.time(name)
    return results


def summarise(rounds: list[dict[str, dict[str, float]]], recording: dict) -> dict[str, dict]:
    """Per controller: mean µs per update over rounds (median, min, max), medians of p50/p99."""
    table = {}
    for name in CONTROLLER_NAMES:
        means = [r[name]["mean_us"] for r in rounds]
        table[name] = {
            "us_per_update_median": float(np.median(means)),
            "us_per_update_min": float(np.min(means)),
            "us_per_update_max": float(np.max(means)),
            "step_p50_us": float(np.median([r[name]["p50_us"] for r in rounds])),
            "step_p99_us": float(np.median([r[name]["p99_us"] for r in rounds])),
            "mpc_solves_per_step": float(recording[f"{name}/mpc_triggered"].mean()),
        }
    return table


def print_table(title: str, table: dict[str, dict], baseline: dict | None) -> None:
    print(title)
    header = f"{'controller':10s} {'median':>8s} {'min':>8s} {'max':>8s} {'p50':>8s} {'p99':>8s}"
    header += f" {'solves':>7s}"
    if baseline is not None:
        header += f" {'before':>8s} {'after/before':>13s}"
    print(header + "   (µs per update)")
    for name, row in table.items():
        line = f"{name:10s}" + "".join(
            f" {row[key]:8.1f}"
            for key in (
                "us_per_update_median",
                "us_per_update_min",
                "us_per_update_max",
                "step_p50_us",
                "step_p99_us",
            )
        )
        line += f" {row['mpc_solves_per_step']:7.3f}"
        if baseline is not None:
            before = baseline[name]["us_per_update_median"]
            line += f" {before:8.1f} {row['us_per_update_median'] / before:13.2f}"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--scenario", default="figure8")
    parser.add_argument("--baseline", default=None, help="a folder holding a controller package")
    parser.add_argument("--serve", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--source", default="", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve is not None:
        serve(args.serve, args.source)
        return
    baseline = str(Path(args.baseline).resolve()) if args.baseline else None
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "recording.npz"
        record_flights(args.scenario, path)
        with np.load(path) as data:
            recording = dict(data)
        workers = [Worker(path, "")] + ([Worker(path, baseline)] if baseline else [])
        try:
            per_worker = run_rounds(workers, args.rounds)
        finally:
            for worker in workers:
                worker.close()
        current_rounds = per_worker[0]
        baseline_rounds = per_worker[1] if baseline else []
        osqp = osqp_paths(Replay(recording, "mpc"), args.rounds)
    current = summarise(current_rounds, recording)
    before = summarise(baseline_rounds, recording) if baseline is not None else None
    title = f"{args.scenario}, update() replayed open loop, {args.rounds} rounds"
    print_table(title + ("" if baseline is None else " (this checkout)"), current, before)
    if before is not None:
        print_table(f"baseline {baseline}", before, None)
    print(
        f"OSQP per solve, {osqp['qps']} QPs of the mpc flight x {args.rounds} rounds (medians): "
        f"C solve {osqp['c_solve_us']:.1f} µs; wrapper update+solve {osqp['wrapper_us']:.1f} µs "
        f"(+{osqp['wrapper_overhead_us']:.1f}); extension {osqp['extension_us']:.1f} µs "
        f"(+{osqp['extension_overhead_us']:.1f})"
    )
    document = {
        "scenario": args.scenario,
        "rounds": args.rounds,
        "method": "each controller's recorded in-process flight replayed open loop into a "
        "fresh controller; update() timed per call; per round the mean, then median/min/max "
        "over rounds",
        "controllers": current,
        "osqp_per_solve_us": osqp,
    }
    if before is not None:
        document["baseline"] = {"source": baseline, "controllers": before}
    document["tables"] = [_table(title, current, before), _osqp_table(osqp, args.rounds)]
    parallel = [r["parallel"]["mean_us"] for r in current_rounds]
    document["goals"] = [
        goal("parallel controller update() [µs] (the step budget is 40 µs)",
             current["parallel"]["us_per_update_median"], PARALLEL_UPDATE_GOAL_US,
             spread_text(parallel, 1, "µs")),
        goal("OSQP call overhead around the C solve [µs]", osqp["extension_overhead_us"],
             OSQP_OVERHEAD_GOAL_US, f"{osqp['extension_overhead_us']:.1f} µs"),
    ]  # fmt: skip
    print_report([], document["goals"])
    write_results("controller_step", document)


PARALLEL_UPDATE_GOAL_US = 25.0
"""The parallel controller's share of the 40 µs/step goal (plant, loop and recording take ~15)."""
OSQP_OVERHEAD_GOAL_US = 5.0


def _table(title: str, current: dict[str, dict], before: dict | None) -> dict:
    columns = ["controller", "µs per update: median (min–max)", "p99 µs", "MPC solves/step"]
    if before is not None:
        columns += ["before µs", "after/before"]
    rows = []
    for name, row in current.items():
        cells = [
            name,
            f"{row['us_per_update_median']:.1f} ({row['us_per_update_min']:.1f}–"
            f"{row['us_per_update_max']:.1f})",
            f"{row['step_p99_us']:.1f}",
            f"{row['mpc_solves_per_step']:.3f}",
        ]
        if before is not None:
            old = before[name]["us_per_update_median"]
            cells += [f"{old:.1f}", f"{row['us_per_update_median'] / old:.2f}"]
        rows.append(cells)
    return {"title": title, "columns": columns, "rows": rows}


def _osqp_table(osqp: dict, rounds: int) -> dict:
    return {
        "title": f"OSQP per solve, {osqp['qps']} QPs of the mpc flight × {rounds} rounds "
        "(medians)",
        "columns": ["path", "µs per solve", "over the C solve"],
        "rows": [
            ["C solve (OSQP's own timer)", f"{osqp['c_solve_us']:.1f}", "–"],
            ["Python wrapper update + solve", f"{osqp['wrapper_us']:.1f}",
             f"+{osqp['wrapper_overhead_us']:.1f}"],
            ["extension solver (what LinearMpc calls)", f"{osqp['extension_us']:.1f}",
             f"+{osqp['extension_overhead_us']:.1f}"],
        ],
    }  # fmt: skip


if __name__ == "__main__":
    main()
