"""The controllers' task programs: what the tasks declare, the MPC's iteration cap, and the
asynchronous MPC's plan used at its age."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.task_programs import task_program
from quadcosim.controller.task_work import MIXER
from quadcosim.registry import ALL_CONTROLLER_NAMES
from quadcosim.scenarios.flight.simulate import preview_at, reference_table
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.activation_cost import activation_cost
from quadcosim.timing.programs import Sample
from quadcosim.timing.work import StepWork

CONFIG = ControllerConfig()
COST = activation_cost("stm32f405")


def _samples(steps: int) -> list[Sample]:
    scenario = load_scenario("figure8")
    table = reference_table(scenario, CONFIG.preview_steps)
    state = VehicleState.hover_at(np.array([0.2, -0.1, 1.1]))  # off the reference: MPC works
    return [
        Sample(k, k * CONFIG.control_period_s, state, preview_at(table, k, CONFIG.preview_steps))
        for k in range(steps)
    ]


def _program(name: str, mpc: str = "inline"):
    return task_program(make_controller(name, CONFIG), Mixer(CONFIG.vehicle), mpc)


@pytest.mark.parametrize("name", ALL_CONTROLLER_NAMES)
def test_every_controller_declares_one_motor_task_and_its_mpc_as_a_solver(name) -> None:
    for mode in ("inline", "async"):
        tasks = _program(name, mode).tasks
        assert sum(t.writes_motors for t in tasks) == 1
        assert [t.name for t in tasks if t.solver] == (["mpc"] if name != "pid" else [])


def test_the_cap_bounds_the_solvers_iterations_and_its_cost_fits_the_budget() -> None:
    (sample,) = _samples(1)
    free = _program("mpc")
    free.reset()
    uncapped = free.run("mpc", sample, None, COST).work.qp.iterations
    capped = _program("mpc")
    capped.reset()
    solver = capped.work
    per_iteration = COST(solver.work(1)) - COST(solver.work(0))
    fixed = solver.work(0)
    budget_us = COST(StepWork(fixed.kernels + MIXER[False], fixed.qp)) + 3.5 * per_iteration
    activation = capped.run("mpc", sample, budget_us, COST)
    assert uncapped > 3 and activation.work.qp.iterations == 3
    assert COST(activation.work) <= budget_us
    assert np.all(np.isfinite(activation.rotor_thrusts_n))  # the best iterate, not an error


def test_an_asynchronous_plan_is_used_at_its_age() -> None:
    # cascade, async: the plan solved from step 0 is published; at step 3 the attitude loop
    # tracks its input 3, and its thrust is that input's U1
    program = _program("cascade", "async")
    program.reset()
    samples = _samples(4)
    program.run("mpc", samples[0], None, COST)
    assert program.run("attitude", samples[0], None, COST).command is None  # not published
    program.publish("mpc")
    plan = program._solved.plan
    activation = program.run("attitude", samples[3], None, COST)
    assert activation.command.thrust_torque[0] == plan.inputs[3][0]
    assert not np.array_equal(plan.inputs[3], plan.inputs[0])


def test_the_asynchronous_parallel_mpc_is_requested_when_the_trigger_fires() -> None:
    program = _program("parallel", "async")
    program.reset()
    (sample,) = _samples(1)
    assert program.run("position", sample, None, COST).requests == ("mpc",)  # no plan yet
    program.publish("position")
    before = program.run("attitude", sample, None, COST)  # the equilibrium, no plan yet
    assert before.command is not None and not before.command.mpc_triggered
