"""The controller process's compiled step: timed_step (controller/step.py) through the
controller's compiled twin (compiled_twins.py, compiled_mpc_twins.py), its state kept in C from
step to step; and which controllers have a twin (compiled_controller, which the in-process
compiled step asks too).

The twin is built, and the Python controller's state loaded into it, at the first compiled step
after `release()`; release() gives the Python controller its state back (store) and drops the
twin, so whoever touches the controller next (a new flight's reset, a gain changed in flight,
a failsafe's reset) finds exactly what Python would have left, and the next compiled step
starts from what they leave (constants included: a retune rebuilds the twin). A step the C
declines (the parallel controller's trigger fires, so OSQP solves; a step where Python raises)
is flown by Python, the state stored first and loaded again after.
"""

from __future__ import annotations

import ctypes
import math
import time

import numpy as np

from quadcosim.contract import (
    ActuatorOutput,
    Command,
    Controller,
    ReferencePreview,
    VehicleState,
)
from quadcosim.controller.compiled_structs import PTR, Reference
from quadcosim.controller.compiled_twins import CompiledPid
from quadcosim.controller.controller_library import load_library
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.pid_controller import PidController
from quadcosim.controller.step import timed_step
from quadcosim.registry import COMPILED_STEP, STEP_IMPLEMENTATIONS
from quadcosim.units import NS_PER_MS

STATE_VALUES = 12
"""A VehicleState's values in order: position, velocity, Euler angles, body rates."""


class CompiledStepper:
    """timed_step for one controller and its mixer, compiled where its twin exists (the pid
    controller, the parallel controller with the paper's MPC channel), Python otherwise."""

    def __init__(self, controller: Controller, mixer: Mixer, library: ctypes.CDLL) -> None:
        self.controller = controller
        self.mixer = mixer
        self.library = library
        self.compiled_steps = 0
        """Steps the C flew (the rest were Python's)."""
        self._twin: CompiledPid | None = None
        self._loaded = False
        rows = controller.preview_steps
        self._rows = rows
        self._buffers = (np.zeros((rows, 3)), np.zeros((rows, 3)), np.zeros((rows, 3)))
        self._yaw, self._yaw_rate = np.zeros(rows), np.zeros(rows)
        self._state = np.zeros(STATE_VALUES)
        self._u, self._rotors = np.zeros(4), np.zeros(4)
        arrays = (*self._buffers, self._yaw, self._yaw_rate)
        self._reference = Reference(*(a.ctypes.data for a in arrays), rows)
        self._call_args: tuple = ()

    def release(self) -> None:
        """The controller's state back into the Python objects, the twin dropped (before
        anything else reads or changes the controller)."""
        if self._twin is not None and self._loaded:
            self._twin.store()
        self._twin, self._loaded = None, False

    def step(self, t_s: float, state: VehicleState, preview: ReferencePreview) -> ActuatorOutput:
        """timed_step(controller, mixer, t_s, state, preview): compiled where the C flies it,
        the same numbers either way (the twin's C is the Python reference's operations)."""
        if len(preview) != self._rows:
            return self._python(t_s, state, preview)
        if not self._loaded and not self._load():
            return timed_step(self.controller, self.mixer, t_s, state, preview)
        start_ns = time.perf_counter_ns()
        position, velocity, acceleration = self._buffers
        position[:] = preview.position_m
        velocity[:] = preview.velocity_m_s
        acceleration[:] = preview.acceleration_m_s2
        self._yaw[:] = preview.yaw_rad
        self._yaw_rate[:] = preview.yaw_rate_rad_s
        values = self._state
        values[0:3], values[3:6], values[6:9], values[9:12] = state
        ok = self.library.controller_update(*self._call_args, ctypes.c_double(t_s), *self._outs)
        if ok != 1:
            return self._python(t_s, state, preview)
        twin = self._twin.state
        kp, ki, kd = twin.kp, twin.ki, twin.kd
        gains = (
            (kp[0] + kp[1] + kp[2]) / 3.0,
            (ki[0] + ki[1] + ki[2]) / 3.0,
            (kd[0] + kd[1] + kd[2]) / 3.0,
        )
        alpha = math.nan if self._twin.parallel is None else twin.alpha
        command = Command(self._u.copy(), alpha, False, 0.0, gains)
        rotors = self._rotors.copy()
        self.compiled_steps += 1
        return ActuatorOutput(rotors, command, (time.perf_counter_ns() - start_ns) / NS_PER_MS)

    def _load(self) -> bool:
        """Build the twin and load the controller's state into it; False: no twin (Python)."""
        if self._twin is None:
            self._twin = compiled_controller(self.library, self.controller, self.mixer)
            if self._twin is None:
                return False
            twin = self._twin
            parallel = None if twin.parallel is None else ctypes.byref(twin.parallel)
            self._call_args = (
                ctypes.byref(twin.params),
                ctypes.byref(twin.state),
                parallel,
                ctypes.byref(self._reference),
            )
            self._outs = (
                PTR(self._state.ctypes.data),
                PTR(self._u.ctypes.data),
                PTR(self._rotors.ctypes.data),
            )
        self._twin.load()
        self._loaded = True
        return True

    def _python(self, t_s: float, state: VehicleState, preview: ReferencePreview) -> ActuatorOutput:
        """Python flies this step: the state stored first, loaded again at the next."""
        if self._twin is not None and self._loaded:
            self._twin.store()
            self._loaded = False
        return timed_step(self.controller, self.mixer, t_s, state, preview)


def compiled_stepper(controller: Controller, mixer: Mixer, step: str) -> CompiledStepper | None:
    """The compiled stepper when `step` (registry.STEP_IMPLEMENTATIONS) is compiled, the
    library loads (controller_library.load_library; it prints a one-line notice when it cannot)
    and the controller has a compiled twin; None: the Python step. ValueError for an unknown
    step."""
    if step not in STEP_IMPLEMENTATIONS:
        raise ValueError(f"step must be one of {', '.join(STEP_IMPLEMENTATIONS)}, got {step!r}")
    library = load_library() if step == COMPILED_STEP else None
    if library is None:
        return None
    if compiled_controller(library, controller, mixer) is None:  # no twin: Python's step
        return None
    return CompiledStepper(controller, mixer, library)


def compiled_controller(
    library: ctypes.CDLL, controller: object, mixer: Mixer
) -> CompiledPid | None:
    """The compiled twin of a controller the compiled step flies (the pid controller, the
    parallel controller with the paper's MPC channel); None for any other."""
    if type(controller) is PidController:
        if controller.position.fusion_weight:
            return None
        return CompiledPid(library, controller, mixer)
    if getattr(controller, "mpc", None) is None:  # no MPC: OSQP need not load
        return None
    from quadcosim.controller.compiled_mpc_twins import compiled_parallel

    return compiled_parallel(library, controller, mixer)
