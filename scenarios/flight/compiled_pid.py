"""The pid and parallel controllers in compiled form (c/compiled_step.c): their constants and
state as the C structures hold them, taken from and given back to the Python controllers, which
stay the reference (controller/pid_controller.py, controller/parallel.py). Between chunks of
compiled steps the controller objects hold exactly what they would hold had Python flown them,
so Python may fly any step: the parallel controller's steps that solve the MPC are Python's."""

from __future__ import annotations

import ctypes
import sys
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller import attitude
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.pid_controller import PidController
from quadcosim.scenarios.flight.compiled_types import (
    D3,
    PTR,
    Flight,
    MpcChannelState,
    PidParams,
    PidState,
)

if TYPE_CHECKING:  # OSQP loads only for a controller that has an MPC
    from quadcosim.controller.mpc import MpcPlan
    from quadcosim.controller.parallel import ParallelController


class CompiledPid:
    """The compiled twin of one PidController and its Mixer: `params` and `state` for the C
    loop, `load()` / `store()` to move the state from / to the Python objects, and `update()`,
    one step alone (the step-by-step check)."""

    def __init__(self, library: ctypes.CDLL, controller: PidController, mixer: Mixer) -> None:
        self.library = library
        self.controller = controller
        self.mixer = mixer
        config, loop = controller.config, controller.position
        vehicle, gains = config.vehicle, config.position_pid
        inner = controller.attitude
        params = PidParams(
            mass_kg=vehicle.mass_kg,
            gravity_m_s2=vehicle.gravity_m_s2,
            max_tilt_rad=gains.max_tilt_rad,
            control_period_s=config.control_period_s,
            min_thrust_fraction=attitude.MIN_THRUST_FRACTION,
            arm_length_m=mixer.arm_length_m,
            torque_coeff_m=mixer.torque_coeff_m,
            max_rotor_thrust_n=mixer.max_rotor_thrust_n,
            inertia=D3(*inner.inertia),
            attitude_kp=D3(*inner.kp),
            attitude_kd=D3(*inner.kd),
            integral_limit=D3(*loop.pid.integral_limit),
            output_limit=D3(*loop.pid.output_limit),
            acceleration_feedforward=int(loop.feedforward),
            attitude_feedforward=int(gains.attitude_feedforward),
            fuzzy=int(loop.fuzzy is not None),
            fusion_weight=int(loop.fusion_weight),
        )
        self._arrays: tuple[np.ndarray, ...] = ()
        """The fuzzy table's arrays the C reads (kept alive here)."""
        if loop.fuzzy is not None:
            layout = loop.fuzzy.c_layout()
            nodes = np.ascontiguousarray(layout["nodes"], dtype=np.float64)
            inv_width = np.ascontiguousarray(layout["inv_width"], dtype=np.float64)
            values = np.ascontiguousarray(layout["values"], dtype=np.float64)
            buckets = np.ascontiguousarray(layout["bucket_cell"], dtype=np.int64)
            self._arrays = (nodes, inv_width, values, buckets)
            params.nodes, params.inv_width = nodes.ctypes.data, inv_width.ctypes.data
            params.values, params.bucket_cell = values.ctypes.data, buckets.ctypes.data
            params.n_nodes = len(nodes)
            params.buckets_per_unit = int(layout["buckets_per_unit"])
            params.cells_per_interval = int(layout["cells_per_interval"])
            params.inv_error_scale = float(layout["inv_error_scale"])
            params.inv_rate_scale = float(layout["inv_rate_scale"])
        self.params = params
        self.state = PidState()
        self.parallel: MpcChannelState | None = None
        """The parallel controller's MPC channel (CompiledParallel); None: the pid controller."""

    def load(self) -> None:
        """The Python controller's state into `state` (before compiled steps)."""
        loop, state = self.controller.position, self.state
        state.integral[:] = loop.pid.integral
        state.k0[:] = loop.k0
        state.kp[:], state.ki[:], state.kd[:] = loop.kp, loop.ki, loop.kd
        state.last_error[:] = loop.last_error
        state.last_error_rate[:] = loop.last_error_rate
        state.error_norm_m, state.alpha = loop.error_norm_m, loop.alpha
        state.last_s = self.controller.clock.last_s

    def store(self) -> None:
        """`state` back into the Python controller (after compiled steps), as Python would
        have left it: lists of floats, its clock's last time."""
        loop, state = self.controller.position, self.state
        loop.pid.integral = list(state.integral)
        loop.kp, loop.ki, loop.kd = list(state.kp), list(state.ki), list(state.kd)
        loop.last_error = list(state.last_error)
        loop.last_error_rate = list(state.last_error_rate)
        loop.error_norm_m, loop.alpha = state.error_norm_m, state.alpha
        self.controller.clock.last_s = state.last_s

    def update(
        self, t_s: float, state: VehicleState, reference: ReferencePreview
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """One compiled step at t_s [s] from the Python controller's state, left in it: U1..U4
        (4,) and the mixer's f1..f4 (4,) [N]; None where the Python step raises (a NaN fuzzy
        input, time not moving forward)."""
        flight = Flight()
        rows = [np.ascontiguousarray(a, dtype=np.float64) for a in _reference_arrays(reference)]
        flight.ref_position, flight.ref_velocity, flight.ref_acceleration = (
            a.ctypes.data for a in rows[:3]
        )
        flight.ref_yaw, flight.ref_yaw_rate = rows[3].ctypes.data, rows[4].ctypes.data
        flight.preview_rows = len(reference)
        vector = np.ascontiguousarray(np.concatenate(state), dtype=np.float64)
        u, rotors = np.zeros(4), np.zeros(4)
        self.load()
        ok = self.library.controller_update(
            ctypes.byref(self.params),
            ctypes.byref(self.state),
            None if self.parallel is None else ctypes.byref(self.parallel),
            ctypes.byref(flight),
            ctypes.c_double(t_s),
            PTR(vector.ctypes.data),
            PTR(u.ctypes.data),
            PTR(rotors.ctypes.data),
        )
        if not ok:
            return None
        self.store()
        return u, rotors


def _reference_arrays(reference: ReferencePreview) -> tuple[np.ndarray, ...]:
    return (
        reference.position_m,
        reference.velocity_m_s,
        reference.acceleration_m_s2,
        reference.yaw_rad,
        reference.yaw_rate_rad_s,
    )


class CompiledParallel(CompiledPid):
    """The compiled twin of a ParallelController (its plain MPC channel, not parallel-of's): its
    PID channel as CompiledPid, and its event trigger and MPC channel between solves."""

    def __init__(self, library: ctypes.CDLL, controller: ParallelController, mixer: Mixer) -> None:
        super().__init__(library, controller.pid, mixer)
        self.parallel_controller = controller
        trigger = controller.trigger
        self.parallel = MpcChannelState(
            control_horizon=trigger.control_horizon, delta_m=trigger.delta_m, sigma=trigger.sigma
        )
        self._plan_inputs: np.ndarray | None = None
        """The stored plan's inputs the C reads (kept alive here)."""
        self.first_input = np.zeros(4)
        """The last solve's first input U1..U4 (solve), which the C blends."""
        self.last_plan: MpcPlan | None = None
        """The last solve's plan (its work prices a flight computer's MPC task)."""

    def load(self) -> None:
        super().load()
        trigger, parallel = self.parallel_controller.trigger, self.parallel
        plan = trigger.plan
        parallel.has_plan = int(plan is not None)
        if plan is not None:
            self._plan_inputs = np.ascontiguousarray(plan.inputs, dtype=np.float64)
            parallel.plan_inputs = self._plan_inputs.ctypes.data
            parallel.plan_rows = len(self._plan_inputs)
        parallel.age_steps, parallel.steps = trigger.age_steps, trigger.steps
        parallel.error_at_solve_m = trigger.error_at_solve_m
        parallel.last_row = -1

    def store(self) -> None:
        super().store()
        trigger, parallel = self.parallel_controller.trigger, self.parallel
        trigger.age_steps, trigger.steps = parallel.age_steps, parallel.steps
        self._note_replayed()

    def _note_replayed(self) -> None:
        """The channel's last input, after steps that replayed the plan (note_applied)."""
        controller, parallel = self.parallel_controller, self.parallel
        if parallel.last_row >= 0:
            controller.mpc.note_applied(controller.trigger.plan.inputs[parallel.last_row])
            parallel.last_row = -1

    def solve(
        self,
        t_s: float,
        state: VehicleState,
        reference: ReferencePreview,
        max_iter: int | None = None,
    ) -> float:
        """The MPC's part of a step whose trigger fired (the chunk stopped at it: the PID
        channel's part is done in C), as ParallelController.update does it: observe, plan
        (OSQP; max_iter: a flight computer's `cap`), store the plan in the trigger, which the C
        then replays. Returns the solve's time [ms]; the plan's first input is
        `first_input`."""
        self._note_replayed()
        controller, parallel = self.parallel_controller, self.parallel
        mpc, trigger = controller.mpc, controller.trigger
        mpc.observe(state)
        plan = self.last_plan = mpc.plan(t_s, state, reference, max_iter)
        self.first_input = np.ascontiguousarray(trigger.store(plan, parallel.pending_error_m))
        self._plan_inputs = np.ascontiguousarray(plan.inputs, dtype=np.float64)
        parallel.plan_inputs = self._plan_inputs.ctypes.data
        parallel.plan_rows = len(self._plan_inputs)
        parallel.has_plan = 1
        parallel.age_steps = trigger.age_steps
        parallel.error_at_solve_m = trigger.error_at_solve_m
        return plan.solve_ms


def compiled_controller(
    library: ctypes.CDLL, controller: object, mixer: Mixer
) -> CompiledPid | None:
    """The compiled twin of a controller the compiled step flies (the pid controller, the
    parallel controller with the paper's MPC channel); None for any other."""
    if type(controller) is PidController:
        return (
            None if controller.position.fusion_weight else CompiledPid(library, controller, mixer)
        )
    parallel = loaded_class("quadcosim.controller.parallel", "ParallelController")
    if type(controller) is parallel and type(controller.mpc) is _mpc_channel():
        return CompiledParallel(library, controller, mixer)
    return None


def loaded_class(module: str, name: str) -> type | None:
    """Class `name` of `module` if that module is loaded, else None (importing nothing).

    An object is an instance of a class only once the class's module is loaded, so a type test
    against it never needs the import: a PID flight never loads the MPC's modules (OSQP and
    scipy, about 0.2 s of CPU at each start of a process that flies one)."""
    loaded = sys.modules.get(module)
    return None if loaded is None else getattr(loaded, name, None)


def _mpc_channel() -> type:
    from quadcosim.controller.mpc_controller import MpcChannel  # loaded: a parallel is flying

    return MpcChannel
