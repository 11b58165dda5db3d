"""The compiled step (scenarios/flight/c/compiled_step.c) against the Python reference: one pid
update, and one parallel update replaying a stored plan, on random states and references,
within a tolerance float64 rounding allows (and a 1 % gain change outside it); a parallel step
whose trigger fires left to Python untouched; whole flights (pid, parallel, mpc, cascade)
within the cross-machine pin's tolerance, FMI 2.0 and 3.0; divergence, an interrupt,
observers and progress as the Python loop serves them; and a machine without a C compiler
flies the Python step after a one-line notice."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.compiled_mpc_twins import CompiledParallel
from quadcosim.controller.compiled_twins import CompiledPid
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import MpcPlan
from quadcosim.fmu.build import ensure_fmu
from quadcosim.fmu.plant import Plant
from quadcosim.fmu.plant_errors import CLOSED_MESSAGE
from quadcosim.registry import COMPILED_STEP, INPROC, PAPER_SCENARIOS, PYTHON_STEP
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight import compiled_flight, compiled_library
from quadcosim.scenarios.flight.compiled_types import RECORD_COLUMNS
from quadcosim.scenarios.flight.flight_record import (
    ABORTED,
    COMPLETED,
    DIVERGED,
    INTERRUPTED,
    FlightRecord,
)
from quadcosim.scenarios.flight.fly import RunInterrupted, controller_config, fly
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.wind import ConstantForce

EPS = np.finfo(np.float64).eps
ROUNDINGS = 256
"""An upper bound on the rounded operations from a state to its rotor thrusts (pid_step in
compiled_step.c counts about 150, libm calls included at one rounding each): the two steps may
differ by that many roundings of the step's largest magnitude, no more."""
TRIALS = 300
"""Random controllers, each stepped STEPS_PER_TRIAL times (its integrators and clock carried
from step to step, as in flight)."""
STEPS_PER_TRIAL = 4
CHANGE = 1.01


@pytest.fixture(scope="module")
def library():
    library = compiled_library.load_library()
    assert library is not None, "the compiled step did not build on a machine with a compiler"
    return library


def _random_step(rng: np.random.Generator, rows: int, t_s: float):
    state = VehicleState(
        rng.normal(0.0, 1.0, 3),
        rng.normal(0.0, 1.0, 3),
        rng.normal(0.0, 0.4, 3),
        rng.normal(0.0, 1.5, 3),
    )
    reference = ReferencePreview(
        t_s + 0.01 * np.arange(rows),
        rng.normal(0.0, 1.0, (rows, 3)),
        rng.normal(0.0, 1.0, (rows, 3)),
        rng.normal(0.0, 3.0, (rows, 3)),
        rng.normal(0.0, 2.0, rows),
        rng.normal(0.0, 1.0, rows),
    )
    return state, reference


NO_TRIGGER_M = 1e6
"""The error a stored plan was solved at in the random parallel steps: a threshold no random
error passes, so every step replays the plan (the steps the compiled step flies)."""


def _twins(library, name: str, config: ControllerConfig, python, other, rng):
    """The Python controller `python` and a compiled twin of `other` (both of `name`, flying
    `config`'s vehicle), reset (a new flight), the parallel ones holding the same random plan,
    solved at NO_TRIGGER_M."""
    python.reset()
    other.reset()
    mixer = Mixer(config.vehicle)
    if name == "pid":
        return python, CompiledPid(library, other, mixer)
    inputs = rng.normal(0.0, 1.0, (config.mpc.control_horizon_steps, 4))
    inputs[:, 0] += config.vehicle.hover_thrust_n
    for controller in (python, other):
        controller.trigger.store(MpcPlan(inputs.copy(), 0.0, 0), NO_TRIGGER_M)
    return python, CompiledParallel(library, other, mixer)


def _worst_excess(
    library,
    config: ControllerConfig,
    compiled_config: ControllerConfig,
    name: str = "pid",
    stop_above: float = math.inf,
) -> float:
    """The largest |compiled - Python| over random steps, in units of the rounding tolerance
    (the first one above stop_above, once one is)."""
    rng = np.random.default_rng(23)
    worst = 0.0
    steps = STEPS_PER_TRIAL if name == "pid" else config.mpc.control_horizon_steps - 1
    controllers = make_controller(name, config), make_controller(name, compiled_config)
    mixer = Mixer(config.vehicle)
    for _ in range(TRIALS):
        python, twin = _twins(library, name, config, *controllers, rng)
        for step in range(steps):
            t_s = 0.01 * step
            state, reference = _random_step(rng, config.preview_steps, t_s)
            command = python.update(t_s, state, reference)
            assert not command.mpc_triggered
            expected = np.concatenate(
                [command.thrust_torque, mixer.rotor_thrusts(command.thrust_torque)]
            )
            u, rotors = twin.update(t_s, state, reference)
            tolerance = ROUNDINGS * EPS * max(1.0, float(np.max(np.abs(expected))))
            excess = np.max(np.abs(np.concatenate([u, rotors]) - expected)) / tolerance
            worst = max(worst, float(excess))
            if worst > stop_above:
                return worst
    return worst


