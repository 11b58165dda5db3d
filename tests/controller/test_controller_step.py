"""One controller step without the plant: reset() makes a controller new, time must move on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.controller.factory import make_controller
from quadcosim.registry import CONTROLLER_NAMES
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.flight.simulate import preview_at, reference_table
from quadcosim.scenarios.spec.scenario import load_scenario

STEPS = 60


@pytest.fixture(scope="module")
def inputs():
    """(config, [(t, state, preview)]): the figure-8 reference with a state off it by a few cm."""
    scenario = load_scenario("figure8")
    config = controller_config(scenario)
    rows = config.preview_steps
    table = reference_table(scenario, STEPS + rows)
    steps = []
    for k in range(STEPS):
        wobble = np.array([math.sin(k / 7.0), math.cos(k / 5.0), math.sin(k / 3.0)])
        state = VehicleState(
            table.position_m[k] + 0.04 * wobble,
            table.velocity_m_s[k] - 0.1 * wobble,
            0.02 * wobble,
            0.05 * wobble[::-1].copy(),
        )
        steps.append((k * config.control_period_s, state, preview_at(table, k, rows)))
    return config, steps


def _fly(controller, steps) -> np.ndarray:
    return np.array([controller.update(t, s, p).thrust_torque for t, s, p in steps])


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_after_reset_the_same_inputs_give_the_same_commands(inputs, name):
    """reset() forgets everything, the MPC solver's warm start included."""
    config, steps = inputs
    controller = make_controller(name, config)
    controller.reset()
    first = _fly(controller, steps)
    controller.reset()
    np.testing.assert_array_equal(_fly(controller, steps), first)
    fresh = make_controller(name, config)
    fresh.reset()
    np.testing.assert_array_equal(_fly(fresh, steps), first)


@pytest.mark.parametrize("name", ["pid", "parallel"])
def test_time_that_does_not_move_forward_raises(inputs, name):
    config, steps = inputs
    controller = make_controller(name, config)
    controller.reset()
    t, state, preview = steps[0]
    controller.update(t, state, preview)
    with pytest.raises(ValueError, match="dt must be > 0"):
        controller.update(t, state, preview)


def test_parallel_reports_alpha_and_gains_of_its_one_fuzzy_call(inputs):
    config, steps = inputs
    controller = make_controller("parallel", config)
    controller.reset()
    for t, state, preview in steps[:5]:
        command = controller.update(t, state, preview)
    loop = controller.pid.position
    error, rate = loop.last_error, loop.last_error_rate
    norm = math.sqrt(sum(e * e for e in error))
    assert command.alpha == controller.fuzzy.lookup_step(error, rate, norm).alpha
    assert 0.3 <= command.alpha <= 0.8
    assert command.gains == loop.mean_gains()
