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
import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.errors import QuadcosimError
from quadcosim.link.wire import frames
from quadcosim.units import MS_PER_S, US_PER_MS, US_PER_S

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

_UNKNOWN_COVARIANCE = (math.nan,) + (0.0,) * (ODOMETRY_COVARIANCE_LEN - 1)
"""ODOMETRY covariances: first element NaN (unknown), the rest 0; built once, shared."""
_HALF_SQRT2 = math.sqrt(0.5)
_MIN_QUATERNION_NORM = 1e-6
_UNUSED_CONTROLS = (0.0,) * (HIL_CONTROL_CHANNELS - ROTOR_COUNT)

INTERNALS_NAME = "QCS_CTRL"
INTERNALS_ARRAY_ID = 1
INTERNALS_LAYOUT = (
    "alpha",
    "mpc_triggered",
    "mpc_solve_ms",
    "controller_ms",
    "kp",
    "ki",
    "kd",
    "u1_n",
    "u2_nm",
    "u3_nm",
    "u4_nm",
)
"""DEBUG_FLOAT_ARRAY.data[i] carries INTERNALS_LAYOUT[i] (NaN = not applicable); the rest is 0."""
_INTERNALS_NAME_BYTES = INTERNALS_NAME.encode()
_DEBUG_PADDING = (0.0,) * (DEBUG_ARRAY_LEN - len(INTERNALS_LAYOUT))


class LinkDecodeError(QuadcosimError, ValueError):
    """A well-formed MAVLink message whose content breaks the quadcosim contract."""


@dataclass(frozen=True, slots=True)
class Identity:
    """Who a MAVLink endpoint is: system/component ids and the HEARTBEAT type/autopilot."""

    system_id: int
    component_id: int
    mav_type: int
    autopilot: int


CONTROLLER = Identity(
    1, mav.MAV_COMP_ID_AUTOPILOT1, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_GENERIC
)
SIMULATOR = Identity(
    255, mav.MAV_COMP_ID_MISSIONPLANNER, mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID
)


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
    """ODOMETRY: pose in MAV_FRAME_LOCAL_NED, velocity and rates in MAV_FRAME_BODY_FRD.

    Scalar math (this runs once per step on the hot path); it equals the frames-module
    composition state_to_ned + world_to_body to rounding (checked by the tests).
    """
    x, y, z = state.position_m.tolist()
    vx, vy, vz = state.velocity_m_s.tolist()
    phi, theta, psi = state.euler_rad.tolist()
    p, q, r = state.body_rates_rad_s.tolist()
    cr, sr = math.cos(phi), math.sin(phi)
    cp, sp = math.cos(theta), math.sin(theta)
    cy, sy = math.cos(psi), math.sin(psi)
    # body FLU velocity R^T v (R = Rz(psi) Ry(theta) Rx(phi)), then FLU -> FRD
    forward = cy * cp * vx + sy * cp * vy - sp * vz
    left = (cy * sp * sr - sy * cr) * vx + (sy * sp * sr + cy * cr) * vy + cp * sr * vz
    up = (cy * sp * cr + sy * sr) * vx + (sy * sp * cr - cy * sr) * vy + cp * cr * vz
    wire = (y, x, -z, forward, -left, -up, p, -q, -r)
    _check_f32_scalars("ODOMETRY", wire)
    return mav.MAVLink_odometry_message(
        _uint("time_us", time_us, 2**64 - 1),
        mav.MAV_FRAME_LOCAL_NED,
        mav.MAV_FRAME_BODY_FRD,
        y,
        x,
        -z,
        _quaternion_ned_frd(phi, theta, psi),
        forward,
        -left,
        -up,
        p,
        -q,
        -r,
        _UNKNOWN_COVARIANCE,
        _UNKNOWN_COVARIANCE,
        0,
        ODOMETRY_ESTIMATOR,
        ODOMETRY_QUALITY_PERCENT,
    )


def _quaternion_ned_frd(phi: float, theta: float, psi: float) -> list[float]:
    """q_ned_frd = Q_NED_ENU * q_enu_flu(phi, theta, psi) * Q_FLU_FRD with w >= 0 (closed form)."""
    c1, s1 = math.cos(0.5 * phi), math.sin(0.5 * phi)
    c2, s2 = math.cos(0.5 * theta), math.sin(0.5 * theta)
    c3, s3 = math.cos(0.5 * psi), math.sin(0.5 * psi)
    w = c1 * c2 * c3 + s1 * s2 * s3
    x = s1 * c2 * c3 - c1 * s2 * s3
    y = c1 * s2 * c3 + s1 * c2 * s3
    z = c1 * c2 * s3 - s1 * s2 * c3
    # the product expands to -(w+z, x+y, x-y, w-z) / sqrt(2); pick the sign with w >= 0
    sign = -_HALF_SQRT2 if w + z < 0.0 else _HALF_SQRT2
    return [sign * (w + z), sign * (x + y), sign * (x - y), sign * (w - z)]


