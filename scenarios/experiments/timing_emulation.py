"""Emulate the calibration's points on one core: build each harness, run it under QEMU with
the instruction-count plugin, and turn every counted region into a record (what it was, its
work's counts, its cycles by the cycle table)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.controller.mpc_export import gradient_map, write_solver_code
from quadcosim.errors import SetupError
from quadcosim.scenarios.experiments.timing_kernels import (
    HELD_OUT_PHASE,
    harness_outputs,
    kernel_header,
    python_outputs,
    twin_differences,
)
from quadcosim.scenarios.experiments.timing_points import KernelInputs, QpRecording
from quadcosim.timing.calibration.emulator import RegionPricer, disassemble, run_firmware
from quadcosim.timing.calibration.harness_data import qp_points_header
from quadcosim.timing.calibration.toolchain import C_SOURCES, Core, Toolchain, build_firmware
from quadcosim.timing.cost_model import qp_counts
from quadcosim.timing.work import KernelWork

KERNEL_REGIONS = {
    "fuzzy3": KernelWork(fuzzy_lookups=3),
    "fuzzy1": KernelWork(fuzzy_lookups=1),
    "position_pid": KernelWork(position_pid=1),
    "thrust_attitude": KernelWork(thrust_attitude=1),
    "attitude_loop": KernelWork(attitude_loop=1),
    "trigger_blend": KernelWork(trigger_blend=1),
    "observer_update": KernelWork(observer_update=1),
}
"""The kernel harness's regions and the work each is (the mixer's and mpc_prepare's from
their lines: saturated, rows)."""


@dataclass(frozen=True)
class Emulator:
    """The tools, the plugin and a work folder for one calibration run."""

    tools: Toolchain
    plugin: Path
    folder: Path

    def run(self, core: Core, elf: Path) -> tuple[list[Any], list[str], RegionPricer]:
        """(per-region counts, the harness's region lines, the ELF's pricer)."""
        regions, lines = run_firmware(self.tools, core, elf, self.plugin, elf.parent)
        pricer = RegionPricer(disassemble(self.tools, elf), core.double_fpu)
        lines = [line for line in lines if line.split()[:1] != ["outputs"]]
        if len(lines) != len(regions):
            raise SetupError(f"{elf.name}: {len(regions)} regions but {len(lines)} region lines")
        return regions, lines, pricer


def record_of_region(kind: str, pricer: RegionPricer, region: Any, **fields: Any) -> dict[str, Any]:
    """A region's record: its kind, instructions, cycles, transfers of control, double
    precision instructions, and the caller's fields."""
    cost = pricer.cost(region)
    return {
        "kind": kind,
        "instructions": cost.instructions,
        "cycles": cost.cycles,
        "taken": cost.taken,
        "double_precision": cost.double_precision,
        **fields,
    }


def emulate_qp(emulator: Emulator, core: Core, recording: QpRecording) -> list[dict[str, Any]]:
    """The records of a QP point on `core`: per solve its gradient and its solve, then the
    refactorisations."""
    point, mpc = recording.point, recording.mpc
    folder = emulator.folder / point.name
    osqp = folder / "osqp"
    if not (osqp / "qp_points.h").is_file():
        write_solver_code(mpc, osqp)
        g, c = gradient_map(mpc)
        parameters = np.array([solve.parameters for solve in recording.solves])
        (osqp / "qp_points.h").write_text(qp_points_header(g, c, parameters))
    sources = [*sorted((osqp / "src").glob("*.c")), osqp / "qp_workspace.c"]
    sources.append(C_SOURCES / "qp_harness.c")
    includes = [osqp, osqp / "inc" / "public", osqp / "inc" / "private"]
    elf = build_firmware(emulator.tools, core, sources, includes, folder / f"qp-{core.name}.elf")
    regions, lines, pricer = emulator.run(core, elf)
    size = mpc.qp_size
    multiply_adds = mpc.plan_kernels.gradient_multiply_adds
    common = {"point": point.name, "held_out": point.held_out}
    records = []
    for counts, line in zip(regions, lines, strict=True):
        fields = line.split()
        kind, step = fields[0], int(fields[1])
        if kind == "gradient":
            if step:
                continue  # the same multiply-adds every step: one record per point
            work = KernelWork(gradient_multiply_adds=multiply_adds)
            extra = {"counts": list(work.counts())}
        elif kind == "solve":
            iterations, rho_updates, status = (int(f) for f in fields[2:5])
            work_c = size.of_solve(iterations, rho_updates)
            desktop = recording.solves[step].work
            extra = {
                "counts": list(qp_counts(work_c)),
                "iterations": iterations,
                "factorisations": rho_updates,
                "status": status,
                "desktop_iterations": desktop.iterations,
                "desktop_factorisations": desktop.factorisations,
            }
        else:
            refactorised = np.subtract(
                qp_counts(size.of_solve(0, 1)), qp_counts(size.of_solve(0, 0))
            )
            extra = {"counts": refactorised.tolist(), "status": int(fields[2])}
        records.append(record_of_region(kind, pricer, counts, step=step, **common, **extra))
    return records


def emulate_kernels(
    emulator: Emulator, core: Core, inputs: KernelInputs, table: FuzzyTable
) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """The kernel harness's records on `core`, and the largest relative differences of its
    outputs from the Python's (timing_kernels.twin_differences)."""
    folder = emulator.folder / "kernels"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "kernel_points.h").write_text(kernel_header(inputs, table))
    sources = [C_SOURCES / "kernels.c", C_SOURCES / "kernel_harness.c"]
    elf = build_firmware(emulator.tools, core, sources, [folder], folder / f"k-{core.name}.elf")
    regions, lines, pricer = emulator.run(core, elf)
    records = []
    for counts, line in zip(regions, lines, strict=True):
        fields = line.split()
        kind, step = fields[0], int(fields[1])
        if step == 0:
            continue  # the first step: no previous state, a one-off (docs/timing.md)
        if kind == "mpc_prepare":
            work = KernelWork(mpc_prepare=1, reference_rows=int(fields[2]))
        elif kind == "mixer":
            work = KernelWork(mixer=1, mixer_saturations=int(fields[2]))
        else:
            work = KERNEL_REGIONS[kind]
        held_out = step % 4 == HELD_OUT_PHASE
        records.append(
            record_of_region(
                kind,
                pricer,
                counts,
                point="kernels",
                step=step,
                held_out=held_out,
                counts=list(work.counts()),
            )
        )
    console = (elf.parent / f"{elf.stem}.console").read_text().splitlines()
    differences = twin_differences(python_outputs(inputs, table), harness_outputs(console))
    return records, differences
