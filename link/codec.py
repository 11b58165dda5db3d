"""The MAVLink 2 data messages (common dialect) and their conversion to and from our types.

Pure functions only: each builder returns a pymavlink message object (the endpoint packs it),
each reader takes a parsed message and returns one of the dataclasses below, raising
LinkDecodeError (a ValueError) when the content breaks the contract. The contract itself is
written down in docs/mavlink.md.

    simulator -> controller  ODOMETRY (state of step k), SET_POSITION_TARGET_LOCAL_NED (preview)
    controller -> simulator  HIL_ACTUATOR_CONTROLS (echoes k), DEBUG_FLOAT_ARRAY (internals, k)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.controller.contract import Command, ReferencePreview, VehicleState
from quadcosim.link import frames

US_PER_S = 1_000_000
MS_PER_S = 1_000
UINT32_MAX = 2**32 - 1
FLOAT32_MAX = float(np.finfo(np.float32).max)
ROTOR_COUNT = 4
HIL_CONTROL_CHANNELS = 16
DEBUG_ARRAY_LEN = 58
"""Length of DEBUG_FLOAT_ARRAY.data in common.xml."""
ODOMETRY_COVARIANCE_LEN = 21
ODOMETRY_QUALITY_PERCENT = 100
ODOMETRY_ESTIMATOR = mav.MAV_ESTIMATOR_TYPE_MOCAP
"""Simulation truth; MAVLink has no 'simulated' estimator, ground truth is closest to mocap."""
FRACTION_TOLERANCE = 1e-9
"""Rounding slack accepted on f_i / f_max before an actuator value counts as out of [0, 1]."""
SETPOINT_TYPE_MASK = 0
"""Every field of SET_POSITION_TARGET_LOCAL_NED is used; afx..afz are accelerations."""
ARMED_MODE = mav.MAV_MODE_FLAG_SAFETY_ARMED | mav.MAV_MODE_FLAG_GUIDED_ENABLED
HIL_MODE = mav.MAV_MODE_FLAG_HIL_ENABLED

INTERNALS_NAME = "QCS_CTRL"
INTERNALS_ARRAY_ID = 1
INTERNALS_LAYOUT = ("alpha", "mpc_triggered", "mpc_solve_ms", "controller_ms",
                    "kp", "ki", "kd", "u1_n", "u2_nm", "u3_nm", "u4_nm")
"""DEBUG_FLOAT_ARRAY.data[i] carries INTERNALS_LAYOUT[i] (NaN = not applicable); the rest is 0."""


class LinkDecodeError(ValueError):
    """A well-formed MAVLink message whose content breaks the quadcosim contract."""


@dataclass(frozen=True, slots=True)
class Identity:
    """Who a MAVLink endpoint is: system/component ids and the HEARTBEAT type/autopilot."""

    system_id: int
    component_id: int
    mav_type: int
    autopilot: int


CONTROLLER = Identity(1, mav.MAV_COMP_ID_AUTOPILOT1, mav.MAV_TYPE_QUADROTOR,
                      mav.MAV_AUTOPILOT_GENERIC)
SIMULATOR = Identity(255, mav.MAV_COMP_ID_MISSIONPLANNER, mav.MAV_TYPE_GCS,
                     mav.MAV_AUTOPILOT_INVALID)


def seconds_to_us(time_s: float) -> int:
    """Simulation time [s] -> integer microseconds (rounded), as ODOMETRY.time_usec carries it."""
    if not (math.isfinite(time_s) and time_s >= 0.0):
        raise ValueError(f"time_s must be finite and >= 0, got {time_s!r}")
    return round(time_s * US_PER_S)


@dataclass(frozen=True, slots=True)
class Odometry:
    """ODOMETRY content: the state of the step whose simulation time is time_us [µs]."""

    time_us: int
    state: VehicleState


def odometry_message(time_us: int, state: VehicleState) -> mav.MAVLink_odometry_message:
    """ODOMETRY: pose in MAV_FRAME_LOCAL_NED, velocity and rates in MAV_FRAME_BODY_FRD."""
    ned = frames.state_to_ned(state)
    velocity_frd = frames.world_to_body(ned.quaternion, ned.velocity_m_s)
    _check_f32("ODOMETRY", np.concatenate([ned.position_m, velocity_frd, ned.body_rates_rad_s]))
    unknown_covariance = [math.nan] + [0.0] * (ODOMETRY_COVARIANCE_LEN - 1)
    return mav.MAVLink_odometry_message(
        _uint("time_us", time_us, 2**64 - 1), mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD,
        *ned.position_m.tolist(), ned.quaternion.tolist(), *velocity_frd.tolist(),
        *ned.body_rates_rad_s.tolist(), unknown_covariance, unknown_covariance,
        0, ODOMETRY_ESTIMATOR, ODOMETRY_QUALITY_PERCENT)


def odometry_from_message(msg: mav.MAVLink_odometry_message) -> Odometry:
    """Odometry from ODOMETRY; velocity may be in BODY_FRD (our default) or LOCAL_NED."""
    if msg.frame_id != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError(f"ODOMETRY.frame_id must be MAV_FRAME_LOCAL_NED, got {msg.frame_id}")
    values = np.array([msg.x, msg.y, msg.z, *msg.q, msg.vx, msg.vy, msg.vz,
                       msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float)
    if not np.all(np.isfinite(values)):
        raise LinkDecodeError(f"ODOMETRY has non-finite fields: {values.tolist()}")
    try:
        quaternion = frames.normalized_quaternion(values[3:7])
    except ValueError as err:
        raise LinkDecodeError(f"ODOMETRY.q: {err}") from None
    velocity = values[7:10]
    if msg.child_frame_id == mav.MAV_FRAME_BODY_FRD:
        velocity = frames.body_to_world(quaternion, velocity)
    elif msg.child_frame_id != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError("ODOMETRY.child_frame_id must be MAV_FRAME_BODY_FRD or "
                              f"MAV_FRAME_LOCAL_NED, got {msg.child_frame_id}")
    ned = frames.NedState(values[0:3], velocity, quaternion, values[10:13])
    return Odometry(int(msg.time_usec), frames.ned_to_state(ned))


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One reference row in the plant's world frame (ENU), for simulation time time_s [s].

    position_m, velocity_m_s, acceleration_m_s2: (3,); yaw_rad, yaw_rate_rad_s: ENU heading
    (0 = East, counter-clockwise positive). Fields the sender marked ignored are NaN.
    """

    time_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    yaw_rad: float
    yaw_rate_rad_s: float


