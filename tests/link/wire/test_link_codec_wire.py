"""The scalar hot-path codec equals the frames composition; known poses through real UDP bytes;
the DEBUG_FLOAT_ARRAY fast pack equals pymavlink's."""

import math

import numpy as np
import pytest

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, frames
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.udp import UdpSocket

WAIT_S = 1.0
LOOPBACK = ("127.0.0.1", 0)


def _random_states(n, seed=5):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield VehicleState(
            rng.normal(size=3) * 3,
            rng.normal(size=3) * 2,
            np.array(
                [rng.uniform(-1.2, 1.2), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)]
            ),
            rng.normal(size=3),
        )


def test_odometry_builder_equals_the_frames_composition():
    for state in _random_states(200):
        msg = codec.odometry_message(0, state)
        ned = frames.state_to_ned(state)
        velocity_frd = frames.world_to_body(ned.quaternion, ned.velocity_m_s)
        np.testing.assert_allclose([msg.x, msg.y, msg.z], ned.position_m, atol=1e-12)
        np.testing.assert_allclose(msg.q, ned.quaternion, atol=1e-12)
        np.testing.assert_allclose([msg.vx, msg.vy, msg.vz], velocity_frd, atol=1e-12)
        np.testing.assert_allclose(
            [msg.rollspeed, msg.pitchspeed, msg.yawspeed], ned.body_rates_rad_s, atol=1e-12
        )
        assert msg.q[0] >= 0.0


def test_odometry_reader_equals_the_frames_composition():
    for state in _random_states(200, seed=6):
        msg = codec.odometry_message(0, state)
        back = codec.odometry_from_message(msg).state
        q = frames.normalized_quaternion(msg.q)
        expected = frames.ned_to_state(
            frames.NedState(
                np.array([msg.x, msg.y, msg.z]),
                frames.body_to_world(q, [msg.vx, msg.vy, msg.vz]),
                q,
                np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed]),
            )
        )
        for name in ("position_m", "velocity_m_s", "euler_rad", "body_rates_rad_s"):
            np.testing.assert_allclose(
                getattr(back, name), getattr(expected, name), atol=1e-9, err_msg=name
            )


KNOWN_POSES = [
    # (euler phi, theta, psi), expected wire quaternion (w, x, y, z) in NED/FRD
    ((0.0, 0.0, 0.0), (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))),  # facing East
    ((0.0, 0.0, math.pi / 2), (1.0, 0.0, 0.0, 0.0)),  # facing North
    ((0.0, 0.0, math.pi), (math.sqrt(0.5), 0.0, 0.0, -math.sqrt(0.5))),  # facing West
]


@pytest.mark.parametrize(("euler", "quaternion"), KNOWN_POSES)
def test_known_poses_through_real_udp_bytes(euler, quaternion):
    state = VehicleState(
        np.array([1.0, 2.0, 3.0]),
        np.array([0.5, 0.0, 0.0]),
        np.array(euler),
        np.array([0.1, 0.2, 0.3]),
    )
    sim = MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id)
    ctl = MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
    with UdpSocket(LOOPBACK) as server, UdpSocket(LOOPBACK, remote=server.address) as client:
        assert client.send(sim.encode(codec.odometry_message(1_230_000, state)))
        data = server.recv(WAIT_S)
    (msg,) = ctl.parse(data)
    np.testing.assert_allclose(msg.q, quaternion, atol=1e-7)
    np.testing.assert_allclose([msg.x, msg.y, msg.z], [2.0, 1.0, -3.0])  # ENU -> NED
    np.testing.assert_allclose(
        [msg.rollspeed, msg.pitchspeed, msg.yawspeed], [0.1, -0.2, -0.3], rtol=1e-6
    )
    odo = codec.odometry_from_message(msg)
    assert odo.time_us == 1_230_000
    np.testing.assert_allclose(odo.state.position_m, state.position_m, atol=1e-6)
    np.testing.assert_allclose(odo.state.velocity_m_s, state.velocity_m_s, atol=1e-6)
    wrapped = [frames.wrap_angle(a) for a in euler]
    np.testing.assert_allclose(odo.state.euler_rad, wrapped, atol=1e-6)


def test_internals_packet_is_byte_for_byte_pymavlink():
    from pymavlink.dialects.v20 import common as mav

    from quadcosim.contract import Command

    for command in (
        Command(np.array([13.7, 0.1, -0.2, 0.0]), 0.7, True, 1.5, (4.5, 0.8, 2.1)),
        Command(np.zeros(4), 0.0, False, 0.0, (0.0, 0.0, 0.0)),
    ):
        fast = codec.internals_message(codec.ControllerInternals(40_000, command, 0.25))
        plain = mav.MAVLink_debug_float_array_message(
            fast.time_usec, fast._name_raw, fast.array_id, fast.data
        )
        ours, theirs = mav.MAVLink(None, 1, 1), mav.MAVLink(None, 1, 1)
        assert fast.pack(ours) == plain.pack(theirs)
