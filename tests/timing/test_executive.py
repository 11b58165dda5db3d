"""The executive: releases, overrun policies, the grid a command takes effect on, what it
reports; on a task program whose work (and so cost) each test sets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.contract import Command, VehicleState
from quadcosim.timing.deployment import Deployment
from quadcosim.timing.executive import Executive, hover_output
from quadcosim.timing.programs import Activation, Sample, iterations_within
from quadcosim.timing.tasks import TaskDecl

PERIOD_S = 0.010
STATE = VehicleState.hover_at(np.zeros(3))


def cost_us(counters) -> float:
    """1 µs per count of "us": a program's work is its cost."""
    return float(counters.get("us", 0.0))


class Program:
    """Tasks whose activations cost what `costs_us` says, in turn; the motor task writes its
    step number as thrust, so a test sees which command took effect."""

    def __init__(self, tasks, costs_us, requests=None) -> None:
        self.tasks = tuple(tasks)
        self.costs_us = {name: list(values) for name, values in costs_us.items()}
        self.requests = requests or {}
        self.runs: list[tuple[str, int, float | None]] = []
        self.published: list[str] = []

    def reset(self) -> None:
        self.runs.clear()

    def run(self, task, sample, budget_us, cost):
        self.runs.append((task, sample.step, budget_us))
        us = self.costs_us[task].pop(0) if len(self.costs_us[task]) > 1 else self.costs_us[task][0]
        decl = next(d for d in self.tasks if d.name == task)
        if not decl.writes_motors:
            return Activation({"us": us}, requests=self.requests.get(task, ()))
        thrust = np.full(4, float(sample.step))
        return Activation({"us": us}, Command(np.zeros(4)), thrust)

    def publish(self, task) -> None:
        self.published.append(task)


def executive(program, overrun="skip", resolution_s=None) -> Executive:
    computer = Deployment("stm32f405", resolution_s=resolution_s, overrun=overrun)
    ex = Executive(program, cost_us, computer, PERIOD_S, hover_output(4.0))
    ex.reset()
    return ex


def fly(ex, steps):
    return [ex.period(Sample(k, k * PERIOD_S, STATE, None)) for k in range(steps)]


def test_a_command_takes_effect_at_the_first_grid_point_at_or_after_its_completion() -> None:
    # 1.2 ms of work: done at t_k + 1.2 ms, in effect from the grid point t_k + 2 ms; exactly
    # 3 ms of work takes effect at t_k + 3 ms.
    motor = TaskDecl("control", writes_motors=True)
    out = fly(executive(Program([motor], {"control": [1200.0, 3000.0]})), 2)
    assert [i for i, _ in out[0].changes] == [0, 2]
    assert out[0].changes[0][1] == pytest.approx(np.full(4, 1.0))  # the hover thrust before
    assert out[0].changes[1][1][0] == 0.0 and out[0].response_ms == 2.0
    assert [i for i, _ in out[1].changes] == [0, 3] and out[1].response_ms == 3.0
    # a finer grid takes effect sooner
    fine = fly(executive(Program([motor], {"control": [1200.0]}), resolution_s=0.0001), 1)
    assert fine[0].changes[1][0] == 12 and fine[0].response_ms == pytest.approx(1.2)


def test_a_chain_at_one_instant_runs_producer_first_and_its_times_add_up() -> None:
    decls = [TaskDecl("position"), TaskDecl("attitude", writes_motors=True)]
    program = Program(decls, {"position": [700.0], "attitude": [600.0]})
    ex = executive(program)
    out = fly(ex, 3)
    assert [r[0] for r in program.runs[:2]] == ["position", "attitude"]
    assert program.published[:2] == ["position", "attitude"]
    assert all(o.response_ms == 2.0 for o in out)  # 1.3 ms of work -> the 2 ms grid point
    report = ex.report(3)
    assert report["tasks"]["attitude"]["response_ms"]["max"] == pytest.approx(1.3)
    assert report["tasks"]["position"]["response_ms"]["max"] == pytest.approx(0.7)
    assert report["utilisation"] == pytest.approx(1.3 / 10.0)
    assert report["warnings"] == []


def test_skip_holds_the_last_output_and_counts_the_skipped_releases() -> None:
    # 25 ms of work in a 10 ms period: step 0's command lands at 25 ms, the releases at 10 and
    # 20 ms are skipped (the last output held), step 3's runs.
    program = Program([TaskDecl("mpc", writes_motors=True)], {"mpc": [25_000.0, 1000.0]})
    ex = executive(program, "skip")
    out = fly(ex, 4)
    assert [r[1] for r in program.runs] == [0, 3]
    assert out[1].changes == ((0, out[0].changes[0][1]),)  # still the hover thrust
    assert [i for i, _ in out[2].changes] == [0, 5] and out[2].response_ms == 25.0
    block = ex.report(4)["tasks"]["mpc"]
    assert (block["activations"], block["skipped"], block["deadline_misses"]) == (4, 2, 3)
    assert ex.report(4)["warnings"][0].startswith("mpc missed 75 % of its deadlines")


