"""Benchmark of the fuzzy module: scikit-fuzzy compute() against the lookup table, and the build.

Run: python bench/fuzzy.py [--rounds R] — prints a table and the goal, writes
bench/results/fuzzy.json.
Builds the table in a temporary cache folder, so the user's cache is neither used nor changed.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import platform
import tempfile
import time
import warnings
from importlib.metadata import version

import numpy as np
from bench_results import goal, print_report, spread, spread_text, write_results
from skfuzzy.control import ControlSystemSimulation

from quadcosim.controller.fuzzy import (
    OUTPUT_LABELS,
    FuzzyConfig,
    build_control_system,
    evaluate_reference,
)
from quadcosim.controller.fuzzy_table import FuzzyTable, cache_path

SEED = 2024
COMPUTE_CALLS = 20
REFERENCE_POINTS = 1000
LOOKUP_CALLS = 200_000
LOOKUP_MANY_POINTS = 100_000


def _seconds(action) -> tuple[float, object]:
    start = time.perf_counter()
    result = action()
    return time.perf_counter() - start, result


def skfuzzy_compute_ms(system, points: np.ndarray) -> float:
    """Mean wall time [ms] of one scalar ControlSystemSimulation.compute() at new inputs."""
    simulation = ControlSystemSimulation(system)
    total = 0.0
    with warnings.catch_warnings():  # skfuzzy 0.5.0 vs numpy >= 2.4, see controller/fuzzy.py
        warnings.filterwarnings(
            "ignore",
            message="Passing more than 2 positional arguments",
            category=DeprecationWarning,
        )
        for e_n, edot_n in points:
            simulation.input["e"] = float(e_n)
            simulation.input["edot"] = float(edot_n)
            start = time.perf_counter()
            simulation.compute()
            total += time.perf_counter() - start
    return total / len(points) * 1e3


def lookup_us(table: FuzzyTable, points: np.ndarray, calls: int) -> float:
    """Mean wall time [µs] of one FuzzyTable.lookup, cycling through `points`."""
    inputs = [(float(a), float(b)) for a, b in points]
    lookup = table.lookup
    rounds = max(1, calls // len(inputs))
    start = time.perf_counter()
    for _ in range(rounds):
        for e_n, edot_n in inputs:
            lookup(e_n, edot_n)
    return (time.perf_counter() - start) / (rounds * len(inputs)) * 1e6


def max_error_fraction(
    table: FuzzyTable, system, e_n: np.ndarray, edot_n: np.ndarray
) -> dict[str, float]:
    """Largest |table - scikit-fuzzy| per output, as a fraction of the output's span."""
    got, want = table.lookup_many(e_n, edot_n), evaluate_reference(system, e_n, edot_n)
    errors = {}
    for label in OUTPUT_LABELS:
        low, high = table.config.output_range(label)
        errors[label] = float(
            np.abs(getattr(got, label) - getattr(want, label)).max() / (high - low)
        )
    return errors


def near_peak_points(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n points with one input within 0.03 of a set peak, where the surface bends most."""
    near = np.clip(rng.choice(np.arange(-3, 4) / 3.0, n) + rng.uniform(-0.03, 0.03, n), -1, 1)
    anywhere = rng.uniform(-1.0, 1.0, n)
    half = n // 2
    return (
        np.concatenate([near[:half], anywhere[half:]]),
        np.concatenate([anywhere[:half], near[half:]]),
    )


def run() -> dict:
    config = FuzzyConfig()
    rng = np.random.default_rng(SEED)
    system_s, system = _seconds(lambda: build_control_system(config))
    compute_ms = skfuzzy_compute_ms(system, rng.uniform(-1, 1, (COMPUTE_CALLS, 2)))
    reference = rng.uniform(-1, 1, (2, REFERENCE_POINTS))
    reference_s, _ = _seconds(lambda: evaluate_reference(system, *reference))
    with tempfile.TemporaryDirectory() as folder:
        build_s, table = _seconds(lambda: FuzzyTable.load_or_build(config, cache_dir=folder))
        load_s, _ = _seconds(lambda: FuzzyTable.load_or_build(config, cache_dir=folder))
        file_bytes = cache_path(config, folder).stat().st_size
    many = rng.uniform(-1, 1, (2, LOOKUP_MANY_POINTS))
    many_s, _ = _seconds(lambda: table.lookup_many(*many))
    return {
        "scikit_fuzzy": version("scikit-fuzzy"),
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "table_points_per_axis": len(table.nodes),
        "skfuzzy_compute_ms_per_call": compute_ms,
        "skfuzzy_vectorised_ms_per_point": reference_s / REFERENCE_POINTS * 1e3,
        "table_lookup_us_per_call": lookup_us(
            table, rng.uniform(-1.1, 1.1, (1000, 2)), LOOKUP_CALLS
        ),
        "table_lookup_many_us_per_point": many_s / LOOKUP_MANY_POINTS * 1e6,
        "control_system_build_s": system_s,
        "table_build_s": build_s,
        "table_load_from_cache_s": load_s,
        "table_file_bytes": file_bytes,
        "max_error_fraction_of_span_random_500": max_error_fraction(
            table, system, *np.random.default_rng(SEED).uniform(-1, 1, (2, 500))
        ),
        "max_error_fraction_of_span_near_peaks_500": max_error_fraction(
            table, system, *near_peak_points(rng, 500)
        ),
    }


TIMED = (
    ("scikit-fuzzy compute(), scalar", "skfuzzy_compute_ms_per_call", "ms/call", 1, 1.0),
    ("scikit-fuzzy, vectorised", "skfuzzy_vectorised_ms_per_point", "ms/point", 2, 1.0),
    ("table lookup()", "table_lookup_us_per_call", "µs/call", 2, 1.0),
    ("table lookup_many()", "table_lookup_many_us_per_point", "µs/point", 3, 1.0),
    ("control system build", "control_system_build_s", "s", 2, 1.0),
    ("table build (numpy, every node)", "table_build_s", "s", 2, 1.0),
    ("table load from cache", "table_load_from_cache_s", "ms", 1, 1e3),
)
"""(label, key, unit, digits, scale)."""
TABLE_BUILD_GOAL_S = 1.0
ERROR_KEYS = ("max_error_fraction_of_span_random_500", "max_error_fraction_of_span_near_peaks_500")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rounds = [run() for _ in range(args.rounds)]
    rows = [
        [label, spread_text([r[key] * scale for r in rounds], digits, unit)]
        for label, key, unit, digits, scale in TIMED
    ]
    for key in (
        "max_error_fraction_of_span_random_500",
        "max_error_fraction_of_span_near_peaks_500",
    ):
        worst = max(rounds[0][key].values())
        rows.append([key.replace("_", " "), f"{worst * 100:.2f} % of span"])
    tables = [
        {
            "title": f"fuzzy system and its table ({rounds[0]['table_points_per_axis']}² nodes), "
            f"{args.rounds} rounds: median (min–max)",
            "columns": ["what", "cost"],
            "rows": rows,
        }
    ]
    builds = [r["table_build_s"] for r in rounds]
    goals = [
        goal("fuzzy table build [s]", spread(builds)["median"], TABLE_BUILD_GOAL_S,
             spread_text(builds, 2, "s"))
    ]  # fmt: skip
    print_report(tables, goals)
    write_results("fuzzy", {"rounds": rounds, "tables": tables, "goals": goals})


if __name__ == "__main__":
    main()
