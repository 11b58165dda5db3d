"""The mixer inverts the plant FMU's mixing exactly; saturation keeps thrust, then roll/pitch."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc_models import rotor_from_input
from quadcosim.fmu.plant import Plant
from quadcosim.vehicle import VehicleParams

PARAMS = VehicleParams()


def feasible_inputs(rng: np.random.Generator, count: int) -> np.ndarray:
    """Random U whose rotor thrusts are inside [0, f_max]."""
    f = rng.uniform(0.1, PARAMS.max_rotor_thrust_n - 0.1, size=(count, 4))
    return np.array([Mixer(PARAMS).thrust_torque(row) for row in f])


def test_mixer_then_fmu_mixing_is_identity() -> None:
    """Through the real FMU: the applied U1..U4 it reports equal the U the mixer was asked for."""
    mixer = Mixer(PARAMS)
    rng = np.random.default_rng(0)
    with Plant(PARAMS) as plant:
        plant.reset()
        names = plant.output_names
        index = [names.index(n) for n in ("U1", "U2", "U3", "U4")]
        for u in feasible_inputs(rng, 25):
            outputs = plant.step_outputs(mixer.rotor_thrusts(u))
            np.testing.assert_allclose(outputs[index], u, rtol=0, atol=1e-12)


def test_mixer_inverse_matches_the_matrix_inverse() -> None:
    rng = np.random.default_rng(1)
    for u in feasible_inputs(rng, 50):
        np.testing.assert_allclose(
            Mixer(PARAMS).rotor_thrusts(u), rotor_from_input(PARAMS) @ u, atol=1e-12
        )


def test_yaw_gives_way_first() -> None:
    mixer = Mixer(PARAMS)
    hover = PARAMS.hover_thrust_n
    requested = np.array([hover, 0.3, 0.0, 1.0])  # yaw torque far beyond what is left
    f = mixer.rotor_thrusts(requested)
    achieved = mixer.thrust_torque(f)
    assert np.all(f >= -1e-12) and np.all(f <= PARAMS.max_rotor_thrust_n + 1e-12)
    assert achieved[0] == pytest.approx(hover)  # thrust kept
    assert achieved[1] == pytest.approx(0.3)  # roll kept
    assert 0.0 < achieved[3] < 1.0  # yaw reduced to what fits


def test_roll_and_pitch_are_clipped_before_thrust() -> None:
    mixer = Mixer(PARAMS)
    hover = PARAMS.hover_thrust_n
    f = mixer.rotor_thrusts(np.array([hover, 5.0, -5.0, 0.0]))  # impossible torques
    achieved = mixer.thrust_torque(f)
    assert achieved[0] == pytest.approx(hover)
    assert achieved[1] > 0 and achieved[2] < 0  # same signs, smaller
    assert np.all(f >= -1e-12) and np.all(f <= PARAMS.max_rotor_thrust_n + 1e-12)


@pytest.mark.parametrize("thrust, expected", [(-3.0, 0.0), (1e3, 4 * PARAMS.max_rotor_thrust_n)])
def test_total_thrust_is_clipped_to_the_rotor_range(thrust: float, expected: float) -> None:
    f = Mixer(PARAMS).rotor_thrusts(np.array([thrust, 0.0, 0.0, 0.0]))
    assert f.sum() == pytest.approx(expected)
