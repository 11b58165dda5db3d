"""The controller session's rules: echo, repeats, staleness, readiness, failsafe, TIMESYNC."""

import logging

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.link.flight_controller.session import ControllerSession
from quadcosim.link.wire import codec, housekeeping
from quadcosim.units import NS_PER_S
from quadcosim.vehicle import VehicleParams

PERIOD_US = 10_000


class CountingController:
    """Hover thrust; counts update() calls and resets, records the times it was called with."""

    name = "fake"
    preview_steps = 3

    def __init__(self):
        self.times, self.resets, self.fail = [], 0, False

    def reset(self):
        self.resets += 1

    def update(self, t_s, state, reference):
        if self.fail:
            raise ValueError("QP not solved")
        self.times.append(t_s)
        return Command(
            np.array([VehicleParams().hover_thrust_n, 0, 0, 0]),
            alpha=0.5,
            mpc_triggered=True,
            mpc_solve_ms=0.2,
            gains=(1.0, 2.0, 3.0),
        )


@pytest.fixture()
def session():
    s = ControllerSession(
        CountingController(), Mixer(VehicleParams()), "pid", lockstep=True, state_timeout_s=0.5
    )
    for k in range(100):
        s.on_setpoint(codec.Setpoint(k * 0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0, 0))
    return s


def _odo(k):
    return codec.Odometry(k * PERIOD_US, VehicleState.hover_at(np.zeros(3)))


def test_each_step_answered_once_with_actuators_then_internals(session):
    actuator, internals = session.on_odometry(_odo(0), 0)
    assert isinstance(actuator, mav.MAVLink_hil_actuator_controls_message)
    assert isinstance(internals, mav.MAVLink_debug_float_array_message)
    assert actuator.time_usec == internals.time_usec == 0
    assert actuator.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    np.testing.assert_allclose(actuator.controls[:4], 0.5)  # hover = half of f_max
    assert session.status == mav.MAV_STATE_ACTIVE and session.armed


def test_repeated_odometry_gets_the_same_answer_without_running_again(session):
    first = session.on_odometry(_odo(1), 0)
    again = session.on_odometry(_odo(1), 1)
    assert again is first and session.controller.times == [0.01]
    assert session.counters.answers_repeated == 1


def test_older_odometry_is_ignored(session):
    session.on_odometry(_odo(5), 0)
    assert session.on_odometry(_odo(4), 1) == []
    assert session.counters.stale_odometry == 1 and session.controller.times == [0.05]


def test_no_answer_before_the_setpoints_it_needs():
    s = ControllerSession(CountingController(), Mixer(VehicleParams()), "pid")
    assert s.on_odometry(_odo(0), 0) == [] and s.status == mav.MAV_STATE_STANDBY
    for k in range(3):
        s.on_setpoint(codec.Setpoint(k * 0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0, 0))
    assert len(s.on_odometry(_odo(0), 1)) == 2  # the resend of step 0 is answered
    assert s.counters.steps_not_ready == 1


def test_failsafe_after_state_loss_then_resume(session, caplog):
    session.on_odometry(_odo(0), 0)
    assert not session.check_link(int(0.4 * NS_PER_S))
    with caplog.at_level(logging.WARNING, logger="quadcosim.link.controller"):
        assert session.check_link(int(0.6 * NS_PER_S))
    assert "failsafe" in caplog.text
    assert session.status == mav.MAV_STATE_CRITICAL and not session.armed
    heartbeat = housekeeping.heartbeat_from_message(session.heartbeat())
    assert heartbeat.status == mav.MAV_STATE_CRITICAL and not heartbeat.armed
    resets = session.controller.resets
    session.on_odometry(_odo(1), int(0.7 * NS_PER_S))  # the next step: a paused simulator
    assert session.status == mav.MAV_STATE_ACTIVE and session.controller.resets == resets


def test_failsafe_resume_after_a_time_jump_resets_the_controller(session):
    session.on_odometry(_odo(0), 0)
    session.check_link(NS_PER_S)
    resets = session.controller.resets
    assert session.on_odometry(_odo(60), 2 * NS_PER_S)  # 0.6 s flown without us: stale
    assert session.controller.resets == resets + 1 and session.armed


def test_controller_errors_are_counted_not_raised(session, caplog):
    session.controller.fail = True
    with caplog.at_level(logging.ERROR, logger="quadcosim.link.controller"):
        assert session.on_odometry(_odo(0), 0) == []
    assert session.counters.controller_errors == 1 and "QP not solved" in caplog.text


def test_timesync_requests_are_answered_responses_ignored(session):
    (reply,) = session.on_timesync(housekeeping.Timesync(0, 123), 456)
    assert (reply.tc1, reply.ts1) == (456, 123)
    assert session.on_timesync(housekeeping.Timesync(5, 123), 456) == []
