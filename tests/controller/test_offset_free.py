"""The offset-free MPC (mpc-of, cascade-of, parallel-of): zero steady offset on the plant under a
constant force and a mass error, the observer's designed rate, the target calculation, the rotor
limits, and the configurations the controllers share."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from quadcosim.contract import VehicleState
from quadcosim.controller.config import ControllerConfig, MpcSettings, OffsetFreeSettings
from quadcosim.controller.disturbance_observer import (
    NOMINAL,
    TRACKED_ROWS,
    DisturbanceObserver,
    disturbance_input,
    model_disturbance,
    observer_eigenvalues,
    steady_state_target,
)
from quadcosim.controller.factory import make_controller
from quadcosim.controller.linear_model import N_STATES
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import LinearMpc
from quadcosim.controller.mpc_models import cascade_model, full_model, rotor_from_input
from quadcosim.errors import InputError
from quadcosim.registry import (
    ALL_CONTROLLER_NAMES,
    CONTROLLER_NAMES,
    OFFSET_FREE_CONTROLLER_NAMES,
    OFFSET_FREE_SUFFIX,
)
from quadcosim.scenarios.flight.fly import RunResult, controller_config, fly
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.spec.scenario import load_scenario, scenario_from_toml

CONFIG = ControllerConfig()
HOVER = """
duration_s = {duration}
control_period_s = 0.01
[trajectory]
kind = "hover"
position_m = [0.0, 0.0, 1.0]
"""
FORCE = '[[disturbance]]\nkind = "constant"\nforce_n = [0.8, -0.6, 0.5]\n'
MASS = "[plant]\nmass_scale = 1.2\ninertia_scale = 1.15\n"
STEADY_STEPS = 200
"""The last 2 s of a flight: where the steady offset is read."""


def hover_flight(controller: str, extra: str, duration_s: float = 8.0) -> RunResult:
    """A hover at (0, 0, 1) m with the extra TOML (disturbances, plant) flown in-process.

    (fly with our own transport: run_flight's make_transport still accepts CONTROLLER_NAMES
    only.)"""
    scenario = scenario_from_toml(HOVER.format(duration=duration_s) + extra)
    config = controller_config(scenario)
    transport = InProcessTransport(make_controller(controller, config), Mixer(config.vehicle))
    return fly(scenario, transport, controller)


def steady_offset_m(result: RunResult) -> float:
    """Mean |p_ref - p| [m] over the last STEADY_STEPS steps."""
    record = result.record
    assert result.completed, result.message
    error = np.linalg.norm(record.reference_m - record.position_m, axis=1)
    return float(error[-STEADY_STEPS:].mean())


# ---- names ---------------------------------------------------------------------------------


def test_the_offset_free_names_extend_the_paper_names():
    assert CONTROLLER_NAMES == ("pid", "mpc", "cascade", "parallel")
    assert ALL_CONTROLLER_NAMES == CONTROLLER_NAMES + OFFSET_FREE_CONTROLLER_NAMES
    for name in OFFSET_FREE_CONTROLLER_NAMES:
        assert name.removesuffix(OFFSET_FREE_SUFFIX) in CONTROLLER_NAMES


@pytest.mark.parametrize("name", ALL_CONTROLLER_NAMES)
def test_the_factory_builds_every_name(name):
    assert make_controller(name, CONFIG).name == name


def test_the_factory_rejects_an_unknown_name_listing_all():
    with pytest.raises(InputError, match="parallel-of"):
        make_controller("pid-of", CONFIG)


# ---- closed loop on the plant ----------------------------------------------------------------


@pytest.mark.parametrize("extra", [FORCE, MASS, FORCE + MASS], ids=["force", "mass", "both"])
@pytest.mark.parametrize("name", ["mpc", "cascade"])
def test_zero_steady_offset_on_the_plant(name, extra):
    """A constant force [0.8, -0.6, 0.5] N and/or a plant 20 % heavier with 15 % larger
    inertias: the offset-free MPC holds the point exactly, the plain one stays 5-8 cm off."""
    offset_free = steady_offset_m(hover_flight(name + OFFSET_FREE_SUFFIX, extra))
    plain = steady_offset_m(hover_flight(name, extra))
    assert offset_free < 1e-6
    assert plain > 0.04


def test_mpc_of_removes_the_wind_bias_of_the_paper_scenario():
    """continuous-wind (Dryden turbulence + a [0.8, 0.6, 0] N bias): the mean error over the
    last 5 s drops from ~11 cm to under 1 cm (single seed)."""
    errors = {}
    for name in ("mpc", "mpc-of"):
        scenario = load_scenario("continuous-wind")
        config = controller_config(scenario)
        transport = InProcessTransport(make_controller(name, config), Mixer(config.vehicle))
        errors[name] = fly(scenario, transport, name).metrics["steady_state_error_m"]
    assert errors["mpc-of"] < 0.01
    assert errors["mpc-of"] < errors["mpc"] / 5.0


@pytest.mark.parametrize("extra", [FORCE, MASS], ids=["force", "mass"])
def test_parallel_of_offsets_decay_no_slower_than_the_paper_parallels(extra):
    """In parallel-of the MPC channel cancels alpha of the estimate; the rest of the offset is
    the PID channel's integral's (paper gains): it decays, and no slower than in D."""
    offset_free = hover_flight("parallel-of", extra, duration_s=30.0)
    plain = hover_flight("parallel", extra, duration_s=30.0)
    error = np.linalg.norm(offset_free.record.reference_m - offset_free.record.position_m, axis=1)
    at_10_s = float(error[900:1100].mean())
    assert steady_offset_m(offset_free) < at_10_s / 2.0
    assert steady_offset_m(offset_free) < steady_offset_m(plain)


def test_the_plans_keep_the_rotor_limits_on_the_plant():
    """mpc-of applies its plan's first input: every one of them within [0, f_max] per rotor."""
    result = hover_flight("mpc-of", FORCE + MASS)
    rotors = result.record.thrust_torque @ rotor_from_input(CONFIG.vehicle).T
    f_max = CONFIG.vehicle.max_rotor_thrust_n
    assert rotors.min() >= -1e-5 and rotors.max() <= f_max + 1e-5


