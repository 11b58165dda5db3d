"""The in-process link model: delay, jitter and loss in whole steps, seeded, and its agreement
with real-time flights through the UDP impairment relay."""

import statistics

import numpy as np
import pytest

from quadcosim.contract import ActuatorOutput, Command
from quadcosim.errors import InputError
from quadcosim.link.relay.impairment import Impairment
from quadcosim.scenarios.fly import controller_config, fly
from quadcosim.scenarios.latency import fly_realtime
from quadcosim.scenarios.link_model import (
    BLOCK_STEPS,
    ImpairedLink,
    LinkModel,
    round_trip_delay_ms,
)
from quadcosim.scenarios.run import prepare_scenario
from quadcosim.scenarios.transports import make_transport

STEPS = 3 * BLOCK_STEPS + 17  # crosses block edges


def computed(step: int) -> ActuatorOutput:
    """A fake command computed at `step`: every number names the step."""
    command = Command(np.full(4, float(step)), alpha=0.5, mpc_triggered=True, mpc_solve_ms=1.0)
    return ActuatorOutput(np.full(4, float(step)), command, controller_ms=float(step) + 0.25)


def applied_indices(model: LinkModel, steps: int = STEPS) -> list[int]:
    link = ImpairedLink(model)
    return [int(link.step(k, computed(k)).rotor_thrusts_n[0]) for k in range(steps)]


def newest_arrived(model: LinkModel, steps: int = STEPS) -> list[int]:
    """The rule by brute force: the newest command arrived by step k, else the one held."""
    arrival = model.arrivals(0, steps)
    out, held = [], 0
    for k in range(steps):
        arrived = [j for j in range(held, k + 1) if 0 <= arrival[j] <= k]
        held = max(arrived, default=held)
        out.append(held)
    return out


@pytest.mark.parametrize(
    "fields",
    [
        {"delay_steps": -1},
        {"delay_steps": 101},
        {"delay_steps": 1.5},
        {"jitter_steps": 101},
        {"loss": 1.5},
        {"loss": -0.1},
        {"loss": float("nan")},
        {"seed": -1},
        {"delay_steps": True},
    ],
)
def test_invalid_link_models_are_refused(fields) -> None:
    with pytest.raises(InputError, match="LinkModel"):
        LinkModel(**fields)


def test_only_an_impairment_counts_as_impaired() -> None:
    assert not LinkModel(seed=7).impaired
    assert LinkModel(delay_steps=1).impaired and LinkModel(loss=0.01).impaired
    assert LinkModel(jitter_steps=1).impaired


@pytest.mark.parametrize("delay", [0, 1, 2, 5])
def test_a_delay_of_d_steps_acts_d_steps_later_and_holds_command_0_until_then(delay) -> None:
    link = ImpairedLink(LinkModel(delay_steps=delay))
    outputs = [link.step(k, computed(k)) for k in range(40)]
    applied = [int(o.rotor_thrusts_n[0]) for o in outputs]
    assert applied == [max(k - delay, 0) for k in range(40)]
    for k, output in enumerate(outputs):
        assert output.controller_ms == k + 0.25  # this step's compute, whatever was applied
        first_time = k == 0 or k > delay
        assert output.command.mpc_triggered is first_time  # a held command solved nothing
        assert int(output.command.thrust_torque[0]) == applied[k]


@pytest.mark.parametrize(
    "model",
    [
        LinkModel(delay_steps=3, jitter_steps=2, seed=1),
        LinkModel(delay_steps=1, jitter_steps=4, seed=2),
        LinkModel(delay_steps=2, loss=0.3, seed=3),
        LinkModel(delay_steps=4, jitter_steps=3, loss=0.2, seed=4),
        LinkModel(loss=0.5, seed=5),
    ],
)
def test_the_newest_arrived_command_acts_and_nothing_older_ever_returns(model) -> None:
    applied = applied_indices(model)
    assert applied == newest_arrived(model)
    assert all(b >= a for a, b in zip(applied, applied[1:], strict=False))
    arrival = model.arrivals(0, STEPS)
    for k, j in enumerate(applied):
        low = max(model.delay_steps - model.jitter_steps, 0)
        assert j == 0 or (arrival[j] >= 0 and low <= k - j and j + low <= arrival[j] <= k)


