"""What the vehicle says to a ground station: each streamed message built from one Snapshot.

Pure functions of the flight's true state (docs/mavlink.md §9). The vehicle shows itself as a
PX4 quadrotor, because that is what MAVSDK and QGroundControl name modes and health for: PX4's
custom_mode packs a main mode into bits 16..23 and a sub-mode into bits 24..31
(px4_custom_mode.h). OFFBOARD while the controller flies (an external controller commands the
vehicle), HOLD (AUTO / LOITER) before and after.

Frames as on the control link (docs/mavlink.md §3): the world frame is local ENU about the
home point, sent as NED; body rates FRD; NED Euler angles (roll φ, pitch −θ, yaw π/2 − ψ).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.ground_station.geodetic import Geodetic, enu_to_geodetic
from quadcosim.link.wire import codec
from quadcosim.units import MS_PER_S

PX4_MAIN_MODE_AUTO = 4
PX4_MAIN_MODE_OFFBOARD = 6
PX4_SUB_MODE_AUTO_LOITER = 3


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 main/sub-mode (px4_custom_mode.h's union, little-endian)."""
    return (sub_mode << 24) | (main_mode << 16)


HOLD_MODE = px4_custom_mode(PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_LOITER)
OFFBOARD_MODE = px4_custom_mode(PX4_MAIN_MODE_OFFBOARD)
VEHICLE = codec.Identity(
    1, mav.MAV_COMP_ID_AUTOPILOT1, mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4
)
"""Who the stream speaks as: the vehicle (the control link keeps its own identity)."""
CAPABILITIES = (
    mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)
"""AUTOPILOT_VERSION.capabilities: no FTP (it is answered with NAK), no fence or rally."""
SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mav.MAV_SYS_STATUS_SENSOR_GPS
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mav.MAV_SYS_STATUS_SENSOR_BATTERY
)
"""What the simulated vehicle has: its true state stands for the gyro, accelerometer, compass
and GPS; the controller's loops; motors; a battery."""
NOTHING_WRONG = mav.MAV_SYS_STATUS_GEOFENCE | mav.MAV_SYS_STATUS_PREARM_CHECK
"""Health bits set without the part present: no fence to breach (MAVProxy says "fence
breach" when the bit falls), pre-arm checks pass (MAVSDK's is_armable)."""
BATTERY_CELLS = 4
BATTERY_CELL_MV = 3_950
"""A nominal 4S pack at 3.95 V a cell (15.8 V): there is no battery model; remaining unknown."""
GPS_SATELLITES = 12
GPS_EPH_CM = 80
"""HDOP x 100 of a good open-sky fix (0.8)."""
GPS_H_ACC_MM = 500
GPS_V_ACC_MM = 800
"""The accuracy a consumer GNSS receiver reports with a 3-D fix [mm] (the state is exact)."""
UNKNOWN_U16 = 2**16 - 1


@dataclass(frozen=True)
class Snapshot:
    """The vehicle as last seen: t_s the state's simulation time [s]; state None before the
    first step; throttle the rotor thrusts' share of their maximum [0, 1]; load_permille the
    controller's compute time per period [‰]; in_air while the flight runs; reference: the
    scenario's trajectory (its sample(t_s), world frame), None: no setpoint to show."""

    t_s: float
    state: VehicleState | None
    home: Geodetic
    armed: bool = False
    in_air: bool = False
    status: int = mav.MAV_STATE_STANDBY
    throttle: float = 0.0
    load_permille: int = 0
    reference: object | None = None

    @property
    def time_boot_ms(self) -> int:
        return min(max(round(self.t_s * MS_PER_S), 0), codec.UINT32_MAX)


def heartbeat_message(snap: Snapshot) -> mav.MAVLink_heartbeat_message:
    """HIL, custom mode enabled, PX4 OFFBOARD while armed else HOLD; armed while flying."""
    base_mode = mav.MAV_MODE_FLAG_HIL_ENABLED | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if snap.armed:
        base_mode |= codec.ARMED_MODE
    mode = OFFBOARD_MODE if snap.armed else HOLD_MODE
    return mav.MAVLink_heartbeat_message(
        VEHICLE.mav_type, VEHICLE.autopilot, base_mode, mode, snap.status, 3
    )