def test_the_estimate_converges_at_the_designed_rate_on_the_plant():
    """From t = 0 a constant horizontal force acts: the estimate is (1 - lambda^k) F / m, lambda
    the observer's eigenvalue, while the vehicle tilts against the force. (A vertical force is
    taken for a thrust scale, which then leaks (s - 1) of the tilted thrust into the horizontal
    estimate: about 5 % of it under FORCE's 0.5 N; the model's target is built the same way,
    so the offset is still zero.)"""
    force_n = np.array([0.8, -0.6])
    horizontal_force = '[[disturbance]]\nkind = "constant"\nforce_n = [0.8, -0.6, 0.0]\n'
    scenario = scenario_from_toml(HOVER.format(duration=1.0) + horizontal_force)
    config = controller_config(scenario)
    controller = make_controller("mpc-of", config)
    estimates = []
    update = controller.update

    def spy(t_s, state, reference):
        command = update(t_s, state, reference)
        estimates.append(controller.channel.estimate.copy())
        return command

    controller.update = spy
    fly(scenario, InProcessTransport(controller, Mixer(config.vehicle)), "mpc-of")
    lam = observer_eigenvalues(config)[0]
    k = np.arange(len(estimates))  # step 0 only records the state: k measurements by step k
    designed = (1.0 - lam**k)[:, None] * force_n / config.vehicle.mass_kg
    horizontal = np.array(estimates)[:, :2]
    np.testing.assert_allclose(horizontal, designed, atol=2e-3 * np.abs(force_n).max())


# ---- the observer ------------------------------------------------------------------------------


