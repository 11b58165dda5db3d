"""Where a benchmark's numbers go: bench/results/<name>.json, with the command and the machine."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"
PYTHON_LOOP = (
    "import time; start = time.perf_counter(); s = 0\n"
    "for i in range(3_000_000): s += i\n"
    "print(time.perf_counter() - start)"
)
"""The machine's speed yardstick: a 3-million-iteration `s += i` loop at a script's top level
(global names, as a loop typed into `python3 -c` runs: the issues' "0.8 s" machines are timed
so; inside a function, as timeit runs it, the same loop takes about a third of that), best of
PYTHON_LOOP_RUNS runs."""
PYTHON_LOOP_RUNS = 5


def cpu_model() -> str:
    """The CPU's model name as the kernel reports it ("AMD EPYC"), else what platform knows."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown CPU"


def python_loop_s() -> float:
    """The yardstick's time on this machine now [s]: the best of PYTHON_LOOP_RUNS runs."""
    runs = (
        subprocess.run([sys.executable, "-c", PYTHON_LOOP], capture_output=True, text=True)
        for _ in range(PYTHON_LOOP_RUNS)
    )
    return min(float(run.stdout) for run in runs)


def python_loop_command() -> str:
    """The yardstick as a user types it (one run; the results keep the best of several)."""
    return "python3 -c $'" + PYTHON_LOOP.replace("\n", "\\n") + "'"


def machine() -> dict[str, Any]:
    """The machine a benchmark ran on, its speed yardstick and how loaded it was, at the end."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_model": cpu_model(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "python_loop_s": python_loop_s(),
        "python_loop_command": python_loop_command(),
        "load_average": os.getloadavg(),
    }


def write_results(
    name: str, document: dict[str, Any], measured: dict[str, Any] | None = None
) -> Path:
    """Write bench/results/<name>.json: the command that ran, the machine (`measured`, when the
    benchmark used its yardstick already; else measured now), then `document`."""
    path = RESULTS_DIR / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    command = " ".join(["python", f"bench/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    full = {"command": command, "machine": measured or machine(), **document}
    path.write_text(json.dumps(full, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return path


def spread(values: list[float]) -> dict[str, float]:
    """Median, min and max of a benchmark's rounds."""
    ordered = sorted(values)
    return {"median": statistics.median(ordered), "min": ordered[0], "max": ordered[-1]}


def spread_text(values: list[float], digits: int = 2, unit: str = "") -> str:
    """ "0.21 s (0.19–0.25)": the median, then min–max."""
    s = spread(values)
    unit = f" {unit}" if unit else ""
    return f"{s['median']:.{digits}f}{unit} ({s['min']:.{digits}f}–{s['max']:.{digits}f})"


def goal(what: str, measured: float, limit: float, text: str, *, lower: bool = True) -> dict:
    """A goal's verdict on a measured median: met when measured <= limit (>= with lower=False)."""
    met = measured <= limit if lower else measured >= limit
    target = f"{'≤' if lower else '≥'} {limit:g}"
    return {"what": what, "target": target, "measured": text, "met": bool(met)}


def print_report(tables: list[dict[str, Any]], goals: list[dict[str, Any]]) -> None:
    """The tables and the goals, as the benchmark prints them (and docs/benchmarks.md shows)."""
    for table in tables:
        print(f"\n{table['title']}")
        widths = [
            max(len(str(cell)) for cell in column)
            for column in zip(table["columns"], *table["rows"], strict=True)
        ]
        for row in (table["columns"], *table["rows"]):
            print(
                "  ".join(str(cell).ljust(width) for cell, width in zip(row, widths, strict=True))
            )
    if goals:
        print("\ngoals")
        for g in goals:
            verdict = "met" if g["met"] else "NOT MET"
            print(f"  {verdict:8s} {g['what']}: {g['measured']} (goal {g['target']})")
