"""Benchmark: how long the commands take as a user types them — start-up, not flying.

Run: python bench/startup.py [--rounds R]. Every case is a real process of the `quadcosim`
installed beside the Python that runs this (install the checkout there first: `pip install .`);
for the controller, the time from its start to its first HEARTBEAT on a socket of ours. The
cases are interleaved round by round, so load on the machine hits them alike. "warm" means the
caches (FMU, fuzzy table) are built; "cold" starts each round with an empty cache folder (the
FMU is compiled, the table built). Prints a table and the goals, writes bench/results/startup.json.

Run: python bench/startup.py --fresh [--rounds R] (default 2 rounds; slow: pip installs every
dependency). A new user's first run, as the README's first line does it: a new venv,
`pip install .` of this checkout (PIP_CONSTRAINT and pip's configured index apply), then
`quadcosim compare` twice, the first with every cache empty. Writes
bench/results/startup_fresh.json, a file of its own so the quick run above never drops it.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from bench_results import goal, print_report, spread_text, write_results

ROOT = Path(__file__).resolve().parent.parent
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
FRESH_CASES = {
    "python3 -m venv (a new venv)": "venv",
    "pip install . (this checkout and every dependency, no pip cache)": "pip-install",
    "compare, first run (the default: 28 x 20 s, figures; every cache empty)": "compare-first",
    "compare again in that venv (caches built: the warm time)": "compare-again",
}
"""label -> key, in the order a new user meets them."""
OUTPUT_TAIL_CHARS = 2000
NOT_IN_A_CLONE = {".git", "build", "dist", ".venv", "__pycache__", ".pytest_cache"}
"""Folder names a fresh clone does not hold (.gitignore), with *.egg-info and the top /results."""


def _timed(argv: list[str], env: dict[str, str] | None = None, cwd: Path | None = None) -> float:
    """Wall time of one process [s]; a failing process raises with the tail of its output."""
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd)
    elapsed_s = time.perf_counter() - start
    if done.returncode != 0:
        output = (done.stdout + done.stderr)[-OUTPUT_TAIL_CHARS:]
        raise RuntimeError(f"{' '.join(argv)} exited {done.returncode}:\n{output}")
    return elapsed_s


def _not_in_a_clone(folder: str, names: list[str]) -> set[str]:
    """What a fresh clone of the checkout does not hold: build output, venvs, caches, results."""
    top = Path(folder) == ROOT
    return {
        name
        for name in names
        if name in NOT_IN_A_CLONE or name.endswith(".egg-info") or (top and name == "results")
    }


def _fresh_round(work: Path) -> dict[str, float]:
    """One new user's first run [s per step]: a new venv, `pip install .`, compare twice.

    As on a new machine, the first compare finds every cache empty: quadcosim's
    (QUADCOSIM_CACHE_DIR: the FMU compiled, the fuzzy table built), matplotlib's (MPLCONFIGDIR:
    its font list) and pip's (PIP_NO_CACHE_DIR). pip runs in a copy of the checkout as a new
    clone holds it (no build/ left from an earlier install: setuptools would pack its stale
    modules), as the README's `pip install .` does, so a relative PIP_CONSTRAINT (the CI's)
    resolves there.
    """
    folder = Path(tempfile.mkdtemp(dir=work))
    clone = shutil.copytree(ROOT, folder / "checkout", ignore=_not_in_a_clone)
    venv_bin = folder / "venv" / "bin"
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    env |= {
        "VIRTUAL_ENV": str(venv_bin.parent),
        "PATH": f"{venv_bin}{os.pathsep}{env.get('PATH', '')}",
        "QUADCOSIM_CACHE_DIR": str(folder / "quadcosim-cache"),
        "MPLCONFIGDIR": str(folder / "matplotlib"),
        "PIP_NO_CACHE_DIR": "1",
    }
    compare = [str(venv_bin / "quadcosim"), "compare", "--out"]
    return {
        "venv": _timed([sys.executable, "-m", "venv", str(venv_bin.parent)], env),
        "pip-install": _timed([str(venv_bin / "pip"), "install", "."], env, cwd=clone),
        "compare-first": _timed([*compare, str(folder / "first")], env, cwd=folder),
        "compare-again": _timed([*compare, str(folder / "again")], env, cwd=folder),
    }


def run_fresh(rounds: int) -> None:
    """The first-run case: print its table, write bench/results/startup_fresh.json."""
    load_at_start = os.getloadavg()
    times: dict[str, list[float]] = {key: [] for key in FRESH_CASES.values()}
    with tempfile.TemporaryDirectory(prefix="quadcosim-fresh-") as folder:
        for _ in range(rounds):
            for key, elapsed_s in _fresh_round(Path(folder)).items():
                times[key].append(elapsed_s)
    rows = [[label, spread_text(times[key], 1, "s")] for label, key in FRESH_CASES.items()]
    tables = [
        {
            "title": f"a new user's first run, {rounds} round(s), each in a new venv with empty "
            "caches: median (min–max)",
            "columns": ["step", "wall"],
            "rows": rows,
        }
    ]
    print_report(tables, [])
    document = {
        "rounds": rounds,
        "pip_constraint": os.environ.get("PIP_CONSTRAINT"),
        "load_average_at_start": load_at_start,
    }
    write_results("startup_fresh", {**document, "tables": tables, "goals": [], "times_s": times})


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


def run_startup(rounds: int) -> None:
    """The start-up cases, interleaved: print the table, write bench/results/startup.json."""
    with tempfile.TemporaryDirectory(prefix="quadcosim-startup-") as folder:
        cases = _cases(Path(folder))
        cases["run-warm"]()  # builds the caches: every "warm" case below finds them
        times: dict[str, list[float]] = {key: [] for key in cases}
        for _ in range(rounds):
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
            "title": f"wall time per command, {rounds} interleaved rounds: median (min–max)",
            "columns": ["command", "wall"],
            "rows": rows,
        }
    ]
    print_report(tables, goals)
    write_results("startup", {"rounds": rounds, "tables": tables, "goals": goals, "times_s": times})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--fresh", action="store_true", help="only a new user's first run in a new venv (slow)"
    )
    parser.add_argument("--rounds", type=int, help="rounds (default 5; with --fresh 2)")
    args = parser.parse_args()
    if args.rounds is not None and args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    if args.fresh:
        run_fresh(args.rounds or 2)
    else:
        run_startup(args.rounds or 5)


if __name__ == "__main__":
    main()
