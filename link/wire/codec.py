"""The MAVLink 2 messages of each step (common dialect), who speaks them, and the field checks.

Pure functions only: each builder returns a pymavlink message object (the endpoint packs it),
each reader takes a parsed message and returns one of the dataclasses below, raising
LinkDecodeError (a ValueError) when the content breaks the contract. The contract itself is
written down in docs/mavlink.md.

    simulator -> controller  ODOMETRY (state of step k)
    controller -> simulator  HIL_ACTUATOR_CONTROLS (echoes k), DEBUG_FLOAT_ARRAY (internals, k)

The reference preview's SET_POSITION_TARGET_LOCAL_NED rows are in setpoints.py, the session
handshake in session_messages.py, HEARTBEAT and TIMESYNC in housekeeping.py.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.errors import QuadcosimError
from quadcosim.link.wire import step_codec
from quadcosim.link.wire.step_packets import LAYOUTS, WireMessage, wire_message
from quadcosim.units import US_PER_S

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
_ODOMETRY_LAYOUT = LAYOUTS[mav.MAVLINK_MSG_ID_ODOMETRY]
_ACTUATOR_LAYOUT = LAYOUTS[mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS]
_INTERNALS_LAYOUT = LAYOUTS[mav.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY]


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
    return mav.MAVLink_odometry_message(*_odometry_args(time_us, state))


def odometry_wire(time_us: int, state: VehicleState, *, compiled: bool = True) -> WireMessage:
    """odometry_message's ODOMETRY, packed without a pymavlink object (the step's path): by
    the compiled codec (step_codec) when loaded and compiled, else (and wherever it declines,
    so that the errors are Python's) by Python."""
    payload = step_codec.odometry_payload(time_us, state) if compiled else None
    if payload is not None:
        return WireMessage(_ODOMETRY_LAYOUT, payload)
    return wire_message(mav.MAVLink_odometry_message, _odometry_args(time_us, state))


def _odometry_args(time_us: int, state: VehicleState) -> tuple:
    """ODOMETRY's constructor arguments for the state of time_us [µs] (see odometry_message)."""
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
    check_float32_fields("ODOMETRY", wire)
    return (
        uint_field("time_us", time_us, 2**64 - 1),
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
    return mav.MAVLink_hil_actuator_controls_message(*_actuator_args(controls))


def actuator_wire(controls: ActuatorControls, *, compiled: bool = True) -> WireMessage:
    """actuator_message's HIL_ACTUATOR_CONTROLS, packed as odometry_wire packs."""
    if compiled:
        fractions = np.asarray(controls.rotor_fractions, dtype=float).tolist()
        payload = step_codec.actuator_payload(
            controls.time_us, fractions, controls.lockstep, controls.armed
        )
        if payload is not None:
            return WireMessage(_ACTUATOR_LAYOUT, payload)
    return wire_message(mav.MAVLink_hil_actuator_controls_message, _actuator_args(controls))


def _actuator_args(controls: ActuatorControls) -> tuple:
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
    return uint_field("time_us", controls.time_us, 2**64 - 1), channels, mode, flags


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
    return _InternalsMessage(*_internals_args(internals))


def internals_wire(internals: ControllerInternals, *, compiled: bool = True) -> WireMessage:
    """internals_message's DEBUG_FLOAT_ARRAY, packed as odometry_wire packs."""
    if compiled:
        payload = step_codec.internals_payload(internals.time_us, _internals_values(internals))
        if payload is not None:
            return WireMessage(_INTERNALS_LAYOUT, payload)
    return wire_message(mav.MAVLink_debug_float_array_message, _internals_args(internals))


def _internals_values(internals: ControllerInternals) -> list[float]:
    """INTERNALS_LAYOUT's values of internals."""
    c = internals.command
    return [
        float(c.alpha),
        1.0 if c.mpc_triggered else 0.0,
        float(c.mpc_solve_ms),
        float(internals.controller_ms),
        *(float(g) for g in c.gains),
        *np.asarray(c.thrust_torque, dtype=float).tolist(),
    ]


def _internals_args(internals: ControllerInternals) -> tuple:
    values = _internals_values(internals)
    if len(values) != len(INTERNALS_LAYOUT):
        raise ValueError(f"internals need {len(INTERNALS_LAYOUT)} values, got {values}")
    check_float32_fields("DEBUG_FLOAT_ARRAY", [v for v in values if v == v])  # NaN allowed
    values.extend(_DEBUG_PADDING)
    return (
        uint_field("time_us", internals.time_us, 2**64 - 1),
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
    values = [float(x) for x in msg.data[: len(INTERNALS_LAYOUT)]]
    return internals_of_values(int(msg.time_usec), values)


def internals_of_values(time_us: int, values: Sequence[float]) -> ControllerInternals:
    """ControllerInternals of INTERNALS_LAYOUT's values, as DEBUG_FLOAT_ARRAY.data holds them."""
    alpha, triggered, solve_ms, controller_ms, kp, ki, kd, u1, u2, u3, u4 = values[:11]
    command = Command(
        thrust_torque=np.array([u1, u2, u3, u4]),
        alpha=alpha,
        mpc_triggered=triggered > 0.5,
        mpc_solve_ms=solve_ms,
        gains=(kp, ki, kd),
    )
    return ControllerInternals(time_us, command, controller_ms)


def uint_field(name: str, value: int, maximum: int) -> int:
    """value as an int for an unsigned wire field; TypeError unless an int, ValueError unless
    within [0, maximum]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if not 0 <= int(value) <= maximum:
        raise ValueError(f"{name} must be in [0, {maximum}], got {value}")
    return int(value)


def check_float32_fields(message: str, values: Sequence[float]) -> None:
    """ValueError unless every value is finite and fits a float32 wire field."""
    if not all(abs(v) <= FLOAT32_MAX for v in values):  # NaN fails the comparison too
        raise ValueError(f"{message}: fields must be finite float32 values, got {list(values)}")
