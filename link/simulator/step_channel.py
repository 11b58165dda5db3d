"""One flight's per-step traffic over an open SimulatorLink: what a pacing sends and receives.

A pacing (lockstep.py, realtime.py) decides when the state of a step goes out and which command
applies; the channel does the sending and the bookkeeping: the setpoint rows ahead of each
ODOMETRY (the whole window again for a new controller), ODOMETRY itself, the answers
(AnswerBook), and the ActuatorOutput of an answer, with the command taken from its
DEBUG_FLOAT_ARRAY when that came (waited for briefly unless the controller sends none).

Arming (docs/mavlink.md §6): an answer with the armed bit cleared is applied as motors off (0 N
on every rotor, as a disarmed vehicle has), logged at once as a `disarmed` event and counted in
disarmed_steps; armed answers again log `armed`. The flight goes on: the vehicle falls, and the
simulation loop's divergence bound ends it. A new controller (a restart) gets a new session.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from quadcosim.contract import ActuatorOutput, Command, ReferencePreview, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.link.simulator.answers import AnswerBook
from quadcosim.link.simulator.internals import InternalsSupply
from quadcosim.link.simulator.link_stats import LinkStats
from quadcosim.link.simulator.setpoint_stream import SetpointStream
from quadcosim.link.simulator.sim_link import SimulatorLink
from quadcosim.link.simulator.timing import LinkTiming
from quadcosim.link.simulator.timings import PeriodTiming
from quadcosim.link.wire import codec
from quadcosim.link.wire.udp import format_address
from quadcosim.vehicle import VehicleParams


class StepChannel:
    """Setpoint rows, ODOMETRY, answers and actuator outputs of one flight (no lifecycle).

    name: the transport's name, which starts its error messages; lead_rows: setpoint rows
    streamed ahead of the current step; exit_detail: '; the controller process exited with
    code N' once a spawned controller has died, else '' (for error messages).
    """

    def __init__(
        self,
        name: str,
        link: SimulatorLink,
        answers: AnswerBook,
        stats: LinkStats,
        timing: LinkTiming,
        *,
        lead_rows: int,
        vehicle: VehicleParams,
        exit_detail: Callable[[], str],
        lockstep: bool = True,
        on_new_peer: Callable[[int], None] = lambda time_us: None,
    ) -> None:
        self.name = name
        self.answers = answers
        self.stats = stats
        self.timing = timing
        self.exit_detail = exit_detail
        self.failsafe_thrusts_n = np.full(4, vehicle.hover_thrust_n / 4.0)
        """Every rotor at the nominal hover thrust m g / 4: level, no torque."""
        self._link = link
        self._stream = SetpointStream(link.send)
        self._lead_rows = lead_rows
        self._f_max = vehicle.max_rotor_thrust_n
        self._mixer = Mixer(vehicle)
        self._lockstep = lockstep
        self._on_new_peer = on_new_peer
        """Called with the current step's time [µs] when a new controller answers from now on
        (the transport starts a new session with it)."""
        self._disarmed = False
        self._mode_checked = False
        self._step, self._t_s = 0, 0.0

    # -- sending -----------------------------------------------------------------------------
    def begin_step(self, step: int, t_s: float, preview: ReferencePreview) -> None:
        """Housekeeping, then the setpoint rows ODOMETRY(step) needs (the window if new peer)."""
        self._link.at_step(step, t_s)
        self._step, self._t_s = step, t_s
        self._link.housekeeping()
        if self.take_new_peer():
            self._stream.resend(preview, self._lead_rows - 1)
        else:
            self._stream.send_new(preview, self._lead_rows - 1)

    def send_state(self, time_us: int, state: VehicleState, preview: ReferencePreview) -> None:
        """ODOMETRY, then the one new row the next step needs (sent while the controller works)."""
        self.answers.sent(time_us, self._link.send(codec.odometry_wire(time_us, state)))
        self._stream.send_new(preview, self._lead_rows)

    def resend(self, time_us: int, state: VehicleState, preview: ReferencePreview) -> None:
        """The whole setpoint window and ODOMETRY again (a lost packet or a new controller)."""
        self._stream.resend(preview, self._lead_rows)
        self.send_state(time_us, state, preview)

    def resend_window(self, preview: ReferencePreview) -> None:
        """The setpoint rows of the current step's window again (a resync)."""
        self._stream.resend(preview, self._lead_rows - 1)

    def housekeeping(self) -> None:
        """HEARTBEAT when due."""
        self._link.housekeeping()

    def timesync_probe(self, wait_s: float) -> None:
        """When due, a TIMESYNC request, and up to wait_s for its answer."""
        self._link.timesync_probe(wait_s, self.timing.spin_s)

    # -- receiving ---------------------------------------------------------------------------
    def wait(self, timeout_s: float, done: Callable[[], bool]) -> bool:
        """Serve the socket (busy-polling spin_s first) until done() or timeout_s; done()."""
        return self._link.pump(timeout_s, self.timing.spin_s, done)

    def serve(self, duration_s: float) -> None:
        """Serve the socket for duration_s, blocking between datagrams."""
        self._link.pump(duration_s, 0.0, lambda: False)

    def answered(self, time_us: int) -> bool:
        return self.answers.answered(time_us)

    @property
    def peer_changed(self) -> bool:
        """A new controller announced itself and take_new_peer() has not yet seen it."""
        return self._link.peer_changed

    def take_new_peer(self) -> bool:
        """True (once) when a new controller answers from now on; it has not answered yet."""
        if not self._link.take_peer_changed():
            return False
        self.answers.new_peer()
        self._on_new_peer(codec.seconds_to_us(self._t_s))
        return True

    def rejections(self) -> str:
        """'; <why answers were rejected>' for an error message, or ''."""
        return self.answers.rejections.describe()

    def peer_name(self) -> str:
        """HOST:PORT of the controller, or '(unknown)'."""
        peer = self._link.peer
        return format_address(peer) if peer else "(unknown)"

    # -- outputs -----------------------------------------------------------------------------
    def output(self, controls: codec.ActuatorControls, internals_wait_s: float) -> ActuatorOutput:
        """Rotor thrusts of an answer plus its command (from DEBUG_FLOAT_ARRAY when it came)."""
        if controls.armed == self._disarmed:
            self._arming_changed(controls)
        if not self._mode_checked:
            self._check_mode(controls)
        if controls.armed:
            thrusts = codec.rotor_thrusts(controls.rotor_fractions, self._f_max)
        else:
            self.stats.disarmed_steps += 1
            thrusts = np.zeros(4)
        internals, t_us = self._link.internals, controls.time_us
        found = internals.get(t_us)
        if found is None and internals.worth_waiting and internals_wait_s > 0:
            self.wait(internals_wait_s, lambda: t_us in internals)
            found = internals.get(t_us)
        if found is not None:
            return ActuatorOutput(thrusts, found.command, found.controller_ms)
        if internals.missed():
            self._link.event(
                "no-internals", "the controller sends no DEBUG_FLOAT_ARRAY; diagnostics unknown"
            )
        if internals.supply is InternalsSupply.SENDS:  # this one is missing
            self.stats.internals_missing += 1
            return self._derived_output(thrusts, 0.0)
        return self._derived_output(thrusts, math.nan)

    def period_timing(self, time_us: int, wait_s: float) -> PeriodTiming | None:
        """The whole QCS_TIME of the answer to time_us (a controller on a flight computer),
        waited for up to wait_s; None when it has not come."""
        timings = self._link.timings
        if timings.complete(time_us) is None and wait_s > 0:
            self.wait(wait_s, lambda: timings.complete(time_us) is not None)
        return timings.complete(time_us)

    def _arming_changed(self, controls: codec.ActuatorControls) -> None:
        self._disarmed = not controls.armed
        t_s = controls.time_us / 1e6
        if self._disarmed:
            self._link.event(
                "disarmed",
                f"the controller's answer for t = {t_s:.3f} s has the armed bit cleared "
                "(HIL_ACTUATOR_CONTROLS.mode): motors off, 0 N on every rotor, until it arms",
            )
        else:
            self._link.event("armed", f"the controller arms again (answer for t = {t_s:.3f} s)")

    def _check_mode(self, controls: codec.ActuatorControls) -> None:
        """Once per flight: whether the answers' LOCKSTEP flag says this flight's mode."""
        self._mode_checked = True
        if controls.lockstep != self._lockstep:
            said, is_ = (
                ("lockstep", "real time") if controls.lockstep else ("real time", "lockstep")
            )
            self._link.event(
                "mode-mismatch",
                f"the controller's answers say {said} (HIL_ACTUATOR_CONTROLS.flags) but this "
                f"flight is {is_}; flown as {is_}",
                logging.INFO,
            )

    def failsafe_output(self) -> ActuatorOutput:
        """Hover thrust on every rotor, nothing computed (controller_ms 0)."""
        return self._derived_output(self.failsafe_thrusts_n.copy(), 0.0)

    def _derived_output(self, thrusts_n: np.ndarray, controller_ms: float) -> ActuatorOutput:
        return ActuatorOutput(
            thrusts_n, Command(self._mixer.thrust_torque(thrusts_n)), controller_ms
        )
