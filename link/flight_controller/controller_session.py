"""What the controller process does with each decoded message of a flight, without sockets.

The session knows no scenario: the reference comes only from the setpoint stream (a bounded
SetpointBuffer), the state only from ODOMETRY. Echo rules (docs/mavlink.md §4): each step is
answered once, with HIL_ACTUATOR_CONTROLS then DEBUG_FLOAT_ARRAY, both echoing time_usec; an
ODOMETRY for the step already answered gets the same answer again without running the
controller; an ODOMETRY older than the newest seen is ignored; a step whose preview cannot be
built yet (setpoints missing) is not answered.

Flights (docs/mavlink.md §5). begin() starts a flight: the newest time, the setpoint buffer, the
cached answer and the controller's internals all start fresh, and the controller arms. A
simulator that speaks the session handshake calls it with the flight's mode, period and start
time; one that does not gets an implicit flight at its first ODOMETRY (and a new one when,
after a failsafe, time starts over). end() disarms quietly. Within a flight an ODOMETRY whose
time lies outside the plausible window is dropped and counted (implausible_time): before the
flight's start, or ahead of the newest state by more than two periods (lockstep) or by the
wall time since then plus REALTIME_MARGIN_S (real time, and flights without a handshake).

On a modelled flight computer (`timed`, timed_answers.py) the executive answers each state,
with the QCS_TIME parts behind QCS_CTRL; in real time `hold_ns` says how long after its state's
arrival the answer is due (the process holds it).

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
from quadcosim.controller.compiled_stepper import compiled_stepper
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.step import timed_step
from quadcosim.errors import InputError
from quadcosim.link.flight_controller.flight_gains import FlightGains
from quadcosim.link.flight_controller.process_options import DEFAULT_STATE_TIMEOUT_S
from quadcosim.link.flight_controller.setpoint_buffer import SetpointBuffer
from quadcosim.link.flight_controller.timed_answers import TimedAnswers
from quadcosim.link.wire import codec, housekeeping, setpoints
from quadcosim.link.wire.step_packets import Outgoing
from quadcosim.registry import LOCKSTEP, PYTHON_STEP
from quadcosim.units import NS_PER_S, NS_PER_US, US_PER_MS, US_PER_S

LOG = logging.getLogger("quadcosim.link.controller")
REALTIME_MARGIN_S = 1.0
"""Real time: an ODOMETRY may be ahead of the newest state by the wall time since it plus this."""
LOCKSTEP_PERIODS_AHEAD = 2
"""Lockstep: an ODOMETRY may be ahead of the newest state by at most this many periods."""


@dataclass
class SessionCounters:
    """Steps answered and ignored by the controller session (over every flight)."""

    steps_answered: int = 0
    answers_repeated: int = 0
    """ODOMETRY for the step already answered: the cached answer was sent again."""
    stale_odometry: int = 0
    superseded_odometry: int = 0
    """ODOMETRY that arrived together with a newer one: only the newest was answered."""
    steps_not_ready: int = 0
    """ODOMETRY that could not be answered: no setpoint at or before its time yet."""
    outside_flight: int = 0
    """ODOMETRY or setpoints while no flight is on and none may begin without a handshake."""
    implausible_time: int = 0
    """ODOMETRY outside the flight's plausible time window (e.g. time_usec = 10**12)."""
    controller_errors: int = 0
    """The controller raised or produced a non-finite command; the step was not answered."""
    failsafes: int = 0
    timesync_answered: int = 0
    flights: int = 0
    """Flights begun (with or without the session handshake)."""
    flights_ended: int = 0
    """Flights the simulator ended with a session end."""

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
        timed: TimedAnswers | None = None,
        config: ControllerConfig | None = None,
        step: str = PYTHON_STEP,
    ) -> None:
        if not state_timeout_s > 0.0:
            raise InputError(f"state_timeout_s must be > 0, got {state_timeout_s!r}")
        self.controller = controller
        self.gains = FlightGains(controller, config or ControllerConfig())
        """The controller's gains as configured (config) and as changed in flight."""
        self.mixer = mixer
        self.timed = timed
        """On a modelled flight computer: the executive that answers (timed_answers.py)."""
        self.stepper = None if timed is not None else compiled_stepper(controller, mixer, step)
        """`step` compiled (registry.STEP_IMPLEMENTATIONS; an ideal flight computer, a
        controller with a compiled twin): the compiled step, its controller state in C between
        steps, released before anything else touches the controller. None: timed_step."""
        self.hold_ns = 0
        """Real time on a flight computer: how long after its state's arrival the last
        computed answer is due [ns] (0: at once)."""
        self.kind = kind
        self.default_lockstep = lockstep
        """The LOCKSTEP flag of flights without a handshake (which say no mode)."""
        self.lockstep = lockstep
        self.state_timeout_s = state_timeout_s
        self.setpoints = SetpointBuffer(controller.preview_steps)
        self.counters = SessionCounters()
        self.in_failsafe = False
        self.flying = False
        """A flight is on: begun, not ended."""
        self.explicit = False
        """The flight began with a session start (it knows its mode, period and start)."""
        self._period_us = 0
        self._start_us = 0
        self._begun_ns = 0
        self._newest_us = -1
        self._answered_us = -1
        self._answer: list[Outgoing] = []
        self._last_state_ns: int | None = None
        self._state_gap_ns = 0
        self._warned_implausible = False
        self._warned_outside = False
        self.implicit_allowed = True
        """Whether a data message outside a flight begins one (a simulator without the
        handshake); the process clears it with signing, and for the simulator of a flight that
        just ended (its stragglers must not start another)."""
        self.implicit_refusal = "a flight starts with the session handshake"
        """Why implicit flights are refused, for the log."""

    # -- flights -----------------------------------------------------------------------------
    def begin(
        self,
        now_ns: int,
        *,
        mode: str | None = None,
        control_period_us: int = 0,
        start_time_us: int = 0,
    ) -> None:
        """A new flight: everything per flight starts fresh and the controller arms.

        mode: lockstep | realtime from a session start (None: a flight without a handshake,
        flagged as the process was told); control_period_us, start_time_us: the flight's
        period and the time of its first step [µs].
        """
        self._release()
        self.gains.restore()
        self.controller.reset()
        if self.timed is not None:
            self.timed.reset()
        self.setpoints.clear()
        self.explicit = mode is not None
        self.lockstep = self.default_lockstep if mode is None else mode == LOCKSTEP
        self._period_us = control_period_us
        self._start_us = start_time_us
        self._begun_ns = now_ns
        self._newest_us = -1
        self._answered_us = -1
        self._answer = []
        self._last_state_ns = None
        self._state_gap_ns = 0
        self._warned_implausible = False
        self.in_failsafe = False
        self.flying = True
        self.counters.flights += 1

    def end(self) -> None:
        """The simulator ended the flight: disarm quietly (no failsafe), STANDBY, wait."""
        if self.flying:
            self.counters.flights_ended += 1
        self.flying = False
        self.in_failsafe = False

    def is_live(self, now_ns: int) -> bool:
        """A flight is on and its simulator sent a state of it (or began it) within the state
        timeout: until then no other simulator may take the controller over."""
        if not self.flying or self.in_failsafe:
            return False
        heard_ns = max(self._begun_ns, self._last_state_ns or 0)
        return (now_ns - heard_ns) / NS_PER_S <= self.state_timeout_s

    @property
    def status(self) -> int:
        """MAV_STATE for the HEARTBEAT: STANDBY, ACTIVE, or CRITICAL in failsafe."""
        if self.in_failsafe:
            return mav.MAV_STATE_CRITICAL
        return mav.MAV_STATE_ACTIVE if self.armed else mav.MAV_STATE_STANDBY

    @property
    def armed(self) -> bool:
        """Armed from the first answer of a flight until its end (or a failsafe)."""
        return self.flying and self._answered_us >= 0 and not self.in_failsafe

    def heartbeat(self) -> mav.MAVLink_heartbeat_message:
        return housekeeping.heartbeat_message(codec.CONTROLLER, self.status, self.armed, self.kind)

    # -- messages ----------------------------------------------------------------------------
    def on_setpoint(self, row: setpoints.Setpoint, now_ns: int = 0) -> None:
        if self._in_flight(round(row.time_s * US_PER_S), now_ns):
            self.setpoints.insert(row)

    def on_timesync(self, sync: housekeeping.Timesync, now_ns: int) -> list[mav.MAVLink_message]:
        """Answer a TIMESYNC request at once; responses are ignored (this side never asks)."""
        if not sync.is_request or sync.ts1_ns <= 0:
            return []
        self.counters.timesync_answered += 1
        return [housekeeping.timesync_response(sync, now_ns)]

    def on_odometry(self, odo: codec.Odometry, now_ns: int) -> list[Outgoing]:
        """The answer to one ODOMETRY (empty when it is stale or cannot be answered yet)."""
        if not self._in_flight(odo.time_us, now_ns):
            return []
        if odo.time_us < self._newest_us:
            self.counters.stale_odometry += 1
            return []
        if odo.time_us == self._answered_us:
            self.counters.answers_repeated += 1
            self.hold_ns = 0
            return self._answer
        if not self._plausible(odo.time_us, now_ns):
            return []
        if self._newest_us >= 0:
            self._state_gap_ns = (odo.time_us - self._newest_us) * NS_PER_US
        self._newest_us = odo.time_us
        self._last_state_ns = now_ns
        within = self.timed is not None and self.timed.resumes(odo.time_us)
        preview = None if within else self.setpoints.preview(odo.time_us, self.lockstep)
        if preview is None and not within:  # a state within the period needs none
            self.counters.steps_not_ready += 1
            return []
        self._leave_failsafe(odo.time_us)
        answer = self._compute(odo, preview)
        if answer:
            self._answered_us = odo.time_us
            self._answer = answer
            self.counters.steps_answered += 1
        return answer

    def next_state_ns(self) -> int | None:
        """Real time: when the next ODOMETRY is expected (monotonic ns: the newest one's
        arrival plus the flight time between the newest two); None in lockstep, before two
        states of a flight, or out of one (the next state may come at once)."""
        if self.lockstep or not self.flying or self._state_gap_ns <= 0:
            return None
        return self._last_state_ns + self._state_gap_ns

    def check_link(self, now_ns: int) -> bool:
        """Enter the failsafe when no state came for state_timeout_s; True when it just did."""
        if (
            not self.flying
            or self.in_failsafe
            or self._last_state_ns is None
            or self._answered_us < 0
        ):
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

    # -- inside ------------------------------------------------------------------------------
    def _in_flight(self, time_us: int, now_ns: int) -> bool:
        """Whether a data message belongs to a flight, beginning an implicit one when allowed:
        a simulator without the handshake starts a flight with its first message, and starts
        over when, after a failsafe, its time goes back."""
        if not self.flying:
            if not self.implicit_allowed:
                self.counters.outside_flight += 1
                if not self._warned_outside:
                    self._warned_outside = True
                    LOG.warning(
                        "ignoring ODOMETRY and setpoints outside a flight: %s (counted as "
                        "outside_flight; logged once)",
                        self.implicit_refusal,
                    )
                return False
            self.begin(now_ns)
        elif not self.explicit and self.in_failsafe and time_us < self._newest_us:
            self.begin(now_ns)
        return True

    def _plausible(self, time_us: int, now_ns: int) -> bool:
        """Whether time_us lies in the flight's plausible window (see module doc)."""
        if self._newest_us < 0:
            reference_us, since_ns = self._start_us, self._begun_ns
        else:
            reference_us, since_ns = self._newest_us, self._last_state_ns
        if self.explicit and self.lockstep and not self.in_failsafe:
            ahead_us = LOCKSTEP_PERIODS_AHEAD * self._period_us + US_PER_MS
        else:
            ahead_us = max(now_ns - since_ns, 0) / NS_PER_US + REALTIME_MARGIN_S * US_PER_S
        low_us = self._start_us if self.explicit else 0
        if low_us <= time_us <= reference_us + ahead_us:
            return True
        self.counters.implausible_time += 1
        if not self._warned_implausible:
            self._warned_implausible = True
            LOG.warning(
                "dropped ODOMETRY time_usec %d: outside this flight's plausible window "
                "[%d, %d] µs (counted as implausible_time; logged once per flight)",
                time_us,
                low_us,
                round(reference_us + ahead_us),
            )
        return False

    def set_gain(self, name: str, value: float) -> list[mav.MAVLink_message]:
        """A gain the simulator forwards in flight (flight_gains.FlightGains.set): the
        answers (refused in a lockstep flight)."""
        self._release()
        return self.gains.set(name, value, self.lockstep)

    def _release(self) -> None:
        """The controller's state back from the compiled step (before Python touches it)."""
        if self.stepper is not None:
            self.stepper.release()

    def _leave_failsafe(self, time_us: int) -> None:
        if not self.in_failsafe:
            return
        self.in_failsafe = False
        gap_s = (time_us - self._answered_us) / US_PER_S
        reset = gap_s > self.state_timeout_s
        if reset:
            self._release()
            self.controller.reset()
        LOG.warning(
            "failsafe ended: ODOMETRY again at t = %.3f s (%.3f s of simulation time "
            "after the last answer)%s",
            time_us / US_PER_S,
            gap_s,
            "; controller reset" if reset else "",
        )

    def _compute(self, odo: codec.Odometry, preview) -> list[Outgoing]:
        t_s = odo.time_us / US_PER_S
        self.hold_ns = 0
        try:
            if self.timed is not None:
                answer = self.timed.answer(odo.time_us, odo.state, preview, self.lockstep)
                self.hold_ns = 0 if self.lockstep else answer.hold_ns
                return answer.messages
            if self.stepper is not None:
                step = self.stepper.step(t_s, odo.state, preview)
            else:
                step = timed_step(self.controller, self.mixer, t_s, odo.state, preview)
            fractions = np.clip(
                codec.rotor_fractions(step.rotor_thrusts_n, self.mixer.max_rotor_thrust_n), 0.0, 1.0
            )
            actuator = codec.actuator_wire(
                codec.ActuatorControls(odo.time_us, fractions, self.lockstep, armed=True)
            )
            internals = codec.internals_wire(
                codec.ControllerInternals(odo.time_us, step.command, step.controller_ms)
            )
        except (ValueError, ArithmeticError, RuntimeError) as error:
            self.counters.controller_errors += 1
            LOG.error("controller %s failed at t = %.3f s: %s", self.kind, t_s, error)
            return []
        return [actuator, internals]
