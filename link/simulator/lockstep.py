"""Lockstep pacing: the simulator waits for the answer to step k before it steps (docs/link.md).

Before the controller's first answer (startup, or a restarted controller) simulation time is
held and the window and ODOMETRY are resent every answer_timeout_s, up to
first_answer_timeout_s; after it, a missing answer is resent max_resends times, then the flight
ends with LinkLostError naming the step. Nothing waits unbounded.
"""

from __future__ import annotations

import time

from quadcosim.contract import ActuatorOutput, ReferencePreview, VehicleState
from quadcosim.link.simulator.link_errors import LinkLostError
from quadcosim.link.simulator.step_channel import StepChannel
from quadcosim.link.simulator.timing import LOCKSTEP_SPIN_S
from quadcosim.link.wire import codec
from quadcosim.registry import LOCKSTEP
from quadcosim.units import MS_PER_S


class LockstepPacing:
    """Wait (bounded) for the answer to every step; the controller sets the LOCKSTEP flag."""

    name = LOCKSTEP
    lockstep_flag = True

    def __init__(self) -> None:
        self._channel: StepChannel | None = None

    def controller_spin_s(self, control_period_s: float) -> float:
        return LOCKSTEP_SPIN_S

    def start(self, channel: StepChannel) -> None:
        self._channel = channel

    def exchange(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> ActuatorOutput:
        channel = self._channel
        time_us = codec.seconds_to_us(t_s)
        channel.begin_step(step, t_s, preview)
        channel.send_state(time_us, state, preview)
        self._await_answer(step, t_s, time_us, state, preview)
        output = channel.output(channel.answers.answer(time_us), channel.timing.internals_wait_s)
        channel.timesync_probe(channel.timing.timesync_wait_s)
        channel.stats.steps += 1
        return output

    def _await_answer(
        self, step: int, t_s: float, time_us: int, state: VehicleState, preview: ReferencePreview
    ) -> None:
        """Block (bounded) until step's answer is in; resend on timeouts; raise when lost."""
        channel = self._channel
        timing, stats = channel.timing, channel.stats
        started = time.monotonic()
        resends = 0

        def done() -> bool:
            return channel.answered(time_us) or channel.peer_changed

        while True:
            if channel.wait(timing.answer_timeout_s, done):
                if channel.answered(time_us):
                    return
                channel.take_new_peer()
                started, resends = time.monotonic(), 0
                channel.resend(time_us, state, preview)
                continue
            waited = time.monotonic() - started
            if channel.answers.peer_answered:
                give_up = resends >= timing.max_resends
            else:
                give_up = waited >= timing.first_answer_timeout_s
            if give_up:
                raise _lost(channel, step, t_s, resends + 1, waited)
            resends += 1
            stats.resends += 1
            if channel.answers.peer_answered:
                stats.event(
                    "resend",
                    step,
                    t_s,
                    f"no answer within {timing.answer_timeout_s * MS_PER_S:.0f} ms; "
                    f"resending ({resends}/{timing.max_resends})",
                )
            channel.resend(time_us, state, preview)
            channel.housekeeping()


def _lost(
    channel: StepChannel, step: int, t_s: float, sends: int, waited_s: float
) -> LinkLostError:
    message = (
        f"{channel.name}: no HIL_ACTUATOR_CONTROLS for step {step} (t = {t_s:.3f} s) "
        f"from the controller at {channel.peer_name()} after {sends} sends over {waited_s:.2f} s"
        f"{channel.exit_detail()}{channel.rejections()}"
    )
    channel.stats.event("failsafe", step, t_s, "simulation held and stopped: " + message)
    return LinkLostError(message)
