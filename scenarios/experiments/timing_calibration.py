"""`quadcosim timing calibrate`: fit the flight computers' figures to emulated Cortex-M cores.

For each core (timing.calibration.toolchain.CORES) the QP points (timing_points.QP_POINTS:
the project's MPC QPs with the solves of a flight) and the fixed-cost pieces run on QEMU; every
counted region is priced by the cycle table; the cost model's figures are fitted on the points
not held out and checked on the others (docs/timing.md, "Calibration"). Then the `paper`
target is the F405's with its QP figures scaled so the parallel controller's mean solve on
the figure-8 is the paper's, and the published points are set beside the model.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import platform
import subprocess
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.errors import SetupError
from quadcosim.scenarios.experiments.paper import paper_value
from quadcosim.scenarios.experiments.timing_emulation import Emulator, emulate_kernels, emulate_qp
from quadcosim.scenarios.experiments.timing_points import (
    QP_POINTS,
    QpPoint,
    record_kernel_inputs,
    record_qp,
)
from quadcosim.scenarios.experiments.timing_reference import (
    flight_solves,
    paper_scale,
    published_points,
)
from quadcosim.timing.calibration.fit import Point, fit
from quadcosim.timing.calibration.toolchain import CORES, Core, build_plugin, find_toolchain
from quadcosim.timing.cost_model import QP_KEYS, FlightComputer
from quadcosim.timing.targets import flight_computer_toml
from quadcosim.timing.work import KERNEL_NAMES, OSQP

TARGETS = {
    "stm32f405": ("STM32F405, Cortex-M4F at 168 MHz (Crazyflie 2.x, F4 autopilots)", 168.0),
    "stm32h743": ("STM32H743, Cortex-M7 at 480 MHz (Pixhawk 6 class)", 480.0),
}
"""Each calibrated target's description and clock [MHz] (ST's datasheets: the parts' maximum
CPU clocks)."""
PAPER_TARGET, PAPER_BASE = "paper", "stm32f405"
QP_KINDS = ("solve", "factorisation")
RESULTS_FILE = "timing_calibration.json"
TARGETS_FOLDER = "flight_computers"
REFERENCE_FLIGHTS = {
    "parallel-np20-nc10": ("parallel", 20, 10),
    "mpc-np20-nc10": ("mpc", 20, 10),
    "mpc-np15-nc8": ("mpc", 15, 8),
}
"""The whole figure-8 flights whose solves the targets are set against: the paper's scale and
the published points (timing_reference)."""


@dataclass(frozen=True)
class CalibrationPlan:
    """What a calibration emulates: the QP points, solves kept per point, kernel steps (every
    `kernel_every`-th step of the kernel flight) and the cores."""

    points: tuple[QpPoint, ...] = QP_POINTS
    solves_per_point: int = 12
    kernel_steps: int = 24
    kernel_every: int = 80
    cores: tuple[Core, ...] = CORES


def calibrate(
    plan: CalibrationPlan, folder: Path, say: Callable[[str], None] = print
) -> dict[str, Any]:
    """Emulate, price and fit every core of the plan (work files in `folder`): the results
    document (docs/timing.md renders its tables). SetupError when a tool is missing."""
    tools = find_toolchain()
    folder.mkdir(parents=True, exist_ok=True)
    emulator = Emulator(tools, build_plugin(tools, folder), folder)
    say(f"flying {len(plan.points)} QP points and the kernel flight")
    recordings = [record_qp(point, plan.solves_per_point) for point in plan.points]
    table = FuzzyTable.load_or_build()
    inputs = record_kernel_inputs(plan.kernel_steps, plan.kernel_every)
    cores = {}
    for core in plan.cores:
        say(f"emulating {core.name} on QEMU {core.board}")
        records = [r for rec in recordings for r in emulate_qp(emulator, core, rec)]
        kernel_records, twins = emulate_kernels(emulator, core, inputs, table)
        records += kernel_records
        refuse_double_precision(core, records)
        cores[core.name] = {
            "target": core.target,
            "board": core.board,
            "cflags": list(core.cflags),
            "qp": fit_section(QP_KEYS, [r for r in records if r["kind"] in QP_KINDS]),
            "kernels": fit_section(KERNEL_NAMES, [r for r in records if r["kind"] not in QP_KINDS]),
            "twin_differences": twins,
        }
    return {
        "command": "quadcosim timing calibrate",
        "created": datetime.date.today().isoformat(),
        "machine": platform.machine(),
        "tools": _versions(tools.cross_gcc, tools.qemu),
        "solver": "OSQP 1.0.0 C (the osqp wheel's code-generation sources), embedded mode 2, "
        "single precision",
        "plan": {
            "points": [dataclasses.asdict(p) | {"name": p.name} for p in plan.points],
            "solves_per_point": plan.solves_per_point,
            "kernel_steps": plan.kernel_steps,
            "kernel_every": plan.kernel_every,
        },
        "cores": cores,
    }


def fit_section(keys: tuple[str, ...], records: list[dict[str, Any]]) -> dict[str, Any]:
    """A fit's figures and worst errors, and its records as columns (field -> one value per
    record), each record given its prediction and error."""
    points = [
        Point(
            f"{r['point']} {r['kind']} {r['step']}", tuple(r["counts"]), r["cycles"], r["held_out"]
        )
        for r in records
    ]
    result = fit(keys, points)
    for record, predicted, error in zip(records, result.predicted, result.errors, strict=True):
        record["predicted_cycles"] = round(predicted, 1)
        record["error"] = round(error, 5)
    fields = list(dict.fromkeys(name for record in records for name in record))
    return {
        "figures": dict(zip(keys, result.figures, strict=True)),
        "worst_fitted_error": result.worst(points, held_out=False),
        "worst_held_out_error": result.worst(points, held_out=True),
        "records": {name: [record.get(name) for record in records] for name in fields},
    }


def refuse_double_precision(core: Core, records: list[dict[str, Any]]) -> None:
    doubled = [r for r in records if r["double_precision"]]
    if doubled:
        r = doubled[0]
        raise SetupError(
            f"{core.name}: {r['point']} {r['kind']} {r['step']} executed "
            f"{r['double_precision']} double precision instructions; the single precision "
            "build must have none"
        )


def _versions(*tools: str) -> dict[str, str]:
    versions = {}
    for tool in tools:
        done = subprocess.run([tool, "--version"], capture_output=True, text=True, check=False)
        versions[Path(tool).name] = done.stdout.splitlines()[0] if done.stdout else "?"
    return versions


def calibrated_targets(results: dict[str, Any], paper_scale: float) -> list[FlightComputer]:
    """The shipped targets from a calibration's figures: one per core, and `paper`."""
    targets = []
    calibration = f"bench/results/{RESULTS_FILE} ({results['created']})"
    for core in results["cores"].values():
        description, clock_mhz = TARGETS[core["target"]]
        targets.append(
            FlightComputer(
                name=core["target"],
                description=description,
                clock_mhz=clock_mhz,
                source=f"cycles fitted to instruction counts of the same C code on QEMU "
                f"{core['board']} priced by the Cortex-M4 TRM's cycle table (docs/timing.md)",
                qp_cycles={OSQP: tuple(core["qp"]["figures"][k] for k in QP_KEYS)},
                kernel_cycles=tuple(core["kernels"]["figures"][k] for k in KERNEL_NAMES),
                core=next(c.name for c in CORES if c.target == core["target"]),
                calibration=calibration,
            )
        )
    base = next(t for t in targets if t.name == PAPER_BASE)
    mean_ms = paper_value("figure8", "parallel", "mpc_solve_ms_mean")
    targets.append(
        dataclasses.replace(
            base,
            name=PAPER_TARGET,
            description=f"the paper's MPC: {PAPER_BASE} with its QP figures scaled so the "
            f"parallel controller's mean solve on the figure-8 is the paper's {mean_ms} ms",
            source=f"the paper, section 3.3 (mean solve {mean_ms} ms); {PAPER_BASE}'s figures, "
            f"the QP's times {paper_scale:.6g}",
            qp_cycles={OSQP: tuple(f * paper_scale for f in base.qp_cycles[OSQP])},
        )
    )
    return targets


