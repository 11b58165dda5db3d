"""Real-time pacing: the wall clock's schedule, deadlines, zero-order hold, failsafe (docs/link.md).

Step 0 is lockstep's startup hold (a LockstepPacing runs it); the schedule then starts at the
first answer: ODOMETRY(k) goes out at tick_k = origin + t_k (absolute, so errors do not
accumulate), the answer is due by tick_k + deadline_fraction * Ts, and whatever newest command
has arrived by then is applied (zero-order hold); a missing answer is a deadline miss. Without
a fresh answer for link_timeout_s the failsafe holds hover thrust on every rotor (level, no
torque); a failsafe lasting failsafe_abort_s ends the flight with LinkLostError; an answer
before that restores the link.
"""

from __future__ import annotations

import math
import os
import time

from quadcosim.contract import ActuatorOutput, Command, ReferencePreview, VehicleState
from quadcosim.link.simulator.link_errors import LinkLostError
from quadcosim.link.simulator.lockstep import LockstepPacing
from quadcosim.link.simulator.step_channel import StepChannel
from quadcosim.link.simulator.timing import REALTIME_SPIN_PERIODS
from quadcosim.link.wire import codec
from quadcosim.registry import REALTIME
from quadcosim.units import NS_PER_S

SLEEP_MARGIN_S = 0.0005
"""Block until this close to a tick, then busy-wait to it (sleep overshoots)."""
FAILSAFE_APPLIED = -1
"""LinkStats.applied_from_us of a step that flew the failsafe's hover thrust."""


class RealtimePacing:
    """Absolute wall-clock schedule at the scenario rate, zero-order hold, deadline misses."""

    name = REALTIME
    lockstep_flag = False

    def __init__(self) -> None:
        self._startup = LockstepPacing()
        self._channel: StepChannel | None = None
        self._origin_ns: int | None = None
        self._last_t_s = math.nan
        self._applied: ActuatorOutput | None = None
        self._applied_us = -1
        self._failsafe_since_ns: int | None = None
        self._failsafe_step = -1
        self._last_resync_ns = 0

    def controller_spin_s(self, control_period_s: float) -> float:
        return REALTIME_SPIN_PERIODS * control_period_s

    def start(self, channel: StepChannel) -> None:
        self._channel = channel
        self._startup.start(channel)

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        channel = self._channel
        if self._origin_ns is None:  # the startup hold, then the clock starts at its answer
            output = self._startup.exchange(step, t_s, state, preview)
            self._start_clock(t_s, output)
            channel.stats.applied_from_us.append(self._applied_us)
            return output
        timing, stats = channel.timing, channel.stats
        period_ns = round((t_s - self._last_t_s) * NS_PER_S)
        self._last_t_s = t_s
        tick_ns = self._origin_ns + round(t_s * NS_PER_S)
        _sleep_until(channel, tick_ns)
        now_ns = time.monotonic_ns()
        stats.tick_jitter_ns.append(now_ns - tick_ns)
        time_us = codec.seconds_to_us(t_s)
        channel.begin_step(step, t_s, preview)
        if (
            self._failsafe_since_ns is not None
            and now_ns - self._last_resync_ns >= timing.resync_period_s * NS_PER_S
        ):
            self._last_resync_ns = now_ns
            channel.resend_window(preview)
        channel.send_state(time_us, state, preview)
        deadline_ns = tick_ns + round(timing.deadline_fraction * period_ns)
        channel.wait(
            max(deadline_ns - time.monotonic_ns(), 0) / NS_PER_S,
            lambda: channel.answered(time_us),
        )
        if not channel.answered(time_us):
            stats.deadline_misses += 1
        output = self._apply(step, t_s, deadline_ns)
        failsafe = self._failsafe_since_ns is not None
        stats.applied_from_us.append(FAILSAFE_APPLIED if failsafe else self._applied_us)
        next_tick_s = (tick_ns + period_ns - time.monotonic_ns()) / NS_PER_S - SLEEP_MARGIN_S
        channel.timesync_probe(min(timing.timesync_wait_s, max(next_tick_s, 0.0)))
        stats.steps += 1
        return output

    def _start_clock(self, t_s: float, output: ActuatorOutput) -> None:
        """Step t_s was answered (and output applied) just now: the schedule starts here."""
        channel = self._channel
        self._origin_ns = time.monotonic_ns() - round(t_s * NS_PER_S)
        channel.stats.latency_ns.clear()  # the startup hold is not a real-time sample
        self._last_t_s = t_s
        self._applied, self._applied_us = output, channel.answers.newest.time_us

    def _apply(self, step: int, t_s: float, deadline_ns: int) -> ActuatorOutput:
        """The command for this step: newest answer, held answer, or the failsafe."""
        channel = self._channel
        timing, stats, answers = channel.timing, channel.stats, channel.answers
        now_ns = time.monotonic_ns()
        if self._failsafe_since_ns is not None:
            if answers.newest_arrival_ns > self._failsafe_since_ns:
                self._failsafe_since_ns = None
                stats.event(
                    "link-restored",
                    step,
                    t_s,
                    f"answers again (failsafe since step {self._failsafe_step})",
                )
            elif (now_ns - self._failsafe_since_ns) / NS_PER_S > timing.failsafe_abort_s:
                raise self._abort(step, t_s, now_ns)
        elif (now_ns - answers.newest_arrival_ns) / NS_PER_S > timing.link_timeout_s:
            self._failsafe_since_ns, self._failsafe_step = now_ns, step
            self._last_resync_ns = 0
            stats.event(
                "failsafe",
                step,
                t_s,
                f"no fresh HIL_ACTUATOR_CONTROLS for "
                f"{(now_ns - answers.newest_arrival_ns) / NS_PER_S:.3f} s; holding "
                f"hover thrust {channel.failsafe_thrusts_n[0]:.3f} N on every rotor "
                f"(level, no torque)",
            )
        if self._failsafe_since_ns is not None:
            stats.failsafe_steps += 1
            return channel.failsafe_output()
        newest = answers.newest
        if newest.time_us == self._applied_us:  # zero-order hold: nothing new was computed
            held = self._applied.command
            return ActuatorOutput(
                self._applied.rotor_thrusts_n,
                Command(held.thrust_torque, alpha=held.alpha, gains=held.gains),
                0.0,
            )
        wait_s = min(timing.internals_wait_s, max(deadline_ns - time.monotonic_ns(), 0) / NS_PER_S)
        self._applied, self._applied_us = channel.output(newest, wait_s), newest.time_us
        return self._applied

    def _abort(self, step: int, t_s: float, now_ns: int) -> LinkLostError:
        channel = self._channel
        silent_s = (now_ns - channel.answers.newest_arrival_ns) / NS_PER_S
        message = (
            f"{channel.name}: controller link lost at step {step} (t = {t_s:.3f} s): no "
            f"answer for {silent_s:.2f} s, failsafe since step {self._failsafe_step}"
            f"{channel.exit_detail()}{channel.rejections()}"
        )
        channel.stats.event("abort", step, t_s, message)
        return LinkLostError(message)


def _sleep_until(channel: StepChannel, tick_ns: int) -> None:
    """Serve the socket until just before the tick, then busy-wait to it."""
    remaining_s = (tick_ns - time.monotonic_ns()) / NS_PER_S - SLEEP_MARGIN_S
    if remaining_s > 0.0:
        channel.serve(remaining_s)
    while time.monotonic_ns() < tick_ns:
        os.sched_yield()
