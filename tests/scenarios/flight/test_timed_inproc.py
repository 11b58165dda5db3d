"""Flights on a modelled flight computer, in process: at zero compute time the tasks fly the
controller's own flight bit for bit on the finer grid; on each shipped target the commands act
after their modelled completion, and the timing block adds up."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.registry import FLIGHT_COMPUTER_NAMES, IDEAL_FLIGHT_COMPUTER
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.flight_worker import FlightWorker
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment

DURATION_S = 2.0
MEASURED_HERE = ("controller_ms", "mpc_solve_ms")
"""Desktop times: they differ from run to run."""
TARGETS = tuple(name for name in FLIGHT_COMPUTER_NAMES if name != IDEAL_FLIGHT_COMPUTER)


def _scenario():
    return load_scenario("pulse-wind").with_duration(DURATION_S)


def _same_records(a, b) -> bool:
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
        for f in a.FIELDS
        if f.name not in (*MEASURED_HERE, "response_ms")
    )


@pytest.fixture(scope="module")
def worker():
    flyer = FlightWorker()
    yield flyer
    flyer.close()


@pytest.mark.parametrize("controller", ["pid", "mpc", "cascade-of", "parallel"])
def test_at_zero_compute_time_the_tasks_fly_the_controllers_own_flight(controller) -> None:
    # The zero-cost target through the executive: every task at t_k, the plant stepped ten
    # times a period on the 1 ms grid, each command at the grid point t_k.
    scenario = _scenario()
    config = controller_config(scenario)
    plain = fly(scenario, make_transport("inproc", controller, config), controller)
    transport = TimedInProcessTransport(
        make_controller(controller, config),
        Mixer(config.vehicle),
        Deployment(IDEAL_FLIGHT_COMPUTER),
        config.control_period_s,
        config.vehicle,
    )
    tasked = fly(scenario, transport, controller)
    assert tasked.completed and _same_records(plain.record, tasked.record)
    assert np.all(tasked.record.response_ms == 0.0)
    # negative control: on a processor the same tasks land later and the flight moves
    slow = fly(
        scenario.with_flight_computer("stm32f405"),
        make_transport("inproc", controller, config, computer=Deployment("stm32f405")),
        controller,
    )
    assert not _same_records(plain.record, slow.record)


@pytest.fixture(scope="module")
def target_flights(worker) -> dict:
    scenario = _scenario()
    return {
        target: worker.fly(FlightSpec(target, scenario.with_flight_computer(target), "parallel"))
        for target in TARGETS
    }


@pytest.mark.parametrize("target", TARGETS)
def test_on_each_target_a_command_acts_at_the_grid_point_after_its_completion(
    target, target_flights
) -> None:
    result = target_flights[target]
    timing = result.timing
    assert result.completed and timing["flight_computer"] == target
    grid_ms = timing["grid_s"] * 1e3
    # the attitude task writes the motors: each command takes effect at the first grid point
    # at or after its completion, so no later than one grid step after it
    commands = [j for j in result.timeline.jobs if j[0] == "attitude" and j[4] is not None]
    applied = result.record.response_ms[~np.isnan(result.record.response_ms)]
    responses = np.array([(j[4] - j[1]) / 1e6 for j in commands])
    assert applied.min() >= grid_ms and np.all(applied % grid_ms == 0.0)
    assert applied.min() >= responses.min() and applied.max() <= responses.max() + grid_ms
    attitude = timing["tasks"]["attitude"]
    assert attitude["response_ms"]["max"] == pytest.approx(responses.max())


@pytest.mark.parametrize("target", TARGETS)
def test_every_activation_is_accounted_for(target, target_flights) -> None:
    timing = target_flights[target].timing
    steps = target_flights[target].steps
    for name, block in timing["tasks"].items():
        assert block["activations"] == steps, name
        assert block["completed"] + block["skipped"] + block["unfinished"] == steps
        assert block["deadline_misses"] <= block["activations"]
        assert 0.0 <= block["utilisation"] <= 1.0
    busy = sum(block["utilisation"] for block in timing["tasks"].values())
    assert timing["utilisation"] == pytest.approx(busy)


def test_the_slower_target_responds_later(target_flights) -> None:
    fast, slow = (target_flights[t].timing["tasks"]["mpc"] for t in ("stm32h743", "stm32f405"))
    assert slow["execution_ms"]["mean"] > 2.0 * fast["execution_ms"]["mean"]


def test_a_flight_computer_with_an_impaired_link_is_refused(worker) -> None:
    from quadcosim.scenarios.flight.link_model import LinkModel

    spec = FlightSpec(
        "x", _scenario().with_flight_computer("stm32f405"), "pid", link=LinkModel(delay_steps=1)
    )
    with pytest.raises(ValueError, match="cannot impair a flight on a flight computer"):
        worker.fly(spec)


def test_a_500_hz_attitude_loop_flies_five_attitude_activations_a_period(worker) -> None:
    from dataclasses import replace

    scenario = _scenario()
    fast = Deployment("stm32h743", attitude_period_s=0.002)
    result = worker.fly(FlightSpec("fast", replace(scenario, flight_computer=fast), "pid"))
    tasks = result.timing["tasks"]
    assert result.completed and tasks["attitude"]["activations"] == 5 * result.steps
    assert tasks["attitude"]["priority"] == 0 and tasks["attitude"]["period_ms"] == 2.0
    # every command acts one grid step after its own 500 Hz sample
    assert np.all(result.record.response_ms[1:] == 1.0)


def test_the_offset_free_controllers_refuse_a_fast_attitude_loop(worker) -> None:
    from dataclasses import replace

    fast = Deployment("stm32h743", attitude_period_s=0.002)
    spec = FlightSpec("x", replace(_scenario(), flight_computer=fast), "parallel-of")
    with pytest.raises(ValueError, match="observer measures once a control period"):
        worker.fly(spec)


@pytest.mark.parametrize("mpc", ["inline", "async"])
@pytest.mark.parametrize("overrun", ["skip", "cap", "late"])
def test_every_overrun_policy_flies_the_mpc_controllers_past_their_overruns(
    worker, overrun, mpc
) -> None:
    """stm32f405 asks for over 100 % of the core in the pulse: every policy flies on (with
    `late` a motor job ran after a plan of a newer state was published and indexed it at a
    negative age, aborting cascade at step 27)."""
    from dataclasses import replace

    computer = Deployment("stm32f405", overrun=overrun, mpc=mpc)
    scenario = replace(_scenario().with_duration(0.5), flight_computer=computer)
    for controller in ("mpc", "cascade", "parallel"):
        result = worker.fly(FlightSpec(controller, scenario, controller))
        assert result.status in ("completed", "diverged"), (controller, result.message)
        assert result.steps > 27, (controller, result.message)
