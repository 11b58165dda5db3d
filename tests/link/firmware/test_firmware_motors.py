"""Betaflight's Quad-X motors on the FMU's rotors: each motor alone turns the real plant the
way Betaflight's mixer expects, and the ESC model's curve, inverse and lag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.fmu.plant import Plant
from quadcosim.link.firmware.imu import FC_IN_BODY
from quadcosim.link.firmware.motors import EscModel, Motors, rotor_order
from quadcosim.vehicle import VehicleParams

QUAD_X_MIXER = {1: (-1, 1, -1), 2: (-1, -1, 1), 3: (1, 1, 1), 4: (1, -1, -1)}
"""Betaflight's mixerQuadX (src/main/flight/mixer_init.c): motor -> (roll, pitch, yaw)
coefficients; motors 1..4 are rear-right, front-right, rear-left, front-left. A positive roll
or pitch PID sum rolls right or pitches nose down (positive about FC x and y, FLU); the yaw
PID sum enters negated (mixer.c, yaw_motors_reversed off), so a motor of coefficient -1 speeds
up for a counter-clockwise (positive) yaw."""


@pytest.fixture(scope="module")
def plant():
    with Plant(VehicleParams(), step_s=0.001, integration_step_s=0.001) as opened:
        yield opened


@pytest.mark.parametrize("motor", [1, 2, 3, 4])
def test_each_motor_alone_turns_the_plant_as_betaflight_mixes(plant, motor):
    hover = VehicleParams().hover_thrust_n / 4.0
    outputs = np.zeros(4)
    outputs[motor - 1] = 1.0
    plant.reset()
    for _ in range(20):
        state = plant.step(rotor_order(outputs) * hover)
    rates_fc = FC_IN_BODY.T @ state.body_rates_rad_s
    roll, pitch, yaw = QUAD_X_MIXER[motor]
    assert np.sign(rates_fc[0]) == roll
    assert np.sign(rates_fc[1]) == pitch
    assert np.sign(rates_fc[2]) == -yaw


def test_rotor_order_is_a_permutation():
    assert sorted(rotor_order(np.array([1.0, 2.0, 3.0, 4.0]))) == [1.0, 2.0, 3.0, 4.0]
    assert rotor_order(np.array([1.0, 2.0, 3.0, 4.0])).tolist() == [4.0, 3.0, 1.0, 2.0]


def test_thrust_curve_inverse_and_idle():
    esc = EscModel(6.0)
    for thrust in (0.1, 1.0, 3.0, 5.9):
        output = esc.output_for_thrust(thrust)
        assert esc.static_thrust_n(np.array([output]))[0] == pytest.approx(thrust)
    assert esc.static_thrust_n(np.array([0.005, 0.0, 1.5])).tolist() == [0.0, 0.0, 6.0]
    with pytest.raises(ValueError, match="quadratic_fraction"):
        EscModel(6.0, quadratic_fraction=1.5)


def test_motor_lag_is_first_order_with_the_time_constant():
    esc = EscModel(6.0, time_constant_s=0.03)
    motors = Motors(esc, 0.001)
    motors.reset(np.zeros(4))
    for _ in range(30):  # one time constant
        thrust = motors.step(np.ones(4))
    assert thrust == pytest.approx(np.full(4, 6.0 * (1.0 - math.exp(-1.0))))