def run_calibration(
    out: Path, work: Path, plan: CalibrationPlan | None = None, say: Callable[[str], None] = print
) -> list[Path]:
    """Calibrate, set the targets against the reference flights, and write OUT/RESULTS_FILE
    and OUT/flight_computers/NAME.toml: the paths written."""
    results = calibrate(plan or CalibrationPlan(), work, say)
    say("flying the reference flights")
    flights = {name: flight_solves(*flown) for name, flown in REFERENCE_FLIGHTS.items()}
    provisional = {t.name: t for t in calibrated_targets(results, 1.0)}
    results["paper"] = paper_scale(provisional[PAPER_BASE], flights["parallel-np20-nc10"])
    targets = calibrated_targets(results, results["paper"]["scale"])
    results["published"] = published_points({t.name: t for t in targets}, flights)
    out.mkdir(parents=True, exist_ok=True)
    (out / TARGETS_FOLDER).mkdir(exist_ok=True)
    written = [out / RESULTS_FILE]
    written[0].write_text(json.dumps(results, separators=(",", ":")) + "\n")
    for target in targets:
        path = out / TARGETS_FOLDER / f"{target.name}.toml"
        path.write_text(
            flight_computer_toml(target, f"Flight computer {target.name}: docs/timing.md")
        )
        written.append(path)
    return written
