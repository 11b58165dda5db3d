"""Scenario files: the shipped scenarios and what a valid file says."""

from pathlib import Path

import numpy as np
import pytest
from scenario_texts import BASE, ORIGIN, write

from quadcosim.registry import PAPER_SCENARIOS
from quadcosim.scenarios.spec.dryden import DrydenForce, DrydenSpec
from quadcosim.scenarios.spec.scenario import (
    Scenario,
    ScenarioError,
    list_scenarios,
    load_scenario,
    scenario_from_toml,
)
from quadcosim.scenarios.spec.trajectory import Hover, Lissajous
from quadcosim.vehicle import VehicleParams


def test_shipped_scenarios_are_listed_and_include_the_papers() -> None:
    names = list_scenarios()
    assert set(PAPER_SCENARIOS) <= set(names)
    assert {"hover", "circle"} <= set(names)
    assert PAPER_SCENARIOS == ("figure8", "pulse-wind", "continuous-wind", "mismatch")


@pytest.mark.parametrize(
    "name", ["figure8", "pulse-wind", "continuous-wind", "mismatch", "hover", "circle"]
)
def test_every_shipped_scenario_is_20_s_at_10_ms(name: str) -> None:
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.description
    assert scenario.duration_s == 20.0 and scenario.control_period_s == 0.01
    assert scenario.steps == 2000
    assert scenario.nominal_params() == VehicleParams()
    state = scenario.initial_state()
    np.testing.assert_array_equal(
        state.position_m, scenario.build_trajectory().sample(0.0).position_m
    )
    assert not np.any(state.velocity_m_s) and not np.any(state.euler_rad)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_paper_scenarios_fly_the_papers_figure8(name: str) -> None:
    assert load_scenario(name).build_trajectory() == Lissajous()


def test_figure8_has_no_disturbance_and_the_nominal_plant() -> None:
    scenario = load_scenario("figure8")
    assert scenario.plant_params() == VehicleParams()
    wind = scenario.build_wind()
    assert not any(np.any(wind.force_n(k * 0.01, ORIGIN)) for k in range(0, 2000, 7))
    assert scenario.pulse_onset_s is None


def test_pulse_wind_pushes_from_8_s_for_half_a_second() -> None:
    scenario = load_scenario("pulse-wind")
    wind = scenario.build_wind()
    on = [k for k in range(scenario.steps) if np.any(wind.force_n(k * 0.01, ORIGIN))]
    assert on == list(range(800, 850))
    np.testing.assert_array_equal(wind.force_n(8.2, ORIGIN), [3.0, 2.0, 1.5])
    assert scenario.pulse_onset_s == 8.0


def test_continuous_wind_is_seeded_dryden_plus_the_bias() -> None:
    scenario = load_scenario("continuous-wind")
    wind, again_wind = scenario.build_wind(), scenario.build_wind()
    forces = np.array([wind.force_n(k * 0.01, ORIGIN) for k in range(2000)])
    dryden = DrydenForce(DrydenSpec.at_altitude(1.0, 0.5, 2.0), 0.01, (scenario.seed, 0))
    np.testing.assert_allclose(forces - [0.8, 0.6, 0.0], dryden.sequence(2000), atol=1e-12)
    again = np.array([again_wind.force_n(k * 0.01, ORIGIN) for k in range(2000)])
    np.testing.assert_array_equal(forces, again)
    reseeded = scenario.with_seed(1).build_wind()
    assert not np.allclose(reseeded.force_n(5.0, ORIGIN), forces[500])


def test_continuous_wind_long_run_statistics() -> None:
    wind = load_scenario("continuous-wind").with_duration(4000.0).build_wind()
    dryden, bias = wind.models
    forces = dryden.sequence(400_000) + bias.force_n(0.0, ORIGIN)
    np.testing.assert_allclose(np.mean(forces, axis=0), [0.8, 0.6, 0.0], atol=0.1)
    np.testing.assert_allclose(np.std(forces, axis=0), 0.5, rtol=0.05)


