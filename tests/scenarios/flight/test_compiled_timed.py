"""The compiled step on a flight computer (scenarios/flight/compiled_timed.py, c/timed_step.c)
against the executive in Python: the same modelled times and counters (the timing block and the
timeline, exactly) and trajectories within the cross-machine pin's tolerance, for every
controller it flies, on the three shipped targets; the comparison catches a 1 % change of one
cost figure; what it does not fly (an offset-free controller, the Python step asked for)
falls back to the executive; observers see the same
steps; and the C's structure is the one Python mirrors."""

from __future__ import annotations

import ctypes
import json
from dataclasses import replace

import numpy as np
import pytest

from quadcosim.registry import COMPILED_STEP, INPROC, PYTHON_STEP
from quadcosim.scenarios.flight import compiled_library
from quadcosim.scenarios.flight.compiled_timed_types import Timed
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.targets import SHIPPED_FOLDER

DURATION_S = 4.0
"""Long enough for the pure MPC to diverge on stm32f405 (step 313: a flight that ends early)."""
FLIGHTS = (
    ("pid", "stm32f405", "skip", "inline"),
    ("parallel", "stm32f405", "skip", "inline"),
    ("parallel", "paper", "cap", "inline"),
    ("mpc", "stm32f405", "skip", "inline"),
    ("mpc", "stm32f405", "cap", "inline"),
    ("cascade", "stm32h743", "skip", "inline"),
    ("cascade", "stm32f405", "skip", "async"),
    ("parallel", "stm32f405", "skip", "async"),
    ("parallel", "stm32h743", "skip", "inline", 0.002),
    ("parallel", "stm32f405", "late", "inline"),
)
"""(controller, target, overrun policy, MPC task[, attitude period s]): every compiled task
program, every shipped target, the three policies, both async MPCs (the parallel's a sporadic
task its position task releases) and a fast attitude task; parallel on stm32f405 overruns (its
MPC skips releases, preempted by the position task; under `late` its jobs queue until it
diverges), the pure MPC there diverges unless its iterations are capped, the async MPCs miss
deadlines there."""
STEPS = (PYTHON_STEP, COMPILED_STEP)
CHANGED_FIGURE = ("position_pid", 1.01)
"""The negative control: one kernel's cycles 1 % higher."""


def _flight(
    controller: str,
    target,
    step: str,
    scenario=None,
    overrun: str = "skip",
    mpc: str = "inline",
    attitude_period_s: float | None = None,
):
    scenario = (scenario or load_scenario("figure8").with_duration(DURATION_S)).with_step(step)
    config = controller_config(scenario)
    computer = Deployment(target, overrun=overrun, mpc=mpc, attitude_period_s=attitude_period_s)
    transport = make_transport(INPROC, controller, config, computer=computer)
    result = fly(scenario, transport, controller)
    return result, transport


def _timing(result) -> str:
    """The timing block as text, the target's name left out (a file's path names it): NaNs
    compare equal, any other difference shows."""
    timing = {key: value for key, value in result.timing.items() if key != "flight_computer"}
    return json.dumps(timing, sort_keys=True)


@pytest.fixture(scope="module")
def flights():
    return {
        flight: {step: _flight(*flight[:2], step, None, *flight[2:]) for step in STEPS}
        for flight in FLIGHTS
    }


@pytest.mark.parametrize("flight", FLIGHTS)
def test_the_compiled_step_models_the_executives_times_and_counters(flights, flight):
    (python, _), (compiled, transport) = flights[flight].values()
    assert transport.compiled is not None, "the compiled step did not fly it"
    assert compiled.record.completed_steps == python.record.completed_steps
    assert compiled.record.status == python.record.status
    assert _timing(compiled) == _timing(python)
    assert compiled.timeline == python.timeline
    n = python.record.completed_steps
    np.testing.assert_array_equal(compiled.record.response_ms[:n], python.record.response_ms[:n])
    np.testing.assert_array_equal(
        compiled.record.mpc_triggered[:n], python.record.mpc_triggered[:n]
    )


