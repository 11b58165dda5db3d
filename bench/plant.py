"""Benchmark: cost of one plant step through the wrapper, fmpy's public API, raw ctypes and pure C.

Run: python bench/plant.py [--steps N] [--rounds R]. Prints a table and writes
bench/results/plant.json. The Python paths run interleaved, round after round, on separate
instances of the same FMU, so load on the machine hits them alike; a row's median is over rounds
of `steps` calls, its p99 over single calls.
"""

from __future__ import annotations

import checkout_path  # noqa: F401 - first: this checkout's quadcosim, not an installed copy

from quadcosim.threads import limit_blas_threads

limit_blas_threads()

import argparse
import shutil
import subprocess
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_results import goal, print_report, spread, spread_text, write_results
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from quadcosim.fmu.build import MODEL_IDENTIFIER, ensure_fmu, source_root
from quadcosim.fmu.plant import INPUT_NAMES, Plant
from quadcosim.vehicle import VehicleParams

STEP_S = 0.01
H_INTERNAL_S = 0.001
HOVER_ROTOR_N = VehicleParams().hover_thrust_n / 4


class FmpySlave:
    """One FMU instance driven through fmpy: its public API, or its ctypes functions directly."""

    def __init__(self, fmu: Path) -> None:
        description = read_model_description(str(fmu))
        refs = {v.name: v.valueReference for v in description.modelVariables}
        self.inputs = [refs[n] for n in INPUT_NAMES]
        self.outputs = [
            v.valueReference for v in description.modelVariables if v.causality == "output"
        ]
        self.values = [HOVER_ROTOR_N] * 4 + [0.0] * (len(INPUT_NAMES) - 4)
        self.unzip = extract(str(fmu))
        self.slave = FMU2Slave(
            guid=description.guid, unzipDirectory=self.unzip, modelIdentifier=MODEL_IDENTIFIER
        )
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.steps = 0
        self.in_refs = (fmi2ValueReference * len(self.inputs))(*self.inputs)
        self.out_refs = (fmi2ValueReference * len(self.outputs))(*self.outputs)
        self.in_buf = (fmi2Real * len(self.values))(*self.values)
        self.out_buf = (fmi2Real * len(self.outputs))()

    def public_step(self) -> None:
        self.slave.setReal(self.inputs, self.values)
        self.slave.doStep(self.steps * STEP_S, STEP_S)
        self.steps += 1
        self.slave.getReal(self.outputs)

    def ctypes_step(self) -> None:
        dll = self.slave.dll
        dll.fmi2SetReal(self.slave.component, self.in_refs, len(self.inputs), self.in_buf)
        dll.fmi2DoStep(self.slave.component, self.steps * STEP_S, STEP_S, 1)
        self.steps += 1
        dll.fmi2GetReal(self.slave.component, self.out_refs, len(self.outputs), self.out_buf)

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


def interleaved(paths: dict[str, Callable[[], None]], steps: int, rounds: int) -> dict[str, dict]:
    """Median per-call cost over rounds and p99 over single calls, for each path."""
    batches: dict[str, list[float]] = {label: [] for label in paths}
    singles: dict[str, list[float]] = {label: [] for label in paths}
    clock = time.perf_counter_ns
    for _ in range(rounds):
        for label, fn in paths.items():
            start = clock()
            for _ in range(steps):
                fn()
            batches[label].append((clock() - start) / steps / 1e3)
            for _ in range(steps // 10):
                t0 = clock()
                fn()
                singles[label].append((clock() - t0) / 1e3)
    return {
        label: {"rounds_us": batches[label], "p99_us": float(np.percentile(singles[label], 99))}
        for label in paths
    }


def bench_c(fmu: Path, steps: int) -> dict[str, dict[str, float]]:
    """Compile bench/plant_harness.c and time the FMU's functions from C."""
    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(tmp)
        binary = Path(tmp) / "binaries" / "linux64" / f"{MODEL_IDENTIFIER}.so"
        harness = Path(tmp) / "harness"
        subprocess.run(
            [
                "cc",
                "-O2",
                "-std=c99",
                "-D_POSIX_C_SOURCE=199309L",
                f"-I{source_root() / 'include'}",
                str(Path(__file__).parent / "plant_harness.c"),
                "-o",
                str(harness),
                "-ldl",
            ],
            check=True,
        )
        guid = read_model_description(str(fmu)).guid
        runs = [
            subprocess.run(
                [str(harness), str(binary), guid, str(steps), str(STEP_S), str(H_INTERNAL_S)],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.split()
            for _ in range(5)
        ]
    return {
        "C fmi2SetReal/DoStep/GetReal (10 RK4 steps)": {
            "rounds_us": [float(r[0]) / 1e3 for r in runs]
        },
        "C one RK4 step (h = 1 ms), amortised": {"rounds_us": [float(r[1]) / 1e3 for r in runs]},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args()
    fmu = ensure_fmu()
    f, wind = np.full(4, HOVER_ROTOR_N), np.zeros(3)
    plant_a, plant_b = Plant(fmu_path=fmu).open(), Plant(fmu_path=fmu).open()
    plant_a.reset()
    plant_b.reset()
    public, raw = FmpySlave(fmu), FmpySlave(fmu)
    try:
        rows = interleaved(
            {
                "wrapper Plant.step -> VehicleState": lambda: plant_a.step(f, wind),
                "wrapper Plant.step_outputs -> array": lambda: plant_b.step_outputs(f, wind),
                "fmpy public setReal/doStep/getReal": public.public_step,
                "fmpy ctypes functions, preallocated arrays": raw.ctypes_step,
            },
            args.steps,
            args.rounds,
        )
    finally:
        for closeable in (plant_a, plant_b, public, raw):
            closeable.close()
    rows.update(bench_c(fmu, args.steps * 10))
    table = {
        "title": f"one 10 ms communication step ({args.rounds} interleaved rounds of "
        f"{args.steps} steps): median (min–max) µs, p99 of single calls",
        "columns": ["path", "µs per step", "p99 µs"],
        "rows": [
            [label, spread_text(row["rounds_us"], 2), f"{row['p99_us']:.2f}" if "p99_us" in row
             else "–"]
            for label, row in rows.items()
        ],
    }  # fmt: skip
    wrapper = rows["wrapper Plant.step -> VehicleState"]["rounds_us"]
    goals = [
        goal("the wrapper's Plant.step [µs]", spread(wrapper)["median"], 5.0,
             spread_text(wrapper, 2, "µs"))
    ]  # fmt: skip
    print_report([table], goals)
    write_results(
        "plant",
        {"steps": args.steps, "rounds": args.rounds, "step_s": STEP_S,
         "h_internal_s": H_INTERNAL_S, "tables": [table], "goals": goals, "paths": rows},
    )  # fmt: skip


if __name__ == "__main__":
    main()
