"""Betaflight SITL's simulator interface as it is on the wire: UDP packets of native C structs.

From the sources (src/platform/SIMULATOR/sitl.c, target/SITL/target.h of Betaflight 4.6):
the SITL receives `fdm_packet` on UDP 9003 and `rc_packet` on 9004, and sends `servo_packet`
(4 floats, normal range [0, 1]) to UDP 9002 of the simulator's address, one per state packet;
its UART1 (CLI and MSP) listens on TCP 5761. The ports are compile-time constants. x86-64 and
arm64 are little-endian with no padding in these structs (doubles first, then uint16).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

HOST = "127.0.0.1"
PORT_MOTORS = 9002
"""servo_packet, SITL -> bench (the bench binds it)."""
PORT_STATE = 9003
"""fdm_packet, bench -> SITL."""
PORT_RC = 9004
"""rc_packet, bench -> SITL."""
PORT_CLI = 5761
"""UART1 over TCP: CLI and MSP."""
FIRMWARE_PORTS = (PORT_MOTORS, PORT_STATE, PORT_RC, PORT_CLI)
PAUSE_REPLY_S = 0.5
"""sitl.c's packets' thread itself answers a state packet that comes more than this long [s]
of wall time after the last one (or after the firmware's start) with the last outputs, and
does not use it: an answer that does not show the firmware's PID loop runs."""
RC_CHANNELS = 16
STATE = struct.Struct("<d3d3d4d3d3dd")
"""fdm_packet: timestamp [s]; imu_angular_velocity_rpy [rad/s] (x, -y, -z of the FC's FLU
rates: the SITL negates y and z); imu_linear_acceleration_xyz [m/s^2] (minus the FC's FLU
specific force: the SITL negates all three); imu_orientation_quat (w, x, y, z); velocity_xyz
[m/s]; position_xyz [m]; pressure [Pa]."""
RC = struct.Struct(f"<d{RC_CHANNELS}H")
"""rc_packet: timestamp [s], channels [us] 1000..2000 in AETR1234 order."""
MOTORS = struct.Struct("<4f")
"""servo_packet: motor_speed[4], (PWM - motor idle pulse) / 1000."""
MOTOR_OF_PACKET_SLOT = (2, 3, 4, 1)
"""Betaflight's motor number (1-based) in each servo_packet slot: sitl.c writes
motor_speed[3] = motor 1, [0] = motor 2, [1] = motor 3, [2] = motor 4."""


@dataclass(frozen=True)
class StatePacket:
    """One fdm_packet's fields, in the SITL's frames and units (see STATE)."""

    timestamp_s: float
    gyro_rad_s: tuple[float, float, float]
    accel_m_s2: tuple[float, float, float]
    quaternion_wxyz: tuple[float, float, float, float]
    velocity_m_s: tuple[float, float, float]
    position_m: tuple[float, float, float]
    pressure_pa: float

    def pack(self) -> bytes:
        return STATE.pack(
            self.timestamp_s,
            *self.gyro_rad_s,
            *self.accel_m_s2,
            *self.quaternion_wxyz,
            *self.velocity_m_s,
            *self.position_m,
            self.pressure_pa,
        )


def pack_rc(timestamp_s: float, channels_us: tuple[int, ...]) -> bytes:
    """An rc_packet; channels beyond those given are 1000 us (low)."""
    if len(channels_us) > RC_CHANNELS:
        raise ValueError(f"pack_rc: at most {RC_CHANNELS} channels, got {len(channels_us)}")
    padded = [min(max(int(round(c)), 0), 0xFFFF) for c in channels_us]
    padded += [1000] * (RC_CHANNELS - len(padded))
    return RC.pack(timestamp_s, *padded)


def unpack_motors(datagram: bytes) -> np.ndarray | None:
    """Betaflight motors 1..4 (4,) normalised outputs from a servo_packet, or None for a
    datagram of another size or with a non-finite value (never raises)."""
    if len(datagram) != MOTORS.size:
        return None
    slots = MOTORS.unpack(datagram)
    motors = np.empty(4)
    for slot, motor in enumerate(MOTOR_OF_PACKET_SLOT):
        motors[motor - 1] = slots[slot]
    return motors if np.all(np.isfinite(motors)) else None
