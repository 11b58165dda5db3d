"""The in-process link model: delay, jitter and loss in whole steps, seeded, and its agreement
with real-time flights through the UDP impairment relay."""

import numpy as np
import pytest

from quadcosim.contract import ActuatorOutput, Command
from quadcosim.errors import InputError
from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.simulator.transport_options import TransportOptions
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.link_model import (
    BLOCK_STEPS,
    ImpairedLink,
    LinkModel,
    RecordedLink,
    round_trip_delay_ms,
)
from quadcosim.scenarios.flight.transports import make_transport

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


def test_a_recorded_link_replays_the_schedule_it_was_made_from() -> None:
    model = LinkModel(delay_steps=3, jitter_steps=2, loss=0.2, seed=6)
    applied = applied_indices(model)
    recorded = RecordedLink.from_applied(applied, range(STEPS))
    assert applied_indices(recorded) == applied
    assert recorded.arrivals(STEPS - 2, 5).tolist()[2:] == [-1, -1, -1]  # past the recording


def test_a_state_the_recorded_controller_skipped_computes_nothing() -> None:
    recorded = RecordedLink.from_applied([0, 0, 0, 2, 2, 4], computed_steps=[0, 2, 4])
    link = ImpairedLink(recorded)
    outputs = [link.step(k, computed(k) if recorded.computes(k) else None) for k in range(6)]
    assert [int(o.rotor_thrusts_n[0]) for o in outputs] == [0, 0, 0, 2, 2, 4]
    assert [o.controller_ms for o in outputs] == [0.25, 0.0, 2.25, 0.0, 4.25, 0.0]


@pytest.mark.parametrize(
    ("applied", "computed", "problem"),
    [
        ([1, 1], [1], "start with command 0"),
        ([0, 2, 1], [0, 1, 2], "never go back"),
        ([0, 2], [0, 2], "not sampled yet"),
        ([0, 0, 1], [0], "never computed: \\[1\\]"),
    ],
)
def test_an_impossible_recording_is_refused(applied, computed, problem) -> None:
    with pytest.raises(InputError, match=problem):
        RecordedLink.from_applied(applied, computed)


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
AGREEMENT_RUNS = 2
WIRE_BOUND_M = 1e-4
"""What the wire alone may move a position by in a well-damped flight: the float32 rounding of
states, rows and commands (tests/link/test_link_process_lockstep.py: lockstep against
in-process, the same bound). On-time flights at d = 2 measured 2e-8 m from LinkModel(2)."""
RMSE_AGREEMENT = 1e-3
"""Relative RMSE difference a replay may have from its real-time flight. Between what the
wire's rounding does and the smallest change the test must tell: replays measured 1e-9 to
1.7e-5 (the most with both cores saturated, where answers 3-6 steps late make the loop nearly
unstable and the rounding grows to 1e-3 m in position); one step more delay moves the RMSE by
3.6 % or more (in-process d = 1 against 2; the replay one step late, 5-6 %)."""


def _realtime_through_relay(scenario, seed: int):
    """A real-time pid flight through the relay at AGREEMENT_DELAY_STEPS; (record, stats, the
    number of states the controller process says it answered)."""
    one_way_ms = round_trip_delay_ms(AGREEMENT_DELAY_STEPS, scenario.control_period_s) / 2.0
    options = TransportOptions(impairment=Impairment(delay_ms=one_way_ms), impairment_seed=seed)
    transport = make_transport("realtime", "pid", controller_config(scenario), options)
    record = fly(scenario, transport, "pid").record
    controller = transport.report()["controller_process"]["summary"]["session"]
    return record, transport.stats, controller["steps_answered"]


class _Float32Noise:
    """An in-process transport whose rotor thrusts are moved by one float32 epsilon, with a
    seeded random sign per rotor and step: what the wire's rounding does, so a flight's own
    sensitivity to it can be measured."""

    def __init__(self, inner, seed: int) -> None:
        self.inner, self.name, self.preview_steps = inner, inner.name, inner.preview_steps
        self.signs = np.random.default_rng(seed)

    def start(self) -> None:
        self.inner.start()

    def close(self) -> None:
        self.inner.close()

    def exchange(self, step, t_s, state, preview) -> ActuatorOutput:
        out = self.inner.exchange(step, t_s, state, preview)
        moved = 1.0 + np.finfo(np.float32).eps * self.signs.choice([-1.0, 1.0], 4)
        return ActuatorOutput(out.rotor_thrusts_n * moved, out.command, out.controller_ms)


