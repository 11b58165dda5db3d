"""Benchmark: throughput as ratios measured in one run (issue 23, points 1, 3 and 4).

Run: PYTHONPATH=. python bench/throughput.py [--rounds R] [--no-rotorpy] [--no-dask]
[--baseline DIR] [--plots-only]. Each
round measures, interleaved (so a busy moment of the machine falls on every ratio alike):

- the two-core ceiling c = 2 · t_one / t_pair: one CPU-bound Python loop (bench_results'
  yardstick, 3 million `s += i`, LOOP_REPEATS times) alone, then two side by side (t_pair:
  until both are done);
- 40 × 5 s flights (parallel controller, continuous wind, one wind seed each) through
  `run_campaign` on 1 worker (in this process, `--workers 1`) and on 2 (`--workers 2`); and on
  a Dask LocalCluster of 2 worker processes (one thread each; the cluster started before the
  clock, the kit's registration and the workers' first flights timed);
- 100 × 20 s flights of the same kind on 2 workers, against the same flights flown alone in this
  process (every tenth of the campaign's flights, one after another on a warm FlightWorker: their
  mean is "one flight alone"; each seed's wind makes the MPC solve on a different share of
  steps, so another flight would not do): throughput / (c × one flight's);
- `quadcosim run --scenario figure8 --controller parallel` as a command, with and without
  `--no-plots`: plots' share = (wall with − wall without) / wall with;
- our pid flight (figure-8, 20 s, 100 Hz, in-process, warm: the mean of OUR_FLIGHTS flown one
  after another on one FlightWorker, as a campaign flies them) and rotorpy's Multirotor with its
  own SE3Control on its circular trajectory (100 Hz, 20 s, no wind; its set-up untimed), in
  sim-s per wall-s.

With --baseline DIR (a checkout of the code before, e.g. `git archive`d), the 2-worker campaign
and the `run` with and without plots are also run by its quadcosim, in the same rounds. With
--plots-only, each round runs only the `run` commands (and the baseline's): plots' share alone
(written to bench/results/throughput_plots.json, the full run's file left alone). Each
ratio is taken per round and reported as median (min–max) over the rounds; the load
average is recorded at the start and the end of the run (5 helpers share these 2 cores).
Writes bench/results/throughput.json.
"""

from __future__ import annotations

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_results import PYTHON_LOOP, goal, machine, print_report, spread_text, write_results
from campaign import CAMPAIGN

from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
LOOP_REPEATS = 4
"""The yardstick loop runs this many times in each process (about 1 s): c over a window long
enough that one busy moment of the other helpers does not decide it."""
SHORT_FLIGHTS, SHORT_S = 40, 5.0
LONG_FLIGHTS, LONG_S = 100, 20.0
ALONE_FLIGHTS = 10
SCALING_GOAL, LONG_GOAL, PLOTS_GOAL, ROTORPY_GOAL = 0.9, 0.9, 0.25, 50.0
FLIGHT_S = 20.0
OUR_FLIGHTS = 5
"""Our pid flights per round, one after another: a single one timed alone was 4-16 ms warm but
63 ms when the worker had flown other flights since (its plant and controller built again, its
caches cold), a noise larger than the flight; rotorpy's set-up is not timed at all."""
SHARE = "plots' share"
GOALS = (
    (
        "2 workers / 1, 40 × 5 s flights, as a fraction of c",
        "2 workers / 1, of c",
        SCALING_GOAL,
        False,
        2,
    ),
    (
        "100 × 20 s on 2 workers / (c × one flight alone)",
        "100 × 20 s on 2 / (c × alone)",
        LONG_GOAL,
        False,
        2,
    ),
    ("plots' share of a figure-8 `run`", SHARE, PLOTS_GOAL, True, 2),
    (
        "our pid flight / rotorpy's, sim-s per wall-s",
        "ours / rotorpy, sim-s per wall-s",
        ROTORPY_GOAL,
        False,
        1,
    ),
)
"""(goal, the ratio it reads, target, whether lower is better, digits shown): each goal whose
ratio this run measured."""


def loops_s(count: int) -> float:
    """Wall time [s] until `count` yardstick processes, started together, have all ended."""
    loops = "\n".join([PYTHON_LOOP] * LOOP_REPEATS)
    start = time.perf_counter()
    processes = [
        subprocess.Popen([sys.executable, "-c", loops], stdout=subprocess.DEVNULL)
        for _ in range(count)
    ]
    for process in processes:
        process.wait()
    return time.perf_counter() - start


def campaign_s(folder: Path, samples: int, duration_s: float, **executor) -> float:
    """Wall time [s] of a fresh campaign of `samples` flights (every one must complete)."""
    file = folder / f"bench-{samples}-{duration_s:g}.toml"
    file.write_text(CAMPAIGN.format(samples=samples, duration_s=duration_s), encoding="utf-8")
    out = Path(tempfile.mkdtemp(dir=folder, prefix="run-"))
    start = time.perf_counter()
    request = CampaignRequest(file, out, report=False, **executor)
    outcome = run_campaign(request, stream=io.StringIO())
    wall_s = time.perf_counter() - start
    if outcome.statuses.get("completed", 0) != samples:
        raise RuntimeError(f"{samples} flights asked, {outcome.statuses} flown")
    return wall_s


