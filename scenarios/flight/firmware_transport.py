"""Betaflight SITL in the loop: our outer position loop as a companion computer sending RC
commands (ANGLE roll and pitch, throttle, yaw rate), the firmware's own PID loop at 1 kHz on
the plant's 1 ms grid (docs/firmware.md).

A TimedTransport (quadcosim/contract.py): each control period of the scenario the outer loop
runs once and an RC packet goes out; then every grid step a state packet (link/firmware/imu.py)
goes to the firmware and its motor packet, through the ESC model (link/firmware/motors.py),
sets the rotor thrusts of that step. In lockstep the bench waits for each motor packet; in
real time the firmware free-runs and the bench paces the packets to the wall clock
(scenarios/flight/firmware_realtime.py).
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from quadcosim.contract import ActuatorOutput, Command, ReferencePreview, TimedOutput, VehicleState
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.fuzzy_table import FuzzyTable, needed_by
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc_controller import mpc_channel, plan_every_step
from quadcosim.controller.mpc_models import cascade_model
from quadcosim.controller.pid_controller import PidController
from quadcosim.errors import FlightFailed, InputError
from quadcosim.link.firmware.imu import FC_IN_BODY, Imu, fc_euler_rad, rotation_zyx
from quadcosim.link.firmware.lockstep_clock import clock_library
from quadcosim.link.firmware.motors import EscModel, Motors
from quadcosim.link.firmware.sitl_build import cached_build
from quadcosim.link.firmware.sitl_config import (
    FIRMWARE_PERIOD_S,
    RC_LOW_US,
    cli_script,
    idle_output,
    rc_channels,
    throttle_us,
)
from quadcosim.link.firmware.sitl_process import ANSWER_TIMEOUT_S, SitlProcess
from quadcosim.link.firmware.sitl_wire import pack_rc
from quadcosim.registry import LOCKSTEP, REALTIME
from quadcosim.scenarios.flight.firmware_realtime import RealtimePace

STAMP_STEP_S = FIRMWARE_PERIOD_S
"""The timestamp step between lockstep state packets [s]: the plant's step. Under the lockstep
clock (link/firmware/lockstep_clock.py) the firmware's clock is these timestamps."""
ARM_TIMEOUT_PACKETS = 4000
"""Lockstep: state packets (of 1 ms flight time) the firmware gets to arm and spin the motors
before the flight fails (it arms after 2,751, every time: its CALIB flag clears on packet
2,748, when its barometer's calibration ends, and AUX1's sixth flick comes with packet 2,751;
docs/firmware.md, "Reproducibility")."""
ARM_TIMEOUT_S = 60.0
"""...and wall time [s]; in real time the only bound (the firmware's own clock runs then)."""
SILENT_RESTART_S = 10.0
"""Before the flight, a firmware that answers nothing for this long [s] is started again
(one of about twenty starts here hung after its first state packet, its CLI dead too)."""
PREFLIGHT_ANSWER_S = ANSWER_TIMEOUT_S
"""Before the flight an answer later than this [s] is given up, and the next packet goes.
Under the lockstep clock every state packet is answered (in well under a millisecond here),
so a wait this long is a start that hung (SILENT_RESTART_S); a shorter one could give up on a
slow first answer and pair the next packet with it."""
ARM_TOGGLE_PACKETS = 250
"""AUX1 is low, then high, for this many packets each, over and over until the firmware arms:
a switch that was high while arming was still disabled (calibrating, no RC yet) must go low
again before it arms (Betaflight's ARM_SWITCH flag), as a pilot would flick it."""
YAW_GAIN_1_S = 2.0
"""Yaw-rate command per yaw error [1/s] (the companion computer's heading hold)."""


class FirmwareDisarmed(FlightFailed):
    """The firmware stopped its motors mid-flight, or never armed."""


class OuterSetpoint(NamedTuple):
    """What the companion computer asks of the firmware for one control period: thrust U1
    [N], the body's ZYX (roll, pitch, yaw) [rad], the yaw-rate feed-forward [rad/s]."""

    thrust_n: float
    angles_rad: tuple[float, float, float]
    yaw_rate_ff_rad_s: float