def rigid_body_states(disturbance, thrust_n, euler_rad, steps):
    """States of the observer's own model (module docstring of disturbance_observer) under a
    constant input and attitude: v_{k+1} = v_k + Ts (s U1/m z_b - g e_z + d_h), r likewise."""
    ts, vehicle = CONFIG.control_period_s, CONFIG.vehicle
    ax, ay, scale, yaw_accel = disturbance
    phi, theta, psi = euler_rad
    body_z = np.array(
        [
            math.cos(phi) * math.sin(theta) * math.cos(psi) + math.sin(phi) * math.sin(psi),
            math.cos(phi) * math.sin(theta) * math.sin(psi) - math.sin(phi) * math.cos(psi),
            math.cos(phi) * math.cos(theta),
        ]
    )
    accel = scale * thrust_n / vehicle.mass_kg * body_z + np.array([ax, ay, -vehicle.gravity_m_s2])
    yaw_rate_step = ts * yaw_accel  # U4 = 0
    return [
        VehicleState(
            np.zeros(3),
            k * ts * accel,
            np.array(euler_rad, float),
            np.array([0.0, 0.0, k * yaw_rate_step]),
        )
        for k in range(steps)
    ]


@pytest.mark.parametrize("tau_s", [0.02, 0.05, 0.3])
def test_the_estimate_error_decays_by_the_eigenvalue_each_step(tau_s):
    config = ControllerConfig(offset_free=OffsetFreeSettings(observer_time_constant_s=tau_s))
    lam = observer_eigenvalues(config)
    assert lam == pytest.approx(math.exp(-0.01 / tau_s))
    observer = DisturbanceObserver(config, lam)
    truth = np.array([0.6, -0.4, 0.85, 1.5])
    states = rigid_body_states(truth, 15.0, (0.1, -0.2, 0.3), 20)
    inputs = np.array([15.0, 0.0, 0.0, 0.0])
    errors = []
    for state in states:
        observer.update(state)
        observer.applied(inputs)
        errors.append(truth - observer.estimate)
    errors = np.array(errors[1:])  # the first update only records the state
    ratios = errors[1:] / errors[:-1]
    np.testing.assert_allclose(ratios, np.broadcast_to(lam, ratios.shape), rtol=1e-6)


def test_the_gain_is_the_steady_state_kalman_gain_of_a_random_walk():
    """q / r = (1 - lambda)^2 / lambda: the Riccati solution gives the gain 1 - lambda."""
    for lam in observer_eigenvalues(CONFIG)[:1].tolist() + [0.5, 0.9]:
        q, r = (1.0 - lam) ** 2 / lam, 1.0
        prior = scipy.linalg.solve_discrete_are(
            np.eye(1), np.eye(1), np.array([[q]]), np.array([[r]])
        )[0, 0]
        assert prior / (prior + r) == pytest.approx(1.0 - lam, rel=1e-9)


def test_the_observer_starts_nominal_and_skips_the_scale_without_thrust():
    observer = DisturbanceObserver(CONFIG, observer_eigenvalues(CONFIG))
    state = VehicleState.hover_at(np.zeros(3))
    assert observer.update(state).tolist() == list(NOMINAL)
    observer.applied(np.zeros(4))  # free fall: no thrust to measure a scale with
    falling = VehicleState(np.zeros(3), np.array([0.0, 0.0, -0.0981]), np.zeros(3), np.zeros(3))
    estimate = observer.update(falling)
    assert estimate[2] == 1.0 and np.all(np.isfinite(estimate))


@pytest.mark.parametrize("bad", [[0.5, 0.5, 0.5], [0.5, 0.5, 1.0, 0.5], [-0.1, 0, 0, 0]])
def test_the_observer_rejects_bad_eigenvalues(bad):
    with pytest.raises(ValueError, match="eigenvalues"):
        DisturbanceObserver(CONFIG, np.array(bad))


def test_the_settings_reject_a_time_constant_that_is_not_positive():
    with pytest.raises(ValueError, match="observer_time_constant_s"):
        OffsetFreeSettings(observer_time_constant_s=0.0)


# ---- target calculation and the QP ----------------------------------------------------------