def setpoint_message(setpoint: Setpoint, target: Identity
                     ) -> mav.MAVLink_set_position_target_local_ned_message:
    """SET_POSITION_TARGET_LOCAL_NED for one row; time_boot_ms = the time the row is for."""
    time_ms = round(seconds_to_us(setpoint.time_s) / (US_PER_S / MS_PER_S))
    position, velocity, acceleration = (frames.enu_to_ned(v) for v in (
        setpoint.position_m, setpoint.velocity_m_s, setpoint.acceleration_m_s2))
    yaw = frames.yaw_enu_to_ned(setpoint.yaw_rad)
    yaw_rate = -float(setpoint.yaw_rate_rad_s)
    _check_f32("SET_POSITION_TARGET_LOCAL_NED",
               np.concatenate([position, velocity, acceleration, [yaw, yaw_rate]]))
    return mav.MAVLink_set_position_target_local_ned_message(
        _uint("time_boot_ms", time_ms, UINT32_MAX), target.system_id, target.component_id,
        mav.MAV_FRAME_LOCAL_NED, SETPOINT_TYPE_MASK, *position.tolist(), *velocity.tolist(),
        *acceleration.tolist(), yaw, yaw_rate)


_IGNORE_BITS = (
    (mav.POSITION_TARGET_TYPEMASK_X_IGNORE, "x"), (mav.POSITION_TARGET_TYPEMASK_Y_IGNORE, "y"),
    (mav.POSITION_TARGET_TYPEMASK_Z_IGNORE, "z"), (mav.POSITION_TARGET_TYPEMASK_VX_IGNORE, "vx"),
    (mav.POSITION_TARGET_TYPEMASK_VY_IGNORE, "vy"),
    (mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE, "vz"),
    (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE, "afx"),
    (mav.POSITION_TARGET_TYPEMASK_AY_IGNORE, "afy"),
    (mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE, "afz"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE, "yaw"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE, "yaw_rate"),
)


