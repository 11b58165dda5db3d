"""Real time over UDP with our controller process on a modelled flight computer: the controller
holds each answer until its modelled completion, so the wire carries the target's timing, and
the flight agrees with its in-process replay (as the link model's does: test_link_model.py).

One real-time flight, shared by the tests of this file."""

from __future__ import annotations

import numpy as np
import pytest
from slow_target import slow_target

from quadcosim.contract import ActuatorOutput
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.relay.impairment import Impairment
from quadcosim.scenarios.experiments.latency import fly_realtime
from quadcosim.scenarios.flight.fly import controller_config, fly
from quadcosim.scenarios.flight.timed_inproc import TimedInProcessTransport
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import to_ns

pytestmark = pytest.mark.realtime

CONTROLLER = "pid"
DURATION_S = 3.0
POSITION_PID_CYCLES = 1_000_000
"""A target like stm32f405 whose position PID costs 1e6 cycles (6 ms at 168 MHz): every
command takes effect 6 ms after its state, past the real-time deadline (5 ms), so the hold
decides the schedule; its work is fixed, so the flight is not sensitive to the rounding of the
wire as an MPC's iteration counts make it."""
WIRE_BOUND_M = 1e-4
"""What the wire's float32 rounding may move a position by (tests/link/
test_link_process_lockstep.py: lockstep against in-process, the same bound)."""
SENSITIVITY_SHARE = 0.1
"""A replay is compared only when a float32 epsilon of noise on its thrusts moves it by less
than this share of WIRE_BOUND_M: a flight a saturated machine made nearly unstable (answers
many periods late) amplifies the rounding itself, and no trajectory can be compared there; its
schedule is still checked."""


def _scenario():
    return load_scenario("figure8").with_duration(DURATION_S)


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """The real-time flight on the slow target, as `quadcosim latency` flies it: (result,
    transport, its Deployment, the LatencyFlight)."""
    path = slow_target(tmp_path_factory.mktemp("target"), POSITION_PID_CYCLES)
    scenario = _scenario().with_flight_computer(path)
    measured = fly_realtime(scenario, CONTROLLER, Impairment())
    return measured.result, measured.transport, scenario.flight_computer, measured


class _Replay:
    """In process on the same flight computer, the real-time flight's schedule replayed: the
    executive runs the periods whose states the controller answered, and step k applies the
    answer the real-time flight applied there (computed from state applied_from[k]).
    noise_seed: move the thrusts by one float32 epsilon (a seeded sign per rotor and step)."""

    name = "inproc"

    def __init__(self, scenario, computer, computed, applied_from, noise_seed=None) -> None:
        config = controller_config(scenario)
        controller = make_controller(CONTROLLER, config)
        self.inner = TimedInProcessTransport(
            controller, Mixer(config.vehicle), computer, config.control_period_s, config.vehicle
        )
        self.preview_steps = self.inner.preview_steps
        self.computed, self.applied_from = set(computed), applied_from
        self.signs = None if noise_seed is None else np.random.default_rng(noise_seed)
        self.answers: dict[int, ActuatorOutput] = {}

    def start(self) -> None:
        self.inner.start()

    def close(self) -> None:
        self.inner.close()

    def exchange(self, step, t_s, state, preview) -> ActuatorOutput:
        if step in self.computed:
            self.answers[step] = self.inner.exchange(step, t_s, state, preview)
        out = self.answers[self.applied_from[min(step, len(self.applied_from) - 1)]]
        if self.signs is None:
            return out
        moved = 1.0 + np.finfo(np.float32).eps * self.signs.choice([-1.0, 1.0], 4)
        return ActuatorOutput(out.rotor_thrusts_n * moved, out.command, out.controller_ms)


