"""What the controller process does with each decoded message, without sockets or clocks.

The session knows no scenario: the reference comes only from the setpoint stream (a bounded
SetpointBuffer), the state only from ODOMETRY. Echo rules (docs/mavlink.md §4): each step is
answered once, with HIL_ACTUATOR_CONTROLS then DEBUG_FLOAT_ARRAY, both echoing time_usec; an
ODOMETRY for the step already answered gets the same answer again without running the
controller; an ODOMETRY older than the newest seen is ignored; a step whose preview cannot be
built yet (setpoints missing) is not answered.

Failsafe (state loss): once flying, if no new ODOMETRY arrives for state_timeout_s the session
disarms, reports MAV_STATE_CRITICAL and logs it. A new ODOMETRY ends the failsafe; when the gap
in simulation time exceeds state_timeout_s (the vehicle flew on without us, e.g. real time) the
controller is reset first, since its integrators and stored MPC sequence are stale; after a
pause of the simulator alone (lockstep), it continues where it stopped.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.step import timed_step
from quadcosim.errors import InputError
from quadcosim.link.flight_controller.process_options import DEFAULT_STATE_TIMEOUT_S
from quadcosim.link.flight_controller.setpoint_buffer import SetpointBuffer
from quadcosim.link.wire import codec, housekeeping
from quadcosim.units import NS_PER_S, US_PER_S

LOG = logging.getLogger("quadcosim.link.controller")


@dataclass
class SessionCounters:
    """Steps answered and ignored by the controller session."""

    steps_answered: int = 0
    answers_repeated: int = 0
    """ODOMETRY for the step already answered: the cached answer was sent again."""
    stale_odometry: int = 0
    superseded_odometry: int = 0
    """ODOMETRY that arrived together with a newer one: only the newest was answered."""
    steps_not_ready: int = 0
    """ODOMETRY that could not be answered: no setpoint at or before its time yet."""
    controller_errors: int = 0
    """The controller raised or produced a non-finite command; the step was not answered."""
    failsafes: int = 0
    timesync_answered: int = 0

    def as_dict(self) -> dict[str, int]:
        return asdict(self)


class ControllerSession:
    """Turns decoded link items into the controller's answers (message objects to send)."""

    def __init__(
        self,
        controller: Controller,
        mixer: Mixer,
        kind: str,
        *,
        lockstep: bool = False,
        state_timeout_s: float = DEFAULT_STATE_TIMEOUT_S,
    ) -> None:
        if not state_timeout_s > 0.0:
            raise InputError(f"state_timeout_s must be > 0, got {state_timeout_s!r}")
        self.controller = controller
        self.mixer = mixer
        self.kind = kind
        self.lockstep = lockstep
        self.state_timeout_s = state_timeout_s
        self.setpoints = SetpointBuffer(controller.preview_steps)
        self.counters = SessionCounters()
        self.in_failsafe = False
        self._newest_us = -1
        self._answered_us = -1
        self._answer: list[mav.MAVLink_message] = []
        self._last_state_ns: int | None = None

    @property
    def status(self) -> int:
        """MAV_STATE for the HEARTBEAT: STANDBY, ACTIVE, or CRITICAL in failsafe."""
        if self.in_failsafe:
            return mav.MAV_STATE_CRITICAL
        return mav.MAV_STATE_ACTIVE if self._answered_us >= 0 else mav.MAV_STATE_STANDBY

    @property
    def armed(self) -> bool:
        return self._answered_us >= 0 and not self.in_failsafe

    def heartbeat(self) -> mav.MAVLink_heartbeat_message:
        return housekeeping.heartbeat_message(codec.CONTROLLER, self.status, self.armed, self.kind)

    def on_setpoint(self, row: codec.Setpoint) -> None:
        self.setpoints.insert(row)

    def on_timesync(self, sync: housekeeping.Timesync, now_ns: int) -> list[mav.MAVLink_message]:
        """Answer a TIMESYNC request at once; responses are ignored (this side never asks)."""
        if not sync.is_request or sync.ts1_ns <= 0:
            return []
        self.counters.timesync_answered += 1
        return [housekeeping.timesync_response(sync, now_ns)]

    def on_odometry(self, odo: codec.Odometry, now_ns: int) -> list[mav.MAVLink_message]:
        """The answer to one ODOMETRY (empty when it is stale or cannot be answered yet)."""
        if odo.time_us < self._newest_us:
            self.counters.stale_odometry += 1
            return []
        if odo.time_us == self._answered_us:
            self.counters.answers_repeated += 1
            return self._answer
        self._newest_us = odo.time_us
        self._last_state_ns = now_ns
        preview = self.setpoints.preview(odo.time_us)
        if preview is None:
            self.counters.steps_not_ready += 1
            return []
        self._leave_failsafe(odo.time_us)
        answer = self._compute(odo, preview)
        if answer:
            self._answered_us = odo.time_us
            self._answer = answer
            self.counters.steps_answered += 1
        return answer

    def check_link(self, now_ns: int) -> bool:
        """Enter the failsafe when no state came for state_timeout_s; True when it just did."""
        if self.in_failsafe or self._last_state_ns is None or self._answered_us < 0:
            return False
        silent_s = (now_ns - self._last_state_ns) / NS_PER_S
        if silent_s <= self.state_timeout_s:
            return False
        self.in_failsafe = True
        self.counters.failsafes += 1
        LOG.warning(
            "failsafe: no ODOMETRY for %.2f s after t = %.3f s; disarmed, status "
            "CRITICAL until the state comes back",
            silent_s,
            self._answered_us / US_PER_S,
        )
        return True

    def _leave_failsafe(self, time_us: int) -> None:
        if not self.in_failsafe:
            return
        self.in_failsafe = False
        gap_s = (time_us - self._answered_us) / US_PER_S
        reset = gap_s > self.state_timeout_s
        if reset:
            self.controller.reset()
        LOG.warning(
            "failsafe ended: ODOMETRY again at t = %.3f s (%.3f s of simulation time "
            "after the last answer)%s",
            time_us / US_PER_S,
            gap_s,
            "; controller reset" if reset else "",
        )

    def _compute(self, odo: codec.Odometry, preview) -> list[mav.MAVLink_message]:
        t_s = odo.time_us / US_PER_S
        try:
            step = timed_step(self.controller, self.mixer, t_s, odo.state, preview)
            fractions = np.clip(
                codec.rotor_fractions(step.rotor_thrusts_n, self.mixer.max_rotor_thrust_n), 0.0, 1.0
            )
            actuator = codec.actuator_message(
                codec.ActuatorControls(odo.time_us, fractions, self.lockstep, armed=True)
            )
            internals = codec.internals_message(
                codec.ControllerInternals(odo.time_us, step.command, step.controller_ms)
            )
        except (ValueError, ArithmeticError, RuntimeError) as error:
            self.counters.controller_errors += 1
            LOG.error("controller %s failed at t = %.3f s: %s", self.kind, t_s, error)
            return []
        return [actuator, internals]
