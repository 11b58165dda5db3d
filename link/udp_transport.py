"""The UDP transports (simulator side): lockstep and real time (docs/link.md).

Lockstep: the simulator waits for the answer to step k before it steps. Before the
controller's first answer (startup, or a restarted controller) it holds simulation time and
resends the window and ODOMETRY every answer_timeout_s, up to first_answer_timeout_s; after it,
a missing answer is resent max_resends times, then the flight ends with LinkLostError naming the
step. Nothing waits unbounded.

Real time: step 0 is the same startup hold; the wall-clock schedule then starts at the first
answer: ODOMETRY(k) goes out at tick_k = origin + t_k (absolute, so errors do not accumulate),
the answer is due by tick_k + deadline_fraction * Ts, and whatever newest command has arrived by
then is applied (zero-order hold); a missing answer is a deadline miss. Without a fresh answer
for link_timeout_s the failsafe holds hover thrust on every rotor (level, no torque); a failsafe
lasting failsafe_abort_s ends the flight with LinkLostError; an answer before that restores the
link.
"""

from __future__ import annotations

import math
import os
import time

from quadcosim.contract import ActuatorOutput, Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.link import codec
from quadcosim.link.options import TransportOptions
from quadcosim.link.udp import format_address
from quadcosim.link.udp_base import LinkLostError, UdpTransportBase
from quadcosim.registry import REALTIME
from quadcosim.units import NS_PER_S

__all__ = ["LinkLostError", "LockstepTransport", "RealtimeTransport"]

SLEEP_MARGIN_S = 0.0005
"""Real time: block until this close to a tick, then busy-wait to it (sleep overshoots)."""


class LockstepTransport(UdpTransportBase):
    """Wait for the answer to every step (HIL_ACTUATOR_CONTROLS flag LOCKSTEP)."""

    name = "lockstep"
    lockstep = True

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        time_us = codec.seconds_to_us(t_s)
        self.begin_step(step, t_s, preview)
        self.send_state(time_us, state, preview)
        self.await_answer(step, t_s, time_us, state, preview)
        output = self.output(self._answers[time_us], self.timing.internals_wait_s)
        self.link.timesync_probe(self.timing.timesync_wait_s, self.timing.spin_s)
        self.stats.steps += 1
        return output

    def await_answer(
        self, step: int, t_s: float, time_us: int, state: VehicleState, preview: ReferencePreview
    ) -> None:
        """Block (bounded) until step's answer is in; resend on timeouts; raise when lost."""
        link, timing = self.link, self.timing
        started = time.monotonic()
        resends = 0

        def done() -> bool:
            return self.answered(time_us) or link.peer_changed

        while True:
            if link.pump(timing.answer_timeout_s, timing.spin_s, done):
                if self.answered(time_us):
                    return
                link.peer_changed, self.peer_answered = False, False  # a new controller
                started, resends = time.monotonic(), 0
                self.resend(time_us, state, preview)
                continue
            waited = time.monotonic() - started
            if self.peer_answered:
                give_up = resends >= timing.max_resends
            else:
                give_up = waited >= timing.first_answer_timeout_s
            if give_up:
                raise self._lost(step, t_s, resends + 1, waited)
            resends += 1
            self.stats.resends += 1
            if self.peer_answered:
                self.stats.event(
                    "resend",
                    step,
                    t_s,
                    f"no answer within {timing.answer_timeout_s * 1e3:.0f} ms; "
                    f"resending ({resends}/{timing.max_resends})",
                )
            self.resend(time_us, state, preview)
            link.housekeeping()

    def _lost(self, step: int, t_s: float, sends: int, waited_s: float) -> LinkLostError:
        peer = format_address(self.link.peer) if self.link.peer else "(unknown)"
        detail = self.child_exit_detail()
        message = (
            f"{self.name}: no HIL_ACTUATOR_CONTROLS for step {step} (t = {t_s:.3f} s) "
            f"from the controller at {peer} after {sends} sends over {waited_s:.2f} s"
            f"{detail}"
        )
        self.stats.event("failsafe", step, t_s, "simulation held and stopped: " + message)
        return LinkLostError(message)


