"""Timeouts, waits and schedule settings of the UDP transports (one typed place, with units).

Every wait in the link is bounded by one of these; docs/link.md explains each in context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from quadcosim.errors import InputError

LOCKSTEP_SPIN_S = 0.002
REALTIME_SPIN_PERIODS = 1.5


@dataclass(frozen=True)
class LinkTiming:
    """How long the simulator side waits, resends and holds (all in seconds of wall time).

    connect_timeout_s: start() waits this long for the controller's first HEARTBEAT.
    first_answer_timeout_s: step 0 waits this long for the first answer (the startup hold:
        simulation time does not move before the controller has answered once).
    answer_timeout_s: lockstep waits this long for each answer before it resends the state
        (and the setpoint window); max_resends resends later the flight ends with an error
        naming the step.
    internals_wait_s: after the actuator answer, wait at most this long for its
        DEBUG_FLOAT_ARRAY (sent right behind it).
    spin_s: busy-poll this long before a blocking wait (a wake-up costs tens of µs).
    lead_rows: setpoint rows streamed ahead of the current step (None: the controller's
        preview_steps); the transport's preview_steps is lead_rows + 1.
    deadline_fraction: real time: the answer to step k is due by tick_k + this fraction of
        the control period; later is a deadline miss and the previous command is held.
    link_timeout_s: real time: no fresh answer for this long engages the failsafe.
    failsafe_abort_s: real time: a failsafe lasting this long ends the flight with an error.
    resync_period_s: real time, in failsafe: resend the setpoint window at most this often.
    heartbeat_period_s, timesync_period_s: HEARTBEAT and TIMESYNC request periods.
    timesync_wait_s: wait at most this long for a TIMESYNC answer right after asking.
    session_ack_timeout_s: wait this long (resending every SESSION_RESEND_S) for the
        controller's COMMAND_ACK to the session start; a controller that never answers (one
        written before sessions) then flies without one.
    session_end_wait_s: at the end, wait at most this long for the ACK of the session end.
    controller_state_timeout_s: passed to a spawned controller (its failsafe on state loss).
    controller_spin_s: passed to a spawned controller (its busy-poll before blocking); None:
        lockstep 2 ms, real time REALTIME_SPIN_PERIODS control periods, so the controller
        polls (yielding the CPU) all through the period instead of sleeping: code that sleeps
        between steps runs several times slower when it wakes (cold caches), see docs/link.md.
    """

    connect_timeout_s: float = 30.0
    first_answer_timeout_s: float = 10.0
    answer_timeout_s: float = 0.1
    max_resends: int = 3
    internals_wait_s: float = 0.005
    spin_s: float = LOCKSTEP_SPIN_S
    lead_rows: int | None = None
    deadline_fraction: float = 0.5
    link_timeout_s: float = 0.2
    failsafe_abort_s: float = 1.0
    resync_period_s: float = 0.1
    heartbeat_period_s: float = 1.0
    timesync_period_s: float = 0.1
    timesync_wait_s: float = 0.001
    session_ack_timeout_s: float = 1.0
    session_end_wait_s: float = 0.2
    controller_state_timeout_s: float = 0.5
    controller_spin_s: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("max_resends", "lead_rows") or value is None:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise InputError(f"LinkTiming.{f.name} must be finite and >= 0, got {value!r}")
        for name in (
            "answer_timeout_s",
            "connect_timeout_s",
            "first_answer_timeout_s",
            "link_timeout_s",
            "heartbeat_period_s",
            "timesync_period_s",
            "session_ack_timeout_s",
            "controller_state_timeout_s",
        ):
            if not getattr(self, name) > 0.0:
                raise InputError(f"LinkTiming.{name} must be > 0, got {getattr(self, name)!r}")
        if not (isinstance(self.max_resends, int) and self.max_resends >= 0):
            raise InputError(
                f"LinkTiming.max_resends must be an int >= 0, got {self.max_resends!r}"
            )
        if self.lead_rows is not None and not (
            isinstance(self.lead_rows, int) and self.lead_rows >= 1
        ):
            raise InputError(
                f"LinkTiming.lead_rows must be an int >= 1 or None, got {self.lead_rows!r}"
            )
        if not 0.0 < self.deadline_fraction <= 1.0:
            raise InputError(
                f"LinkTiming.deadline_fraction must be in (0, 1], got {self.deadline_fraction!r}"
            )
