"""TlogWriter output read back with pymavlink's own tlog reader (mavutil)."""

import struct

import numpy as np
import pytest
from pymavlink import mavutil

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, housekeeping
from quadcosim.link.wire.endpoint import MavlinkEndpoint
from quadcosim.link.wire.signing import SigningConfig
from quadcosim.link.wire.tlog import TlogWriter
from quadcosim.units import US_PER_S

START_US = 1_700_000_000_000_000  # 2023-11-14, a plausible wall-clock stamp
STEP_US = 10_000


def _read_all(path):
    log = mavutil.mavlink_connection(str(path))
    messages = []
    while (msg := log.recv_match()) is not None:
        messages.append(msg)
    log.close()
    return messages


def _fake_clock():
    ticks = iter(range(START_US, START_US + 1000 * STEP_US, STEP_US))
    return lambda: next(ticks)


def _fly_three_steps(sim, ctl):
    for k in range(3):
        state = VehicleState.hover_at(np.array([0.0, 0.0, 1.0 + 0.1 * k]))
        ctl.decode(sim.encode(codec.odometry_message(k * STEP_US, state)))
        reply = codec.ActuatorControls(k * STEP_US, np.full(4, 0.5), lockstep=True)
        sim.decode(ctl.encode(codec.actuator_message(reply)))


def test_recorded_run_reads_back_with_mavutil(tmp_path):
    path = tmp_path / "run.tlog"
    with TlogWriter(path, clock_us=_fake_clock()) as tlog:
        sim = MavlinkEndpoint(codec.SIMULATOR, codec.CONTROLLER.system_id, recorder=tlog)
        ctl = MavlinkEndpoint(codec.CONTROLLER, codec.SIMULATOR.system_id)
        sim.encode(housekeeping.heartbeat_message(codec.SIMULATOR))
        _fly_three_steps(sim, ctl)
    assert tlog.records_written == 7
    messages = _read_all(path)
    assert [m.get_type() for m in messages] == ["HEARTBEAT"] + [
        "ODOMETRY",
        "HIL_ACTUATOR_CONTROLS",
    ] * 3
    stamps = [m._timestamp for m in messages]
    np.testing.assert_allclose(stamps, (START_US + STEP_US * np.arange(7)) / US_PER_S, atol=1e-6)
    odometry = [m for m in messages if m.get_type() == "ODOMETRY"]
    np.testing.assert_allclose([m.z for m in odometry], [-1.0, -1.1, -1.2], atol=1e-6)
    actuators = [m for m in messages if m.get_type() == "HIL_ACTUATOR_CONTROLS"]
    assert [m.time_usec for m in actuators] == [0, STEP_US, 2 * STEP_US]
    assert {m.get_srcSystem() for m in actuators} == {codec.CONTROLLER.system_id}


def test_signed_packets_are_readable(tmp_path):
    path = tmp_path / "signed.tlog"
    key = bytes(range(32))
    with TlogWriter(path, clock_us=_fake_clock()) as tlog:
        sim = MavlinkEndpoint(codec.SIMULATOR, 1, signing=SigningConfig(key), recorder=tlog)
        ctl = MavlinkEndpoint(codec.CONTROLLER, 255, signing=SigningConfig(key), recorder=tlog)
        _fly_three_steps(sim, ctl)
    # each packet is recorded by its sender and again by its receiver
    assert [m.get_type() for m in _read_all(path)] == [
        *"ODOMETRY ODOMETRY HIL_ACTUATOR_CONTROLS HIL_ACTUATOR_CONTROLS".split(),
    ] * 3


def test_record_layout_is_big_endian_microseconds_then_packet(tmp_path):
    path = tmp_path / "one.tlog"
    packet = MavlinkEndpoint(codec.SIMULATOR).encode(
        housekeeping.heartbeat_message(codec.SIMULATOR)
    )
    with TlogWriter(path) as tlog:
        tlog.record(packet, time_us=START_US)
    raw = path.read_bytes()
    assert struct.unpack(">Q", raw[:8])[0] == START_US
    assert raw[8:] == packet


def test_misuse(tmp_path):
    tlog = TlogWriter(tmp_path / "sub" / "x.tlog")
    with pytest.raises(RuntimeError, match="not open"):
        tlog.record(b"\xfd", time_us=1)
    tlog.open()
    with pytest.raises(RuntimeError, match="already open"):
        tlog.open()
    with pytest.raises(ValueError, match="timestamp"):
        tlog.record(b"\xfd", time_us=-1)
    tlog.close()
    tlog.close()
    assert (tmp_path / "sub" / "x.tlog").exists()
