"""Contract messages through real MAVLink 2 bytes: field values, frames, echo, validation."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.wire import codec, frames, housekeeping
from quadcosim.link.wire.codec import LinkDecodeError
from quadcosim.link.wire.endpoint import decode_message

F32_ATOL = 1e-5  # a few float32 ulps at the magnitudes used here


def _through(sender, receiver, msg):
    """msg packed by sender, parsed by receiver: the one parsed pymavlink message."""
    parsed = receiver.parse(sender.encode(msg))
    assert len(parsed) == 1, receiver.counters
    return parsed[0]


def test_odometry_round_trip_random_states(sim, ctl):
    rng = np.random.default_rng(11)
    for k in range(100):
        state = VehicleState(
            rng.normal(size=3) * 2,
            rng.normal(size=3),
            np.array([rng.uniform(-1, 1), rng.uniform(-1.4, 1.4), rng.uniform(-3.1, 3.1)]),
            rng.normal(size=3),
        )
        time_us = codec.seconds_to_us(k * 0.01)
        (odo,) = ctl.decode(sim.encode(codec.odometry_message(time_us, state)))
        assert odo.time_us == time_us
        np.testing.assert_allclose(odo.state.position_m, state.position_m, atol=F32_ATOL)
        np.testing.assert_allclose(odo.state.velocity_m_s, state.velocity_m_s, atol=F32_ATOL)
        np.testing.assert_allclose(odo.state.euler_rad, state.euler_rad, atol=F32_ATOL)
        np.testing.assert_allclose(
            odo.state.body_rates_rad_s, state.body_rates_rad_s, atol=F32_ATOL
        )


def test_odometry_wire_fields_are_ned_frd(sim, ctl):
    # level, facing East (psi = 0), flying East at 2 m/s, 3 m up, yawing left at 0.5 rad/s
    state = VehicleState(
        np.array([5.0, 1.0, 3.0]), np.array([2.0, 0.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 0.5])
    )
    msg = _through(sim, ctl, codec.odometry_message(1_230_000, state))
    assert (msg.frame_id, msg.child_frame_id) == (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD)
    assert msg.time_usec == 1_230_000
    np.testing.assert_allclose([msg.x, msg.y, msg.z], [1.0, 5.0, -3.0])
    np.testing.assert_allclose(msg.q, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)], atol=1e-7)
    np.testing.assert_allclose([msg.vx, msg.vy, msg.vz], [2.0, 0.0, 0.0], atol=1e-6)  # forward
    np.testing.assert_allclose([msg.rollspeed, msg.pitchspeed, msg.yawspeed], [0, 0, -0.5])
    assert math.isnan(msg.pose_covariance[0]) and math.isnan(msg.velocity_covariance[0])


def test_odometry_accepts_velocity_in_local_ned(sim, ctl):
    q = frames.state_to_ned(VehicleState.hover_at(np.zeros(3), yaw_rad=0.7)).quaternion
    msg = mav.MAVLink_odometry_message(
        10,
        mav.MAV_FRAME_LOCAL_NED,
        mav.MAV_FRAME_LOCAL_NED,
        0,
        0,
        -1,
        q.tolist(),
        1.0,
        2.0,
        0.5,
        0,
        0,
        0,
        [math.nan] * 21,
        [math.nan] * 21,
    )
    odo = codec.odometry_from_message(_through(sim, ctl, msg))
    np.testing.assert_allclose(odo.state.velocity_m_s, [2.0, 1.0, -0.5], atol=1e-7)
    assert odo.state.euler_rad[2] == pytest.approx(0.7, abs=1e-6)


@pytest.mark.parametrize(
    ("frame_id", "child", "q", "x", "match"),
    [
        (mav.MAV_FRAME_LOCAL_FRD, mav.MAV_FRAME_BODY_FRD, [1, 0, 0, 0], 0.0, "frame_id"),
        (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_FRD, [1, 0, 0, 0], 0.0, "child_frame_id"),
        (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, [0, 0, 0, 0], 0.0, "ODOMETRY.q"),
        (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, [1, 0, 0, 0], math.nan, "non-finite"),
    ],
)
def test_odometry_breaking_the_contract_raises(sim, ctl, frame_id, child, q, x, match):
    msg = mav.MAVLink_odometry_message(
        1, frame_id, child, x, 0, 0, q, 0, 0, 0, 0, 0, 0, [0.0] * 21, [0.0] * 21
    )
    with pytest.raises(LinkDecodeError, match=match):
        codec.odometry_from_message(_through(sim, ctl, msg))


def test_odometry_rejects_non_finite_state():
    state = VehicleState(np.array([math.inf, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="ODOMETRY"):
        codec.odometry_message(0, state)


@pytest.mark.parametrize("time_us", [-1, 2**64, 1.5, True])
def test_odometry_time_must_be_uint64(time_us):
    with pytest.raises((ValueError, TypeError), match="time_us"):
        codec.odometry_message(time_us, VehicleState.hover_at(np.zeros(3)))


def test_seconds_to_us():
    assert codec.seconds_to_us(0.07) == 70_000
    assert codec.seconds_to_us(19.99) == 19_990_000
    for bad in (-0.001, math.nan, math.inf):
        with pytest.raises(ValueError, match="time_s"):
            codec.seconds_to_us(bad)


def test_actuator_round_trip_and_flags(sim, ctl):
    rng = np.random.default_rng(12)
    for lockstep in (True, False):
        for armed in (True, False):
            fractions = rng.uniform(0, 1, 4)
            sent = codec.ActuatorControls(987_654_321, fractions, lockstep, armed)
            msg = _through(ctl, sim, codec.actuator_message(sent))
            assert bool(msg.flags & mav.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP) == lockstep
            assert bool(msg.mode & mav.MAV_MODE_FLAG_SAFETY_ARMED) == armed
            assert msg.mode & mav.MAV_MODE_FLAG_HIL_ENABLED
            assert list(msg.controls[4:]) == [0.0] * 12
            got = decode_message(msg)
            assert (got.time_us, got.lockstep, got.armed) == (987_654_321, lockstep, armed)
            np.testing.assert_allclose(got.rotor_fractions, fractions, atol=1e-7)


def test_rotor_fraction_helpers_are_inverse():
    thrusts = np.array([0.0, 1.0, 3.4335, 6.867])
    fractions = codec.rotor_fractions(thrusts, 6.867)
    assert fractions[-1] == 1.0
    np.testing.assert_allclose(codec.rotor_thrusts(fractions, 6.867), thrusts)


@pytest.mark.parametrize("bad", [[1.2, 0, 0, 0], [-0.1, 0, 0, 0], [math.nan, 0, 0, 0], [0.5] * 3])
def test_actuator_encode_rejects_bad_fractions(bad):
    with pytest.raises(ValueError, match="rotor_fractions"):
        codec.actuator_message(codec.ActuatorControls(0, np.array(bad), True))


def test_actuator_decode_rejects_out_of_range(sim, ctl):
    msg = mav.MAVLink_hil_actuator_controls_message(5, [1.5] + [0.0] * 15, 0, 0)
    with pytest.raises(LinkDecodeError, match=r"controls\[0..3\]"):
        codec.actuator_from_message(_through(ctl, sim, msg))


def test_internals_round_trip_and_layout(sim, ctl):
    command = Command(
        np.array([13.734, 0.12, -0.05, 0.003]),
        alpha=0.72,
        mpc_triggered=True,
        mpc_solve_ms=1.8,
        gains=(4.5, 0.8, 2.1),
    )
    sent = codec.ControllerInternals(40_000, command, controller_ms=2.25)
    msg = _through(ctl, sim, codec.internals_message(sent))
    assert msg.name in (codec.INTERNALS_NAME, codec.INTERNALS_NAME.encode())
    assert msg.array_id == codec.INTERNALS_ARRAY_ID and msg.time_usec == 40_000
    expected = dict(
        alpha=0.72,
        mpc_triggered=1.0,
        mpc_solve_ms=1.8,
        controller_ms=2.25,
        kp=4.5,
        ki=0.8,
        kd=2.1,
        u1_n=13.734,
        u2_nm=0.12,
        u3_nm=-0.05,
        u4_nm=0.003,
    )
    for i, name in enumerate(codec.INTERNALS_LAYOUT):
        assert msg.data[i] == pytest.approx(expected[name], rel=1e-6), name
    got = decode_message(msg)
    np.testing.assert_allclose(got.command.thrust_torque, command.thrust_torque, rtol=1e-6)
    assert got.command.mpc_triggered and got.controller_ms == pytest.approx(2.25)
    assert got.command.gains == pytest.approx((4.5, 0.8, 2.1), rel=1e-6)


def test_internals_carry_nan_for_not_applicable(sim, ctl):
    sent = codec.ControllerInternals(1, Command(np.array([13.7, 0, 0, 0])), controller_ms=0.1)
    got = decode_message(_through(ctl, sim, codec.internals_message(sent)))
    assert math.isnan(got.command.alpha) and all(math.isnan(g) for g in got.command.gains)
    assert not got.command.mpc_triggered


def test_internals_with_another_name_raise(sim, ctl):
    msg = mav.MAVLink_debug_float_array_message(1, b"OTHER", 1, [0.0] * 58)
    with pytest.raises(LinkDecodeError, match="DEBUG_FLOAT_ARRAY"):
        codec.internals_from_message(_through(ctl, sim, msg))


@pytest.mark.parametrize("kind", housekeeping.CONTROLLER_KINDS)
def test_heartbeat_names_the_controller(sim, ctl, kind):
    msg = housekeeping.heartbeat_message(codec.CONTROLLER, armed=True, controller_kind=kind)
    got = decode_message(_through(ctl, sim, msg))
    assert got.controller_kind == kind and got.armed
    assert (got.system_id, got.mav_type) == (1, mav.MAV_TYPE_QUADROTOR)


def test_heartbeat_of_the_simulator(sim, ctl):
    got = decode_message(_through(sim, ctl, housekeeping.heartbeat_message(codec.SIMULATOR)))
    assert got.controller_kind is None and not got.armed
    assert (got.system_id, got.mav_type, got.status) == (
        255,
        mav.MAV_TYPE_GCS,
        mav.MAV_STATE_ACTIVE,
    )


def test_heartbeat_bad_kind():
    with pytest.raises(ValueError, match="controller_kind"):
        housekeeping.heartbeat_message(codec.CONTROLLER, controller_kind="lqr")
    # someone else's controller with modes of its own (custom_mode 99): accepted, no kind named
    msg = mav.MAVLink_heartbeat_message(2, 8, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 99, 4, 3)
    assert housekeeping.heartbeat_from_message(msg).controller_kind is None


def test_timesync_exchange_gives_rtt_and_offset(sim, ctl):
    offset_ns = 5_000_000  # controller clock ahead by 5 ms
    t_send, one_way = 1_000_000_000, 300_000
    request = decode_message(_through(sim, ctl, housekeeping.timesync_request(t_send)))
    assert request.is_request
    reply_msg = housekeeping.timesync_response(request, t_send + one_way + offset_ns)
    reply = decode_message(_through(ctl, sim, reply_msg))
    assert not reply.is_request and reply.ts1_ns == t_send
    sample = housekeeping.timesync_sample(reply, t_send + 2 * one_way)
    assert sample.rtt_ns == 2 * one_way
    assert sample.offset_ns == pytest.approx(offset_ns)


def test_timesync_misuse_raises():
    with pytest.raises(ValueError, match="request"):
        housekeeping.timesync_response(housekeeping.Timesync(5, 1), 10)
    with pytest.raises(ValueError, match="response"):
        housekeeping.timesync_sample(housekeeping.Timesync(0, 1), 10)
    with pytest.raises(ValueError, match="future"):
        housekeeping.timesync_sample(housekeeping.Timesync(5, 100), 10)
    with pytest.raises(ValueError, match="> 0"):
        housekeeping.timesync_request(0)


def test_decode_message_rejects_other_types():
    with pytest.raises(LinkDecodeError, match="ATTITUDE"):
        decode_message(mav.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0))
