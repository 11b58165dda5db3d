"""One small calibration point on the emulated Cortex-M4F: the harness, the plugin, the cycle
table and the shipped figures together (needs gcc-arm-none-eabi, libnewlib-arm-none-eabi,
qemu-system-arm: skipped without them, failed under CI)."""

from __future__ import annotations

import dataclasses
import os

import pytest

from quadcosim.controller.fuzzy_table import FuzzyTable
from quadcosim.errors import SetupError
from quadcosim.scenarios.experiments.timing_emulation import Emulator, emulate_kernels, emulate_qp
from quadcosim.scenarios.experiments.timing_points import QpPoint, record_kernel_inputs, record_qp
from quadcosim.timing.calibration.emulator import run_firmware
from quadcosim.timing.calibration.toolchain import (
    C_SOURCES,
    COMMON_CFLAGS,
    CORES,
    OWN_SOURCE_WARNINGS,
    build_plugin,
    find_toolchain,
    run_tool,
)
from quadcosim.timing.cost_model import cost_cycles
from quadcosim.timing.targets import load_flight_computer
from quadcosim.timing.work import OSQP, QpWork

M4 = CORES[0]
POINT = QpPoint("full", 10, 4)
GOAL = 0.25
"""The cost model's goal against emulated points (docs/timing.md)."""
TWIN_TOLERANCE = 1e-4
"""C twins in single precision against the Python in double: float32 rounds each operation to
6e-8 relative and the chains are a few hundred operations long (measured: below 2e-6; a
wrong index in a twin showed as 0.25)."""


@pytest.fixture(scope="module")
def emulator(tmp_path_factory) -> Emulator:
    try:
        tools = find_toolchain()
    except SetupError as missing:
        if os.environ.get("CI"):
            pytest.fail(f"{missing}; under CI this test must run")
        pytest.skip(str(missing))
    folder = tmp_path_factory.mktemp("calibration")
    return Emulator(tools, build_plugin(tools, folder), folder)


@pytest.fixture(scope="module")
def qp(emulator):
    recording = record_qp(POINT, steps=3)
    return recording, emulate_qp(emulator, M4, recording)


def _solves(records):
    return [r for r in records if r["kind"] == "solve"]


def test_the_emulated_solver_solves_the_flights_qps_single_precision(qp) -> None:
    recording, records = qp
    solves = _solves(records)
    assert len(solves) == 3 and all(r["status"] == 1 for r in solves)
    assert solves[0]["iterations"] == recording.solves[0].work.iterations  # cold: same start
    assert all(r["double_precision"] == 0 for r in records)
    assert [r["kind"] for r in records].count("factorisation") == 3


def test_the_shipped_figures_price_the_point_within_the_goal(qp) -> None:
    recording, records = qp
    f405 = load_flight_computer("stm32f405")
    halved = dataclasses.replace(f405, qp_cycles={OSQP: tuple(f / 2 for f in f405.qp_cycles[OSQP])})
    size = recording.mpc.qp_size
    for record in _solves(records):
        work = dataclasses.replace(
            size, iterations=record["iterations"], factorisations=record["factorisations"]
        )
        assert isinstance(work, QpWork)
        error = cost_cycles(f405, work) / record["cycles"] - 1.0
        assert abs(error) < GOAL, (record["step"], error)
        assert abs(cost_cycles(halved, work) / record["cycles"] - 1.0) > GOAL  # it can fail


def test_the_counts_are_exact_and_repeatable(emulator, qp) -> None:
    elf = emulator.folder / POINT.name / f"qp-{M4.name}.elf"
    first, _ = run_firmware(emulator.tools, M4, elf, emulator.plugin, elf.parent)
    again, _ = run_firmware(emulator.tools, M4, elf, emulator.plugin, elf.parent)
    assert first == again and len(first) == 2 * 3 + 3


@pytest.fixture(scope="module")
def kernels(emulator):
    inputs = record_kernel_inputs(count=4, every=80)
    return emulate_kernels(emulator, M4, inputs, FuzzyTable.load_or_build())


def test_the_c_twins_compute_what_the_python_computes(kernels) -> None:
    records, differences = kernels
    assert set(differences) == {"u_pid", "rotor_thrusts", "model_disturbance", "alpha"}
    assert max(differences.values()) < TWIN_TOLERANCE, differences
    assert {r["kind"] for r in records} >= {"fuzzy3", "mixer", "observer_update", "mpc_prepare"}
    assert all(r["double_precision"] == 0 for r in records)


def test_our_c_compiles_without_a_warning(emulator, qp, kernels) -> None:
    generated = emulator.folder / "kernels"  # the headers the two runs wrote
    osqp = emulator.folder / POINT.name / "osqp"
    includes = [f"-I{f}" for f in (generated, osqp, osqp / "inc" / "public", C_SOURCES)]
    includes.append(f"-I{osqp / 'inc' / 'private'}")
    flags = [f for f in COMMON_CFLAGS if f != "-w"]
    for core in CORES:
        for source in ("startup.c", "kernels.c", "kernel_harness.c", "qp_harness.c"):
            run_tool(
                [
                    emulator.tools.cross_gcc,
                    *core.cflags,
                    *flags,
                    *OWN_SOURCE_WARNINGS,
                    "-fsyntax-only",
                    *includes,
                    str(C_SOURCES / source),
                ],
                f"{source} for {core.name}",
            )
