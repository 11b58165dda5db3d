"""The published compare table is pinned (docs/results/compare.json). Flown here, every metric
matches its pinned value within the pin's tolerance, which tools/pin_tolerance.py derived from
the spread floating point alone causes (tools/results.py); on one machine a flight flown twice is
bit-identical; and a 1 % change of a PID gain, an MPC weight or the trigger threshold, or one
control step of link delay, moves the table beyond the tolerance."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import pytest

from quadcosim.controller.config import ControllerConfig
from quadcosim.registry import INPROC
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.link_model import LinkModel
from quadcosim.scenarios.flight.transports import make_transport

MAX_FACTOR = 10.0
"""The most a tolerance may be over the measured spread (issue 18)."""
CHANGE = 1.01
"""A negative control's change of one setting: 1 %."""


@pytest.fixture(scope="module")
def tool(results_tool):
    return results_tool


@pytest.fixture(scope="module")
def pin(tool):
    return tool.read_pin()


@pytest.fixture(scope="module")
def flown(tool):
    return tool.fly_table()


def flight_cell(tool, scenario_name: str, controller: str, **changes) -> dict:
    """The pinned metrics of one in-process flight; changes: `config` (ControllerConfig ->
    ControllerConfig) and `link` (a LinkModel)."""
    scenario = prepare_scenario(scenario_name)
    config = changes.get("config", lambda c: c)(controller_config(scenario))
    transport = make_transport(INPROC, controller, config, link=changes.get("link"))
    return tool.table_cell(fly(scenario, transport, controller).metrics)


def test_pin_covers_every_controller_and_paper_scenario(tool, pin):
    from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS

    assert tuple(pin["flights"]) == PAPER_SCENARIOS
    for scenario in PAPER_SCENARIOS:
        assert tuple(pin["flights"][scenario]) == ALL_CONTROLLER_NAMES
    assert tuple(pin["metrics"]) == tool.PINNED_METRICS


def test_every_tolerance_is_the_factor_times_its_measured_spread(tool, pin):
    tolerance = pin["tolerance"]
    assert 1.0 <= tolerance["factor"] <= MAX_FACTOR
    assert set(tolerance["metrics"]) == set(tool.PINNED_METRICS)
    for metric, entry in tolerance["metrics"].items():
        assert entry["spread"] == max(entry["by_variant"].values()), metric
        if metric in tool.EVENTS:
            assert entry["events"] == max(1, entry["spread"]), metric
        else:
            assert entry["spread"] > 0.0, metric
            assert entry["relative"] == tolerance["factor"] * entry["spread"], metric


def test_every_pinned_number_is_reproduced_within_its_tolerance(tool, pin, flown):
    moved = tool.moved(pin["flights"], flown, pin["tolerance"])
    assert not moved, "numbers moved (update the pin on purpose: tools/results.py fly): " + str(
        moved
    )


def test_a_flight_flown_again_in_this_process_is_bit_identical(tool, flown):
    """pulse-wind/parallel: the flight floating point moves most across machines."""
    assert flight_cell(tool, "pulse-wind", "parallel") == flown["pulse-wind"]["parallel"]


def _pid_gain(config: ControllerConfig) -> ControllerConfig:
    pid = config.position_pid
    return replace(config, position_pid=replace(pid, kp_1_s2=CHANGE * pid.kp_1_s2))


def _mpc_weight(config: ControllerConfig) -> ControllerConfig:
    q_x, *q_yz = config.mpc.q_position
    return replace(config, mpc=replace(config.mpc, q_position=(CHANGE * q_x, *q_yz)))


def _trigger_threshold(config: ControllerConfig) -> ControllerConfig:
    trigger = config.trigger
    return replace(config, trigger=replace(trigger, delta_m=CHANGE * trigger.delta_m))


NEGATIVE_CONTROLS: dict[str, tuple[str, str, dict[str, Callable | LinkModel]]] = {
    "PID kp +1 %": ("figure8", "pid", {"config": _pid_gain}),
    "MPC q_x +1 %": ("figure8", "mpc", {"config": _mpc_weight}),
    "trigger delta +1 %": ("pulse-wind", "parallel", {"config": _trigger_threshold}),
    "one step of delay": ("figure8", "parallel", {"link": LinkModel(delay_steps=1)}),
}
"""name -> (scenario, controller, the change): each a change the pin must catch."""


@pytest.mark.parametrize("control", NEGATIVE_CONTROLS)
def test_a_real_change_moves_the_table_beyond_its_tolerance(tool, pin, control):
    scenario, controller, changes = NEGATIVE_CONTROLS[control]
    changed = {scenario: {controller: flight_cell(tool, scenario, controller, **changes)}}
    assert tool.moved(pin["flights"], changed, pin["tolerance"]), f"{control} went unnoticed"