def test_the_record_columns_are_the_flight_records_fields_in_order():
    assert RECORD_COLUMNS == FlightRecord.array_names()


@pytest.mark.parametrize(
    ("name", "fuzzy_adaptive"), [("pid", True), ("pid", False), ("parallel", True)]
)
def test_one_compiled_step_is_the_python_step_within_rounding(library, name, fuzzy_adaptive):
    config = ControllerConfig(fuzzy_adaptive=fuzzy_adaptive)
    assert _worst_excess(library, config, config, name) <= 1.0


def _kp_changed(config: ControllerConfig) -> ControllerConfig:
    gains = config.position_pid
    return replace(config, position_pid=replace(gains, kp_1_s2=CHANGE * gains.kp_1_s2))


@pytest.mark.parametrize("name", ["pid", "parallel"])
def test_a_one_percent_gain_change_fails_the_step_tolerance(library, name):
    config = ControllerConfig()
    assert _worst_excess(library, config, _kp_changed(config), name, stop_above=1.0) > 1.0


def test_a_parallel_step_whose_trigger_fires_is_left_to_python(library):
    """The compiled step does not solve: it returns before changing anything, and Python flies
    the step (and solves)."""
    rng = np.random.default_rng(5)
    config = ControllerConfig()
    controllers = make_controller("parallel", config), make_controller("parallel", config)
    _, twin = _twins(library, "parallel", config, *controllers, rng)
    twin.parallel_controller.trigger.error_at_solve_m = 0.0  # any error passes the threshold
    state, reference = _random_step(rng, config.preview_steps, 0.0)
    integral = list(twin.controller.position.pid.integral)
    assert twin.update(0.0, state, reference) is None
    assert twin.parallel_controller.trigger.age_steps == 1
    assert twin.controller.position.pid.integral == integral
    assert twin.parallel_controller.update(0.0, state, reference).mpc_triggered


def _flight(name: str, step: str, controller: str = "pid", config=None, **kwargs):
    scenario = prepare_scenario(name).with_step(step)
    config = controller_config(scenario) if config is None else config(controller_config(scenario))
    transport = make_transport(INPROC, controller, config)
    return fly(scenario, transport, controller, **kwargs)


@pytest.fixture(scope="module")
def unchanged_cell(results_tool):
    """unchanged_cell(scenario, step, controller) -> the pinned metrics of that flight with its
    scenario's own config, flown once in this module: the comparison of whole flights and its
    negative control below both hold a flight to the same Python-step figure-8 flights."""
    cells = {}

    def cell(name: str, step: str, controller: str) -> dict:
        if (name, step, controller) not in cells:
            metrics = _flight(name, step, controller).metrics
            cells[name, step, controller] = results_tool.table_cell(metrics)
        return cells[name, step, controller]

    return cell


@pytest.mark.parametrize("controller", ["pid", "parallel", "mpc", "cascade"])
def test_whole_flights_match_within_the_pins_tolerance(
    library, results_tool, unchanged_cell, controller
):
    tool = results_tool
    tolerance = tool.read_pin()["tolerance"]
    flown = {
        step: {n: {controller: unchanged_cell(n, step, controller)} for n in PAPER_SCENARIOS}
        for step in (PYTHON_STEP, COMPILED_STEP)
    }
    assert not tool.moved(flown[PYTHON_STEP], flown[COMPILED_STEP], tolerance)


def _q_x_changed(config: ControllerConfig) -> ControllerConfig:
    q_x, *q_yz = config.mpc.q_position
    return replace(config, mpc=replace(config.mpc, q_position=(CHANGE * q_x, *q_yz)))


CHANGES = {"pid": _kp_changed, "parallel": _kp_changed, "mpc": _q_x_changed}
"""Each controller's 1 % change of a setting it uses: a position gain, an MPC weight."""


