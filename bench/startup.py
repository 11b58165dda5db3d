"""Benchmark: how long the commands take as a user types them — start-up, not flying.

Run: python bench/startup.py [--rounds R]. Every case is a real `quadcosim` process (or, for the
controller, the time from its start to its first HEARTBEAT on a socket of ours); the cases are
interleaved round by round, so load on the machine hits them alike. "warm" means the caches (FMU,
fuzzy table) are built; "cold" starts each round with an empty cache folder (the FMU is compiled,
the table built). Prints a table and the goals, writes bench/results/startup.json.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from bench_results import goal, print_report, spread_text, write_results

QUADCOSIM = str(Path(sys.executable).with_name("quadcosim"))
HEARTBEAT_TIMEOUT_S = 60.0
PAPER_FOUR = ("--controllers", "pid,mpc,cascade,parallel")
CASES = {
    "quadcosim --help": ("help", 0.3),
    "run hover 1 s, warm, no plots": ("run-warm", 0.8),
    "run hover 1 s, cold cache": ("run-cold", 3.0),
    "run figure-8 parallel, with plots": ("run-plots", 1.5),
    "controller process: start -> HEARTBEAT, warm": ("controller", 1.0),
    "compare, the paper's 4 controllers (16 x 20 s), with figures": ("compare", 4.0),
    "compare, the paper's 4 controllers (16 x 20 s), --no-plots": ("compare-no-plots", None),
    "compare, all 7 controllers (28 x 20 s), with figures (the default)": ("compare-all", None),
    "compare, the paper's 4, --workers 1 (one after another)": ("compare-serial", None),
}
"""label -> (key, goal [s] or None)."""


def _timed(argv: list[str], env: dict[str, str] | None = None) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True, env=env)
    return time.perf_counter() - start


def _controller_start_s() -> float:
    """From spawning `quadcosim controller --connect` to its first datagram (its HEARTBEAT)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(HEARTBEAT_TIMEOUT_S)
        port = sock.getsockname()[1]
        start = time.perf_counter()
        child = subprocess.Popen(
            [QUADCOSIM, "controller", "--controller", "parallel", "--connect", f"127.0.0.1:{port}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            sock.recvfrom(4096)
            return time.perf_counter() - start
        finally:
            child.terminate()
            child.wait()


def _cases(work: Path) -> dict[str, Callable[[], float]]:
    def out(name: str) -> str:
        return str(work / name)

    def cold() -> float:
        env = {**os.environ, "QUADCOSIM_CACHE_DIR": tempfile.mkdtemp(dir=work)}
        return _timed([*run_hover, out("cold")], env)

    run_hover = [
        QUADCOSIM,
        *"run --scenario hover --controller pid --duration 1 --no-plots".split(),
    ]
    run_hover += ["--out"]
    return {
        "help": lambda: _timed([QUADCOSIM, "--help"]),
        "run-warm": lambda: _timed([*run_hover, out("warm")]),
        "run-cold": cold,
        "run-plots": lambda: _timed(
            [QUADCOSIM, *"run --scenario figure8 --controller parallel --out".split(), out("f8")]
        ),
        "controller": _controller_start_s,
        "compare": lambda: _timed([QUADCOSIM, "compare", *PAPER_FOUR, "--out", out("cmp")]),
        "compare-no-plots": lambda: _timed(
            [QUADCOSIM, "compare", *PAPER_FOUR, "--no-plots", "--out", out("cmp-np")]
        ),
        "compare-all": lambda: _timed([QUADCOSIM, "compare", "--out", out("cmp-all")]),
        "compare-serial": lambda: _timed(
            [QUADCOSIM, "compare", *PAPER_FOUR, "--workers", "1", "--out", out("cmp-1")]
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadcosim-startup-") as folder:
        cases = _cases(Path(folder))
        cases["run-warm"]()  # builds the caches: every "warm" case below finds them
        times: dict[str, list[float]] = {key: [] for key in cases}
        for _ in range(args.rounds):
            for key, case in cases.items():
                times[key].append(case())
    rows, goals = [], []
    for label, (key, limit) in CASES.items():
        text = spread_text(times[key], 2, "s")
        rows.append([label, text])
        if limit is not None:
            median = sorted(times[key])[len(times[key]) // 2]
            goals.append(goal(label, median, limit, text))
    tables = [
        {
            "title": f"wall time per command, {args.rounds} interleaved rounds: median (min–max)",
            "columns": ["command", "wall"],
            "rows": rows,
        }
    ]
    print_report(tables, goals)
    write_results(
        "startup", {"rounds": args.rounds, "tables": tables, "goals": goals, "times_s": times}
    )


if __name__ == "__main__":
    main()
