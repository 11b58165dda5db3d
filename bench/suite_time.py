"""Benchmark: how long the whole test suite takes, as the README's second line runs it.

Run: python bench/suite_time.py [--rounds R] [--workers N ...] [--emulate-reference]
(default 1 round, as the README runs it; the suite takes minutes), from the checkout's root in a
venv with the test extra (`pip install ".[test]"`). Each round is one
`python -m pytest -q -p no:cacheprovider`, timed from start to exit, without the one test that
checks the README's times against this result (TIMES_CHECK); with --workers, one run per worker
count (pytest-xdist's `-n N`) in every round, interleaved, so their ratio is measured under one
machine's conditions. A round that fails stops the benchmark before anything is written: a
failing suite's time is not the suite's time. Scaling a wall time by the yardstick treats the
whole suite as CPU-bound, which its waits on real time, on sockets and on the firmware are not;
--emulate-reference also runs it (after the rounds) on the reference machine emulated here
(bench/cpu_quota.py: a CPU quota under which the yardstick, on every core at once, takes
REFERENCE_LOOP_S), and the goal's verdict is that measurement's.
Prints a table and writes suite_time.json into bench/results/ (with the machine and its
yardstick, and each time scaled to the reference machine of REFERENCE_LOOP_S).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from bench_results import goal, machine, print_report, spread_text, write_results
from cpu_quota import QuotaUnavailable, cpu_quota_group, cpus_for, joining, loop_s

ROOT = Path(__file__).resolve().parent.parent
TIMES_CHECK = "tests/tools/test_benchmarks_doc.py::test_the_readme_times_match_the_results"
"""Left out of the timed run: it checks the README against this benchmark's own result, so it
cannot pass before the suite's time is measured (or after the time moved)."""
SUITE = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--deselect", TIMES_CHECK]
OUTPUT_TAIL_LINES = 30
REFERENCE_LOOP_S = 0.8
"""The yardstick's time on the machine the suite's goal is set for (issue 18: <= 5 min on a
2-core machine whose loop takes 0.8 s); a time here scales by REFERENCE_LOOP_S / this loop."""
GOAL_MIN = 5.0
AS_README = "as the README runs it"
SHELL_ONLY_ENV = ("PYTHONDONTWRITEBYTECODE",)
"""Settings of this shell that a default Python on a new user's machine does not have: removed
from each run's environment unless --as-this-shell (this sandbox sets PYTHONDONTWRITEBYTECODE,
so no process here kept the bytecode it compiled: every test module was rewritten and every
module of the checkout compiled again in every process)."""


def fresh_checkout() -> int:
    """Remove the checkout's compiled bytecode (__pycache__ folders), as a fresh clone has
    none: each round then pays its first compile as a new user's first run does. Returns how
    many folders were removed."""
    folders = [p for p in ROOT.rglob("__pycache__") if ".venv" not in p.parts]
    for folder in folders:
        shutil.rmtree(folder, ignore_errors=True)
    return len(folders)


def round_environment(as_this_shell: bool) -> dict[str, str]:
    """The environment a round runs in: this shell's, less SHELL_ONLY_ENV unless as_this_shell."""
    if as_this_shell:
        return dict(os.environ)
    return {key: value for key, value in os.environ.items() if key not in SHELL_ONLY_ENV}


def usable_cores() -> int:
    """The workers `-n auto` starts: one per core this process may run on."""
    return len(os.sched_getaffinity(0))


def environment_text(removed: list[str]) -> str:
    """What the rounds' environment left out of this shell's, in words."""
    if not removed:
        return "in this shell's environment"
    return f"without {', '.join(removed)} (set in this shell, not by a default Python)"


def suite_round(workers: str, **popen) -> tuple[float, str]:
    """One run of the whole suite on `workers` xdist workers (AS_README: the suite's own
    default; popen: subprocess keyword arguments) from a fresh checkout's state: its wall time
    [s] and pytest's summary line."""
    command = SUITE if workers == AS_README else [*SUITE, "-n", workers]
    fresh_checkout()
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, **popen)
    wall_s = time.perf_counter() - start
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0:
        tail = "\n".join(lines[-OUTPUT_TAIL_LINES:])
        sys.exit(f"{' '.join(command)} exited {done.returncode}; nothing written:\n{tail}")
    return wall_s, (lines[-1].strip("= ") if lines else "")


