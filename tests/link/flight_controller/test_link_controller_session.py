"""The controller session's rules: echo, repeats, staleness, readiness, failsafe, TIMESYNC."""

import logging

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.controller.mixer import Mixer
from quadcosim.link.flight_controller.controller_session import ControllerSession
from quadcosim.link.wire import codec, housekeeping, setpoints
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.units import NS_PER_S, NS_PER_US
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
        s.on_setpoint(setpoints.Setpoint(k * 0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0, 0))
    return s


def _odo(k):
    return codec.Odometry(k * PERIOD_US, VehicleState.hover_at(np.zeros(3)))


def _as_sent(message):
    """The message pymavlink reads from the packet the controller's endpoint makes of it."""
    packet = MavlinkEndpoint(codec.CONTROLLER).encode(message)
    return mav.MAVLink(None).decode(bytearray(packet))


def test_each_step_answered_once_with_actuators_then_internals(session):
    actuator, internals = (_as_sent(m) for m in session.on_odometry(_odo(0), 0))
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
        s.on_setpoint(setpoints.Setpoint(k * 0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0, 0))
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


# -- flights: begin, end, the plausible window ----------------------------------------------
def _rows(s, count=30, first=0):
    for k in range(first, first + count):
        s.on_setpoint(setpoints.Setpoint(k * 0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0, 0), 0)


def _explicit(mode="lockstep", start_k=0, now_ns=0):
    s = ControllerSession(CountingController(), Mixer(VehicleParams()), "pid")
    s.begin(now_ns, mode=mode, control_period_us=PERIOD_US, start_time_us=start_k * PERIOD_US)
    _rows(s, first=start_k)
    return s


def test_a_new_flight_starts_fresh_after_one_that_flew_on():
    s = _explicit()
    for k in range(6):
        assert s.on_odometry(_odo(k), k)
    resets = s.controller.resets
    s.end()
    assert not s.armed and s.status == mav.MAV_STATE_STANDBY
    s.begin(10, mode="lockstep", control_period_us=PERIOD_US)
    _rows(s)
    assert s.on_odometry(_odo(0), 11)  # before, time 0 was 'stale' forever
    assert s.controller.resets == resets + 1 and s.counters.stale_odometry == 0
    assert s.counters.flights == 2 and s.counters.flights_ended == 1


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_state_from_the_far_future_is_dropped_and_the_flight_goes_on(mode, caplog):
    s = _explicit(mode)
    assert s.on_odometry(_odo(0), 0)
    with caplog.at_level(logging.WARNING, logger="quadcosim.link.controller"):
        assert s.on_odometry(codec.Odometry(10**12, _odo(0).state), 1) == []
    assert "plausible window" in caplog.text and s.counters.implausible_time == 1
    assert s.on_odometry(_odo(1), 2)  # the genuine next step is answered
    assert s.counters.stale_odometry == 0


def test_lockstep_allows_two_periods_ahead_real_time_the_wall_time_since():
    lockstep = _explicit("lockstep")
    assert lockstep.on_odometry(_odo(0), 0)
    assert lockstep.on_odometry(_odo(3), 1) == []  # three periods ahead: implausible
    assert lockstep.on_odometry(_odo(2), 2)
    realtime = _explicit("realtime")
    assert realtime.on_odometry(_odo(0), 0)
    later_ns = 2 * NS_PER_S  # 2 s of wall time later, 2.5 s ahead: within 2 s + 1 s
    assert realtime.on_odometry(_odo(250), later_ns)
    assert realtime.on_odometry(_odo(700), later_ns) == []  # 4.5 s ahead: not


def test_real_time_expects_the_next_state_one_state_gap_after_the_newest_arrival():
    realtime = _explicit("realtime")
    assert realtime.on_odometry(_odo(0), 1_000) and realtime.next_state_ns() is None
    assert realtime.on_odometry(_odo(2), 25_000_000)  # two periods on: a state was lost
    assert realtime.next_state_ns() == 25_000_000 + 2 * PERIOD_US * NS_PER_US
    realtime.end()
    assert realtime.next_state_ns() is None  # out of a flight the next may come at once
    lockstep = _explicit("lockstep")
    assert lockstep.on_odometry(_odo(0), 0) and lockstep.on_odometry(_odo(1), 5)
    assert lockstep.next_state_ns() is None  # lockstep: the next comes with the answer


def test_a_state_before_the_flights_start_is_dropped():
    s = _explicit(start_k=40)  # a session begun mid-flight, at t = 0.4 s
    assert s.on_odometry(_odo(39), 0) == [] and s.counters.implausible_time == 1
    assert s.on_odometry(_odo(40), 1)


def test_no_flight_begins_without_a_handshake_when_that_is_refused():
    s = ControllerSession(CountingController(), Mixer(VehicleParams()), "pid")
    s.implicit_allowed = False
    _rows(s)
    assert s.on_odometry(_odo(0), 0) == [] and not s.flying
    assert s.counters.outside_flight == 31


def test_a_simulator_without_the_handshake_flies_again_after_its_failsafe():
    s = ControllerSession(CountingController(), Mixer(VehicleParams()), "pid")
    _rows(s)
    assert s.on_odometry(_odo(0), 0) and s.on_odometry(_odo(1), 1)
    assert s.check_link(NS_PER_S)  # silent: failsafe
    assert not s.is_live(NS_PER_S)
    _rows(s)  # a new flight from t = 0: its rows are older than the newest state
    assert s.on_odometry(_odo(0), NS_PER_S + 1)
    assert s.counters.flights == 2 and s.is_live(NS_PER_S + 2)
