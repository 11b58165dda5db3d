"""What the bench tells Betaflight before a flight: the CLI script (arming on AUX1, ANGLE
mode always on, linear rates, the PID gains for our vehicle) and the RC channels a companion
computer sends.

Gains (docs/firmware.md, "Configuration"). Betaflight's rate PID adds, per motor, the output
PTERM_SCALE * P * e / 1000 (e in deg/s) times the motor range (1 - idle). On the FC's frame
(mounted 45 degrees, motors.py) each of the four rotors sits l / sqrt(2) off the roll and pitch
axes, so a rate error e [rad/s] gives the angular acceleration
    alpha = 4 (l / sqrt 2) f'(u_hover) (1 - idle) PTERM_SCALE P (180 / pi) / 1000 / I e,
and P is chosen for a rate-loop crossover RATE_BANDWIDTH_RAD_S; I and D follow as ratios of P
(Ki/Kp, Kd/Kp), yaw the same way with the reaction torque k_m f instead of the arm. ANGLE's
gain (angle_p_gain / 10 [1/s]) puts the attitude loop at ANGLE_BANDWIDTH_RAD_S, 0.4 of the rate
loop's. The crossover: the rate loop's open loop, P (1 + Kd/Kp s + Ki/Kp / s) / (I s) through
the motor lag 1 / (tau s + 1) (tau 30 ms) and the PID's 1 ms period, keeps a phase margin of
54 degrees at 25 rad/s (57 at 15, 52 at 30, 50 at 38). 15 rad/s, the first choice, gave the
paper's figure-8 an RMSE of 0.171 m; 20, 25, 30 and 35 rad/s (the attitude at 0.4 of each) gave
0.152, 0.145, 0.141 and 0.141 m (docs/firmware.md, "Configuration"): 25 is where the figure-8
meets its goal (0.15 m), and past it the RMSE gains under 3 % while the margin keeps falling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadcosim.link.firmware.motors import EscModel
from quadcosim.vehicle import VehicleParams

PTERM_SCALE, ITERM_SCALE, DTERM_SCALE = 0.032029, 0.244381, 0.000529
"""Betaflight's PID term scales (src/main/flight/pid.h)."""
PID_LOOP_DENOM = 8
"""pid_process_denom: the SITL's virtual gyro is 8 kHz, so one PID loop per 1 ms."""
FIRMWARE_PERIOD_S = 0.001
"""The firmware's PID period [s] (8 kHz gyro / PID_LOOP_DENOM): one state packet each."""
MOTOR_IDLE_PERCENT = 5.5
"""motor_idle: armed, a motor never runs below this share of its range."""
MIN_CHECK_US = 1050
"""min_check: throttle at or below it is zero throttle (and allows arming)."""
RC_MAX_US, RC_MID_US, RC_LOW_US = 2000, 1500, 1000
RC_HALF_RANGE_US = 500.0
ARM_SWITCH_ON_US = 1800
"""AUX1 above 1700 us arms."""
ANGLE_LIMIT_DEG = 60
"""angle_limit: full stick is this attitude in ANGLE mode."""
YAW_RATE_LIMIT_DEG_S = 200
"""Yaw full stick [deg/s] (linear: center sensitivity = max rate, no expo)."""
RATE_BANDWIDTH_RAD_S = 25.0
ANGLE_BANDWIDTH_RAD_S = 10.0
INTEGRAL_RATIO_1_S = 4.0
DERIVATIVE_RATIO_S = 0.008
YAW_BANDWIDTH_RAD_S = 3.0
PID_LIMIT = 250
"""Betaflight's gain settings' upper bound."""


@dataclass(frozen=True)
class AxisGains:
    p: int
    i: int
    d: int


def idle_output() -> float:
    return MOTOR_IDLE_PERCENT / 100.0


def rate_gains(vehicle: VehicleParams, esc: EscModel) -> tuple[AxisGains, AxisGains]:
    """(roll and pitch, yaw) gains for the vehicle (see the module's docstring)."""
    hover_output = esc.output_for_thrust(vehicle.hover_thrust_n / 4.0)
    per_p = (
        esc.slope_n(hover_output) * (1.0 - idle_output()) * PTERM_SCALE * math.degrees(1.0) / 1000
    )
    arm_m = vehicle.arm_length_m / math.sqrt(2.0)
    roll_alpha_per_p = 4.0 * arm_m * per_p / vehicle.ixx_kg_m2
    yaw_alpha_per_p = 4.0 * vehicle.torque_coeff_m * per_p / vehicle.izz_kg_m2
    return (
        _gains(RATE_BANDWIDTH_RAD_S / roll_alpha_per_p),
        _gains(YAW_BANDWIDTH_RAD_S / yaw_alpha_per_p, derivative=False),
    )


