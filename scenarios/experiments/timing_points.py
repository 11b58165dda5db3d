"""What the timing calibration emulates, taken from real flights: the MPC's QPs at a few
horizons with the solves of a flight, and the recorded inputs of the fixed-cost pieces.

Each QP point flies the figure-8 in process with the controller that solves that QP (`mpc`
for the full model, `cascade` for the cascade's outer loop) at the point's horizons, and keeps
its first solves (from the start: the catch-up from rest, the hardest ones, then the warm
started ones) with their parameters, so the emulated solver sees the same QPs in the same
order and warm starts the same way. The kernel inputs are the states and reference previews
that the parallel-of controller (every piece: PID, fuzzy, alpha, observer, MPC) saw on the
figure-8 (docs/timing.md, "Calibration").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import LinearMpc
from quadcosim.controller.mpc_export import RecordedSolve, SolveRecorder
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.spec.scenario import Scenario, load_scenario
from quadcosim.timing.work import OSQP

SCENARIO = "figure8"
MODEL_CONTROLLERS = {"full": "mpc", "cascade": "cascade"}
"""The controller flown for each QP model (docs/controllers.md: B's full model, C's outer
loop)."""
KERNEL_CONTROLLER = "parallel-of"
KERNEL_HORIZON_STEPS = 30
"""The kernel flight's MPC horizon: its previews have 31 rows, as many as the calibration's
longest reference build needs."""
FLIGHT_MARGIN_STEPS = 5


@dataclass(frozen=True)
class QpPoint:
    """One QP of the calibration: the model ("full" or "cascade"), Np, Nc, and whether the fit
    leaves it out (held out: its error tests the model on sizes the fit never saw)."""

    model: str
    horizon_steps: int
    control_horizon_steps: int
    held_out: bool = False

    @property
    def name(self) -> str:
        return f"{self.model}-np{self.horizon_steps}-nc{self.control_horizon_steps}"


QP_POINTS = (
    QpPoint("full", 20, 10),
    QpPoint("full", 20, 5),
    QpPoint("full", 10, 4),
    QpPoint("full", 30, 15),
    QpPoint("cascade", 20, 10),
    QpPoint("cascade", 10, 6),
    QpPoint("full", 15, 8, held_out=True),
    QpPoint("full", 25, 12, held_out=True),
    QpPoint("cascade", 20, 5, held_out=True),
)
"""The shipped calibration's points: six fitted, three held out (inside the fitted range)."""


@dataclass(frozen=True)
class QpRecording:
    """A point's MPC (as its controller built it) and the solves of its flight."""

    point: QpPoint
    mpc: LinearMpc
    solves: tuple[RecordedSolve, ...]


@dataclass(frozen=True)
class KernelInputs:
    """Recorded inputs of the fixed-cost pieces: states (K, 12) as the C harness lays them out
    (position, velocity, Euler angles, body rates), previews (K, rows, 11: position, velocity,
    acceleration, yaw, yaw rate), the configuration flown, and the states and previews as the
    controller got them."""

    states: np.ndarray
    previews: np.ndarray
    config: ControllerConfig
    records: tuple[tuple[VehicleState, ReferencePreview], ...]


def short_scenario(steps: int) -> Scenario:
    """The figure-8 cut to `steps` control steps (and a few more)."""
    scenario = load_scenario(SCENARIO)
    return dataclasses.replace(
        scenario, duration_s=(steps + FLIGHT_MARGIN_STEPS) * scenario.control_period_s
    )


def point_config(scenario: Scenario, point: QpPoint, solver: str = OSQP) -> ControllerConfig:
    """The controllers' settings for a point: the scenario's, with the point's horizons and
    the QP solver `solver`."""
    config = controller_config(scenario)
    mpc = dataclasses.replace(
        config.mpc,
        horizon_steps=point.horizon_steps,
        control_horizon_steps=point.control_horizon_steps,
        solver=solver,
    )
    return dataclasses.replace(config, mpc=mpc)


def record_qp(point: QpPoint, steps: int, solver: str = OSQP) -> QpRecording:
    """Fly the point's controller for `steps` steps on `solver` and keep its solves."""
    scenario = short_scenario(steps)
    config = point_config(scenario, point, solver)
    name = MODEL_CONTROLLERS[point.model]
    controller: Any = make_controller(name, config)
    channel = controller.channel
    recorder = SolveRecorder(channel.mpc, steps)
    channel.mpc = recorder
    fly(scenario, InProcessTransport(controller, Mixer(config.vehicle)), name)
    return QpRecording(point, recorder.wrapped, tuple(recorder.solves))


class _InputRecorder:
    """A controller whose updates record their state and preview (otherwise the wrapped)."""

    def __init__(self, controller: Any, every: int, limit: int) -> None:
        self.wrapped, self.every, self.limit = controller, every, limit
        self.steps = 0
        self.records: list[tuple[VehicleState, ReferencePreview]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.wrapped, name)

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Any:
        if self.steps % self.every == 0 and len(self.records) < self.limit:
            self.records.append((state, reference))
        self.steps += 1
        return self.wrapped.update(t_s, state, reference)


def record_kernel_inputs(count: int, every: int) -> KernelInputs:
    """The states and previews of every `every`-th step of the kernel flight, `count` of them."""
    scenario = short_scenario(count * every)
    base = controller_config(scenario)
    mpc = MpcSettings(horizon_steps=KERNEL_HORIZON_STEPS)
    config = dataclasses.replace(base, mpc=mpc)
    recorder = _InputRecorder(make_controller(KERNEL_CONTROLLER, config), every, count)
    fly(scenario, InProcessTransport(recorder, Mixer(config.vehicle)), KERNEL_CONTROLLER)
    states = np.array([_state_row(state) for state, _ in recorder.records])
    previews = np.array([_preview_rows(preview) for _, preview in recorder.records])
    return KernelInputs(states, previews, config, tuple(recorder.records))


def _state_row(state: VehicleState) -> np.ndarray:
    return np.concatenate(
        [state.position_m, state.velocity_m_s, state.euler_rad, state.body_rates_rad_s]
    )


def _preview_rows(preview: ReferencePreview) -> np.ndarray:
    return np.column_stack(
        [
            preview.position_m,
            preview.velocity_m_s,
            preview.acceleration_m_s2,
            preview.yaw_rad,
            preview.yaw_rate_rad_s,
        ]
    )