def test_late_queues_every_activation_behind_the_last() -> None:
    program = Program([TaskDecl("mpc", writes_motors=True)], {"mpc": [15_000.0]})
    ex = executive(program, "late")
    out = fly(ex, 4)
    assert [r[1] for r in program.runs] == [0, 1, 2]  # step 3's has not started by 40 ms
    responses = [o.response_ms for o in out]
    assert responses[1] == 15.0 and responses[3] == 20.0  # each 5 ms later than the last
    block = ex.report(4)["tasks"]["mpc"]
    assert block["skipped"] == 0 and block["unfinished"] == 2 and block["demand"] > 1.0
    assert any("asked for 150 % of the core" in w for w in ex.report(4)["warnings"])


def test_cap_gives_a_solver_the_time_to_its_deadline_less_the_higher_priority_work() -> None:
    decls = [
        TaskDecl("position"),
        TaskDecl("attitude", writes_motors=True),
        TaskDecl("mpc", 2, solver=True),
    ]
    program = Program(decls, {"position": [500.0], "attitude": [1500.0], "mpc": [1000.0]})
    fly(executive(program, "cap"), 2)
    (_, _, budget) = next(r for r in program.runs if r[0] == "mpc")
    # released at 0, due at 20 ms, starts at 2 ms; position and attitude come again at 10 ms
    assert budget == pytest.approx(20_000.0 - 2_000.0 - 2_000.0)
    assert all(b is None for task, _, b in program.runs if task != "mpc")


def test_iterations_within_a_budget_for_an_affine_cost() -> None:
    def counters(iterations: int):
        return {"us": 100.0 + 40.0 * iterations}

    assert iterations_within(500.0, counters, cost_us) == 10
    assert iterations_within(50.0, counters, cost_us) == 1  # at least one iteration
    assert iterations_within(500.0, lambda i: {"us": 10.0}, cost_us) is None


def test_a_sporadic_task_is_released_by_a_request_with_its_requesters_sample() -> None:
    decls = [
        TaskDecl("position"),
        TaskDecl("attitude", writes_motors=True),
        TaskDecl("mpc", solver=True, sporadic=True),
    ]
    program = Program(
        decls, {"position": [100.0], "attitude": [100.0], "mpc": [3000.0]}, {"position": ("mpc",)}
    )
    ex = executive(program)
    fly(ex, 2)
    assert [r[:2] for r in program.runs] == [
        ("position", 0),
        ("attitude", 0),
        ("mpc", 0),
        ("position", 1),
        ("attitude", 1),
        ("mpc", 1),
    ]
    jobs = [j for j in ex.timeline().jobs if j[0] == "mpc"]
    assert jobs[0][1] == 100_000  # released when position completed, 0.1 ms in


def test_a_grid_that_does_not_divide_the_period_is_refused() -> None:
    program = Program([TaskDecl("c", writes_motors=True)], {"c": [1.0]})
    computer = Deployment("stm32f405", resolution_s=0.0003)
    with pytest.raises(ValueError, match="must divide the control period"):
        Executive(program, cost_us, computer, PERIOD_S, hover_output(4.0))


def test_before_any_command_the_motors_hold_the_hover_thrust() -> None:
    out = fly(executive(Program([TaskDecl("c", writes_motors=True)], {"c": [20_000.0]})), 1)
    assert out[0].changes == ((0, out[0].applied.rotor_thrusts_n),)
    assert out[0].applied.rotor_thrusts_n == pytest.approx(np.full(4, 1.0))
    assert math.isnan(out[0].response_ms)


def test_a_fast_attitude_task_is_released_within_the_period_with_the_state_sampled_there() -> None:
    decls = [TaskDecl("position"), TaskDecl("attitude", writes_motors=True, fast=True)]
    program = Program(decls, {"position": [300.0], "attitude": [200.0]})
    computer = Deployment("stm32f405", attitude_period_s=0.002)
    ex = Executive(program, cost_us, computer, PERIOD_S, hover_output(4.0))
    ex.reset()
    assert [t.name for t in ex.tasks] == ["attitude", "position"]  # 2 ms before 10 ms
    out = ex.period(Sample(0, 0.0, STATE, None))
    offsets = [out.sample_at]
    while out.sample_at < ex.grid_steps:
        out = ex.resume(out.sample_at, STATE)
        offsets.append(out.sample_at)
    assert offsets == [2, 4, 6, 8, 10]
    assert [r[0] for r in program.runs] == ["attitude", "position"] + ["attitude"] * 4
    assert ex.report(1)["tasks"]["attitude"]["activations"] == 5
    # each attitude command lands at the grid point after its release + 0.2 ms (+ 0.3 ms at
    # t = 0, where the position task's release waits behind it): 1 ms after its own sample
    assert out.response_ms == 1.0


def test_an_attitude_period_must_divide_the_control_period_and_fit_the_grid() -> None:
    computer = Deployment("stm32f405", attitude_period_s=0.003)
    assert computer.problem(PERIOD_S)[0] == "attitude_period_s"
    assert "must divide the control period" in computer.problem(PERIOD_S)[1]
    fine = Deployment("stm32f405", attitude_period_s=0.0025)
    assert "whole number of the plant's grid steps" in fine.problem(PERIOD_S)[1]
    assert Deployment("stm32f405", attitude_period_s=0.002).problem(PERIOD_S) is None
