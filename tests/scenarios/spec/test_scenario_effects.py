"""The paper scenarios do to a flight what they say: pulse timing, plant mismatch, seeded wind."""

import numpy as np
import pytest

from quadcosim.controller.config import ControllerConfig
from quadcosim.scenarios.experiments.run import prepare_scenario, run_flight
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.vehicle import VehicleParams

GRAVITY_M_S2 = VehicleParams().gravity_m_s2


def test_pulse_wind_acts_exactly_on_steps_800_to_849() -> None:
    result = run_flight(prepare_scenario("pulse-wind", duration_s=9.0), "pid")
    wind = result.record.wind_force_n
    on = np.flatnonzero(np.any(wind != 0.0, axis=1))
    assert on.tolist() == list(range(800, 850))
    np.testing.assert_array_equal(wind[on], np.tile([3.0, 2.0, 1.5], (50, 1)))


def first_step_plant_estimate(result) -> tuple[float, float, float]:
    """Mass [kg] and roll/pitch inertia [kg m²] seen in the flight's first step.

    Over step 0 the vehicle is level and at rest, so the applied rotor thrusts give
    m = Σf / (a_z + g) and I_xx = l (f2 − f4) / ṗ, I_yy = l (f3 − f1) / q̇ (finite differences).
    """
    record, ts = result.record, result.control_period_s
    f = record.rotor_thrusts_n[0]
    accel = (record.velocity_m_s[1] - record.velocity_m_s[0]) / ts
    rate_accel = (record.body_rates_rad_s[1] - record.body_rates_rad_s[0]) / ts
    arm = VehicleParams().arm_length_m
    return (
        f.sum() / (accel[2] + GRAVITY_M_S2),
        arm * (f[1] - f[3]) / rate_accel[0],
        arm * (f[2] - f[0]) / rate_accel[1],
    )


@pytest.mark.parametrize("controller", ["pid", "mpc"])
def test_mismatch_changes_the_plant_and_not_the_controllers_model(controller: str) -> None:
    nominal = run_flight(prepare_scenario("figure8", duration_s=0.2), controller)
    mismatch = run_flight(prepare_scenario("mismatch", duration_s=0.2), controller)
    # The plant: 20 % heavier, 15 % more inertia, as the flown physics shows.
    nominal_params = VehicleParams()
    for result, mass_scale, inertia_scale in ((nominal, 1.0, 1.0), (mismatch, 1.20, 1.15)):
        mass_kg, ixx, iyy = first_step_plant_estimate(result)
        assert mass_kg == pytest.approx(nominal_params.mass_kg * mass_scale, rel=2e-3)
        assert ixx == pytest.approx(nominal_params.ixx_kg_m2 * inertia_scale, rel=1e-2)
        assert iyy == pytest.approx(nominal_params.iyy_kg_m2 * inertia_scale, rel=1e-2)
    # The controllers: same state and reference at step 0, so a nominal model gives the same
    # first command; a controller built on the plant's parameters would ask ~20 % more thrust.
    np.testing.assert_allclose(
        mismatch.record.thrust_torque[0], nominal.record.thrust_torque[0], rtol=1e-9, atol=1e-12
    )
    assert not np.allclose(mismatch.record.position_m[1:], nominal.record.position_m[1:])
    assert controller_config(prepare_scenario("mismatch")).vehicle == VehicleParams()


def test_controller_config_must_match_the_scenario_period() -> None:
    scenario = prepare_scenario("figure8", duration_s=0.2)
    with pytest.raises(ValueError, match="control_period_s"):
        controller_config(scenario, ControllerConfig(control_period_s=0.02))


def test_same_seed_same_wind_other_seed_other_wind() -> None:
    def wind(seed: int, controller: str = "pid") -> np.ndarray:
        scenario = prepare_scenario("continuous-wind", duration_s=0.5, seed=seed)
        result = run_flight(scenario, controller)
        assert result.seed == seed
        return result.record.wind_force_n

    first = wind(0)
    np.testing.assert_array_equal(wind(0), first)
    np.testing.assert_array_equal(wind(0, "mpc"), first)  # the wind does not hang on the flight
    other = wind(1)
    assert other.shape == first.shape
    assert not np.allclose(other, first)