class PidOuter:
    """The paper's PID position loop (controller A's, fuzzy-adaptive as configured)."""

    def __init__(self, config: ControllerConfig) -> None:
        fuzzy = FuzzyTable.load_or_build() if needed_by("pid", config.fuzzy_adaptive) else None
        self.pid = PidController(config, fuzzy)
        self.preview_steps = self.pid.preview_steps

    def reset(self) -> None:
        self.pid.reset()

    def setpoint(self, t_s: float, state: VehicleState, preview: ReferencePreview) -> OuterSetpoint:
        target = self.pid.attitude_setpoint(t_s, state, preview)
        return OuterSetpoint(target.thrust_n, target.angles_rad, target.rates_ff_rad_s[2])


class MpcOuter:
    """Controller C's outer MPC (the cascade's: its model closes an attitude loop inside),
    solved every control period; its first input gives the thrust, roll and pitch.

    The heading is the reference's, as PidOuter's, not the MPC's yaw input: that input drives
    our yaw PD loop (wn 10 rad/s), which the MPC overshoots on purpose, and the firmware has no
    yaw angle loop (ANGLE mode levels roll and pitch; the bench's heading hold turns a heading
    into a yaw rate). Fed that input (at 0.5 s of the figure-8: -1.31 rad, the yaw at +0.38), the
    heading hold asked 194 deg/s; Betaflight's mixer makes room for the yaw by lowering the
    throttle (mixer.c), and the vehicle fell 2.2 m with U1 at its limit. The MPC's hover model
    has yaw decoupled from position, so its roll, pitch and thrust do not depend on it."""

    def __init__(self, config: ControllerConfig) -> None:
        self.channel = mpc_channel(config, cascade_model(config), offset_free=False)
        self.preview_steps = config.preview_steps

    def reset(self) -> None:
        self.channel.reset()

    def setpoint(self, t_s: float, state: VehicleState, preview: ReferencePreview) -> OuterSetpoint:
        thrust, roll, pitch, _ = plan_every_step(self.channel, t_s, state, preview).inputs[0]
        heading = (float(roll), float(pitch), float(preview.yaw_rad[0]))
        return OuterSetpoint(float(thrust), heading, float(preview.yaw_rate_rad_s[0]))


OUTER_LOOPS = {"betaflight-pid": PidOuter, "betaflight-mpc": MpcOuter}
"""Each firmware controller name (registry.FIRMWARE_CONTROLLER_NAMES) -> its outer loop."""


