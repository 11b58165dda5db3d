"""The UDP transports with our controller on a modelled flight computer (docs/scheduling.md).

The spawned controller process runs the controller's tasks on the executive, as in process
(link/flight_controller/timed_answers.py), and sends the timing of each answer (QCS_TIME,
docs/mavlink.md). Lockstep (`LockstepOnFlightComputer`, a TimedTransport): the plant is stepped
on the flight computer's grid, each command from the grid point the controller names (a fast
attitude task's state within the period goes out as one more ODOMETRY), so the flight is the
in-process one on that target up to the wire's float32 rounding. Real time
(`UdpOnFlightComputer`): the controller holds each answer until its modelled completion and the
simulator applies, as always, the newest answer in by the deadline. Either way the task
statistics and the timeline come from the controller's exit summary.
"""

from __future__ import annotations

import time
from typing import Any

from quadcosim.contract import ActuatorOutput, ReferencePreview, TimedOutput, VehicleState
from quadcosim.link.simulator.link_errors import LinkLostError
from quadcosim.link.simulator.transport import UdpSimulatorTransport
from quadcosim.link.wire import codec
from quadcosim.timing.deployment import Deployment, to_ns
from quadcosim.timing.executive import Timeline
from quadcosim.timing.timeline_json import timeline_from_document


class UdpOnFlightComputer:
    """A UDP transport (`inner`) whose spawned controller runs on `computer`; everything but
    the timing is the inner transport's."""

    def __init__(self, inner: UdpSimulatorTransport, computer: Deployment) -> None:
        self.inner = inner
        self.computer = computer

    def __getattr__(self, name: str) -> Any:  # only for what this class does not define
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    @property
    def name(self) -> str:
        return self.inner.name

    @property
    def preview_steps(self) -> int:
        return self.inner.preview_steps

    def start(self) -> None:
        self.inner.start()

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        return self.inner.exchange(step, t_s, state, preview)

    def close(self) -> None:
        self.inner.close()

    def _summary_timing(self) -> dict[str, Any] | None:
        child = self.inner.child
        summary = None if child is None else child.summary()
        return None if summary is None else summary.get("timing")

    def timing_report(self, steps: int) -> dict[str, Any]:
        """result.json's timing block, as the controller process reported it at exit (over the
        periods it ran); a block with a warning when it reported none."""
        timing = self._summary_timing()
        if timing is not None:
            return timing["report"]
        return {
            "flight_computer": self.computer.target,
            "tasks": {},
            "warnings": ["the controller process reported no task statistics"],
        }

    def timeline(self) -> Timeline | None:
        """What the controller's modelled core did (None: it reported nothing)."""
        timing = self._summary_timing()
        return None if timing is None else timeline_from_document(timing["timeline"])


class LockstepOnFlightComputer(UdpOnFlightComputer):
    """Lockstep on a flight computer: a TimedTransport (quadcosim/contract.py) whose period
    outputs come over the wire (module doc)."""

    def __init__(
        self, inner: UdpSimulatorTransport, computer: Deployment, control_period_s: float
    ) -> None:
        super().__init__(inner, computer)
        self.grid_steps = to_ns(control_period_s) // to_ns(computer.grid_s)
        self._max_rotor_thrust_n = inner.config.vehicle.max_rotor_thrust_n
        self._period: tuple[int, float, ReferencePreview] | None = None
        """The current period's step, time [s] and preview (for a resume within it)."""

    def exchange_timed(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> TimedOutput:
        """The answer to step `step` and where on the grid its period's thrusts change."""
        self._period = (step, t_s, preview)
        return self._timed(step, t_s, state, preview)

    def resume(self, offset: int, state: VehicleState) -> TimedOutput:
        """The period goes on at grid offset `offset` (a fast attitude task's release): the
        state there goes out as ODOMETRY at t_k + offset h, its answer the period's rest."""
        step, t_s, preview = self._period
        return self._timed(step, t_s + offset * self.computer.grid_s, state, preview)

    def _timed(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> TimedOutput:
        applied = self.inner.exchange(step, t_s, state, preview)
        channel, link_timing = self.inner.channel, self.inner.timing
        time_us = codec.seconds_to_us(t_s)
        period = channel.period_timing(time_us, link_timing.internals_wait_s)
        resends, started = 0, time.monotonic()
        while period is None:
            if resends >= link_timing.max_resends:
                raise LinkLostError(
                    f"{self.name}: no QCS_TIME for step {step} (t = {t_s:.3f} s) behind the "
                    f"controller's answer after {resends + 1} sends over "
                    f"{time.monotonic() - started:.2f} s{channel.exit_detail()}"
                )
            resends += 1
            channel.resend(time_us, state, preview)
            period = channel.period_timing(time_us, link_timing.answer_timeout_s)
        f_max = self._max_rotor_thrust_n
        changes = tuple((offset, codec.rotor_thrusts(f, f_max)) for offset, f in period.changes)
        return TimedOutput(changes, applied, period.response_ms, period.sample_at)
