"""The IMU in the SITL's frames and units: at rest +1 g along FC z, gyro rates in the FC frame
as FRD, the attitude Betaflight reads back, the barometer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.link.firmware.imu import Imu, ImuNoise, pressure_pa
from quadcosim.link.firmware.sitl_wire import STATE

G = 9.81


def _state(euler=(0.0, 0.0, 0.0), rates=(0.0, 0.0, 0.0), z=1.0):
    return VehicleState(np.array([0.0, 0.0, z]), np.zeros(3), np.array(euler), np.array(rates))


def betaflight_attitude_deg(quaternion):
    """Roll, pitch as Betaflight's simulator build reads them (src/main/flight/imu.c:
    imuComputeRotationMatrix with rMat[2][0] negated, then imuUpdateEulerAngles)."""
    w, x, y, z = quaternion
    r20 = -2.0 * (x * z - w * y)
    r21 = 2.0 * (y * z + w * x)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return math.degrees(math.atan2(r21, r22)), math.degrees(math.pi / 2 - math.acos(-r20))


def test_at_rest_the_accelerometer_reads_one_g_up():
    packet = Imu(G, 0.001).packet(0.0, _state())
    # the SITL negates the packet's acceleration: Betaflight reads (0, 0, +g)
    assert [-a for a in packet.accel_m_s2] == pytest.approx([0.0, 0.0, G])
    assert packet.gyro_rad_s == pytest.approx((0.0, 0.0, 0.0))
    assert len(packet.pack()) == STATE.size == 144


def test_gyro_is_the_fc_frame_rate_as_frd():
    # a pure body roll rate: the FC (turned -45 deg) sees it on its x and y
    packet = Imu(G, 0.001).packet(0.0, _state(rates=(1.0, 0.0, 0.5)))
    s = math.sqrt(0.5)
    assert packet.gyro_rad_s == pytest.approx((s, -s, -0.5))


def test_attitude_betaflight_reads_is_the_fc_frames_tilt():
    # the body pitched nose down by 10 deg (FLU: theta > 0): in the FC frame both roll and
    # pitch, Betaflight's pitch positive nose down
    packet = Imu(G, 0.001).packet(0.0, _state(euler=(0.0, math.radians(10.0), 0.0)))
    roll, pitch = betaflight_attitude_deg(packet.quaternion_wxyz)
    assert pitch > 0.0 and roll < 0.0
    assert math.hypot(roll, pitch) == pytest.approx(10.0, rel=0.01)


def test_specific_force_from_the_velocity_difference():
    imu = Imu(G, 0.01)
    imu.packet(0.0, _state())
    climbing = VehicleState(np.zeros(3), np.array([0.0, 0.0, 0.01]), np.zeros(3), np.zeros(3))
    assert -imu.packet(0.01, climbing).accel_m_s2[2] == pytest.approx(G + 1.0)


def test_barometer_falls_with_altitude():
    assert pressure_pa(0.0) == 101325.0
    assert pressure_pa(100.0) == pytest.approx(101325.0 - 1200.0, rel=0.01)


def test_noise_is_seeded():
    noise = ImuNoise(gyro_std_rad_s=0.01, seed=3)
    a = Imu(G, 0.001, noise).packet(0.0, _state()).gyro_rad_s
    b = Imu(G, 0.001, noise).packet(0.0, _state()).gyro_rad_s
    assert a == b and a != (0.0, 0.0, 0.0)