def attitude_message(snap: Snapshot) -> mav.MAVLink_message | None:
    if snap.state is None:
        return None
    phi, theta, psi = (float(v) for v in snap.state.euler_rad)
    p, q, r = (float(v) for v in snap.state.body_rates_rad_s)
    yaw = math.remainder(math.pi / 2.0 - psi, 2.0 * math.pi)
    return mav.MAVLink_attitude_message(snap.time_boot_ms, phi, -theta, yaw, p, -q, -r)


def local_position_message(snap: Snapshot) -> mav.MAVLink_message | None:
    if snap.state is None:
        return None
    x, y, z = (float(v) for v in snap.state.position_m)
    vx, vy, vz = (float(v) for v in snap.state.velocity_m_s)
    return mav.MAVLink_local_position_ned_message(snap.time_boot_ms, y, x, -z, vy, vx, -vz)


def _where(snap: Snapshot) -> Geodetic:
    x, y, z = (float(v) for v in snap.state.position_m)
    return enu_to_geodetic(x, y, z, snap.home)


def _deg_e7(angle_deg: float) -> int:
    return round(angle_deg * 1e7)


def _heading_cdeg(snap: Snapshot) -> int:
    """Compass heading [cdeg], 0 north, clockwise: from the ENU yaw ψ (0 east)."""
    return round(math.degrees(math.pi / 2.0 - float(snap.state.euler_rad[2])) % 360.0 * 100) % 36000


def global_position_message(snap: Snapshot) -> mav.MAVLink_message | None:
    """GLOBAL_POSITION_INT: lat/lon [degE7], alt above the ellipsoid and above home [mm],
    NED velocity [cm/s], heading [cdeg]."""
    if snap.state is None:
        return None
    where = _where(snap)
    ve, vn, vu = (round(float(v) * 100.0) for v in snap.state.velocity_m_s)
    return mav.MAVLink_global_position_int_message(
        snap.time_boot_ms,
        _deg_e7(where.lat_deg),
        _deg_e7(where.lon_deg),
        round(where.alt_m * 1e3),
        round((where.alt_m - snap.home.alt_m) * 1e3),
        vn,
        ve,
        -vu,
        _heading_cdeg(snap),
    )


def gps_raw_message(snap: Snapshot) -> mav.MAVLink_message | None:
    """GPS_RAW_INT: a 3-D fix at the true position, plausible accuracy."""
    if snap.state is None:
        return None
    where = _where(snap)
    ve, vn, _ = (float(v) for v in snap.state.velocity_m_s)
    course = round(math.degrees(math.atan2(ve, vn)) % 360.0 * 100) % 36000
    return mav.MAVLink_gps_raw_int_message(
        round(snap.t_s * 1e6),
        mav.GPS_FIX_TYPE_3D_FIX,
        _deg_e7(where.lat_deg),
        _deg_e7(where.lon_deg),
        round(where.alt_m * 1e3),
        GPS_EPH_CM,
        GPS_EPH_CM,
        round(math.hypot(ve, vn) * 100.0),
        course,
        GPS_SATELLITES,
        round(where.alt_m * 1e3),
        GPS_H_ACC_MM,
        GPS_V_ACC_MM,
        200,
        0,
    )


def vfr_hud_message(snap: Snapshot) -> mav.MAVLink_message | None:
    """VFR_HUD: ground speed (airspeed the same: no wind model here), heading [deg],
    throttle [%], altitude above the ellipsoid and climb [m, m/s]."""
    if snap.state is None:
        return None
    ve, vn, vu = (float(v) for v in snap.state.velocity_m_s)
    speed = math.hypot(ve, vn)
    return mav.MAVLink_vfr_hud_message(
        speed,
        speed,
        _heading_cdeg(snap) // 100,
        round(min(max(snap.throttle, 0.0), 1.0) * 100),
        _where(snap).alt_m,
        vu,
    )


TARGET_TYPE_MASK = 0
"""POSITION_TARGET_*.type_mask: nothing ignored (position, velocity, acceleration, yaw and yaw
rate all given)."""


def _target(snap: Snapshot) -> tuple[tuple[float, float, float], tuple[float, ...]] | None:
    """The reference at the state's time: (its ENU position [m], (velocity, acceleration NED,
    yaw NED [rad], yaw rate NED [rad/s])); None without a reference."""
    if snap.reference is None:
        return None
    ref = snap.reference.sample(snap.t_s)
    (x, y, z), (vx, vy, vz), (ax, ay, az) = (
        (float(v) for v in vector)
        for vector in (ref.position_m, ref.velocity_m_s, ref.acceleration_m_s2)
    )
    yaw = math.remainder(math.pi / 2.0 - float(ref.yaw_rad), 2.0 * math.pi)
    return (x, y, z), (vy, vx, -vz, ay, ax, -az, yaw, -float(ref.yaw_rate_rad_s))


