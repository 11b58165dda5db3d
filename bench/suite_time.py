"""Benchmark: how long the whole test suite takes, as the README's second line runs it.

Run: python bench/suite_time.py [--rounds R] (default 1; the suite takes minutes), from the
checkout's root in a venv with the test extra (`pip install ".[test]"`). Each round is one
`python -m pytest -q -p no:cacheprovider`, timed from start to exit, without the one test that
checks the README's times against this result (TIMES_CHECK). A round that fails stops
the benchmark before anything is written: a failing suite's time is not the suite's time.
Prints a table and writes suite_time.json into bench/results/ (with the machine and its
yardstick).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from bench_results import print_report, spread_text, write_results

ROOT = Path(__file__).resolve().parent.parent
TIMES_CHECK = "tests/tools/test_benchmarks_doc.py::test_the_readme_times_match_the_results"
"""Left out of the timed run: it checks the README against this benchmark's own result, so it
cannot pass before the suite's time is measured (or after the time moved)."""
SUITE = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--deselect", TIMES_CHECK]
OUTPUT_TAIL_LINES = 30


def suite_round() -> tuple[float, str]:
    """One run of the whole suite: its wall time [s] and pytest's summary line."""
    start = time.perf_counter()
    done = subprocess.run(SUITE, cwd=ROOT, capture_output=True, text=True)
    wall_s = time.perf_counter() - start
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0:
        tail = "\n".join(lines[-OUTPUT_TAIL_LINES:])
        sys.exit(f"{' '.join(SUITE)} exited {done.returncode}; nothing written:\n{tail}")
    return wall_s, (lines[-1].strip("= ") if lines else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    load_at_start = os.getloadavg()
    walls_s, summaries = [], []
    for _ in range(args.rounds):
        wall_s, summary = suite_round()
        walls_s.append(wall_s)
        summaries.append(summary)
    minutes = [wall_s / 60.0 for wall_s in walls_s]
    tables = [
        {
            "title": f"the whole suite ({' '.join(['python', *SUITE[1:]])}), {args.rounds} "
            "round(s): median (min–max)",
            "columns": ["wall", "pytest's summary"],
            "rows": [[spread_text(minutes, 1, "min"), " / ".join(summaries)]],
        }
    ]
    print_report(tables, [])
    document = {"rounds": args.rounds, "load_average_at_start": load_at_start}
    write_results("suite_time", {**document, "tables": tables, "goals": [], "wall_s": walls_s})


if __name__ == "__main__":
    main()
