"""Lockstep over real UDP with our controller process on a modelled flight computer: the
controller's executive and cost model give the in-process flight's modelled times, task
statistics and timeline exactly, and its trajectory to the wire's float32 bound. The flight
has a 500 Hz attitude loop, so every period also asks for the state within it (a resume)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quadcosim.errors import InputError
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment

CONTROLLER = "parallel"
DURATION_S = 1.0
COMPUTER = Deployment("stm32f405", attitude_period_s=0.002)
WIRE_BOUND_M = 1e-4
"""What the wire's float32 rounding of states, rows and commands may move a position by: the
bound of lockstep against in-process without a target (tests/link/test_link_process_lockstep.py)."""


def _scenario():
    return load_scenario("figure8").with_duration(DURATION_S)


def _fly(kind: str, computer: Deployment = COMPUTER):
    scenario = _scenario()
    transport = make_transport(kind, CONTROLLER, controller_config(scenario), computer=computer)
    return fly(scenario, transport, CONTROLLER)


@pytest.fixture(scope="module")
def flights():
    """The same flight on stm32f405 in process and over lockstep (one controller process)."""
    return _fly("inproc"), _fly("lockstep")


def _json(value) -> str:
    return json.dumps(value, sort_keys=True)  # NaN == NaN, as its text


def test_lockstep_has_the_in_process_modelled_times_and_task_statistics(flights) -> None:
    inproc, lockstep = flights
    assert lockstep.completed and lockstep.steps == inproc.steps, lockstep.message
    assert lockstep.timing["flight_computer"] == "stm32f405"
    assert _json(lockstep.timing) == _json(inproc.timing)
    tasks = lockstep.timing["tasks"]
    assert tasks["mpc"]["deadline_misses"] > 0  # a schedule worth comparing
    assert tasks["attitude"]["activations"] == 5 * tasks["position"]["activations"]
    np.testing.assert_array_equal(lockstep.record.response_ms, inproc.record.response_ms)
    np.testing.assert_array_equal(lockstep.record.mpc_triggered, inproc.record.mpc_triggered)
    assert lockstep.timeline == inproc.timeline


def test_lockstep_flies_the_in_process_trajectory_to_the_wire_bound(flights) -> None:
    inproc, lockstep = flights
    worst_m = np.max(np.abs(lockstep.record.position_m - inproc.record.position_m))
    assert worst_m < WIRE_BOUND_M
    # the bound tells the target's timing apart: the same flight on ideal is far outside it
    ideal = _fly("inproc", Deployment())
    assert np.max(np.abs(ideal.record.position_m - inproc.record.position_m)) > 10 * WIRE_BOUND_M


def test_someone_elses_controller_with_a_target_is_refused() -> None:
    options = TransportOptions(controller_endpoint="127.0.0.1:9")
    config = controller_config(_scenario())
    with pytest.raises(InputError, match="someone else's and has its own timing"):
        make_transport("lockstep", CONTROLLER, config, options, computer=COMPUTER)


def test_a_fast_attitude_task_in_real_time_is_refused_naming_it() -> None:
    with pytest.raises(InputError, match="attitude_period_s = 0.002 s.*fly it inproc or lockstep"):
        make_transport("realtime", "pid", controller_config(_scenario()), computer=COMPUTER)