@pytest.mark.parametrize("model_of", [full_model, cascade_model])
def test_the_target_is_an_equilibrium_of_the_augmented_model(model_of):
    """(A - I) T_x d + B T_u d = -B_d d, with the tracked outputs x, y, z, psi unmoved."""
    model = _with(model_of(CONFIG), disturbance_input(CONFIG))
    shift_x, shift_u = steady_state_target(model)
    d = np.array([0.4, -0.3, -1.2, 0.5])
    dx, du = shift_x @ d, shift_u @ d
    np.testing.assert_allclose(
        (model.a - np.eye(N_STATES)) @ dx + model.b @ du, -model.disturbance @ d, atol=1e-15
    )
    np.testing.assert_allclose(dx[list(TRACKED_ROWS)], 0.0, atol=1e-15)
    assert du[0] == pytest.approx(1.2 * CONFIG.vehicle.mass_kg)  # the thrust carries -d_z


def test_the_model_disturbance_makes_the_plants_equilibrium_the_models():
    """For an estimate (d_x, d_y, s, d_yaw) the model's target tilt and thrust hold the rigid body
    still: s (U1 / m) z_b - g e_z + (d_x, d_y, 0) = 0."""
    vehicle = CONFIG.vehicle
    estimate = np.array([0.9, -0.5, 0.8, 0.0])
    d_model = model_disturbance(estimate, vehicle.gravity_m_s2)
    model = _with(full_model(CONFIG), disturbance_input(CONFIG))
    shift_x, shift_u = steady_state_target(model)
    phi, theta = (shift_x @ d_model)[[6, 8]]
    thrust = (model.equilibrium_input + shift_u @ d_model)[0]
    body_z = np.array(
        [math.sin(theta) * math.cos(phi), -math.sin(phi), math.cos(phi) * math.cos(theta)]
    )
    accel = estimate[2] * thrust / vehicle.mass_kg * body_z
    accel += np.array([estimate[0], estimate[1], -vehicle.gravity_m_s2])
    np.testing.assert_allclose(accel, 0.0, atol=1e-9)
    small = model_disturbance(np.array([1e-4, -2e-4, 1.0 + 1e-4, 3e-4]), vehicle.gravity_m_s2)
    np.testing.assert_allclose(small, [1e-4, -2e-4, 1e-4 * vehicle.gravity_m_s2, 3e-4], rtol=1e-3)


def test_the_prediction_adds_the_held_disturbance():
    model = _with(full_model(CONFIG), disturbance_input(CONFIG))
    mpc = LinearMpc(model, CONFIG.mpc)
    rng = np.random.default_rng(4)
    x0 = rng.normal(size=N_STATES) * 0.1
    inputs = model.equilibrium_input + rng.normal(size=(mpc.control_horizon, 4)) * 0.1
    d = np.array([0.3, -0.2, 0.5, 0.1])
    predicted = mpc.predict(x0, inputs, d)
    x = x0
    for k in range(mpc.horizon):
        u = inputs[min(k, mpc.control_horizon - 1)]
        x = model.a @ x + model.b @ (u - model.equilibrium_input) + model.disturbance @ d
        np.testing.assert_allclose(predicted[k], x, atol=1e-9)


def test_a_disturbance_needs_a_model_with_a_disturbance_input():
    mpc = LinearMpc(full_model(CONFIG), CONFIG.mpc)
    reference = np.zeros((mpc.horizon + 1, N_STATES))
    with pytest.raises(ValueError, match="no disturbance input"):
        mpc.solve(np.zeros(N_STATES), mpc.equilibrium_input, reference, disturbance=np.ones(4))


def test_the_rotor_limits_hold_in_the_plan_under_a_large_estimate():
    """A large estimate (a 0.5 g vertical deficit and a sideways push) saturates the plan."""
    config = ControllerConfig(mpc=MpcSettings(eps_abs=1e-9, eps_rel=1e-9, max_iter=200_000))
    model = _with(full_model(config), disturbance_input(config))
    mpc = LinearMpc(model, config.mpc)
    shift_x, _ = steady_state_target(model)
    d = np.array([3.0, -2.0, -4.9, 0.0])
    x0 = np.zeros(N_STATES)
    reference = np.zeros((mpc.horizon + 1, N_STATES)) + shift_x @ d
    reference[:, 4] = 1.0
    plan = mpc.solve(x0, mpc.equilibrium_input, reference, disturbance=d)
    rotors = plan.inputs @ rotor_from_input(config.vehicle).T
    f_max = config.vehicle.max_rotor_thrust_n
    assert rotors.max() == pytest.approx(f_max, abs=1e-5)
    assert rotors.min() >= -1e-6 and rotors.max() <= f_max + 1e-6