@pytest.mark.parametrize("flight", FLIGHTS)
def test_compiled_trajectories_on_a_target_are_within_the_pins_tolerance(
    flights, results_tool, flight
):
    controller = flight[0]
    (python, _), (compiled, _) = flights[flight].values()
    cell = {step: {"figure8": {controller: results_tool.table_cell(r.metrics)}} for step, r in (
        (PYTHON_STEP, python), (COMPILED_STEP, compiled))}  # fmt: skip
    tolerance = results_tool.read_pin()["tolerance"]
    assert not results_tool.moved(cell[PYTHON_STEP], cell[COMPILED_STEP], tolerance)


@pytest.mark.parametrize(("factor", "same"), [(1.0, True), (CHANGED_FIGURE[1], False)])
def test_the_comparison_catches_a_one_percent_cost_change(flights, tmp_path, factor, same):
    """The negative control: stm32f405's file copied flies the same timing block; with one
    kernel 1 % dearer, another."""
    key = CHANGED_FIGURE[0]
    lines = (SHIPPED_FOLDER / "stm32f405.toml").read_text().splitlines()
    changed = [
        f"{key} = {float(line.split('=')[1]) * factor!r}" if line.startswith(f"{key} =") else line
        for line in lines
    ]
    assert (changed == lines) == same
    target = tmp_path / "stm32f405-copy.toml"
    target.write_text("\n".join(changed) + "\n")
    flown, transport = _flight("pid", str(target), COMPILED_STEP)
    assert transport.compiled is not None
    (python, _), _ = flights[FLIGHTS[0]].values()
    assert (_timing(flown) == _timing(python)) == same


@pytest.mark.parametrize(
    ("controller", "computer", "step"),
    [
        ("parallel-of", Deployment("stm32f405"), COMPILED_STEP),
        ("pid", Deployment("stm32f405"), PYTHON_STEP),
    ],
)
def test_what_the_compiled_step_does_not_fly_the_executive_flies(controller, computer, step):
    scenario = load_scenario("figure8").with_duration(0.1).with_step(step)
    config = controller_config(scenario)
    transport = make_transport(INPROC, controller, config, computer=computer)
    result = fly(scenario, transport, controller)
    assert transport.compiled is None
    assert result.record.completed_steps == scenario.steps


def test_the_c_structure_is_the_one_python_mirrors():
    library = compiled_library.load_library()
    assert library is not None
    assert library.timed_size() == ctypes.sizeof(Timed)


def test_a_diverged_flight_on_a_target_ends_where_the_executives_does():
    # A divergence bound of 0.1 mm ends the flight within its first steps: the compiled step
    # stops at the same step, with the same tallies.
    scenario = replace(load_scenario("figure8").with_duration(1.0), divergence_error_m=1e-4)
    python, _ = _flight("pid", "stm32f405", PYTHON_STEP, scenario)
    compiled, _ = _flight("pid", "stm32f405", COMPILED_STEP, scenario)
    assert python.record.status == compiled.record.status != "completed"
    assert compiled.record.completed_steps == python.record.completed_steps
    assert _timing(compiled) == _timing(python)


class _Watch:
    """What an observer sees of each step: the state's position, the rotor thrusts applied,
    whether an MPC solve completed (the desktop times left out)."""

    def __init__(self) -> None:
        self.steps: list[tuple] = []

    def step(self, step, t_s, state, output) -> None:
        command = output.command
        seen = (step, t_s, *state.position_m, *output.rotor_thrusts_n, command.mpc_triggered)
        self.steps.append(seen)

    def event(self, kind, step, t_s, message) -> None:
        self.steps.append((kind, step))


def test_observers_see_the_compiled_steps_on_a_target_as_the_executives():
    scenario = load_scenario("figure8").with_duration(1.0)
    seen = {}
    for step in (PYTHON_STEP, COMPILED_STEP):
        watch = _Watch()
        flown = scenario.with_step(step)
        transport = make_transport(
            INPROC, "parallel", controller_config(flown), computer=Deployment("stm32f405")
        )
        fly(flown, transport, "parallel", observers=(watch,))
        seen[step] = watch.steps
    assert len(seen[COMPILED_STEP]) == scenario.steps + 2  # started, the steps, completed
    assert seen[COMPILED_STEP] == seen[PYTHON_STEP]