_ODOMETRY_POSITION = operator.attrgetter("x", "y", "z")
_ODOMETRY_MOTION = operator.attrgetter("vx", "vy", "vz", "rollspeed", "pitchspeed", "yawspeed")


def odometry_from_message(msg: mav.MAVLink_odometry_message) -> Odometry:
    """Odometry from ODOMETRY; velocity may be in BODY_FRD (our default) or LOCAL_NED."""
    if msg.frame_id != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError(f"ODOMETRY.frame_id must be MAV_FRAME_LOCAL_NED, got {msg.frame_id}")
    values = (*_ODOMETRY_POSITION(msg), *msg.q, *_ODOMETRY_MOTION(msg))
    if not all(math.isfinite(v) for v in values):
        raise LinkDecodeError(f"ODOMETRY has non-finite fields: {list(values)}")
    north, east, down, w, x, y, z, u, v, d, p, q, r = values
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if norm < _MIN_QUATERNION_NORM:
        raise LinkDecodeError(
            f"ODOMETRY.q: quaternion must be finite and non-zero, got {list(msg.q)}"
        )
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    if msg.child_frame_id == mav.MAV_FRAME_BODY_FRD:  # R(q) v: body FRD -> local NED
        xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
        wx, wy, wz = w * x, w * y, w * z
        u, v, d = (
            (1.0 - 2.0 * (yy + zz)) * u + 2.0 * (xy - wz) * v + 2.0 * (xz + wy) * d,
            2.0 * (xy + wz) * u + (1.0 - 2.0 * (xx + zz)) * v + 2.0 * (yz - wx) * d,
            2.0 * (xz - wy) * u + 2.0 * (yz + wx) * v + (1.0 - 2.0 * (xx + yy)) * d,
        )
    elif msg.child_frame_id != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError(
            "ODOMETRY.child_frame_id must be MAV_FRAME_BODY_FRD or "
            f"MAV_FRAME_LOCAL_NED, got {msg.child_frame_id}"
        )
    # q_enu_flu = Q_NED_ENU * q_ned_frd * Q_FLU_FRD, up to sign (Euler angles do not see it)
    qw, qx, qy, qz = w + z, x + y, x - y, w - z
    half_norm2 = 0.5 * (qw * qw + qx * qx + qy * qy + qz * qz)  # = 1 up to rounding
    phi = math.atan2(qw * qx + qy * qz, half_norm2 - (qx * qx + qy * qy))
    theta = math.asin(min(max((qw * qy - qz * qx) / half_norm2, -1.0), 1.0))
    psi = math.atan2(qw * qz + qx * qy, half_norm2 - (qy * qy + qz * qz))
    state = VehicleState(
        np.array([east, north, -down]),
        np.array([v, u, -d]),
        np.array([phi, theta, psi]),
        np.array([p, -q, -r]),
    )
    return Odometry(int(msg.time_usec), state)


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


def setpoint_message(
    setpoint: Setpoint, target: Identity
) -> mav.MAVLink_set_position_target_local_ned_message:
    """SET_POSITION_TARGET_LOCAL_NED for one row; time_boot_ms = the time the row is for."""
    time_ms = round(seconds_to_us(setpoint.time_s) / US_PER_MS)
    x, y, z = setpoint.position_m.tolist()
    vx, vy, vz = setpoint.velocity_m_s.tolist()
    ax, ay, az = setpoint.acceleration_m_s2.tolist()
    yaw = frames.yaw_enu_to_ned(setpoint.yaw_rad)
    yaw_rate = -float(setpoint.yaw_rate_rad_s)
    wire = (y, x, -z, vy, vx, -vz, ay, ax, -az, yaw, yaw_rate)  # ENU -> NED
    _check_f32_scalars("SET_POSITION_TARGET_LOCAL_NED", wire)
    return mav.MAVLink_set_position_target_local_ned_message(
        _uint("time_boot_ms", time_ms, UINT32_MAX),
        target.system_id,
        target.component_id,
        mav.MAV_FRAME_LOCAL_NED,
        SETPOINT_TYPE_MASK,
        *wire,
    )


