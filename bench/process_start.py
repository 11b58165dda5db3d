"""Benchmark: the CPU each process quadcosim starts costs before (and around) its real work.

Run: python bench/process_start.py [--rounds R] [--checkout PATH ...]. Every case is a real
process of a checkout's code (default: this one; `--checkout` twice or more measures each,
interleaved round by round, so load hits them alike: e.g. main against a branch), timed as CPU
(user + system of the process and every process it waited for, from getrusage: what the
machine's cores spent, nearly independent of other load) and wall:

- a spawned controller process over one short lockstep flight (0.05 s of figure-8, 5 steps):
  its whole life, from spawn to reaped, start-up and exit included (what each lockstep or
  real-time flight of a test or a campaign pays for its controller process);
- `quadcosim` commands as a user types them (`python -m quadcosim.cli` in the checkout), with
  bad input (an error before any flight) and with a short good one.

The processes run with bytecode caching on, as a default Python has it (PYTHONDONTWRITEBYTECODE,
which this sandbox's shell sets, is dropped from their environment: it would make every process
compile the checkout's modules again, about 0.1 s of CPU each). Prints a table, writes
bench/results/process_start.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_results import print_report, spread_text, write_results

ROOT = Path(__file__).resolve().parent.parent
SHELL_ONLY_ENV = ("PYTHONDONTWRITEBYTECODE",)
BAD_SCENARIO = "duration_s = 1.0\n"
"""A scenario file without control_period_s: `run` fails with exit code 2 before flying."""
FLIGHT_S = 0.05
CONTROLLER_FLIGHT = """
import json, resource, sys, time
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.flight.transports import TransportOptions, make_transport
from quadcosim.scenarios.spec.scenario import load_scenario

scenario = load_scenario("figure8").with_duration({flight_s})
transport = make_transport("lockstep", {controller!r}, controller_config(scenario),
                           TransportOptions())
start = time.perf_counter()
simulate(scenario, transport)  # spawns the controller process, flies, stops and reaps it
wall_s = time.perf_counter() - start
used = resource.getrusage(resource.RUSAGE_CHILDREN)  # the controller process: our only child
print(json.dumps([used.ru_utime + used.ru_stime, wall_s]))
"""
"""One lockstep flight; prints [the controller process's CPU, the flight's wall] [s]."""


def _environment(checkout: Path) -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if key not in SHELL_ONLY_ENV}
    return env | {"PYTHONPATH": str(checkout)}


def _command_cpu(argv: list[str], checkout: Path, expect: int) -> tuple[float, float]:
    """(CPU, wall) [s] of one command run in `checkout`; a wrong exit code raises."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        argv, cwd=checkout, env=_environment(checkout), capture_output=True, text=True
    )
    wall_s = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != expect:
        tail = (done.stdout + done.stderr)[-2000:]
        raise RuntimeError(f"{' '.join(argv)} exited {done.returncode}, not {expect}:\n{tail}")
    cpu_s = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return cpu_s, wall_s


def _controller_cpu(controller: str, checkout: Path) -> tuple[float, float]:
    """(CPU of the controller process, wall of its flight) [s]."""
    code = CONTROLLER_FLIGHT.format(flight_s=FLIGHT_S, controller=controller)
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=checkout,
        env=_environment(checkout),
        capture_output=True,
        text=True,
        check=True,
    )
    cpu_s, wall_s = json.loads(done.stdout.splitlines()[-1])
    return cpu_s, wall_s