def campaign_flights(folder: Path, samples: int, duration_s: float) -> list:
    """The planned flights of the benchmark's campaign of `samples` flights."""
    from quadcosim.scenarios.campaign.plan import plan_flights
    from quadcosim.scenarios.campaign.sampling import draw_samples
    from quadcosim.scenarios.campaign.spec import load_campaign

    file = folder / f"plan-{samples}-{duration_s:g}.toml"
    file.write_text(CAMPAIGN.format(samples=samples, duration_s=duration_s), encoding="utf-8")
    spec = load_campaign(file)
    return plan_flights(spec, draw_samples(spec, 0, samples))


def alone_s(worker, flights: list) -> float:
    """Mean wall time [s] of these flights flown one after another on a warm FlightWorker."""
    start = time.perf_counter()
    for flight in flights:
        worker.fly(flight)
    return (time.perf_counter() - start) / len(flights)


def one_flight_s(worker, scenario: str, controller: str, duration_s: float) -> float:
    """Wall time [s] of one flight on a warm FlightWorker in this process."""
    from quadcosim.scenarios.executor.flight_spec import FlightSpec
    from quadcosim.scenarios.experiments.run import prepare_scenario

    spec = FlightSpec("bench", prepare_scenario(scenario, duration_s=duration_s), controller)
    start = time.perf_counter()
    result = worker.fly(spec)
    wall_s = time.perf_counter() - start
    if result.status != "completed":
        raise RuntimeError(f"{scenario}/{controller}: {result.status} {result.message}")
    return wall_s


def run_command_s(out: Path, plots: bool, checkout: Path = ROOT) -> float:
    """Wall time [s] of `quadcosim run` of the figure-8 with the parallel controller, the
    quadcosim of `checkout` (default: this one)."""
    return run_command_times(out, plots, checkout)[0]


def run_command_times(out: Path, plots: bool, checkout: Path = ROOT) -> tuple[float, float]:
    """(wall [s], CPU [s]) of run_command_s's command, the CPU (user + system) of the command
    and of every process it waited for (its drawing processes, and those they waited for)."""
    command = [sys.executable, "-m", "quadcosim.cli", "run", "--scenario", "figure8"]
    command += ["--controller", "parallel", "--out", str(out)]
    command += [] if plots else ["--no-plots"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=checkout, env=_env(checkout))
    wall_s = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall_s, cpu_s


def baseline_campaign_s(checkout: Path, folder: Path, samples: int, duration_s: float) -> float:
    """campaign_s on 2 workers, run by the quadcosim of another checkout (--baseline)."""
    code = (
        f"import sys; sys.path.append({str(BENCH)!r}); from pathlib import Path; "
        f"from throughput import campaign_s; "
        f"print(campaign_s(Path({str(folder)!r}), {samples}, {duration_s}, workers=2))"
    )
    run = subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        capture_output=True,
        text=True,
        cwd=checkout,
        env=_env(checkout),
    )
    return float(run.stdout.split()[-1])


def _env(checkout: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(checkout)}