def test_mismatch_plant_is_heavier_and_the_controllers_are_not() -> None:
    scenario = load_scenario("mismatch")
    plant, nominal = scenario.plant_params(), scenario.nominal_params()
    assert plant.mass_kg == pytest.approx(1.680, abs=1e-12)
    for name in ("ixx_kg_m2", "iyy_kg_m2", "izz_kg_m2"):
        assert getattr(plant, name) == pytest.approx(1.15 * getattr(nominal, name), rel=1e-12)
    assert plant.max_rotor_thrust_n == nominal.max_rotor_thrust_n  # same motors
    assert nominal == VehicleParams()


def test_hover_and_circle_references() -> None:
    assert load_scenario("hover").build_trajectory() == Hover((0.0, 0.0, 1.0))
    circle = load_scenario("circle").build_trajectory()
    assert circle == Lissajous.circle(2.0, 0.5, (0.0, 0.0, 1.0))
    np.testing.assert_allclose(load_scenario("circle").initial_state().position_m, [2.0, 0, 1.0])


def test_user_file_with_every_section(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        """
description = "mine"
duration_s = 3
control_period_s = 0.005
seed = 7
[trajectory]
kind = "hover"
position_m = [1, 2, 3]
yaw_rad = 0.5
[[disturbance]]
kind = "constant"
force_n = [0.1, 0.0, 0.0]
[[disturbance]]
kind = "dryden"
std_n = [0.1, 0.2, 0.3]
scale_length_m = [2.0, 2.0, 1.0]
[plant]
mass_kg = 1.5
izz_kg_m2 = 0.05
motor_time_constant_s = 0.02
[initial_state]
velocity_m_s = [0.5, 0.0, 0.0]
""",
        name="my-case.toml",
    )
    scenario = load_scenario(str(path))
    assert scenario.name == "my-case" and scenario.seed == 7 and scenario.steps == 600
    assert scenario.source == str(path)
    plant = scenario.plant_params()
    assert (plant.mass_kg, plant.izz_kg_m2, plant.motor_time_constant_s) == (1.5, 0.05, 0.02)
    assert plant.ixx_kg_m2 == VehicleParams().ixx_kg_m2
    state = scenario.initial_state()
    np.testing.assert_array_equal(state.position_m, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(state.velocity_m_s, [0.5, 0.0, 0.0])
    np.testing.assert_array_equal(state.euler_rad, [0.0, 0.0, 0.5])
    assert scenario.disturbances[1] == DrydenSpec((0.1, 0.2, 0.3), 2.0, (2.0, 2.0, 1.0))
    dryden = DrydenForce(scenario.disturbances[1], 0.005, (7, 1))
    np.testing.assert_allclose(
        scenario.build_wind().force_n(1.0, ORIGIN), dryden.force_n(1.0, ORIGIN) + [0.1, 0.0, 0.0]
    )


def test_lissajous_parameters_default_to_the_figure8() -> None:
    assert scenario_from_toml(BASE).build_trajectory() == Lissajous()
    text = BASE + "amplitude_m = [1.0, 1.0, 0.0]\n"
    assert scenario_from_toml(text).build_trajectory() == Lissajous(amplitude_m=(1, 1, 0))


def test_explicit_initial_state_overrides_the_reference(tmp_path: Path) -> None:
    text = BASE + "[initial_state]\nposition_m = [0, 0, 0]\neuler_rad = [0.1, 0, 0]\n"
    state = scenario_from_toml(text).initial_state()
    np.testing.assert_array_equal(state.position_m, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(state.euler_rad, [0.1, 0.0, 0.0])


def test_with_duration_changes_the_steps_and_checks_the_multiple() -> None:
    scenario = load_scenario("figure8")
    assert scenario.with_duration(2.5).steps == 250
    assert scenario.steps == 2000
    with pytest.raises(ScenarioError, match=r"duration_s must be a whole multiple .* got 2.505"):
        scenario.with_duration(2.505)
    with pytest.raises(ScenarioError, match="duration_s must be > 0, got 0"):
        scenario.with_duration(0)


def test_scenario_can_be_built_in_code() -> None:
    scenario = Scenario("quick", duration_s=1.0, control_period_s=0.01)
    assert scenario.steps == 100 and scenario.build_trajectory() == Lissajous()