def test_jitter_spreads_the_delay_over_its_whole_range_and_loss_drops_its_share() -> None:
    model = LinkModel(delay_steps=3, jitter_steps=2, loss=0.25, seed=9)
    arrival = model.arrivals(1, 20_000)
    delivered = arrival >= 0
    ages = arrival[delivered] - (np.arange(1, 20_001)[delivered])
    assert set(ages.tolist()) == {1, 2, 3, 4, 5}
    assert abs(1.0 - delivered.mean() - 0.25) < 0.02
    clipped = LinkModel(delay_steps=1, jitter_steps=3, seed=9).arrivals(1, 5_000)
    assert (clipped - np.arange(1, 5_001)).min() == 0  # clipped at 0, never negative


def test_decisions_are_a_pure_function_of_seed_and_step() -> None:
    model = LinkModel(delay_steps=2, jitter_steps=2, loss=0.1, seed=11)
    whole = model.arrivals(0, STEPS)
    pieces = np.concatenate([model.arrivals(0, 700), model.arrivals(700, STEPS - 700)])
    assert np.array_equal(whole, pieces)
    assert whole[0] == 0  # the startup hold: command 0 always acts at once
    other = LinkModel(delay_steps=2, jitter_steps=2, loss=0.1, seed=12).arrivals(0, STEPS)
    assert not np.array_equal(whole, other)
    # the same seed with more loss loses a superset of the commands (one draw per command)
    lossier = LinkModel(delay_steps=2, jitter_steps=2, loss=0.3, seed=11).arrivals(0, STEPS)
    assert set(np.flatnonzero(whole < 0)) <= set(np.flatnonzero(lossier < 0))


def test_reset_returns_the_link_to_its_fresh_state() -> None:
    model = LinkModel(delay_steps=2, jitter_steps=1, loss=0.2, seed=3)
    link = ImpairedLink(model)
    first = [int(link.step(k, computed(k)).rotor_thrusts_n[0]) for k in range(300)]
    link.reset()
    again = [int(link.step(k, computed(k)).rotor_thrusts_n[0]) for k in range(300)]
    assert first == again == newest_arrived(model, 300)


def inproc_rmse(scenario, controller: str, link: LinkModel | None) -> float:
    transport = make_transport("inproc", controller, controller_config(scenario), link=link)
    return fly(scenario, transport, controller).metrics["rmse_m"]


def test_no_link_and_an_unimpaired_link_fly_bit_identically() -> None:
    scenario = prepare_scenario("figure8", duration_s=1.0)
    base = inproc_rmse(scenario, "pid", None)
    assert inproc_rmse(scenario, "pid", LinkModel(seed=5)) == base
    assert inproc_rmse(scenario, "pid", LinkModel(delay_steps=3)) != base


def test_one_transport_flies_the_same_flight_again_and_takes_a_new_link() -> None:
    scenario = prepare_scenario("figure8", duration_s=1.0)
    config = controller_config(scenario)
    model = LinkModel(delay_steps=2, jitter_steps=1, loss=0.1, seed=4)
    transport = make_transport("inproc", "pid", config, link=model)
    first = fly(scenario, transport, "pid").record
    again = fly(scenario, transport, "pid").record
    assert np.array_equal(first.position_m, again.position_m)
    transport.link = None
    plain = fly(scenario, transport, "pid").record
    fresh = fly(scenario, make_transport("inproc", "pid", config), "pid").record
    assert np.array_equal(plain.position_m, fresh.position_m)
    assert not np.array_equal(plain.position_m, first.position_m)


def test_the_udp_transports_refuse_the_in_process_link() -> None:
    with pytest.raises(InputError, match="in-process only"):
        make_transport("lockstep", "pid", link=LinkModel(delay_steps=1))