def setpoint_from_message(msg: mav.MAVLink_set_position_target_local_ned_message) -> Setpoint:
    """Setpoint (world ENU) from SET_POSITION_TARGET_LOCAL_NED; ignored fields become NaN."""
    if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError("SET_POSITION_TARGET_LOCAL_NED.coordinate_frame must be "
                              f"MAV_FRAME_LOCAL_NED, got {msg.coordinate_frame}")
    if msg.type_mask & mav.POSITION_TARGET_TYPEMASK_FORCE_SET:
        raise LinkDecodeError("SET_POSITION_TARGET_LOCAL_NED: force setpoints (type_mask bit 10) "
                              f"are not supported, type_mask = {msg.type_mask}")
    value = {}
    for bit, name in _IGNORE_BITS:
        field = float(getattr(msg, name))
        if msg.type_mask & bit:
            field = math.nan
        elif not math.isfinite(field):
            raise LinkDecodeError(f"SET_POSITION_TARGET_LOCAL_NED.{name} is {field}")
        value[name] = field
    return Setpoint(
        time_s=msg.time_boot_ms / MS_PER_S,
        position_m=frames.ned_to_enu([value["x"], value["y"], value["z"]]),
        velocity_m_s=frames.ned_to_enu([value["vx"], value["vy"], value["vz"]]),
        acceleration_m_s2=frames.ned_to_enu([value["afx"], value["afy"], value["afz"]]),
        yaw_rad=frames.yaw_ned_to_enu(value["yaw"]),
        yaw_rate_rad_s=-value["yaw_rate"],
    )


def setpoints_from_preview(preview: ReferencePreview) -> list[Setpoint]:
    """The rows of a reference preview, one Setpoint each (row 0 first)."""
    return [Setpoint(float(preview.time_s[i]), preview.position_m[i], preview.velocity_m_s[i],
                     preview.acceleration_m_s2[i], float(preview.yaw_rad[i]),
                     float(preview.yaw_rate_rad_s[i])) for i in range(len(preview))]


def preview_from_setpoints(rows: Sequence[Setpoint]) -> ReferencePreview:
    """A reference preview from setpoint rows, in the order given (row 0 = current step)."""
    if not rows:
        raise ValueError("preview_from_setpoints needs at least one row, got none")
    return ReferencePreview(
        time_s=np.array([r.time_s for r in rows]),
        position_m=np.array([r.position_m for r in rows], dtype=float),
        velocity_m_s=np.array([r.velocity_m_s for r in rows], dtype=float),
        acceleration_m_s2=np.array([r.acceleration_m_s2 for r in rows], dtype=float),
        yaw_rad=np.array([r.yaw_rad for r in rows]),
        yaw_rate_rad_s=np.array([r.yaw_rate_rad_s for r in rows]),
    )


@dataclass(frozen=True, slots=True)
class ActuatorControls:
    """HIL_ACTUATOR_CONTROLS content.

    time_us: the ODOMETRY.time_usec this answers; rotor_fractions: (4,) f_i / f_max in [0, 1];
    lockstep: the sender waits for the next ODOMETRY (flag LOCKSTEP); armed: rotors may spin.
    """

    time_us: int
    rotor_fractions: np.ndarray
    lockstep: bool
    armed: bool = True


def rotor_fractions(rotor_thrusts_n: np.ndarray, max_rotor_thrust_n: float) -> np.ndarray:
    """f_i / f_max (4,) for rotor thrusts f_i [N]."""
    return np.asarray(rotor_thrusts_n, dtype=float) / float(max_rotor_thrust_n)


def rotor_thrusts(fractions: np.ndarray, max_rotor_thrust_n: float) -> np.ndarray:
    """Rotor thrusts f_i [N] (4,) for fractions f_i / f_max."""
    return np.asarray(fractions, dtype=float) * float(max_rotor_thrust_n)


def actuator_message(controls: ActuatorControls) -> mav.MAVLink_hil_actuator_controls_message:
    """HIL_ACTUATOR_CONTROLS; ValueError unless the fractions are finite and within [0, 1]."""
    fractions = np.asarray(controls.rotor_fractions, dtype=float)
    if fractions.shape != (ROTOR_COUNT,) or not np.all(np.isfinite(fractions)):
        raise ValueError(f"rotor_fractions must be 4 finite values, got {fractions.tolist()}")
    if np.any(fractions < -FRACTION_TOLERANCE) or np.any(fractions > 1.0 + FRACTION_TOLERANCE):
        raise ValueError(f"rotor_fractions must lie in [0, 1], got {fractions.tolist()}")
    channels = np.zeros(HIL_CONTROL_CHANNELS)
    channels[:ROTOR_COUNT] = np.clip(fractions, 0.0, 1.0)
    mode = HIL_MODE | (ARMED_MODE if controls.armed else 0)
    flags = mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if controls.lockstep else 0
    return mav.MAVLink_hil_actuator_controls_message(
        _uint("time_us", controls.time_us, 2**64 - 1), channels.tolist(), mode, flags)