class FirmwareTransport:
    """Betaflight SITL (its lockstep build, or its realtime build free-running) under an outer
    position loop (OUTER_LOOPS)."""

    def __init__(
        self, controller_name: str, config: ControllerConfig, realtime: bool = False
    ) -> None:
        if controller_name not in OUTER_LOOPS:
            raise InputError(
                f"unknown firmware controller {controller_name!r}; choose one of "
                f"{', '.join(OUTER_LOOPS)}"
            )
        self.controller_name = controller_name
        self.config = config
        self.name = REALTIME if realtime else LOCKSTEP
        self.pace = RealtimePace(FIRMWARE_PERIOD_S) if realtime else None
        self.outer = OUTER_LOOPS[controller_name](config)
        self.preview_steps = self.outer.preview_steps
        self.grid_steps = round(config.control_period_s / FIRMWARE_PERIOD_S)
        if not math.isclose(self.grid_steps * FIRMWARE_PERIOD_S, config.control_period_s):
            raise InputError(
                f"{controller_name}: the control period {config.control_period_s:g} s is not a "
                f"whole number of the firmware's {FIRMWARE_PERIOD_S:g} s PID period"
            )
        vehicle = config.vehicle
        self.esc = EscModel(vehicle.max_rotor_thrust_n)
        self.mixer = Mixer(vehicle)
        self.motors = Motors(self.esc, FIRMWARE_PERIOD_S)
        self.imu = Imu(vehicle.gravity_m_s2, FIRMWARE_PERIOD_S)
        self.sitl: SitlProcess | None = None
        self._packets = 0
        self._answer_s: list[float] = []
        self._armed_after = 0
        self._channels: tuple[int, ...] = ()
        self._step = 0
        self.restarts = 0

    def start(self) -> None:
        """Start the firmware and configure it (it is armed at the first exchange, on the
        flight's initial state)."""
        build = cached_build(variant=self.name)
        clock = None if self.pace is not None else clock_library()
        folder = Path(tempfile.mkdtemp(prefix="quadcosim-betaflight-"))
        self.sitl = SitlProcess(build, folder, preload=clock)
        self.outer.reset()
        self.imu.reset()
        self._packets, self._answer_s = 0, []
        self.restarts = 0
        if self.pace is not None:
            self.pace.reset()
        try:
            self.sitl.start()
            self.sitl.configure(cli_script(self.config.vehicle, self.esc))
        except BaseException:
            self.close()
            raise

    def exchange_timed(
        self, step: int, t_s: float, state: VehicleState, preview: ReferencePreview
    ) -> TimedOutput:
        if step == 0:
            self._arm(state)
        self._step = step
        setpoint = self.outer.setpoint(t_s, state, preview)
        roll, pitch = _fc_angles_rad(setpoint.angles_rad)
        yaw_error = _wrapped(setpoint.angles_rad[2] - float(state.euler_rad[2]))
        yaw_rate = setpoint.yaw_rate_ff_rad_s + YAW_GAIN_1_S * yaw_error
        channels = rc_channels(
            math.degrees(roll),
            math.degrees(pitch),
            throttle_us(setpoint.thrust_n / 4.0, self.esc),
            math.degrees(yaw_rate),
            armed=True,
        )
        self._channels = channels
        return self.resume(0, state)

    def resume(self, offset: int, state: VehicleState) -> TimedOutput:
        started = time.perf_counter()
        outputs = self._exchange(state, self._channels)
        if outputs.max() <= 0.0:
            raise FirmwareDisarmed(
                f"the firmware disarmed (all motor outputs 0) at "
                f"t = {self._flown_s(offset):.3f} s ({self._flags()}); log: {self._log()}"
            )
        thrusts = self.motors.step(outputs)
        controller_ms = (time.perf_counter() - started) * 1e3
        command = Command(self.mixer.thrust_torque(thrusts))  # what the firmware mixed
        applied = ActuatorOutput(thrusts, command, controller_ms)
        return TimedOutput(((offset, thrusts),), applied, math.nan, offset + 1)

    def _exchange(
        self, state: VehicleState, channels: tuple[int, ...], flying: bool = True
    ) -> np.ndarray | None:
        """Send the RC and state packets, return the motor packet that answers. Flying: in
        lockstep, silence for ANSWER_TIMEOUT_S is a FirmwareError; before the flight (held
        plant) an unanswered packet is None after PREFLIGHT_ANSWER_S, and the next one goes."""
        sitl = self.sitl
        assert sitl is not None
        if self.pace is not None:
            return self.pace.exchange(sitl, self.imu.packet, state, channels, flying)
        stamp = (self._packets + 1) * STAMP_STEP_S
        sitl.send_rc(pack_rc(stamp, channels))
        sent = time.perf_counter()
        packet = self.imu.packet(stamp, state).pack()
        self._packets += 1
        if not flying:
            sitl.send_state(packet)
            return sitl.receive(PREFLIGHT_ANSWER_S)
        outputs = sitl.exchange(packet, ANSWER_TIMEOUT_S)
        self._answer_s.append(time.perf_counter() - sent)
        return outputs

    def _arm(self, state: VehicleState) -> None:
        """Hold the plant at `state`, throttle low, flicking AUX1 (ARM_TOGGLE_PACKETS) until
        every motor spins at idle or more. FirmwareDisarmed if it never does.

        Lockstep: first the motor socket is emptied. The SITL that was configured (before
        `save`, on the real clock, without state packets) may have sent one motor packet from
        its first PID loop, or none, as it happened to run. Taken as the answer to the first
        state packet, it put the bench one packet ahead of the firmware for the whole arming,
        so the AUX1 flicks reached the firmware a packet earlier or later, and a bench ahead
        sent packets while the main loop ran (docs/firmware.md, "Reproducibility"). A start
        made again (silent for SILENT_RESTART_S) gets the packets a first start gets: its
        stamps and AUX1's flicks begin again, and its packets are counted from there."""
        sitl = self.sitl
        assert sitl is not None
        self._fresh_start()
        started = 0  # the packet the firmware that arms was started at
        low = (1500, 1500, RC_LOW_US, 1500)
        deadline_s = time.monotonic() + ARM_TIMEOUT_S
        bound = (
            ARM_TIMEOUT_PACKETS if self.pace is None else round(ARM_TIMEOUT_S / FIRMWARE_PERIOD_S)
        )
        if self.pace is not None:  # its scheduler runs first (a stalled start is made again)
            self.restarts += self.pace.until_live(
                sitl, self.imu.packet, state, (*low, RC_LOW_US), ARM_TIMEOUT_S
            )
        heard_s = time.monotonic()
        for packet in range(bound):
            now_s = time.monotonic()
            if now_s > deadline_s:
                break
            if now_s - heard_s > SILENT_RESTART_S:  # hung at start (seen once): start again
                sitl.restart()
                self.restarts += 1
                if self.pace is not None:
                    self.pace.restarted()
                heard_s = time.monotonic()
                if self._fresh_start():
                    started = packet
            armed = ((packet - started) // ARM_TOGGLE_PACKETS) % 2 == 1
            outputs = self._exchange(state, (*low, 1800 if armed else RC_LOW_US), flying=False)
            if outputs is not None:
                heard_s = time.monotonic()
            if armed and outputs is not None and outputs.min() >= idle_output() * 0.999:
                self._armed_after = self._packets if self.pace is None else self.pace.ticks
                sitl.drain()  # a late answer to a packet given up on
                self.motors.reset(outputs)
                self.imu.reset()
                return
        raise FirmwareDisarmed(
            f"the firmware did not arm within {bound} state packets or "
            f"{ARM_TIMEOUT_S:g} s "
            f"(AUX1 high, throttle low; {self._flags()}); "
            f"log: {self._log()}"
        )

    def _fresh_start(self) -> bool:
        """Lockstep, before a (re)started firmware's first state packet: no motor packet of
        an earlier process is taken as an answer, and the packets (their stamps, the IMU's
        last velocity) begin as for any start. Whether it applied (real time: no)."""
        if self.pace is not None:
            return False
        assert self.sitl is not None
        self.sitl.drain()
        self._packets = 0
        self.imu.reset()
        return True

    def _flown_s(self, offset: int) -> float:
        """Flight time [s] of this period's grid offset (for messages)."""
        return (self._step * self.grid_steps + offset) * FIRMWARE_PERIOD_S

    def _flags(self) -> str:
        """Betaflight's own arming-disable flags, for an error's message."""
        flags = None if self.sitl is None else self.sitl.arming_flags()
        return flags or "its flags unknown"

    def _log(self) -> Path | None:
        return None if self.sitl is None else self.sitl.log_path

    def timing_report(self, steps: int) -> dict[str, Any]:
        answers_ms = np.array(self._answer_s) * 1e3
        silent_starts = 0 if self.sitl is None else self.sitl.silent_starts
        if self.pace is not None:
            return {
                "firmware": "betaflight",
                "firmware_log": str(self._log()),
                "packets_to_arm": self._armed_after,
                "restarts_before_arming": self.restarts,
                "silent_starts": silent_starts,
                **self.pace.report(),
            }
        return {
            "firmware": "betaflight",
            "firmware_period_s": FIRMWARE_PERIOD_S,
            "packets": self._packets,
            "packets_to_arm": self._armed_after,
            "restarts_before_arming": self.restarts,
            "silent_starts": silent_starts,
            "answer_ms_median": float(np.median(answers_ms)) if answers_ms.size else math.nan,
            "answer_ms_max": float(answers_ms.max()) if answers_ms.size else math.nan,
            "firmware_log": str(self._log()),
        }

    def close(self) -> None:
        if self.sitl is not None:
            self.sitl.close()


def _fc_angles_rad(angles_rad: tuple[float, float, float]) -> tuple[float, float]:
    """The FC frame's (roll, pitch) [rad] for the body's desired ZYX (roll, pitch, yaw)."""
    body = rotation_zyx(np.array(angles_rad))
    roll, pitch, _ = fc_euler_rad(body @ FC_IN_BODY)
    return roll, pitch


def _wrapped(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