# ---- no baseline weakened: the configurations that must match --------------------------------


def test_the_offset_free_mpcs_share_horizon_weights_and_observer():
    mpc_of = make_controller("mpc-of", CONFIG).channel
    parallel_of = make_controller("parallel-of", CONFIG).mpc
    cascade_of = make_controller("cascade-of", CONFIG).channel
    plain = make_controller("mpc", CONFIG).channel.mpc
    for field in ("a", "b", "q_stage", "terminal", "r_increment", "constraint", "lower", "upper"):
        np.testing.assert_array_equal(
            getattr(mpc_of.mpc.model, field), getattr(parallel_of.mpc.model, field)
        )
        np.testing.assert_array_equal(getattr(mpc_of.mpc.model, field), getattr(plain.model, field))
    np.testing.assert_array_equal(mpc_of.mpc.model.disturbance, parallel_of.mpc.model.disturbance)
    np.testing.assert_array_equal(mpc_of.mpc.model.disturbance, cascade_of.mpc.model.disturbance)
    for channel in (parallel_of, cascade_of):
        assert channel.mpc.settings == mpc_of.mpc.settings
        np.testing.assert_array_equal(channel.mpc.hessian.shape, mpc_of.mpc.hessian.shape)
        np.testing.assert_array_equal(channel.observer.eigenvalues, mpc_of.observer.eigenvalues)
        np.testing.assert_array_equal(channel.target_state.shape, mpc_of.target_state.shape)
    np.testing.assert_array_equal(cascade_of.mpc.model.q_stage, mpc_of.mpc.model.q_stage)
    np.testing.assert_array_equal(cascade_of.mpc.model.r_increment, mpc_of.mpc.model.r_increment)
    assert mpc_of.mpc.hessian.shape == plain.hessian.shape  # the QP keeps its size


@pytest.mark.parametrize("parallel", ["parallel", "parallel-of"])
def test_pid_has_the_gains_and_feedforward_of_the_parallel_pid_channel(parallel):
    pid = make_controller("pid", CONFIG)
    channel = make_controller(parallel, CONFIG).pid
    assert pid.config.position_pid == channel.config.position_pid
    assert pid.config.attitude == channel.config.attitude
    assert pid.position.k0 == channel.position.k0
    assert pid.position.feedforward == channel.position.feedforward
    assert pid.position.fuzzy.config == channel.position.fuzzy.config
    assert (pid.attitude.kp, pid.attitude.kd) == (channel.attitude.kp, channel.attitude.kd)


def test_parallel_of_keeps_the_paper_trigger_and_alpha():
    result = hover_flight("parallel-of", FORCE, duration_s=4.0)
    record = result.record
    assert np.all((record.alpha >= 0.3) & (record.alpha <= 0.8))
    assert 0 < record.mpc_triggered.sum() < record.completed_steps


@pytest.mark.parametrize("name", OFFSET_FREE_CONTROLLER_NAMES)
def test_reset_forgets_the_estimate(name):
    result_a = hover_flight(name, FORCE, duration_s=1.0)
    controller = make_controller(name, CONFIG)
    scenario = scenario_from_toml(HOVER.format(duration=1.0) + FORCE)
    transport = InProcessTransport(controller, Mixer(CONFIG.vehicle))
    first = fly(scenario, transport, name).record.thrust_torque.copy()
    again = fly(scenario, transport, name).record.thrust_torque  # start() resets the controller
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(result_a.record.thrust_torque, first)


def _with(model, disturbance):
    """The model with a disturbance input."""
    return dataclasses.replace(model, disturbance=disturbance)