def _gains(p: float, derivative: bool = True) -> AxisGains:
    i = p * INTEGRAL_RATIO_1_S * PTERM_SCALE / ITERM_SCALE
    d = p * DERIVATIVE_RATIO_S * PTERM_SCALE / DTERM_SCALE if derivative else 0.0
    return AxisGains(*(min(max(round(v), 0), PID_LIMIT) for v in (p, i, d)))


def cli_script(vehicle: VehicleParams, esc: EscModel) -> list[str]:
    """The CLI lines (without `save`) that configure the SITL for the vehicle."""
    tilt, yaw = rate_gains(vehicle, esc)
    lines = [
        "feature -GPS",
        "set motor_pwm_protocol = PWM",
        f"set motor_idle = {round(MOTOR_IDLE_PERCENT * 100)}",
        f"set min_check = {MIN_CHECK_US}",
        f"set pid_process_denom = {PID_LOOP_DENOM}",
        "set pwr_on_arm_grace = 0",
        "set runaway_takeoff_prevention = OFF",
        "set acc_calibration = 0,0,0,1",
        "set rc_smoothing = OFF",
        "set deadband = 0",
        "set yaw_deadband = 0",
        "set tpa_rate = 0",
        "set anti_gravity_gain = 0",
        "set throttle_boost = 0",
        "set simplified_pids_mode = OFF",
        "set angle_feedforward = 0",
        "set angle_earth_ref = 0",
        f"set angle_limit = {ANGLE_LIMIT_DEG}",
        f"set angle_p_gain = {round(10 * ANGLE_BANDWIDTH_RAD_S)}",
        "set rates_type = ACTUAL",
        "set gyro_lpf1_static_hz = 0",
        "set gyro_lpf1_dyn_min_hz = 0",
        "set gyro_lpf2_static_hz = 0",
    ]
    for axis, gains in (("roll", tilt), ("pitch", tilt), ("yaw", yaw)):
        lines += [
            f"set p_{axis} = {gains.p}",
            f"set i_{axis} = {gains.i}",
            f"set d_{axis} = {gains.d}",
            f"set f_{axis} = 0",
        ]
    rate = round(YAW_RATE_LIMIT_DEG_S / 10)
    for axis in ("roll", "pitch", "yaw"):
        lines += [f"set {axis}_rc_rate = {rate}", f"set {axis}_srate = {rate}"]
        lines.append(f"set {axis}_expo = 0")
    lines += ["aux 0 0 0 1700 2100 0 0", "aux 1 1 0 900 2100 0 0"]
    return lines


def throttle_us(thrust_n: float, esc: EscModel) -> float:
    """The throttle channel [us] whose collective output makes each rotor's steady thrust
    thrust_n [N]: Betaflight maps min_check..2000 linearly onto idle..1 of the motor range."""
    output = esc.output_for_thrust(thrust_n)
    fraction = min(max((output - idle_output()) / (1.0 - idle_output()), 0.0), 1.0)
    return MIN_CHECK_US + fraction * (RC_MAX_US - MIN_CHECK_US)


def stick_us(value: float, limit: float) -> float:
    """A centred stick [us] for value against its full-stick limit (clipped)."""
    return RC_MID_US + RC_HALF_RANGE_US * min(max(value / limit, -1.0), 1.0)


def rc_channels(
    roll_deg: float, pitch_deg: float, throttle: float, yaw_rate_deg_s: float, armed: bool
) -> tuple[int, ...]:
    """AETR + AUX1 [us]: FC-frame roll and pitch [deg] (ANGLE targets; pitch positive nose
    down), throttle [us], yaw rate [deg/s] counter-clockwise positive (Betaflight's yaw stick
    is clockwise positive), AUX1 high when armed."""
    return (
        round(stick_us(roll_deg, ANGLE_LIMIT_DEG)),
        round(stick_us(pitch_deg, ANGLE_LIMIT_DEG)),
        round(throttle),
        round(stick_us(-yaw_rate_deg_s, YAW_RATE_LIMIT_DEG_S)),
        ARM_SWITCH_ON_US if armed else RC_LOW_US,
    )
