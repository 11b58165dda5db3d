"""The task programs of the controllers that pair an MPC with a PID path: cascade (the MPC
outer loop, the attitude loop inner) and parallel (the blend of the two), with the MPC inline
(a task of the same period, run before the task that writes the motors) or asynchronous (a
task of its own at the lowest priority, fed the state of its release, its plan used from its
completion on while the PID path keeps its period, as the Crazyflie runs TinyMPC).

An asynchronous plan solved from the state of step j is used at step k by its input k - j
(the last one past its end): the plan is shifted by its own latency. With the offset-free MPC
the observer runs in the PID path every step (it needs every step's state and input), and a
plan being solved keeps the estimate the plan in use was solved with until it is published.
The observer's work (its update, the mixer `applied` passes the input through) is counted in
the task that writes the motors, where the step's input is applied.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from quadcosim.contract import Command
from quadcosim.controller.cascade import CascadeController
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import MpcPlan
from quadcosim.controller.parallel import ParallelController, blend
from quadcosim.controller.pid_controller import AttitudeSetpoint
from quadcosim.controller.position_loop import tracking_error_m
from quadcosim.controller.task_work import (
    ATTITUDE,
    BLEND,
    NOTHING,
    SolverWork,
    TaskWork,
    position_work,
)
from quadcosim.timing.activation_cost import ActivationCost
from quadcosim.timing.programs import Activation, Sample
from quadcosim.timing.tasks import TaskDecl


class _Solved(NamedTuple):
    """A plan, the step whose state it was solved from, and what it was solved with."""

    plan: MpcPlan
    step: int
    error_m: float = math.nan
    estimate: object = None


def _mpc_decl(period_steps: int, asynchronous: bool, sporadic: bool = False) -> TaskDecl:
    return TaskDecl(
        "mpc",
        period_steps if asynchronous else 1,
        solver=True,
        sporadic=sporadic and asynchronous,
        doc="the MPC: reference, linear cost, QP",
    )


class CascadeProgram:
    """Controller C (and cascade-of): the MPC outer loop -> the attitude loop (motors)."""

    def __init__(
        self,
        controller: CascadeController,
        mixer: Mixer,
        asynchronous: bool = False,
        mpc_period_steps: int = 1,
    ) -> None:
        self.controller, self.mixer, self.asynchronous = controller, mixer, asynchronous
        attitude = TaskDecl(
            "attitude", writes_motors=True, fast=True, doc="attitude PD, mixer, motors"
        )
        mpc = _mpc_decl(mpc_period_steps, asynchronous)
        self.tasks = (attitude, mpc) if asynchronous else (mpc, attitude)
        self.work = SolverWork(controller.channel.mpc)
        self.attitude_work = TaskWork(ATTITUDE, controller.channel.step_kernels)
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self._pending: _Solved | None = None
        self._solved: _Solved | None = None

    def run(
        self, task: str, sample: Sample, budget_us: float | None, cost: ActivationCost
    ) -> Activation:
        channel = self.controller.channel
        if task == "mpc":
            if not self.asynchronous:
                channel.observe(sample.state)
            cap = self.work.cap(budget_us, cost)
            plan = channel.plan(sample.t_s, sample.state, sample.reference, cap)
            self._pending = _Solved(plan, sample.step)
            return Activation(self.work.plan_work(plan), solved=True, solve_ms=plan.solve_ms)
        if self.asynchronous:
            channel.observe(sample.state)
        solved = self._solved
        if solved is None:
            return Activation(NOTHING)  # no plan yet: the motors hold
        age = sample.step - solved.step  # < 0: this job ran late, past a plan of a newer state
        inputs = solved.plan.inputs[min(max(age, 0), len(solved.plan.inputs) - 1)]
        channel.note_applied(inputs)
        thrust, roll, pitch, yaw = inputs.tolist()
        state = sample.state
        u2, u3, u4 = self.controller.attitude.torques(
            (roll, pitch, yaw), state.euler_rad.tolist(), state.body_rates_rad_s.tolist()
        )
        u = np.array([thrust, u2, u3, u4])
        channel.applied(u)
        fresh = age == 0
        command = Command(u, math.nan, fresh, solved.plan.solve_ms if fresh else 0.0)
        thrusts = self.mixer.rotor_thrusts(u)
        return Activation(
            self.attitude_work.of(self.mixer, channel.mixer_saturated), command, thrusts
        )

    def publish(self, task: str) -> None:
        if task == "mpc":
            self._solved = self._pending


class ParallelProgram:
    """Controller D (and parallel-of): position (PID, fuzzy, trigger), the event-triggered
    MPC, attitude (the PID channel's torques, the blend, mixer, motors)."""

    def __init__(
        self,
        controller: ParallelController,
        mixer: Mixer,
        asynchronous: bool = False,
        mpc_period_steps: int = 1,
    ) -> None:
        self.controller, self.mixer, self.asynchronous = controller, mixer, asynchronous
        position = TaskDecl("position", doc="fuzzy PID, alpha, the event trigger")
        attitude = TaskDecl(
            "attitude", writes_motors=True, fast=True, doc="PD, blend, mixer, motors"
        )
        mpc = _mpc_decl(mpc_period_steps, asynchronous, sporadic=True)
        self.tasks = (position, attitude, mpc) if asynchronous else (position, mpc, attitude)
        self.work = SolverWork(controller.mpc.mpc)
        self.position_work = position_work(controller.pid.position.fuzzy is not None, True)
        self.attitude_work = TaskWork(ATTITUDE + BLEND, controller.mpc.step_kernels)
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self._pending_position = self._position_out = None
        self._pending_mpc: tuple[np.ndarray, bool, float] | _Solved | None = None
        self._mpc_out: tuple[np.ndarray, bool, float] | None = None
        self._solved: _Solved | None = None

    def run(
        self, task: str, sample: Sample, budget_us: float | None, cost: ActivationCost
    ) -> Activation:
        if task == "position":
            return self._run_position(sample)
        if task == "mpc":
            return self._run_mpc(sample, self.work.cap(budget_us, cost))
        return self._run_attitude(sample)

    def publish(self, task: str) -> None:
        if task == "position":
            self._position_out = self._pending_position
        elif task == "mpc" and self.asynchronous:
            solved = self._pending_mpc
            self.controller.trigger.adopt(solved.plan, solved.error_m)
            self.controller.mpc.planned_estimate = solved.estimate
            self._solved = solved
        elif task == "mpc":
            self._mpc_out = self._pending_mpc

    def _run_position(self, sample: Sample) -> Activation:
        pid, trigger = self.controller.pid, self.controller.trigger
        setpoint = pid.attitude_setpoint(sample.t_s, sample.state, sample.reference)
        error_m, alpha = pid.error_norm_m(), pid.fusion_weight()
        triggered = trigger.should_solve(error_m)
        self._pending_position = (setpoint, error_m, alpha, triggered, sample.step)
        requests = ("mpc",) if self.asynchronous and triggered else ()
        return Activation(self.position_work, requests=requests)

    def _run_mpc(self, sample: Sample, cap: int | None) -> Activation:
        mpc, trigger = self.controller.mpc, self.controller.trigger
        if self.asynchronous:
            error_m = tracking_error_m(sample.state, sample.reference)
            in_use = mpc.planned_estimate
            plan = mpc.plan(sample.t_s, sample.state, sample.reference, cap)
            self._pending_mpc = _Solved(plan, sample.step, error_m, mpc.planned_estimate)
            mpc.planned_estimate = in_use  # the plan in use keeps its own until this one lands
            return Activation(self.work.plan_work(plan), solved=True, solve_ms=plan.solve_ms)
        _, error_m, _, triggered, _ = self._position_out
        mpc.observe(sample.state)
        if triggered:
            plan = mpc.plan(sample.t_s, sample.state, sample.reference, cap)
            self._pending_mpc = (trigger.store(plan, error_m), True, plan.solve_ms)
            return Activation(self.work.plan_work(plan), solved=True, solve_ms=plan.solve_ms)
        u_mpc = mpc.retarget(trigger.replay())
        mpc.note_applied(u_mpc)
        self._pending_mpc = (u_mpc, False, 0.0)
        return Activation(NOTHING)

    def _run_attitude(self, sample: Sample) -> Activation:
        position = self._position_out
        if position is None:
            return Activation(NOTHING)  # nothing to track yet: the motors hold
        setpoint, _, alpha, _, _ = position
        u_mpc, fresh, solve_ms = self._mpc_input(sample)
        p2, p3, p4 = self.controller.pid.setpoint_torques(setpoint, sample.state)
        return self._blend(setpoint, (p2, p3, p4), u_mpc, alpha, fresh, solve_ms)

    def _mpc_input(self, sample: Sample) -> tuple[np.ndarray, bool, float]:
        """This step's MPC channel input: the inline task's output, or (async) the plan in use
        at its age (the equilibrium before the first output or plan lands)."""
        mpc = self.controller.mpc
        if not self.asynchronous:
            if self._mpc_out is None:  # a fast attitude task before the MPC's first output
                return mpc.mpc.equilibrium_input, False, 0.0
            return self._mpc_out
        mpc.observe(sample.state)
        solved = self._solved
        if solved is None:
            return mpc.mpc.equilibrium_input, False, 0.0
        age = sample.step - solved.step
        u_mpc = mpc.retarget(self.controller.trigger.replay_at(age))
        mpc.note_applied(u_mpc)
        return u_mpc, age == 0, solved.plan.solve_ms if age == 0 else 0.0

    def _blend(
        self,
        setpoint: AttitudeSetpoint,
        torques: tuple[float, float, float],
        u_mpc: np.ndarray,
        alpha: float,
        fresh: bool,
        solve_ms: float,
    ) -> Activation:
        """u = alpha u_mpc + (1 - alpha) u_pid, as ParallelController.update blends."""
        u = blend(alpha, u_mpc, (setpoint.thrust_n, *torques))
        self.controller.mpc.applied(u)
        gains = self.controller.pid.mean_gains()
        command = Command(u, alpha, fresh, solve_ms, gains)
        thrusts = self.mixer.rotor_thrusts(u)
        work = self.attitude_work.of(self.mixer, self.controller.mpc.mixer_saturated)
        return Activation(work, command, thrusts)