_IGNORE_BITS = (
    (mav.POSITION_TARGET_TYPEMASK_X_IGNORE, "x"),
    (mav.POSITION_TARGET_TYPEMASK_Y_IGNORE, "y"),
    (mav.POSITION_TARGET_TYPEMASK_Z_IGNORE, "z"),
    (mav.POSITION_TARGET_TYPEMASK_VX_IGNORE, "vx"),
    (mav.POSITION_TARGET_TYPEMASK_VY_IGNORE, "vy"),
    (mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE, "vz"),
    (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE, "afx"),
    (mav.POSITION_TARGET_TYPEMASK_AY_IGNORE, "afy"),
    (mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE, "afz"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE, "yaw"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE, "yaw_rate"),
)
_SETPOINT_FIELDS = operator.attrgetter(*(name for _, name in _IGNORE_BITS))
"""msg -> the tuple of the fields _IGNORE_BITS names, in its order."""


def setpoint_from_message(msg: mav.MAVLink_set_position_target_local_ned_message) -> Setpoint:
    """Setpoint (world ENU) from SET_POSITION_TARGET_LOCAL_NED; ignored fields become NaN."""
    if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError(
            "SET_POSITION_TARGET_LOCAL_NED.coordinate_frame must be "
            f"MAV_FRAME_LOCAL_NED, got {msg.coordinate_frame}"
        )
    mask = msg.type_mask
    if mask & mav.POSITION_TARGET_TYPEMASK_FORCE_SET:
        raise LinkDecodeError(
            "SET_POSITION_TARGET_LOCAL_NED: force setpoints (type_mask bit 10) "
            f"are not supported, type_mask = {mask}"
        )
    fields = _SETPOINT_FIELDS(msg)
    if mask:
        fields = tuple(
            math.nan if mask & bit else v for (bit, _), v in zip(_IGNORE_BITS, fields, strict=True)
        )
    for (bit, name), value in zip(_IGNORE_BITS, fields, strict=True):
        if not (mask & bit or math.isfinite(value)):
            raise LinkDecodeError(f"SET_POSITION_TARGET_LOCAL_NED.{name} is {value}")
    n, e, d, vn, ve, vd, an, ae, ad, yaw, yaw_rate = fields
    return Setpoint(
        time_s=msg.time_boot_ms / MS_PER_S,
        position_m=np.array([e, n, -d]),
        velocity_m_s=np.array([ve, vn, -vd]),
        acceleration_m_s2=np.array([ae, an, -ad]),
        yaw_rad=frames.yaw_ned_to_enu(yaw),
        yaw_rate_rad_s=-yaw_rate,
    )


def setpoint_of_row(preview: ReferencePreview, index: int) -> Setpoint:
    """Row `index` of a reference preview as a Setpoint."""
    return Setpoint(
        float(preview.time_s[index]),
        preview.position_m[index],
        preview.velocity_m_s[index],
        preview.acceleration_m_s2[index],
        float(preview.yaw_rad[index]),
        float(preview.yaw_rate_rad_s[index]),
    )


def setpoints_from_preview(preview: ReferencePreview) -> list[Setpoint]:
    """The rows of a reference preview, one Setpoint each (row 0 first)."""
    return [setpoint_of_row(preview, i) for i in range(len(preview))]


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
    array = np.asarray(controls.rotor_fractions, dtype=float)
    fractions = array.tolist()
    if array.shape != (ROTOR_COUNT,) or not all(math.isfinite(f) for f in fractions):
        raise ValueError(f"rotor_fractions must be 4 finite values, got {fractions}")
    if not all(-FRACTION_TOLERANCE <= f <= 1.0 + FRACTION_TOLERANCE for f in fractions):
        raise ValueError(f"rotor_fractions must lie in [0, 1], got {fractions}")
    channels = [min(max(f, 0.0), 1.0) for f in fractions]
    channels.extend(_UNUSED_CONTROLS)
    mode = HIL_MODE | (ARMED_MODE if controls.armed else 0)
    flags = mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if controls.lockstep else 0
    return mav.MAVLink_hil_actuator_controls_message(
        _uint("time_us", controls.time_us, 2**64 - 1), channels, mode, flags
    )