def test_the_round_trip_of_d_steps_is_d_control_periods() -> None:
    assert round_trip_delay_ms(2, 0.01) == pytest.approx(20.0)
    with pytest.raises(InputError):
        round_trip_delay_ms(2, 0.0)


AGREEMENT_DELAY_STEPS = 2
AGREEMENT_RUNS = 3
AGREEMENT_ATTEMPTS = 6
"""Real-time runs flown at most to find AGREEMENT_RUNS whose answers all came on time."""
AGREEMENT_FLOOR = 1e-4
"""Relative floor of the tolerance: the wire's float32 rounding moves the RMSE by ~1e-8."""


@pytest.mark.realtime
def test_the_link_model_agrees_with_real_time_flights_through_the_relay() -> None:
    """At delay_steps = 2 the in-process flight's RMSE lies within the spread of 3 real-time flights
    through the UDP impairment relay at the same delay.

    The same delay: real time sends state k at tick k and applies the newest answer that has
    arrived by tick + half a period, so a round trip of d periods (the relay delays each
    direction by half of it) acts at step k + d with half a period of slack either way, and
    before that the startup hold's command 0 is held — what LinkModel(d) does.

    The real-time runs compared are those whose every answer arrived by its deadline (what a
    fixed delay models), up to AGREEMENT_ATTEMPTS flights; a machine too busy for two such runs
    compares with every completed run; one that cannot complete two real-time flights at all
    (the link gives up: seen with both cores saturated) skips, saying so. Tolerance: the
    real-time runs differ from one another only by timing (an answer late by a step under load, a
    state the controller skipped); the in-process flight has none of that, so it should lie
    among them. Three runs underestimate the spread (a fourth run falls outside [min, max] half
    of the time), so the window is [min - tol, max + tol] with tol the measured spread max -
    min, but at least AGREEMENT_FLOOR of the mean (when the runs coincide the wire's float32
    rounding, ~1e-8 relative, is all that is left). Measured on the 2-core machine: in-process
    0.167312 m; real time 0.167270–0.167312 m (spread 4e-5 m), and with both cores busy
    0.16578–0.16747 m (a few answers a step late). That the test can tell one step apart: among
    in-process delays 0-4 the one nearest to the real-time median is 2 (d = 1 and 3 differ by
    6e-3 and 8e-3 m, a hundred times the spread).
    """
    scenario = prepare_scenario("figure8", duration_s=4.0)
    period_s = scenario.control_period_s
    one_way_ms = round_trip_delay_ms(AGREEMENT_DELAY_STEPS, period_s) / 2.0
    runs, late = [], []
    for seed in range(AGREEMENT_ATTEMPTS):
        flight = fly_realtime(scenario, "pid", Impairment(delay_ms=one_way_ms), seed=seed)
        if flight.status != "completed":  # the link gave up: the machine did not keep real time
            continue
        on_time = flight.report["deadline_misses"] == 0
        (runs if on_time else late).append(flight.metrics["rmse_m"])
        if len(runs) == AGREEMENT_RUNS:
            break
    if len(runs) < 2:  # a machine too busy for on-time answers: compare with every run flown
        runs += late
    if len(runs) < 2:
        pytest.skip(f"this machine kept real time in {len(runs)} of {AGREEMENT_ATTEMPTS} flights")
    inproc = {d: inproc_rmse(scenario, "pid", LinkModel(delay_steps=d, seed=0)) for d in range(5)}
    low, high = min(runs), max(runs)
    tol = max(high - low, AGREEMENT_FLOOR * statistics.fmean(runs))
    assert low - tol <= inproc[AGREEMENT_DELAY_STEPS] <= high + tol, (inproc, runs, tol)
    median = statistics.median(runs)
    nearest = min(inproc, key=lambda d: abs(inproc[d] - median))
    assert nearest == AGREEMENT_DELAY_STEPS, (inproc, runs)
