"""The project's vocabulary: the state, the reference preview, a controller's command and the
rotor thrusts that come back, and the two contracts every part keeps — a `Controller`
(update(t, state, reference_preview) -> Command) and a `Transport` (how the simulation loop
reaches a controller: in-process or over UDP). numpy and the standard library only."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np


class VehicleState(NamedTuple):
    """Measured vehicle state.

    World frame: x, y horizontal, z up. Body frame: x forward, y left, z up (FLU).
    Euler angles are ZYX (yaw psi, pitch theta, roll phi). Arrays have shape (3,).
    (A NamedTuple rather than a frozen dataclass: the plant makes one every step, and a tuple is
    built in a fifth of the time.)
    """

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    euler_rad: np.ndarray
    """(phi, theta, psi)."""
    body_rates_rad_s: np.ndarray
    """(p, q, r) about body x, y, z."""

    @classmethod
    def hover_at(cls, position_m: np.ndarray, yaw_rad: float = 0.0) -> VehicleState:
        """At rest, level, at the given world position and yaw."""
        zero = np.zeros(3)
        return cls(
            np.asarray(position_m, float).copy(),
            zero.copy(),
            np.array([0.0, 0.0, yaw_rad]),
            zero.copy(),
        )


@dataclass(frozen=True, slots=True)
class ReferencePreview:
    """Reference for the next N control steps, row 0 being the current step.

    Shapes: time_s (N,), position_m / velocity_m_s / acceleration_m_s2 (N, 3) in the world
    frame, yaw_rad and yaw_rate_rad_s (N,). This is exactly what the MAVLink setpoint stream
    (SET_POSITION_TARGET_LOCAL_NED) carries, so in-process and UDP runs see the same thing.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    yaw_rad: np.ndarray
    yaw_rate_rad_s: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def window(self, start: int, rows: int) -> ReferencePreview:
        """Rows start..start+rows-1 (views, no copy): step `start`'s preview of a flight's
        reference table."""
        end = start + rows
        return ReferencePreview(
            self.time_s[start:end],
            self.position_m[start:end],
            self.velocity_m_s[start:end],
            self.acceleration_m_s2[start:end],
            self.yaw_rad[start:end],
            self.yaw_rate_rad_s[start:end],
        )


class Command(NamedTuple):
    """A controller's output for one step (a NamedTuple: one is made every step).

    thrust_torque: (4,) array U1 [N] total thrust along body z, U2, U3, U4 [N·m] torques about
    body x, y, z. Diagnostics: alpha is the MPC fusion weight (NaN when not applicable),
    mpc_triggered whether the MPC QP was solved this step, mpc_solve_ms the solve time, gains
    the position-loop (Kp, Ki, Kd) in use (NaN when not applicable).
    """

    thrust_torque: np.ndarray
    alpha: float = math.nan
    mpc_triggered: bool = False
    mpc_solve_ms: float = 0.0
    gains: tuple[float, float, float] = (math.nan, math.nan, math.nan)


class Controller(Protocol):
    """What every controller provides. `preview_steps` rows of reference are passed each step."""

    name: str
    preview_steps: int

    def reset(self) -> None:
        """Forget all internal state (integrators, stored MPC sequence, counters)."""

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        """Command for time t_s [s] given the measured state and the reference preview."""


@dataclass(frozen=True, slots=True)
class ActuatorOutput:
    """What comes back for one step.

    rotor_thrusts_n: (4,) f1..f4 [N] as the flight controller commanded them (its mixer's output);
    command: the controller's U1..U4 and diagnostics; controller_ms: the controller's compute time
    for this step, measured where it ran [ms].
    """

    rotor_thrusts_n: np.ndarray
    command: Command
    controller_ms: float


class TimedOutput(NamedTuple):
    """What a transport with a modelled flight computer gives for one control period
    [t_k, t_k+1): where on the plant's grid (grid step h) the rotor thrusts change within it.
    (A NamedTuple, as VehicleState: the executive makes one every period.)

    changes: (i, f1..f4 [N] (4,)) in order, the first at i = 0: from t_k + i h on, the plant
    takes those thrusts (0 <= i < grid steps per period; at one i, the last counts);
    applied: the command in effect at the period's end, with the period's diagnostics
    (mpc_triggered: an MPC solve completed in it, mpc_solve_ms their time, controller_ms the
    compute time [ms] of what ran, measured where it ran); response_ms: that command's response
    time, from the sample of its state to its taking effect [ms] (NaN before the first);
    sample_at: the grid offset up to which the changes are known: the period's end (grid
    steps per period), or where the transport needs the state to go on (TimedTransport.resume;
    the changes of a resumed output start at its offset, `applied` is the period's when it
    reaches the end).
    """

    changes: tuple[tuple[int, np.ndarray], ...]
    applied: ActuatorOutput
    response_ms: float
    sample_at: int


class Transport(Protocol):
    """One implementation per way of reaching the controller: inproc, lockstep, realtime."""

    name: str
    preview_steps: int
    """Reference rows the controller needs each step (current step first)."""

    def start(self) -> None:
        """Open sockets / start processes. Never done in __init__."""

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        """Deliver the state of step `step` (time t_s [s]) and return the command to apply."""

    def close(self) -> None:
        """Release everything start() acquired; safe to call twice."""


class TimedTransport(Transport, Protocol):
    """A transport whose controller runs on a modelled flight computer: the loop steps the
    plant `grid_steps` times per control period and asks for each period's TimedOutput."""

    grid_steps: int
    """Plant steps (of the flight computer's grid) per control period."""

    def exchange_timed(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> TimedOutput:
        """Deliver the state of step `step` and return the period's timed output."""

    def resume(self, offset: int, state: VehicleState) -> TimedOutput:
        """Go on with the period at grid offset `offset` (the last output's sample_at), with
        the state the plant reached there."""

    def timing_report(self, steps: int) -> dict:
        """result.json's timing block after `steps` control periods."""


class FlightObserver(Protocol):
    """Watches a flight as it is flown (a ground-station stream, a live plot); never changes it.

    The simulation loop calls `step` once per control step, after the plant has advanced, and
    `event` for what the flight reports (kind: "started", "completed", "aborted", "diverged",
    "interrupted", or a link event such as "failsafe"). Opening and closing whatever the
    observer needs is its owner's business, around the flight.
    """

    def step(self, step: int, t_s: float, state: VehicleState, output: ActuatorOutput) -> None:
        """Step `step` (time t_s [s]) applied `output`; `state` is the state it led to."""

    def event(self, kind: str, step: int, t_s: float, message: str) -> None:
        """Something happened at step `step` (time t_s [s]), described in one line."""