def _cases(work: Path) -> dict[str, tuple]:
    """label -> (kind, argument, expected exit code)."""
    bad = work / "bad.toml"
    bad.write_text(BAD_SCENARIO, encoding="utf-8")
    cli = [sys.executable, "-m", "quadcosim.cli"]
    hover = "--scenario hover --controller pid --duration 0.2".split()
    return {
        "controller process, pid: one 0.05 s lockstep flight, spawn to reaped": (
            "controller",
            "pid",
            0,
        ),
        "controller process, parallel (MPC): the same": ("controller", "parallel", 0),
        "quadcosim --help": ("command", [*cli, "--help"], 0),
        "run, a scenario file without control_period_s (exit 2), figures on": (
            "command",
            [*cli, "run", "--scenario", str(bad), "--controller", "pid", "--out", str(work)],
            2,
        ),
        "run hover pid 0.2 s, --no-plots": (
            "command",
            [*cli, "run", *hover, "--no-plots", "--out", str(work / "run")],
            0,
        ),
        "run hover pid 0.2 s, with figures": (
            "command",
            [*cli, "run", *hover, "--out", str(work / "run-plots")],
            0,
        ),
        "compare pid on hover 0.2 s, --workers 1 --no-plots": (
            "command",
            [*cli, "compare", "--controllers", "pid", "--scenarios", "hover", "--duration", "0.2"]
            + ["--workers", "1", "--no-plots", "--out", str(work / "compare")],
            0,
        ),
        "run, a scenario name that does not exist (exit 2)": (
            "command",
            [*cli, "run", "--scenario", "nope", "--controller", "pid", "--out", str(work)],
            2,
        ),
        "compare --help": ("command", [*cli, "compare", "--help"], 0),
        "campaign run, a campaign file that does not exist (exit 2)": (
            "command",
            [*cli, "campaign", "run", str(work / "none.toml"), "--out", str(work / "c")],
            2,
        ),
    }


def _measure(case: tuple, checkout: Path) -> tuple[float, float]:
    kind, argument, expect = case
    if kind == "controller":
        return _controller_cpu(argument, checkout)
    return _command_cpu(argument, checkout, expect)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="rounds (default %(default)s)")
    parser.add_argument(
        "--checkout",
        type=Path,
        action="append",
        help="a checkout whose code to measure (repeat to compare; default: this one)",
    )
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    checkouts = [path.resolve() for path in args.checkout or [ROOT]]
    load_at_start = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="quadcosim-process-start-") as folder:
        cases = _cases(Path(folder))
        for checkout in checkouts:  # warm: caches built, bytecode written
            for case in cases.values():
                _measure(case, checkout)
        cpu: dict[str, dict[str, list[float]]] = {str(c): {k: [] for k in cases} for c in checkouts}
        wall: dict[str, dict[str, list[float]]] = {
            str(c): {k: [] for k in cases} for c in checkouts
        }
        for _ in range(args.rounds):
            for label, case in cases.items():
                for checkout in checkouts:
                    cpu_s, wall_s = _measure(case, checkout)
                    cpu[str(checkout)][label].append(cpu_s)
                    wall[str(checkout)][label].append(wall_s)
    names = [c.name for c in checkouts]
    columns = ["process"]
    for name in names:
        suffix = f" ({name})" if len(checkouts) > 1 else ""
        columns += [f"CPU{suffix}", f"wall{suffix}"]
    rows = []
    for label in cases:
        row = [label]
        for checkout in checkouts:
            row += [
                spread_text(cpu[str(checkout)][label], 3, "s"),
                spread_text(wall[str(checkout)][label], 3, "s"),
            ]
        rows.append(row)
    tables = [
        {
            "title": f"CPU (user + system, the process and its children) and wall per process, "
            f"{args.rounds} interleaved rounds: median (min–max); load average at the start "
            + ", ".join(f"{v:.1f}" for v in load_at_start),
            "columns": columns,
            "rows": rows,
        }
    ]
    print_report(tables, [])
    document = {
        "rounds": args.rounds,
        "checkouts": [str(c) for c in checkouts],
        "load_average_at_start": load_at_start,
        "tables": tables,
        "goals": [],
        "cpu_s": cpu,
        "wall_s": wall,
    }
    write_results("process_start", document)


if __name__ == "__main__":
    main()
