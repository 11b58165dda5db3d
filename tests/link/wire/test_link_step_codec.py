"""step_codec: the compiled step codec reads and builds what the Python reference does, declines
what the reference rejects (which then raises or counts as without the C), and a machine
without a C compiler runs the reference after a one-line notice."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Command, VehicleState
from quadcosim.link.wire import codec, setpoints, step_codec, timing_message
from quadcosim.link.wire.endpoint import MavlinkEndpoint

NAN = math.nan


@pytest.fixture(scope="module")
def library():
    library = step_codec.load_library()
    assert library is not None  # this machine has a C compiler: the C path is the one tested
    return library


def _sender():
    return mav.MAVLink(None, codec.SIMULATOR.system_id, codec.SIMULATOR.component_id)


def _both(packet):
    """Items and counters of the compiled and the Python endpoint for one datagram."""
    out = []
    for compiled in (True, False):
        endpoint = MavlinkEndpoint(codec.CONTROLLER, None, compiled=compiled)
        items = endpoint.decode(packet)
        out.append((repr(items), endpoint.counters.as_dict()))
    return out


def _states(rng, count):
    """Random states with angles beyond ±pi, near the pitch singularity and tiny values."""
    for k in range(count):
        euler = rng.uniform(-4.0, 4.0, 3)
        if k % 5 == 0:
            euler[1] = math.copysign(math.pi / 2, euler[1]) - rng.uniform(0, 1e-7)
        scale = 10.0 ** rng.integers(-30, 4)
        yield VehicleState(
            rng.normal(size=3) * scale, rng.normal(size=3) * scale, euler, rng.normal(size=3)
        )


def test_odometry_of_random_states_reads_to_the_same_values_both_ways(library):
    rng, sender = np.random.default_rng(7), _sender()
    for k, state in enumerate(_states(rng, 300)):
        wire = codec.odometry_wire(k, state)
        assert wire.payload == codec.odometry_wire(k, state, compiled=False).payload
        packet = MavlinkEndpoint(codec.SIMULATOR).encode(wire)
        assert packet == codec.odometry_message(k, state).pack(sender)
        assert step_codec.read(packet) is not None
        compiled, python = _both(packet)
        assert compiled == python and compiled[1]["packets_accepted"] == 1


def _spoiled_odometry(**fields):
    values = dict(
        time_usec=5, frame_id=mav.MAV_FRAME_LOCAL_NED, child_frame_id=mav.MAV_FRAME_BODY_FRD,
        x=1.0, y=2.0, z=3.0, q=[1.0, 0.0, 0.0, 0.0], vx=0.1, vy=0.2, vz=0.3, rollspeed=0.0,
        pitchspeed=0.0, yawspeed=0.0, pose_covariance=[NAN] + [0.0] * 20,
        velocity_covariance=[NAN] + [0.0] * 20, reset_counter=0, estimator_type=6, quality=100,
    )  # fmt: skip
    values.update(fields)
    return mav.MAVLink_odometry_message(**values)


def _setpoint(**fields):
    values = dict(
        time_boot_ms=20, target_system=1, target_component=1,
        coordinate_frame=mav.MAV_FRAME_LOCAL_NED, type_mask=0, x=1.0, y=2.0, z=-3.0, vx=0.0,
        vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=0.5, yaw_rate=0.0,
    )  # fmt: skip
    values.update(fields)
    return mav.MAVLink_set_position_target_local_ned_message(**values)


def _actuator(controls):
    return mav.MAVLink_hil_actuator_controls_message(5, [*controls, *[0.0] * 12], 160, 1)


def _debug(name, array_id):
    return mav.MAVLink_debug_float_array_message(5, name, array_id, [0.5] * 58)


PLAIN = [
    _spoiled_odometry(),
    _spoiled_odometry(child_frame_id=mav.MAV_FRAME_LOCAL_NED),  # velocity unrotated
    _setpoint(),
    _actuator([0.2, 0.4, 0.6, 1.0]),
    _debug(b"QCS_CTRL", 1),
]
DECLINED = [  # the reference raises (counted invalid_content) or reads what the C does not
    _spoiled_odometry(frame_id=mav.MAV_FRAME_BODY_FRD),
    _spoiled_odometry(child_frame_id=7),
    _spoiled_odometry(q=[0.0, 0.0, 0.0, 0.0]),
    _spoiled_odometry(x=math.inf),
    _spoiled_odometry(vz=NAN),
    _setpoint(type_mask=mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE),
    _setpoint(type_mask=mav.POSITION_TARGET_TYPEMASK_FORCE_SET),
    _setpoint(coordinate_frame=mav.MAV_FRAME_BODY_FRD),
    _setpoint(yaw=math.inf),
    _actuator([0.2, 1.5, 0.0, 0.0]),
    _actuator([NAN, 0.0, 0.0, 0.0]),
    _debug(b"QCS_CTRL", 2),
    _debug(b"QCS_CTRLX", 1),
    _debug(timing_message.TIMING_NAME.encode(), timing_message.TIMING_ARRAY_ID),
]


@pytest.mark.parametrize("message", PLAIN + DECLINED, ids=lambda m: m.get_type())
def test_content_the_c_declines_is_read_by_the_reference_as_without_it(message, library):
    packet = message.pack(_sender())
    compiled, python = _both(packet)
    assert compiled == python  # the same items (or none) and the same counters
    assert (step_codec.read(packet) is not None) == (message in PLAIN)


def test_a_setpoint_for_another_system_is_counted_as_without_the_c(library):
    packet = _setpoint(target_system=9).pack(_sender())
    compiled, python = _both(packet)
    assert compiled == python and compiled[1]["wrong_target"] == 1
    assert step_codec.read(packet)[2] == 9  # the C read it; the screen dropped it


def _raised(build):
    try:
        build()
    except (ValueError, TypeError) as error:
        return type(error), str(error)
    return None


@pytest.mark.parametrize(
    "build",
    [
        lambda c: codec.odometry_wire(0, VehicleState.hover_at(np.array([1e39, 0, 0])), compiled=c),
        lambda c: codec.odometry_wire(-1, VehicleState.hover_at(np.zeros(3)), compiled=c),
        lambda c: codec.odometry_wire(1.0, VehicleState.hover_at(np.zeros(3)), compiled=c),
        lambda c: codec.actuator_wire(
            codec.ActuatorControls(0, np.array([0.5, 1.1, 0.5, 0.5]), True), compiled=c
        ),
        lambda c: codec.actuator_wire(codec.ActuatorControls(0, np.ones(3), True), compiled=c),
        lambda c: codec.internals_wire(
            codec.ControllerInternals(0, Command(np.array([1e39, 0, 0, 0])), 0.1), compiled=c
        ),
        lambda c: setpoints.setpoint_wire(
            setpoints.Setpoint(-0.01, np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0),
            codec.CONTROLLER,
            compiled=c,
        ),
        lambda c: setpoints.setpoint_wire(
            setpoints.Setpoint(0.0, np.zeros(3), np.zeros(3), np.zeros(3), math.inf, 0.0),
            codec.CONTROLLER,
            compiled=c,
        ),
    ],
)
def test_a_value_that_does_not_fit_raises_as_the_reference_raises(build, library):
    raised = _raised(lambda: build(True))
    assert raised is not None and raised == _raised(lambda: build(False))


def test_the_crc_is_mavlinks(library):
    data = bytes(range(40))
    assert step_codec.crc(data, 91) == mav.x25crc(data + bytes([91])).crc


def test_no_compiler_runs_the_reference_after_a_one_line_notice(monkeypatch, capsys, tmp_path):
    state = VehicleState.hover_at(np.ones(3))
    expected = codec.odometry_wire(3, state, compiled=False).payload
    monkeypatch.setenv("CC", str(tmp_path / "nonexistent-cc"))
    step_codec.load_library.cache_clear()
    try:
        capsys.readouterr()
        assert step_codec.load_library() is None and step_codec.load_library() is None
        assert codec.odometry_wire(3, state).payload == expected
        notice = capsys.readouterr().err.strip().splitlines()
        monkeypatch.setenv(step_codec.CODEC_ENV_VAR, step_codec.PYTHON_CODEC)
        step_codec.load_library.cache_clear()
        assert step_codec.load_library() is None
        assert capsys.readouterr().err == ""  # asked for: no notice
    finally:
        step_codec.load_library.cache_clear()
    assert len(notice) == 1 and notice[0].startswith("quadcosim: the compiled link codec")
    assert "nonexistent-cc" in notice[0]