class RealtimeTransport(LockstepTransport):
    """Absolute wall-clock schedule at the scenario rate, zero-order hold, deadline misses."""

    name = "realtime"
    lockstep = False

    def __init__(
        self, controller_name: str, config: ControllerConfig, options: TransportOptions
    ) -> None:
        super().__init__(controller_name, config, options)
        self._origin_ns: int | None = None
        self._last_t_s = math.nan
        self._applied: ActuatorOutput | None = None
        self._applied_us = -1
        self._failsafe_since_ns: int | None = None
        self._failsafe_step = -1
        self._last_resync_ns = 0

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        if self._origin_ns is None:  # the startup hold, then the clock starts
            output = super().exchange(step, t_s, state, preview)
            self._origin_ns = time.monotonic_ns() - round(t_s * NS_PER_S)
            self.stats.latency_ns.clear()  # the startup hold is not a real-time sample
            self._last_t_s = t_s
            self._applied, self._applied_us = output, self.newest.time_us
            return output
        period_ns = round((t_s - self._last_t_s) * NS_PER_S)
        self._last_t_s = t_s
        tick_ns = self._origin_ns + round(t_s * NS_PER_S)
        self._sleep_until(tick_ns)
        now_ns = time.monotonic_ns()
        self.stats.tick_jitter_ns.append(now_ns - tick_ns)
        time_us = codec.seconds_to_us(t_s)
        self.begin_step(step, t_s, preview)
        if (
            self._failsafe_since_ns is not None
            and now_ns - self._last_resync_ns >= self.timing.resync_period_s * NS_PER_S
        ):
            self._last_resync_ns = now_ns
            self._stream.resend(preview, self.lead_rows - 1)
        self.send_state(time_us, state, preview)
        deadline_ns = tick_ns + round(self.timing.deadline_fraction * period_ns)
        self.link.pump(
            max(deadline_ns - time.monotonic_ns(), 0) / NS_PER_S,
            self.timing.spin_s,
            lambda: self.answered(time_us),
        )
        if not self.answered(time_us):
            self.stats.deadline_misses += 1
        output = self._apply(step, t_s, deadline_ns)
        next_tick_s = (tick_ns + period_ns - time.monotonic_ns()) / NS_PER_S - SLEEP_MARGIN_S
        self.link.timesync_probe(
            min(self.timing.timesync_wait_s, max(next_tick_s, 0.0)), self.timing.spin_s
        )
        self.stats.steps += 1
        return output

    def _apply(self, step: int, t_s: float, deadline_ns: int) -> ActuatorOutput:
        """The command for this step: newest answer, held answer, or the failsafe."""
        now_ns = time.monotonic_ns()
        if self._failsafe_since_ns is not None:
            if self.newest_arrival_ns > self._failsafe_since_ns:
                self._failsafe_since_ns = None
                self.stats.event(
                    "link-restored",
                    step,
                    t_s,
                    f"answers again (failsafe since step {self._failsafe_step})",
                )
            elif (now_ns - self._failsafe_since_ns) / NS_PER_S > self.timing.failsafe_abort_s:
                raise self._abort(step, t_s, now_ns)
        elif (now_ns - self.newest_arrival_ns) / NS_PER_S > self.timing.link_timeout_s:
            self._failsafe_since_ns, self._failsafe_step = now_ns, step
            self._last_resync_ns = 0
            self.stats.event(
                "failsafe",
                step,
                t_s,
                f"no fresh HIL_ACTUATOR_CONTROLS for "
                f"{(now_ns - self.newest_arrival_ns) / NS_PER_S:.3f} s; holding "
                f"hover thrust {self.failsafe_thrusts_n[0]:.3f} N on every rotor "
                f"(level, no torque)",
            )
        if self._failsafe_since_ns is not None:
            self.stats.failsafe_steps += 1
            thrusts = self.failsafe_thrusts_n.copy()
            return ActuatorOutput(thrusts, Command(self.mixer.thrust_torque(thrusts)), 0.0)
        newest = self.newest
        if newest.time_us == self._applied_us:  # zero-order hold: nothing new was computed
            held = self._applied.command
            return ActuatorOutput(
                self._applied.rotor_thrusts_n,
                Command(held.thrust_torque, alpha=held.alpha, gains=held.gains),
                0.0,
            )
        wait_s = min(
            self.timing.internals_wait_s, max(deadline_ns - time.monotonic_ns(), 0) / NS_PER_S
        )
        self._applied, self._applied_us = self.output(newest, wait_s), newest.time_us
        return self._applied

    def _abort(self, step: int, t_s: float, now_ns: int) -> LinkLostError:
        silent_s = (now_ns - self.newest_arrival_ns) / NS_PER_S
        detail = self.child_exit_detail()
        message = (
            f"{self.name}: controller link lost at step {step} (t = {t_s:.3f} s): no "
            f"answer for {silent_s:.2f} s, failsafe since step {self._failsafe_step}"
            f"{detail}"
        )
        self.stats.event("abort", step, t_s, message)
        return LinkLostError(message)

    def _sleep_until(self, tick_ns: int) -> None:
        """Serve the socket until just before the tick, then busy-wait to it."""
        link = self.link
        remaining_s = (tick_ns - time.monotonic_ns()) / NS_PER_S - SLEEP_MARGIN_S
        if remaining_s > 0.0:
            link.pump(remaining_s, 0.0, lambda: False)
        while time.monotonic_ns() < tick_ns:
            os.sched_yield()


def udp_transport(
    kind: str, controller_name: str, config: ControllerConfig, options: TransportOptions
) -> LockstepTransport:
    """The simulator side of a `kind` (lockstep | realtime) flight over UDP."""
    transport_class = RealtimeTransport if kind == REALTIME else LockstepTransport
    return transport_class(controller_name, config, options)