def rotorpy_flight_s(duration_s: float) -> float:
    """Wall time [s] of rotorpy's quadrotor flying its circular trajectory with SE3Control."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    environment = Environment(
        vehicle=Multirotor(quad_params),
        controller=SE3Control(quad_params),
        trajectory=ThreeDCircularTraj(),
        sim_rate=100,
    )
    start = time.perf_counter()
    environment.run(t_final=duration_s, plot=False, animate_bool=False, verbose=False)
    return time.perf_counter() - start


class Rounds:
    """Named measurements, one value per round."""

    def __init__(self) -> None:
        self.values: dict[str, list[float]] = {}

    def add(self, name: str, value: float) -> float:
        self.values.setdefault(name, []).append(value)
        return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-rotorpy", action="store_true")
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument(
        "--plots-only",
        action="store_true",
        help="only the `run` with and without plots (and the baseline's), each round",
    )
    parser.add_argument(
        "--baseline",
        type=Path,
        help="a checkout of the code before (e.g. `git archive`d): its 2-worker campaign and "
        "its `run` measured in the same rounds",
    )
    args = parser.parse_args()
    load_start = os.getloadavg()
    if args.plots_only:
        m, r = Rounds(), Rounds()
        with tempfile.TemporaryDirectory(prefix="quadcosim-bench-plots-") as name:
            run_command_s(Path(name) / "warm", True)  # warm-up: FMU, fuzzy table, font cache
            for _ in range(args.rounds):
                _plots_round(args, Path(name), m, r)
        _report(args, m.values, r.values, load_start)
        return
    from quadcosim.scenarios.executor.flight_worker import FlightWorker
    from quadcosim.scenarios.executor.worker_kit import WorkerKit

    worker = FlightWorker.from_kit(WorkerKit.build())
    cluster = None if args.no_dask else _local_cluster()
    m, r = Rounds(), Rounds()  # measurements [s]; ratios per round
    try:
        with tempfile.TemporaryDirectory(prefix="quadcosim-bench-throughput-") as name:
            folder = Path(name)
            campaign_s(folder, 2, SHORT_S, workers=1)  # warm-up: FMU, fuzzy table
            planned = campaign_flights(folder, LONG_FLIGHTS, LONG_S)
            alone_flights = planned[:: LONG_FLIGHTS // ALONE_FLIGHTS]
            alone_s(worker, alone_flights[:1])
            for _ in range(args.rounds):
                one = m.add("loop alone", loops_s(1))
                pair = m.add("two loops side by side", loops_s(2))
                c = r.add("c", 2.0 * one / pair)
                w1 = m.add("40 × 5 s, 1 worker", campaign_s(folder, 40, SHORT_S, workers=1))
                w2 = m.add("40 × 5 s, 2 workers", campaign_s(folder, 40, SHORT_S, workers=2))
                r.add("2 workers / 1, of c", (w1 / w2) / c)
                if args.baseline is not None:
                    before = m.add(
                        "40 × 5 s, 2 workers, baseline",
                        baseline_campaign_s(args.baseline, folder, 40, SHORT_S),
                    )
                    r.add("2 workers / 1, of c, baseline", (w1 / before) / c)
                if cluster is not None:
                    dask = m.add(
                        "40 × 5 s, Dask, 2 worker processes",
                        campaign_s(folder, 40, SHORT_S, scheduler=cluster.scheduler_address),
                    )
                    r.add("Dask 2 processes / 1 worker, of c", (w1 / dask) / c)
                alone = m.add("one 20 s flight alone (mean of 10)", alone_s(worker, alone_flights))
                many = m.add("100 × 20 s, 2 workers", campaign_s(folder, 100, LONG_S, workers=2))
                r.add("100 × 20 s on 2 / (c × alone)", (LONG_FLIGHTS / many) / (c / alone))
                _plots_round(args, folder, m, r)
                ours = m.add(
                    "our pid flight, 20 s",
                    statistics.fmean(
                        one_flight_s(worker, "figure8", "pid", FLIGHT_S) for _ in range(OUR_FLIGHTS)
                    ),
                )
                if not args.no_rotorpy:
                    theirs = m.add("rotorpy SE3Control flight, 20 s", rotorpy_flight_s(20.0))
                    r.add("ours / rotorpy, sim-s per wall-s", theirs / ours)
    finally:
        worker.close()
        if cluster is not None:
            cluster.close()
    _report(args, m.values, r.values, load_start)


def _plots_round(args, folder: Path, m: Rounds, r: Rounds) -> None:
    """One round of the `run` with and without plots (and the baseline's): plots' share of
    the wall time, and of the CPU time (what the share tends to when other work keeps every
    core busy: the kernel then shares the CPUs between sessions, not processes)."""
    for suffix, checkout in [("", ROOT)] + [(", baseline", args.baseline)] * bool(args.baseline):
        tag = "before" if suffix else ""
        wall, cpu = run_command_times(folder / f"plots{tag}", True, checkout)
        bare_wall, bare_cpu = run_command_times(folder / f"bare{tag}", False, checkout)
        m.add(f"run, plots{suffix}", wall)
        m.add(f"run, --no-plots{suffix}", bare_wall)
        m.add(f"run, plots, CPU{suffix}", cpu)
        m.add(f"run, --no-plots, CPU{suffix}", bare_cpu)
        r.add(f"{SHARE}{suffix}", (wall - bare_wall) / wall)
        r.add(f"{SHARE} of the CPU{suffix}", (cpu - bare_cpu) / cpu)


def _local_cluster():
    from distributed import LocalCluster

    return LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)


def _report(args, measured: dict, ratios: dict, load_start: tuple) -> None:
    measured_doc = machine()
    load = ", ".join(f"{v:.1f}" for v in (*load_start, *measured_doc["load_average"]))
    rounds = f"{args.rounds} interleaved rounds: median (min–max)"
    tables = [
        {
            "title": f"Wall times, {rounds}",
            "columns": ["what", "wall"],
            "rows": [[name, spread_text(values, 2, "s")] for name, values in measured.items()],
        },
        {
            "title": f"Ratios, each taken within a round, {rounds}; load average (1, 5, 15 min) "
            f"at the start, then at the end: {load}",
            "columns": ["ratio", "value"],
            "rows": [[name, spread_text(values, 2)] for name, values in ratios.items()],
        },
    ]
    median = {name: statistics.median(values) for name, values in ratios.items()}
    goals = [
        goal(title, median[key], target, f"{median[key]:.{digits}f}", lower=lower)
        for title, key, target, lower, digits in GOALS
        if key in median
    ]
    print_report(tables, goals)
    write_results(
        "throughput_plots" if args.plots_only else "throughput",
        {
            "rounds": args.rounds,
            "load_average_start": load_start,
            "tables": tables,
            "goals": goals,
            "measured_s": measured,
            "ratios": ratios,
        },
        measured_doc,
    )


if __name__ == "__main__":
    main()
