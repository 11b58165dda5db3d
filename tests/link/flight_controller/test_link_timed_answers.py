"""The controller session on a modelled flight computer: each state answers its control period
with QCS_TIME behind QCS_CTRL; in real time the answer is held to its command's modelled
taking effect, in lockstep and for a repeat it goes at once; a period whose state never came
releases nothing and the core runs on through it."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav
from slow_target import slow_target

from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.link.flight_controller.controller_session import ControllerSession
from quadcosim.link.flight_controller.timed_answers import HeldAnswers, timed_answers
from quadcosim.link.wire import codec, setpoints, timing_message
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.spec.scenario import load_scenario
from quadcosim.timing.deployment import Deployment

PERIOD_US = 10_000
MS_NS = 1_000_000


def _target(tmp_path, position_pid_cycles: int) -> Deployment:
    return Deployment(str(slow_target(tmp_path, position_pid_cycles)))


def _session(computer: Deployment, lockstep: bool) -> ControllerSession:
    config = controller_config(load_scenario("hover"))
    controller = make_controller("pid", config)
    mixer = Mixer(config.vehicle)
    session = ControllerSession(
        controller,
        mixer,
        "pid",
        lockstep=lockstep,
        timed=timed_answers(controller, mixer, computer, config),
    )
    for k in range(100):
        row = setpoints.Setpoint(k * 0.01, np.zeros(3) + [0, 0, 1], np.zeros(3), np.zeros(3), 0, 0)
        session.on_setpoint(row)
    return session


def _answer(session: ControllerSession, k: int):
    """(actuators, internals, the timing parts) of state k."""
    state = load_scenario("hover").initial_state()
    messages = session.on_odometry(codec.Odometry(k * PERIOD_US, state), k * 10 * MS_NS)
    actuator, internals, *timing = messages
    assert isinstance(actuator, mav.MAVLink_hil_actuator_controls_message)
    assert codec.internals_from_message(internals).time_us == k * PERIOD_US
    return actuator, [timing_message.timing_from_message(m) for m in timing]


def test_real_time_holds_each_answer_to_its_command_and_lockstep_does_not(tmp_path) -> None:
    computer = _target(tmp_path, 1_000_000)
    realtime, lockstep = _session(computer, False), _session(computer, True)
    for k in range(3):
        _, (part,) = _answer(realtime, k)
        assert [c[0] for c in part.changes] == [0, 6] and part.response_ms == 6.0
        assert realtime.hold_ns == 6 * MS_NS
        _answer(lockstep, k)
        assert lockstep.hold_ns == 0
    _answer(realtime, 2)  # the same state again: the same answer, at once
    assert realtime.hold_ns == 0 and realtime.counters.answers_repeated == 1


def test_a_period_whose_state_never_came_releases_nothing(tmp_path) -> None:
    """With a 24 ms position PID the first command completes at 24 ms, in period 2, whose
    state never comes: period 3 starts with it in effect (offset 0, not before its start);
    period 1's release was skipped behind it, and period 3's own command is still running."""
    session = _session(_target(tmp_path, 4_000_000), False)
    for k in (0, 1, 3):
        _, (part,) = _answer(session, k)
    assert [c[0] for c in part.changes] == [0]
    report = session.timed.summary()["report"]["tasks"]["position"]
    assert report["activations"] == 3 and report["skipped"] == 1
    assert session.hold_ns == 0


def test_held_answers_go_out_earliest_due_first() -> None:
    held = HeldAnswers()
    held.hold(30, b"late")
    held.hold(10, b"early")
    assert held.wait_s(1.0, 0) == pytest.approx(10e-9)
    assert held.due(9) == [] and held.due(30) == [b"early", b"late"]
    assert held.wait_s(1.0, 40) == 1.0


def test_a_fast_attitude_task_asks_for_the_state_within_the_period(tmp_path) -> None:
    """500 Hz attitude on a 1 ms grid: each answer says where the period needs the state next
    (sample_at 2, 4, ..., then the period's end), the state sent there goes on with the period
    (no preview needed), and a state at any other time within the period is not answered."""
    session = _session(Deployment("stm32f405", attitude_period_s=0.002), True)
    state = load_scenario("hover").initial_state()
    for offset in (0, 2, 4, 6, 8):
        messages = session.on_odometry(codec.Odometry(offset * 1000, state), offset * MS_NS)
        (part,) = [timing_message.timing_from_message(m) for m in messages[2:]]
        assert part.sample_at == offset + 2 and part.changes[0][0] == offset
    assert session.timed.summary()["report"]["tasks"]["attitude"]["activations"] == 5
    not_ready = session.counters.steps_not_ready
    assert session.on_odometry(codec.Odometry(13_000, state), 13 * MS_NS) == []
    # in lockstep no preview is complete at 13 ms (no row is for that time): not answered
    assert session.counters.steps_not_ready == not_ready + 1
    assert session.setpoints.counters.previews_incomplete == 1