def emulated_round(workers: str, env: dict[str, str]) -> dict:
    """One run of the suite on the emulated reference machine: the quota [CPUs], the yardstick
    inside it alone and on every core at once [s], the wall time [s] and pytest's summary."""
    cores = usable_cores()
    cpus = cpus_for(REFERENCE_LOOP_S, cores, loop_s(None, 1))
    try:
        with cpu_quota_group(cpus) as members:
            all_cores_s = loop_s(members, cores)
        cpus = cpus_for(REFERENCE_LOOP_S, cores, all_cores_s * cpus / cores)
        with cpu_quota_group(cpus) as members:
            alone_s, all_cores_s = loop_s(members, 1), loop_s(members, cores)
            wall_s, summary = suite_round(workers, env=env, **joining(members))
    except QuotaUnavailable as error:
        sys.exit(f"--emulate-reference: {error}; nothing written")
    return {
        "quota_cpus": cpus,
        "loop_alone_s": alone_s,
        "loop_on_every_core_s": all_cores_s,
        "wall_s": wall_s,
        "summary": summary,
    }


def emulated_table(emulated: dict) -> dict:
    """The emulated reference machine's run, as a table."""
    return {
        "title": f"on the reference machine emulated here: a CPU quota of "
        f"{emulated['quota_cpus']:.2f} CPUs, under which the yardstick took "
        f"{emulated['loop_on_every_core_s']:.2f} s on every core at once and "
        f"{emulated['loop_alone_s']:.2f} s alone (bench/cpu_quota.py)",
        "columns": ["workers", "wall", "pytest's summary"],
        "rows": [[AS_README, f"{emulated['wall_s'] / 60.0:.1f} min", emulated["summary"]]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--workers", nargs="+", default=[AS_README], metavar="N")
    parser.add_argument("--emulate-reference", action="store_true")
    parser.add_argument(
        "--as-this-shell", action="store_true", help="keep SHELL_ONLY_ENV (default: removed)"
    )
    args = parser.parse_args()
    env = round_environment(args.as_this_shell)
    removed = sorted(set(os.environ) - set(env))
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    load_at_start = os.getloadavg()
    walls_s = {workers: [] for workers in args.workers}
    summaries = {workers: [] for workers in args.workers}
    for _ in range(args.rounds):
        for workers in args.workers:
            wall_s, summary = suite_round(workers, env=env)
            walls_s[workers].append(wall_s)
            summaries[workers].append(summary)
    emulated = emulated_round(AS_README, env) if args.emulate_reference else None
    here = machine()
    scale = REFERENCE_LOOP_S / here["python_loop_s"]
    rows = [
        [
            workers,
            spread_text([w / 60.0 for w in walls], 1, "min"),
            spread_text([w * scale / 60.0 for w in walls], 1, "min"),
            " / ".join(summaries[workers]),
        ]
        for workers, walls in walls_s.items()
    ]
    tables = [
        {
            "title": f"the whole suite ({' '.join(['python', *SUITE[1:]])}), {args.rounds} "
            f"round(s): median (min–max); scaled: x {scale:.2f}, to a machine whose yardstick "
            f"loop takes {REFERENCE_LOOP_S} s; each round from a fresh checkout (no bytecode), "
            f"{environment_text(removed)}",
            "columns": ["workers", "wall", f"scaled to {REFERENCE_LOOP_S} s", "pytest's summary"],
            "rows": rows,
        }
    ]
    readme = next((w for w in (AS_README, str(usable_cores())) if w in walls_s), args.workers[0])
    first = walls_s[readme]
    scaled_min = statistics.median(first) * scale / 60.0
    goals = [
        goal(
            f"suite ({readme} workers) on the reference machine",
            scaled_min,
            GOAL_MIN,
            f"{scaled_min:.1f} min scaled (goal <= {GOAL_MIN:.0f} min)",
        )
    ]
    if emulated:
        tables.append(emulated_table(emulated))
        emulated_min = emulated["wall_s"] / 60.0
        goals = [
            goal(
                f"suite ({AS_README}) on the emulated reference machine",
                emulated_min,
                GOAL_MIN,
                f"{emulated_min:.1f} min (scaled linearly: {scaled_min:.1f} min)",
            )
        ]
    print_report(tables, goals)
    document = {
        "rounds": args.rounds,
        "load_average_at_start": load_at_start,
        "reference_loop_s": REFERENCE_LOOP_S,
        "scale": scale,
        "removed_from_environment": removed,
    }
    write_results(
        "suite_time",
        {
            **document,
            "tables": tables,
            "goals": goals,
            "wall_s": first,
            "wall_s_by_workers": walls_s,
            "emulated_reference": emulated,
        },
        measured=here,
    )


if __name__ == "__main__":
    main()