def _schedule(transport):
    """(steps before any failsafe, the state each applied, the states answered, each answer's
    hold [grid steps] and latency [ns] by state)."""
    stats, period_us = transport.stats, round(_scenario().control_period_s * 1e6)
    applied_us = np.asarray(stats.applied_from_us)
    steps = int(np.argmax(applied_us < 0)) if np.any(applied_us < 0) else applied_us.size
    answered = [t // period_us for t in stats.answered_us]
    held = {t // period_us: n for t, n in transport.inner.link.timings.held_steps.items()}
    latency = dict(zip(answered[-len(stats.latency_ns) :], stats.latency_ns, strict=True))
    return steps, (applied_us[:steps] // period_us).tolist(), answered, held, latency


def test_every_answer_is_held_until_its_modelled_completion(flight) -> None:
    """At any load: an answer cannot arrive before the grid point at which its command takes
    effect on the target, since the controller holds it that long after its state arrived (so
    from the state's send to the answer's arrival is at least that). On the slow target every
    command takes effect its modelled response time (6 ms, the timing block's) after its state:
    without the hold the answers come back in the desktop's compute time."""
    result, transport, computer, _ = flight
    assert result.completed, result.message
    _, _, answered, held, latency = _schedule(transport)
    grid_ns = to_ns(computer.grid_s)
    response_ms = result.timing["command_response_ms"]
    deadline_ms = transport.timing.deadline_fraction * _scenario().control_period_s * 1e3
    assert response_ms["p50"] == response_ms["max"] > deadline_ms  # the hold decides
    assert set(answered) <= set(held) and latency
    assert {held[k] * grid_ns for k in answered} == {round(response_ms["max"] * 1e6)}
    assert all(latency[k] >= held[k] * grid_ns for k in latency)


def test_latency_measures_the_held_answers_and_reports_the_timing(flight) -> None:
    """`quadcosim latency` on a target: its latencies include the modelled compute (none below
    the modelled response time), and its document carries the flight's timing block."""
    result, _, _, measured = flight
    response_ms = result.timing["command_response_ms"]["max"]
    assert measured.latency_ms.size and measured.latency_ms.min() >= response_ms
    assert measured.report["timing"] is result.timing


def test_the_task_statistics_come_from_the_controller_process(flight) -> None:
    result, transport, computer, _ = flight
    timing, periods = result.timing, len(set(_schedule(transport)[2]))
    controller = transport.report()["controller_process"]["summary"]["session"]
    assert timing["flight_computer"] == computer.target
    for block in timing["tasks"].values():
        assert block["activations"] == block["completed"] + block["skipped"] + block["unfinished"]
    assert timing["tasks"]["position"]["activations"] == periods <= controller["steps_answered"]
    assert result.timeline is not None and result.timeline.tasks == ("position", "attitude")


def test_the_in_process_replay_of_its_schedule_is_the_same_flight(flight, record_property) -> None:
    """The real-time flight replayed in process (its answered states computed by the same
    executive, its applied answers applied) flies its trajectory to the wire's bound, and the
    same replay one step late does not. A flight too sensitive to tell (a saturated machine's,
    answers late and states skipped: the replay with a float32 epsilon of noise moves by
    SENSITIVITY_SHARE of the bound) has no trajectory to compare: there its schedule is still
    checked (_schedule) and its replay must repeat bit for bit, and the test says so."""
    result, transport, computer, _ = flight
    scenario = _scenario()
    steps, applied, answered, _, _ = _schedule(transport)
    flown_m = result.record.position_m[:steps]

    def replay_m(applied_from, noise_seed=None):
        replay = _Replay(scenario, computer, answered, applied_from, noise_seed)
        return fly(scenario, replay, CONTROLLER).record.position_m[:steps]

    replayed_m = replay_m(applied)
    noisy_m = replay_m(applied, noise_seed=0)
    if np.max(np.abs(noisy_m - replayed_m)) >= SENSITIVITY_SHARE * WIRE_BOUND_M:
        np.testing.assert_array_equal(replay_m(applied), replayed_m)
        record_property("trajectory_compared", "no: the flight amplifies the wire's rounding")
        return
    assert np.max(np.abs(replayed_m - flown_m)) < WIRE_BOUND_M
    late = [applied[max(j - 1, 0)] for j in range(steps)]
    assert np.max(np.abs(replay_m(late) - flown_m)) > 10 * WIRE_BOUND_M