def actuator_from_message(msg: mav.MAVLink_hil_actuator_controls_message) -> ActuatorControls:
    """ActuatorControls from HIL_ACTUATOR_CONTROLS; LinkDecodeError if a fraction is bad."""
    fractions = [float(f) for f in msg.controls[:ROTOR_COUNT]]
    if not all(0.0 <= f <= 1.0 for f in fractions):  # NaN fails the comparison too
        index = next(i for i, f in enumerate(fractions) if not 0.0 <= f <= 1.0)
        raise LinkDecodeError(
            f"controls[{index}] = {fractions[index]:.6g} outside [0, 1] (fractions of f_max, "
            f"not newtons; controls[0..3] = {[round(f, 6) for f in fractions]})"
        )
    return ActuatorControls(
        time_us=int(msg.time_usec),
        rotor_fractions=np.array(fractions),
        lockstep=bool(msg.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
        armed=bool(msg.mode & mav.MAV_MODE_FLAG_SAFETY_ARMED),
    )


@dataclass(frozen=True, slots=True)
class ControllerInternals:
    """DEBUG_FLOAT_ARRAY content: the Command of the step time_us echoes, and its compute time."""

    time_us: int
    command: Command
    controller_ms: float


class _InternalsMessage(mav.MAVLink_debug_float_array_message):
    """DEBUG_FLOAT_ARRAY that cuts MAVLink 2's trailing zero bytes with bytes.rstrip before
    pymavlink's _pack (whose byte-by-byte loop over the 47 unused floats costs ~8 µs); the
    packet bytes are the same (checked by the tests)."""

    def pack(self, mav_link: mav.MAVLink, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.time_usec, self.array_id, self._name_raw, *self.data)
        if not force_mavlink1:
            payload = payload.rstrip(b"\0") or payload[:1]
        return self._pack(mav_link, self.crc_extra, payload, force_mavlink1=force_mavlink1)


def internals_message(internals: ControllerInternals) -> mav.MAVLink_debug_float_array_message:
    """DEBUG_FLOAT_ARRAY named INTERNALS_NAME, array_id INTERNALS_ARRAY_ID, INTERNALS_LAYOUT."""
    c = internals.command
    values = [
        float(c.alpha),
        1.0 if c.mpc_triggered else 0.0,
        float(c.mpc_solve_ms),
        float(internals.controller_ms),
        *(float(g) for g in c.gains),
        *np.asarray(c.thrust_torque, dtype=float).tolist(),
    ]
    if len(values) != len(INTERNALS_LAYOUT):
        raise ValueError(f"internals need {len(INTERNALS_LAYOUT)} values, got {values}")
    _check_f32_scalars("DEBUG_FLOAT_ARRAY", [v for v in values if v == v])  # NaN allowed
    values.extend(_DEBUG_PADDING)
    return _InternalsMessage(
        _uint("time_us", internals.time_us, 2**64 - 1),
        _INTERNALS_NAME_BYTES,
        INTERNALS_ARRAY_ID,
        values,
    )


def internals_from_message(msg: mav.MAVLink_debug_float_array_message) -> ControllerInternals:
    """ControllerInternals from a DEBUG_FLOAT_ARRAY that has our name and array_id."""
    name = msg.name.decode("ascii", "replace") if isinstance(msg.name, bytes) else str(msg.name)
    if name != INTERNALS_NAME or msg.array_id != INTERNALS_ARRAY_ID:
        raise LinkDecodeError(
            f"DEBUG_FLOAT_ARRAY must be name {INTERNALS_NAME!r} array_id "
            f"{INTERNALS_ARRAY_ID}, got {name!r} {msg.array_id}"
        )
    (alpha, triggered, solve_ms, controller_ms, kp, ki, kd, u1, u2, u3, u4) = (
        float(x) for x in msg.data[: len(INTERNALS_LAYOUT)]
    )
    command = Command(
        thrust_torque=np.array([u1, u2, u3, u4]),
        alpha=alpha,
        mpc_triggered=triggered > 0.5,
        mpc_solve_ms=solve_ms,
        gains=(kp, ki, kd),
    )
    return ControllerInternals(int(msg.time_usec), command, controller_ms)


def _uint(name: str, value: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if not 0 <= int(value) <= maximum:
        raise ValueError(f"{name} must be in [0, {maximum}], got {value}")
    return int(value)


def _check_f32_scalars(message: str, values: Sequence[float]) -> None:
    """ValueError unless every value is finite and fits a float32 wire field."""
    if not all(abs(v) <= FLOAT32_MAX for v in values):  # NaN fails the comparison too
        raise ValueError(f"{message}: fields must be finite float32 values, got {list(values)}")
