"""The controller process's answers on a modelled flight computer (docs/scheduling.md).

The controller's tasks run on the same executive, priced by the same cost model, as in process
(controller/deployed_executive.py). Each state answers one control period: HIL_ACTUATOR_CONTROLS
with the command in effect at the period's end, QCS_CTRL with its diagnostics, and the QCS_TIME
parts (link/wire/timing_message.py) saying where on the flight computer's grid the rotor
thrusts change within the period and that command's response time. A fast attitude task asks
for the state within the period (QCS_TIME's sample_at): the simulator (lockstep) sends
ODOMETRY at that time, and its answer goes on with the period. In real time the answer is
held until the grid point at which that command takes effect (`hold_ns`), so the wire carries
the target's timing. The period's task statistics and timeline go to the exit summary.
"""

from __future__ import annotations

import heapq
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Controller, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mixer import Mixer
from quadcosim.link.wire import codec, timing_message
from quadcosim.units import NS_PER_S, NS_PER_US, US_PER_S

if TYPE_CHECKING:  # the executive's modules load only on a flight computer (timed_answers)
    from quadcosim.timing.deployment import Deployment
    from quadcosim.timing.executive import Executive


class TimedAnswer(NamedTuple):
    """The messages answering one state, and how long after the state's arrival they are due
    [ns] (real time; lockstep sends at once)."""

    messages: list[mav.MAVLink_message]
    hold_ns: int


class TimedAnswers:
    """An executive (controller/deployed_executive.py) answering states of a control period
    control_period_s [s], rotor thrusts sent as fractions of max_rotor_thrust_n [N] (module
    doc)."""

    def __init__(
        self, executive: Executive, control_period_s: float, max_rotor_thrust_n: float
    ) -> None:
        self.executive = executive
        self.control_period_s = control_period_s
        self.period_us = round(control_period_s * US_PER_S)
        self.grid_ns = executive.grid_ns
        self.grid_us = executive.grid_ns // NS_PER_US
        self.max_rotor_thrust_n = max_rotor_thrust_n
        self.periods = 0
        self._resume_us: int | None = None
        """Where the current period needs the state next [µs] (None: at the next period)."""

    def reset(self) -> None:
        """A new flight: nothing run, nothing counted."""
        self.executive.reset()
        self.periods = 0
        self._resume_us = None

    def answer(
        self,
        time_us: int,
        state: VehicleState,
        preview: ReferencePreview | None,
        lockstep: bool,
    ) -> TimedAnswer:
        """Run the control period of the state at time_us [µs] (a whole number of periods from
        t = 0), or go on with the current one where it asked for the state (a fast attitude
        task's release: `resumes`, no preview needed); its messages. ValueError for a time that
        is neither."""
        step, rest = divmod(time_us, self.period_us)
        if rest:
            if not self.resumes(time_us):
                raise ValueError(
                    f"time_usec {time_us} is neither a control period's start (every "
                    f"{self.period_us} µs) nor where this period needs the state"
                )
            timed = self.executive.resume(rest // self.grid_us, state)
        else:
            from quadcosim.timing.programs import Sample  # loaded with the executive

            sample = Sample(step, step * self.control_period_s, state, preview)
            timed = self.executive.period(sample)
            self.periods = max(self.periods, step + 1)
        grid_steps = self.executive.grid_steps
        self._resume_us = None
        if timed.sample_at < grid_steps:
            self._resume_us = step * self.period_us + timed.sample_at * self.grid_us
        applied = timed.applied
        changes = [  # a change before the period's start (in one whose state never came,
            # real time on a busy machine) is in effect from its start
            (max(offset, 0), self._fractions(thrusts))
            for offset, thrusts in timed.changes
        ]
        messages: list[mav.MAVLink_message] = [
            codec.actuator_message(
                codec.ActuatorControls(time_us, changes[-1][1], lockstep, armed=True)
            ),
            codec.internals_message(
                codec.ControllerInternals(time_us, applied.command, applied.controller_ms)
            ),
            *timing_message.timing_messages(time_us, timed.response_ms, timed.sample_at, changes),
        ]
        hold_offset = changes[-1][0] - (rest // self.grid_us)
        return TimedAnswer(messages, max(hold_offset, 0) * self.grid_ns)

    def resumes(self, time_us: int) -> bool:
        """Whether time_us is where the current period asked for the state (its last answer's
        sample_at within the period)."""
        return time_us == self._resume_us

    def _fractions(self, thrusts_n: np.ndarray) -> np.ndarray:
        return np.clip(codec.rotor_fractions(thrusts_n, self.max_rotor_thrust_n), 0.0, 1.0)

    def summary(self) -> dict[str, Any]:
        """result.json's timing block of the periods run, and the timeline for the figures."""
        from quadcosim.timing.timeline_json import timeline_document

        return {
            "report": self.executive.report(self.periods),
            "timeline": timeline_document(self.executive.timeline()),
        }


def timed_answers(
    controller: Controller, mixer: Mixer, computer: Deployment | None, config: ControllerConfig
) -> TimedAnswers | None:
    """The answers of `controller` on `computer` under `config` (None: ideal, no executive)."""
    if computer is None or computer.ideal:
        return None
    # Imported here: an ideal controller process (most) never loads the executive's modules.
    from quadcosim.controller.deployed_executive import deployed_executive

    period_s = config.control_period_s
    executive = deployed_executive(controller, mixer, computer, period_s, config.vehicle)
    return TimedAnswers(executive, period_s, mixer.max_rotor_thrust_n)


class HeldAnswers:
    """Real time on a flight computer: answer datagrams held until they are due (monotonic
    ns), sent the earliest due first."""

    def __init__(self) -> None:
        self._heap: list[tuple[int, int, bytes]] = []
        self._count = 0

    def hold(self, due_ns: int, datagram: bytes) -> None:
        self._count += 1
        heapq.heappush(self._heap, (due_ns, self._count, datagram))

    def wait_s(self, timeout_s: float, now_ns: int) -> float:
        """timeout_s [s], shortened to the next answer's due time."""
        if not self._heap:
            return timeout_s
        return min(timeout_s, max(self._heap[0][0] - now_ns, 0) / NS_PER_S)

    def next_due_ns(self) -> int | None:
        """When the earliest held answer is due (monotonic ns); None when none is held."""
        return self._heap[0][0] if self._heap else None

    def due(self, now_ns: int) -> list[bytes]:
        """The datagrams due by now_ns, taken off."""
        out = []
        while self._heap and self._heap[0][0] <= now_ns:
            out.append(heapq.heappop(self._heap)[2])
        return out