def actuator_from_message(msg: mav.MAVLink_hil_actuator_controls_message) -> ActuatorControls:
    """ActuatorControls from HIL_ACTUATOR_CONTROLS; LinkDecodeError if a fraction is bad."""
    fractions = np.array(msg.controls[:ROTOR_COUNT], dtype=float)
    if not np.all(np.isfinite(fractions)) or np.any(fractions < 0.0) or np.any(fractions > 1.0):
        raise LinkDecodeError(
            f"HIL_ACTUATOR_CONTROLS.controls[0..3] must lie in [0, 1], got {fractions.tolist()}")
    return ActuatorControls(
        time_us=int(msg.time_usec), rotor_fractions=fractions,
        lockstep=bool(msg.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
        armed=bool(msg.mode & mav.MAV_MODE_FLAG_SAFETY_ARMED))


@dataclass(frozen=True, slots=True)
class ControllerInternals:
    """DEBUG_FLOAT_ARRAY content: the Command of the step time_us echoes, and its compute time."""

    time_us: int
    command: Command
    controller_ms: float


def internals_message(internals: ControllerInternals) -> mav.MAVLink_debug_float_array_message:
    """DEBUG_FLOAT_ARRAY named INTERNALS_NAME, array_id INTERNALS_ARRAY_ID, INTERNALS_LAYOUT."""
    c = internals.command
    values = np.array([c.alpha, 1.0 if c.mpc_triggered else 0.0, c.mpc_solve_ms,
                       internals.controller_ms, *c.gains, *np.asarray(c.thrust_torque)],
                      dtype=float)
    if values.shape != (len(INTERNALS_LAYOUT),):
        raise ValueError(f"internals need {len(INTERNALS_LAYOUT)} values, got {values.tolist()}")
    _check_f32("DEBUG_FLOAT_ARRAY", values[~np.isnan(values)])
    data = np.zeros(DEBUG_ARRAY_LEN)
    data[:len(values)] = values
    return mav.MAVLink_debug_float_array_message(
        _uint("time_us", internals.time_us, 2**64 - 1), INTERNALS_NAME.encode(),
        INTERNALS_ARRAY_ID, data.tolist())


def internals_from_message(msg: mav.MAVLink_debug_float_array_message) -> ControllerInternals:
    """ControllerInternals from a DEBUG_FLOAT_ARRAY that has our name and array_id."""
    name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else str(msg.name)
    if name != INTERNALS_NAME or msg.array_id != INTERNALS_ARRAY_ID:
        raise LinkDecodeError(f"DEBUG_FLOAT_ARRAY must be name {INTERNALS_NAME!r} array_id "
                              f"{INTERNALS_ARRAY_ID}, got {name!r} {msg.array_id}")
    v = dict(zip(INTERNALS_LAYOUT, (float(x) for x in msg.data), strict=False))
    command = Command(
        thrust_torque=np.array([v["u1_n"], v["u2_nm"], v["u3_nm"], v["u4_nm"]]),
        alpha=v["alpha"], mpc_triggered=v["mpc_triggered"] > 0.5,
        mpc_solve_ms=v["mpc_solve_ms"], gains=(v["kp"], v["ki"], v["kd"]))
    return ControllerInternals(int(msg.time_usec), command, v["controller_ms"])


def _uint(name: str, value: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if not 0 <= int(value) <= maximum:
        raise ValueError(f"{name} must be in [0, {maximum}], got {value}")
    return int(value)


def _check_f32(message: str, values: np.ndarray) -> None:
    """ValueError unless every value is finite and fits a float32 wire field."""
    if not np.all(np.isfinite(values)) or np.any(np.abs(values) > FLOAT32_MAX):
        raise ValueError(f"{message}: fields must be finite float32 values, got {values.tolist()}")
