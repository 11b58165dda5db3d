"""Reference rows through real MAVLink 2 bytes: the preview round trip, NED fields, the
ignore mask, validation (link/wire/setpoints.py)."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ReferencePreview
from quadcosim.link.wire import codec, setpoints
from quadcosim.link.wire.codec import LinkDecodeError
from quadcosim.link.wire.endpoint import decode_message
from quadcosim.units import MS_PER_S

F32_ATOL = 1e-5  # a few float32 ulps at the magnitudes used here


def _through(sender, receiver, msg):
    """msg packed by sender, parsed by receiver: the one parsed pymavlink message."""
    parsed = receiver.parse(sender.encode(msg))
    assert len(parsed) == 1, receiver.counters
    return parsed[0]


def _figure8_preview(n_rows, t0_s=1.23, ts_s=0.010):
    t = t0_s + ts_s * np.arange(n_rows)
    pos = np.stack([2 * np.sin(0.5 * t), 2 * np.sin(t), 1.0 + 0.3 * np.sin(0.5 * t)], axis=1)
    vel = np.stack([np.cos(0.5 * t), 2 * np.cos(t), 0.15 * np.cos(0.5 * t)], axis=1)
    acc = np.stack([-0.5 * np.sin(0.5 * t), -2 * np.sin(t), -0.075 * np.sin(0.5 * t)], axis=1)
    return ReferencePreview(t, pos, vel, acc, 0.1 * t, np.full(n_rows, 0.1))


def test_setpoint_preview_round_trip(sim, ctl):
    preview = _figure8_preview(20)
    rows = []
    for row in setpoints.setpoints_from_preview(preview):
        msg = _through(sim, ctl, setpoints.setpoint_message(row, codec.CONTROLLER))
        assert msg.time_boot_ms == round(row.time_s * MS_PER_S)
        assert (msg.target_system, msg.target_component) == (1, 1)
        assert msg.coordinate_frame == mav.MAV_FRAME_LOCAL_NED and msg.type_mask == 0
        rows.append(decode_message(msg))
    back = setpoints.preview_from_setpoints(rows)
    np.testing.assert_allclose(back.time_s, preview.time_s, atol=5e-4)  # 1 ms resolution
    for name in ("position_m", "velocity_m_s", "acceleration_m_s2", "yaw_rad", "yaw_rate_rad_s"):
        np.testing.assert_allclose(
            getattr(back, name), getattr(preview, name), atol=F32_ATOL, err_msg=name
        )


def test_setpoint_wire_fields_are_ned(sim, ctl):
    row = setpoints.Setpoint(
        2.5,
        np.array([1.0, 2.0, 3.0]),
        np.array([0.1, 0.2, 0.3]),
        np.array([-1.0, -2.0, -3.0]),
        0.0,
        0.25,
    )
    msg = _through(sim, ctl, setpoints.setpoint_message(row, codec.CONTROLLER))
    assert msg.time_boot_ms == 2500
    np.testing.assert_allclose([msg.x, msg.y, msg.z], [2.0, 1.0, -3.0])
    np.testing.assert_allclose([msg.vx, msg.vy, msg.vz], [0.2, 0.1, -0.3], atol=1e-7)
    np.testing.assert_allclose([msg.afx, msg.afy, msg.afz], [-2.0, -1.0, 3.0])
    assert msg.yaw == pytest.approx(math.pi / 2, abs=1e-6)  # facing East
    assert msg.yaw_rate == pytest.approx(-0.25)


def test_setpoint_ignored_fields_become_nan(sim, ctl):
    mask = (
        mav.POSITION_TARGET_TYPEMASK_AX_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    )
    msg = mav.MAVLink_set_position_target_local_ned_message(
        100, 1, 1, mav.MAV_FRAME_LOCAL_NED, mask, 1, 2, -3, 0, 0, 0, 9, 9, 9, 9, 0.5
    )
    row = setpoints.setpoint_from_message(_through(sim, ctl, msg))
    np.testing.assert_array_equal(row.position_m, [2.0, 1.0, 3.0])
    assert np.all(np.isnan(row.acceleration_m_s2)) and math.isnan(row.yaw_rad)
    assert row.yaw_rate_rad_s == -0.5


@pytest.mark.parametrize(
    ("frame", "mask", "x", "match"),
    [
        (mav.MAV_FRAME_BODY_NED, 0, 0.0, "coordinate_frame"),
        (mav.MAV_FRAME_LOCAL_NED, mav.POSITION_TARGET_TYPEMASK_FORCE_SET, 0.0, "force"),
        (mav.MAV_FRAME_LOCAL_NED, 0, math.nan, r"\.x is nan"),
    ],
)
def test_setpoint_breaking_the_contract_raises(sim, ctl, frame, mask, x, match):
    msg = mav.MAVLink_set_position_target_local_ned_message(
        100, 1, 1, frame, mask, x, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    with pytest.raises(LinkDecodeError, match=match):
        setpoints.setpoint_from_message(_through(sim, ctl, msg))


def test_setpoint_time_limits():
    row = setpoints.Setpoint(5e6, np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 0.0)
    with pytest.raises(ValueError, match="time_boot_ms"):
        setpoints.setpoint_message(row, codec.CONTROLLER)
    with pytest.raises(ValueError, match="at least one row"):
        setpoints.preview_from_setpoints([])