def _inproc(scenario, link, noise_seed: int | None = None):
    transport = make_transport("inproc", "pid", controller_config(scenario), link=link)
    if noise_seed is not None:
        transport = _Float32Noise(transport, noise_seed)
    return fly(scenario, transport, "pid").record


def _rmse_m(record, steps: int) -> float:
    """RMSE [m] of the position error over the first `steps` steps (fewer if it ended)."""
    error = record.position_m[:steps] - record.reference_m[:steps]
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


@pytest.mark.realtime
def test_the_link_model_agrees_with_real_time_flights_through_the_relay() -> None:
    """Real time through the UDP impairment relay, replayed in-process, is the same flight.

    What a real-time flight did is recorded per step (LinkStats.applied_from_us: the state each
    applied command was computed from; answered_us: the states the controller answered). At any
    load: that record is a possible schedule (it starts at command 0, never goes back, applies
    only commands the controller answered: RecordedLink.from_applied refuses anything else), each
    answer came once, and no more came than the controller process says it sent. And the in-process
    flight with that RecordedLink must have its RMSE to RMSE_AGREEMENT, while the same replay
    one step late must not, in every flight whose own sensitivity to the wire's rounding is
    small enough to tell (the replay with a float32 epsilon of noise on the thrusts moves the
    RMSE by less than a tenth of RMSE_AGREEMENT). A flight that a saturated machine flew with
    answers 4-6 steps late and many states skipped can be nearly unstable (RMSE above 1 m
    against 0.16 m): there the rounding alone moves the RMSE by a percent, and no trajectory
    can be compared; its schedule and counts are still checked. Compared over the steps flown
    before any failsafe (the replay does not model the failsafe's hover thrust).

    The seeded LinkModel(d) is that schedule when every answer is on time: a command applied
    exactly d steps after its state, with no state skipped, is what LinkModel(d) does, and the
    test then checks the whole trajectory to the wire's bound. On a busy machine answers come a
    step or more late and the controller skips states (measured with both cores busy: ages of
    2-6 steps, 7-160 states skipped in 4 s); that check then has nothing to compare, and the
    replay above is what is checked.
    """
    scenario = prepare_scenario("figure8", duration_s=4.0)
    period_us = round(scenario.control_period_s * 1e6)
    d = AGREEMENT_DELAY_STEPS
    for seed in range(AGREEMENT_RUNS):
        flown, stats, controller_answered = _realtime_through_relay(scenario, seed)
        assert stats.disarmed_steps == 0 and flown.completed_steps > d, flown.message
        applied_us = np.asarray(stats.applied_from_us)
        steps = int(np.argmax(applied_us < 0)) if np.any(applied_us < 0) else applied_us.size
        applied = applied_us[:steps] // period_us
        computed = np.asarray(stats.answered_us) // period_us
        answered = {int(k) for k in computed}
        assert stats.answered_steps == len(computed) == len(answered) <= controller_answered
        recorded = RecordedLink.from_applied(applied, computed)
        replay_m = _rmse_m(_inproc(scenario, recorded), steps)
        noisy_m = _rmse_m(_inproc(scenario, recorded, noise_seed=seed), steps)
        if abs(noisy_m - replay_m) < RMSE_AGREEMENT / 10 * replay_m:
            rmse_m = _rmse_m(flown, steps)
            assert abs(replay_m - rmse_m) <= RMSE_AGREEMENT * rmse_m, seed
            late = RecordedLink.from_applied(np.maximum(applied - 1, 0), range(steps))
            assert abs(_rmse_m(_inproc(scenario, late), steps) - rmse_m) > RMSE_AGREEMENT * rmse_m
        on_time = np.array_equal(applied, np.maximum(np.arange(steps) - d, 0))
        if on_time and set(computed.tolist()) >= set(range(steps)):
            modelled = _inproc(scenario, LinkModel(delay_steps=d, seed=0)).position_m[:steps]
            assert np.max(np.abs(modelled - flown.position_m[:steps])) < WIRE_BOUND_M, seed