@pytest.mark.parametrize("controller", ["pid", "parallel", "mpc"])
def test_a_changed_gain_moves_a_flight_beyond_the_pins_tolerance(
    library, results_tool, unchanged_cell, controller
):
    """The negative control of the flight comparison: the same check catches a 1 % kp change."""
    tool = results_tool
    changed = _flight("figure8", COMPILED_STEP, controller, CHANGES[controller])
    reference = {"figure8": {controller: unchanged_cell("figure8", PYTHON_STEP, controller)}}
    flown = {"figure8": {controller: tool.table_cell(changed.metrics)}}
    assert tool.moved(reference, flown, tool.read_pin()["tolerance"])


def _same_record(a: FlightRecord, b: FlightRecord, tolerance_m: float) -> None:
    assert a.completed_steps == b.completed_steps
    assert (a.status, a.message) == (b.status, b.message)
    n = a.completed_steps
    np.testing.assert_allclose(a.position_m[:n], b.position_m[:n], rtol=0, atol=tolerance_m)
    np.testing.assert_array_equal(a.mpc_triggered[:n], b.mpc_triggered[:n])


POSITION_TOLERANCE_M = 1e-9
"""Positions of a short flight flown both ways: far above the rounding of a few thousand steps
(~1e-13 m), far below what a changed setting moves (a 1 % gain: ~1e-4 m)."""


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmi_2_and_3_plants_fly_alike_both_ways(library, fmi_version):
    scenario = prepare_scenario("pulse-wind", duration_s=9.0)
    records = []
    with Plant(fmu_path=ensure_fmu(fmi_version)) as plant:
        for step in (PYTHON_STEP, COMPILED_STEP):
            flown = scenario.with_step(step)
            transport = make_transport(INPROC, "pid", controller_config(flown))
            records.append(fly(flown, transport, "pid", plant=plant).record)
    _same_record(*records, POSITION_TOLERANCE_M)
    assert records[0].completed_steps == scenario.steps


class _Watcher:
    """Keeps what a FlightObserver is shown of every step."""

    def __init__(self) -> None:
        self.steps: list[tuple[int, float, np.ndarray, np.ndarray]] = []

    def step(self, step, t_s, state, output) -> None:
        self.steps.append((step, t_s, state.position_m.copy(), output.rotor_thrusts_n.copy()))

    def event(self, kind, step, t_s, message) -> None:
        pass


def test_a_diverging_flight_ends_alike_both_ways(library):
    records, watched = [], []
    for step in (PYTHON_STEP, COMPILED_STEP):
        scenario = replace(prepare_scenario("figure8").with_step(step), divergence_error_m=0.05)
        transport = make_transport(INPROC, "pid", controller_config(scenario))
        watcher = _Watcher()
        records.append(fly(scenario, transport, "pid", observers=[watcher]).record)
        watched.append([s[0] for s in watcher.steps])
    assert watched[0] == watched[1] == list(range(records[0].completed_steps - 1))
    assert records[0].status == DIVERGED
    assert 0 < records[0].completed_steps < prepare_scenario("figure8").steps
    _same_record(*records, POSITION_TOLERANCE_M)


def test_observers_see_every_step_as_the_python_loop_shows_them(library):
    watchers = {}
    for step in (PYTHON_STEP, COMPILED_STEP):
        watchers[step] = _Watcher()
        _flight("hover", step, observers=[watchers[step]])
    python, compiled = watchers[PYTHON_STEP].steps, watchers[COMPILED_STEP].steps
    assert [s[:2] for s in python] == [s[:2] for s in compiled]
    for (_, _, p_python, f_python), (_, _, p_compiled, f_compiled) in zip(
        python, compiled, strict=True
    ):
        np.testing.assert_allclose(p_compiled, p_python, rtol=0, atol=POSITION_TOLERANCE_M)
        np.testing.assert_allclose(f_compiled, f_python, rtol=0, atol=POSITION_TOLERANCE_M)


def test_an_interrupt_between_chunks_keeps_every_step_flown(library):
    seen = []

    def progress(done: int, total: int) -> None:
        seen.append(done)
        if done >= compiled_flight.CHUNK_STEPS:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted) as stopped:
        _flight("figure8", COMPILED_STEP, progress=progress)
    record = stopped.value.result.record
    assert seen == [compiled_flight.CHUNK_STEPS]
    assert record.status == INTERRUPTED
    assert record.completed_steps == compiled_flight.CHUNK_STEPS
    assert np.isfinite(record.position_m).all()


