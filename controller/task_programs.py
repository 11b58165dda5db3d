"""Each controller's tasks on a flight computer, and what each task counts of its work.

A task program (timing/programs.py) splits a controller's update into the tasks a flight
controller runs it as, declared once per controller (docs/scheduling.md, "Tasks"):

    pid            position (fuzzy PID, thrust and attitude inversion) > attitude (PD, mixer)
    mpc, mpc-of    mpc (reference, QP, mixer)
    cascade(-of)   inline: mpc (the outer loop) > attitude;  async: attitude > mpc
    parallel(-of)  inline: position > mpc > attitude (the blend, mixer);
                   async: position > attitude > mpc (released when the trigger fires)

(highest priority first; the motors are written by the last of the PID path)

Run back to back at one instant (zero compute time) the tasks compute exactly what the
controller's update() does. Each run returns its work (timing/work.py); the
`task_program` factory builds the program of any controller; the MPC-bearing ones are in
mpc_task_programs.py, what each task counts in task_work.py.
"""

from __future__ import annotations

import math

import numpy as np

from quadcosim.contract import Command, Controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.pid_controller import AttitudeSetpoint, PidController
from quadcosim.controller.task_work import (
    ATTITUDE,
    MIXER,
    NOTHING,
    SolverWork,
    TaskWork,
    position_work,
)
from quadcosim.errors import InputError
from quadcosim.registry import OFFSET_FREE_SUFFIX
from quadcosim.timing.activation_cost import ActivationCost
from quadcosim.timing.programs import Activation, Sample, TaskProgram
from quadcosim.timing.tasks import TaskDecl


class PidProgram:
    """Controller A as two tasks: position (PID, fuzzy, inversion) -> attitude (PD, mixer)."""

    tasks = (
        TaskDecl("position", doc="fuzzy PID, thrust and attitude inversion"),
        TaskDecl("attitude", writes_motors=True, fast=True, doc="attitude PD, mixer, motors"),
    )

    def __init__(self, controller: PidController, mixer: Mixer) -> None:
        self.controller, self.mixer = controller, mixer
        self.position_work = position_work(controller.position.fuzzy is not None, False)
        self.attitude_work = TaskWork(ATTITUDE, None)
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self._pending: AttitudeSetpoint | None = None
        self._setpoint: AttitudeSetpoint | None = None

    def run(
        self, task: str, sample: Sample, budget_us: float | None, cost: ActivationCost
    ) -> Activation:
        pid = self.controller
        if task == "position":
            self._pending = pid.attitude_setpoint(sample.t_s, sample.state, sample.reference)
            return Activation(self.position_work)
        setpoint = self._setpoint
        if setpoint is None:
            return Activation(NOTHING)  # nothing to track yet: the motors hold
        u2, u3, u4 = pid.setpoint_torques(setpoint, sample.state)
        u = np.array((setpoint.thrust_n, u2, u3, u4))
        command = Command(u, math.nan, False, 0.0, pid.mean_gains())
        thrusts = self.mixer.rotor_thrusts(u)
        return Activation(self.attitude_work.of(self.mixer), command, thrusts)

    def publish(self, task: str) -> None:
        if task == "position":
            self._setpoint = self._pending


class MpcProgram:
    """Controller B (and mpc-of) as one task: reference, QP, mixer, motors (and the
    offset-free observer)."""

    tasks = (TaskDecl("mpc", writes_motors=True, solver=True, doc="reference, QP, mixer"),)

    def __init__(self, controller: Controller, mixer: Mixer) -> None:
        from quadcosim.controller.mpc_controller import plan_every_step

        self.controller, self.mixer, self._plan = controller, mixer, plan_every_step
        channel = controller.channel
        self.work = SolverWork(channel.mpc)
        self._motors = {
            (mixed, seen): MIXER[mixed] + channel.step_kernels[seen]
            for mixed in (False, True)
            for seen in (False, True)
        }

    def reset(self) -> None:
        self.controller.reset()

    def run(
        self, task: str, sample: Sample, budget_us: float | None, cost: ActivationCost
    ) -> Activation:
        channel = self.controller.channel
        cap = self.work.cap(budget_us, cost, self._motors[False, False])
        plan = self._plan(channel, sample.t_s, sample.state, sample.reference, cap)
        u = plan.inputs[0]
        channel.applied(u)
        command = Command(u.copy(), math.nan, True, plan.solve_ms)
        thrusts = self.mixer.rotor_thrusts(u)
        motors = self._motors[self.mixer.last_saturated, channel.mixer_saturated]
        work = self.work.plan_work(plan, motors)
        return Activation(work, command, thrusts, solved=True, solve_ms=plan.solve_ms)

    def publish(self, task: str) -> None:
        pass


def task_program(
    controller: Controller,
    mixer: Mixer,
    mpc: str = "inline",
    mpc_period_steps: int = 1,
    fast_attitude: bool = False,
) -> TaskProgram:
    """The task program of a controller made by controller/factory.py (module doc's table);
    mpc: "inline" or "async" (parallel, cascade and their -of; the others have no separate
    MPC task and fly as inline), mpc_period_steps: the async MPC's period in control periods;
    fast_attitude: the attitude task runs more often than once a control period (InputError
    for the offset-free controllers, whose observer measures once a period)."""
    base = controller.name.removesuffix(OFFSET_FREE_SUFFIX)
    if fast_attitude and controller.name.endswith(OFFSET_FREE_SUFFIX):
        raise InputError(
            f"{controller.name}: an attitude task faster than the control period does not "
            "suit the offset-free MPC, whose observer measures once a control period "
            "(leave attitude_period_s out, or fly pid, cascade or parallel)"
        )
    if base == "pid":
        return PidProgram(controller, mixer)
    if base == "mpc":
        return MpcProgram(controller, mixer)
    from quadcosim.controller.mpc_task_programs import CascadeProgram, ParallelProgram

    program = CascadeProgram if base == "cascade" else ParallelProgram
    return program(controller, mixer, mpc == "async", mpc_period_steps)
