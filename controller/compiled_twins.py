"""The compiled twins of the pid controller (c/compiled_controllers.c): its constants and state
as the C structures hold them, taken from and given back to the Python controller, which stays
the reference (controller/pid_controller.py). The in-process compiled step
(scenarios/flight/compiled_flight.py) and the controller process (controller/compiled_stepper.py)
fly them (compiled_stepper.compiled_controller picks the twin); the twins of the controllers
with an MPC are compiled_mpc_twins.py's (OSQP loads only for a controller that has an MPC).

Between compiled steps the C carries the state; `store()` gives the Python objects exactly what
they would hold had Python flown those steps, so Python may fly any step, and `load()` takes it
back."""

from __future__ import annotations

import ctypes

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller import attitude
from quadcosim.controller.compiled_structs import (
    D3,
    PTR,
    MpcChannelState,
    PidParams,
    PidState,
    Reference,
)
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.pid_controller import PidController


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
        rows = [np.ascontiguousarray(a, dtype=np.float64) for a in _reference_arrays(reference)]
        preview = Reference(*(a.ctypes.data for a in rows), len(reference))
        vector = np.ascontiguousarray(np.concatenate(state), dtype=np.float64)
        u, rotors = np.zeros(4), np.zeros(4)
        self.load()
        ok = self.library.controller_update(
            ctypes.byref(self.params),
            ctypes.byref(self.state),
            None if self.parallel is None else ctypes.byref(self.parallel),
            ctypes.byref(preview),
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