@pytest.mark.parametrize("step", [COMPILED_STEP, PYTHON_STEP])
def test_an_interrupt_after_the_last_step_ends_a_completed_flight(library, step):
    """The stop comes while the last chunk (or step) flies: every step is flown, so the flight
    is completed, and the interrupt still reaches the caller (a pool stops)."""

    def progress(done: int, total: int) -> None:
        if done == total:
            raise KeyboardInterrupt

    with pytest.raises(RunInterrupted) as stopped:
        _flight("hover", step, progress=progress)
    record = stopped.value.result.record
    assert (record.status, record.completed_steps) == (COMPLETED, record.steps)
    assert record.message == f"after {record.steps} steps ({record.steps // 100} s)"


def test_no_compiler_flies_the_python_step_after_a_one_line_notice(monkeypatch, capsys):
    fmu = ensure_fmu()  # the plant is built before the compiler goes missing
    expected = _flight("hover", PYTHON_STEP, fmu_path=fmu).record
    monkeypatch.setenv("CC", str(Path("/nonexistent") / "cc"))
    compiled_library.load_library.cache_clear()
    try:
        capsys.readouterr()
        flown = _flight("hover", COMPILED_STEP, fmu_path=fmu).record
        notice = capsys.readouterr().err.strip().splitlines()
    finally:
        compiled_library.load_library.cache_clear()
    assert notice[0].startswith("quadcosim: the compiled step is not available")
    assert "/nonexistent/cc" in notice[0]
    assert sum("compiled step" in line for line in notice) == 1
    _same_record(expected, flown, POSITION_TOLERANCE_M)


def test_the_controller_is_left_as_the_python_loop_leaves_it(library):
    """After a compiled flight the parallel controller's objects hold what Python's flight
    leaves them: the trigger's counts and age, the PID's integrals, the MPC channel's input."""
    controllers = {}
    for step in (PYTHON_STEP, COMPILED_STEP):
        scenario = prepare_scenario("figure8", duration_s=5.0).with_step(step)
        transport = make_transport(INPROC, "parallel", controller_config(scenario))
        fly(scenario, transport, "parallel")
        controllers[step] = transport.controller
    python, compiled = controllers[PYTHON_STEP], controllers[COMPILED_STEP]
    for name in ("steps", "solves", "age_steps"):
        assert getattr(compiled.trigger, name) == getattr(python.trigger, name), name
    assert python.trigger.solves > 1
    np.testing.assert_allclose(
        compiled.pid.position.pid.integral, python.pid.position.pid.integral, rtol=1e-9
    )
    np.testing.assert_allclose(compiled.mpc.last_input, python.mpc.last_input, rtol=1e-9)
    assert compiled.pid.clock.last_s == python.pid.clock.last_s


def test_a_plant_that_refuses_a_step_ends_the_flight_alike_both_ways(library):
    """Our FMU refuses a step whose state turns non-finite (a 1e308 N force): the compiled step
    raises the Plant's error as Plant.step does, the same status, step and message."""
    records = []
    for step in (PYTHON_STEP, COMPILED_STEP):
        scenario = replace(
            prepare_scenario("hover", duration_s=1.0).with_step(step),
            disturbances=(ConstantForce((1e308, 0.0, 0.0)),),
        )
        transport = make_transport(INPROC, "pid", controller_config(scenario))
        records.append(fly(scenario, transport, "pid").record)
    assert records[0].status == DIVERGED and "non-finite" in records[0].message
    assert records[0].completed_steps == 0
    assert (records[1].status, records[1].message) == (records[0].status, records[0].message)
    assert records[1].completed_steps == 0


@pytest.mark.parametrize("step", [COMPILED_STEP, PYTHON_STEP])
def test_a_plant_closed_mid_flight_ends_it_alike_both_ways(library, step):
    """The plant closed between two chunks (or steps), as a Dask worker's teardown closes it from
    another thread: the next step is refused without calling the freed instance (the compiled
    step called it, and a Dask worker died of a segmentation fault), the flight aborted."""
    scenario = prepare_scenario("hover", duration_s=5.0).with_step(step)
    with Plant(fmu_path=ensure_fmu()) as plant:

        def progress(done: int, total: int) -> None:
            if done >= compiled_flight.CHUNK_STEPS:
                plant.close()

        transport = make_transport(INPROC, "pid", controller_config(scenario))
        record = fly(scenario, transport, "pid", plant=plant, progress=progress).record
    assert record.status == ABORTED and CLOSED_MESSAGE in record.message, record.message
    assert record.completed_steps == compiled_flight.CHUNK_STEPS