def position_target_local_message(snap: Snapshot) -> mav.MAVLink_message | None:
    """POSITION_TARGET_LOCAL_NED: the reference (the setpoint) beside the actual position."""
    if (target := _target(snap)) is None:
        return None
    (x, y, z), rest = target
    return mav.MAVLink_position_target_local_ned_message(
        snap.time_boot_ms, mav.MAV_FRAME_LOCAL_NED, TARGET_TYPE_MASK, y, x, -z, *rest
    )


def position_target_global_message(snap: Snapshot) -> mav.MAVLink_message | None:
    """POSITION_TARGET_GLOBAL_INT: the reference on Earth (height above home [m])."""
    if (target := _target(snap)) is None:
        return None
    (x, y, z), rest = target
    where = enu_to_geodetic(x, y, z, snap.home)
    return mav.MAVLink_position_target_global_int_message(
        snap.time_boot_ms,
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        TARGET_TYPE_MASK,
        _deg_e7(where.lat_deg),
        _deg_e7(where.lon_deg),
        where.alt_m - snap.home.alt_m,
        *rest,
    )


def sys_status_message(snap: Snapshot) -> mav.MAVLink_message:
    """SYS_STATUS: what is present is enabled and healthy (motor outputs while armed); the
    controller's load; the battery's voltage."""
    health = SENSORS if snap.armed else SENSORS & ~mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    return mav.MAVLink_sys_status_message(
        SENSORS,
        SENSORS,
        health | NOTHING_WRONG,
        snap.load_permille,
        BATTERY_CELLS * BATTERY_CELL_MV,
        -1,
        -1,
        0,
        0,
        0,
        0,
        0,
        0,
    )


def battery_message(snap: Snapshot) -> mav.MAVLink_message:
    """BATTERY_STATUS: the nominal pack's cells; current, consumption, remaining unknown."""
    cells = [BATTERY_CELL_MV] * BATTERY_CELLS + [UNKNOWN_U16] * (10 - BATTERY_CELLS)
    return mav.MAVLink_battery_status_message(
        0,
        mav.MAV_BATTERY_FUNCTION_ALL,
        mav.MAV_BATTERY_TYPE_LIPO,
        2**15 - 1,
        cells,
        -1,
        -1,
        -1,
        -1,
    )


def extended_sys_state_message(snap: Snapshot) -> mav.MAVLink_message:
    landed = mav.MAV_LANDED_STATE_IN_AIR if snap.in_air else mav.MAV_LANDED_STATE_ON_GROUND
    return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, landed)


def home_position_message(snap: Snapshot) -> mav.MAVLink_message:
    """HOME_POSITION: the world frame's origin (local 0, 0, 0), identity quaternion."""
    home = snap.home
    return mav.MAVLink_home_position_message(
        _deg_e7(home.lat_deg),
        _deg_e7(home.lon_deg),
        round(home.alt_m * 1e3),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        round(snap.t_s * 1e6),
    )


def autopilot_version_message(snap: Snapshot) -> mav.MAVLink_message:
    """AUTOPILOT_VERSION: the capabilities served (CAPABILITIES), a fixed uid."""
    return mav.MAVLink_autopilot_version_message(
        CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x5143_5349_4D00_0001
    )


BUILDERS: dict[int, Callable[[Snapshot], mav.MAVLink_message | None]] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: heartbeat_message,
    mav.MAVLINK_MSG_ID_ATTITUDE: attitude_message,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_message,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_message,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_message,
    mav.MAVLINK_MSG_ID_VFR_HUD: vfr_hud_message,
    mav.MAVLINK_MSG_ID_SYS_STATUS: sys_status_message,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: battery_message,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state_message,
    mav.MAVLINK_MSG_ID_HOME_POSITION: home_position_message,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: position_target_local_message,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: position_target_global_message,
    mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version_message,
}
"""Every message the vehicle can send by id: what MAV_CMD_REQUEST_MESSAGE may ask for."""
STREAM_HZ: dict[int, float] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_ATTITUDE: 4.0,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 4.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    mav.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
    mav.MAVLINK_MSG_ID_VFR_HUD: 2.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 4.0,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT: 2.0,
}
"""The default stream: message id -> rate [Hz of wall time] (SET_MESSAGE_INTERVAL changes it)."""
