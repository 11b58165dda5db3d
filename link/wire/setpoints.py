"""The reference preview on the wire: SET_POSITION_TARGET_LOCAL_NED rows (common dialect).

The simulator sends each row of the preview once, ahead of the step that needs it; the
controller rebuilds the preview from the rows it holds (docs/mavlink.md §4). Pure functions,
like codec.py: a builder returns a pymavlink message, a reader raises LinkDecodeError (a
ValueError) when the content breaks the contract. Rows are in the plant's world frame (ENU)
here and NED on the wire.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import ReferencePreview
from quadcosim.link.wire import frames, step_codec
from quadcosim.link.wire.codec import (
    UINT32_MAX,
    Identity,
    LinkDecodeError,
    check_float32_fields,
    seconds_to_us,
    uint_field,
)
from quadcosim.link.wire.step_packets import LAYOUTS, WireMessage, wire_message
from quadcosim.units import MS_PER_S, US_PER_MS

SETPOINT_TYPE_MASK = 0
"""Every field of SET_POSITION_TARGET_LOCAL_NED is used; afx..afz are accelerations."""
_LAYOUT = LAYOUTS[mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED]


@dataclass(frozen=True, slots=True)
class Setpoint:
    """One reference row in the plant's world frame (ENU), for simulation time time_s [s].

    position_m, velocity_m_s, acceleration_m_s2: (3,); yaw_rad, yaw_rate_rad_s: ENU heading
    (0 = East, counter-clockwise positive). Fields the sender marked ignored are NaN.
    """

    time_s: float
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    yaw_rad: float
    yaw_rate_rad_s: float


def setpoint_message(
    setpoint: Setpoint, target: Identity
) -> mav.MAVLink_set_position_target_local_ned_message:
    """SET_POSITION_TARGET_LOCAL_NED for one row; time_boot_ms = the time the row is for."""
    return mav.MAVLink_set_position_target_local_ned_message(*_setpoint_args(setpoint, target))


def setpoint_wire(setpoint: Setpoint, target: Identity, *, compiled: bool = True) -> WireMessage:
    """setpoint_message's SET_POSITION_TARGET_LOCAL_NED, packed without a pymavlink object: by
    the compiled codec (step_codec) when loaded and compiled, else (and wherever it declines,
    so that the errors are Python's) by Python."""
    if compiled:
        row = (
            float(setpoint.time_s),
            *setpoint.position_m.tolist(),
            *setpoint.velocity_m_s.tolist(),
            *setpoint.acceleration_m_s2.tolist(),
            float(setpoint.yaw_rad),
            float(setpoint.yaw_rate_rad_s),
        )
        payload = step_codec.setpoint_payload(row, target.system_id, target.component_id)
        if payload is not None:
            return WireMessage(_LAYOUT, payload)
    return wire_message(
        mav.MAVLink_set_position_target_local_ned_message, _setpoint_args(setpoint, target)
    )


def _setpoint_args(setpoint: Setpoint, target: Identity) -> tuple:
    time_ms = round(seconds_to_us(setpoint.time_s) / US_PER_MS)
    x, y, z = setpoint.position_m.tolist()
    vx, vy, vz = setpoint.velocity_m_s.tolist()
    ax, ay, az = setpoint.acceleration_m_s2.tolist()
    yaw = frames.yaw_enu_to_ned(setpoint.yaw_rad)
    yaw_rate = -float(setpoint.yaw_rate_rad_s)
    wire = (y, x, -z, vy, vx, -vz, ay, ax, -az, yaw, yaw_rate)  # ENU -> NED
    check_float32_fields("SET_POSITION_TARGET_LOCAL_NED", wire)
    return (
        uint_field("time_boot_ms", time_ms, UINT32_MAX),
        target.system_id,
        target.component_id,
        mav.MAV_FRAME_LOCAL_NED,
        SETPOINT_TYPE_MASK,
        *wire,
    )


_IGNORE_BITS = (
    (mav.POSITION_TARGET_TYPEMASK_X_IGNORE, "x"),
    (mav.POSITION_TARGET_TYPEMASK_Y_IGNORE, "y"),
    (mav.POSITION_TARGET_TYPEMASK_Z_IGNORE, "z"),
    (mav.POSITION_TARGET_TYPEMASK_VX_IGNORE, "vx"),
    (mav.POSITION_TARGET_TYPEMASK_VY_IGNORE, "vy"),
    (mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE, "vz"),
    (mav.POSITION_TARGET_TYPEMASK_AX_IGNORE, "afx"),
    (mav.POSITION_TARGET_TYPEMASK_AY_IGNORE, "afy"),
    (mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE, "afz"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE, "yaw"),
    (mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE, "yaw_rate"),
)
_SETPOINT_FIELDS = operator.attrgetter(*(name for _, name in _IGNORE_BITS))
"""msg -> the tuple of the fields _IGNORE_BITS names, in its order."""


def setpoint_from_message(msg: mav.MAVLink_set_position_target_local_ned_message) -> Setpoint:
    """Setpoint (world ENU) from SET_POSITION_TARGET_LOCAL_NED; ignored fields become NaN."""
    if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
        raise LinkDecodeError(
            "SET_POSITION_TARGET_LOCAL_NED.coordinate_frame must be "
            f"MAV_FRAME_LOCAL_NED, got {msg.coordinate_frame}"
        )
    mask = msg.type_mask
    if mask & mav.POSITION_TARGET_TYPEMASK_FORCE_SET:
        raise LinkDecodeError(
            "SET_POSITION_TARGET_LOCAL_NED: force setpoints (type_mask bit 10) "
            f"are not supported, type_mask = {mask}"
        )
    fields = _SETPOINT_FIELDS(msg)
    if mask:
        fields = tuple(
            math.nan if mask & bit else v for (bit, _), v in zip(_IGNORE_BITS, fields, strict=True)
        )
    for (bit, name), value in zip(_IGNORE_BITS, fields, strict=True):
        if not (mask & bit or math.isfinite(value)):
            raise LinkDecodeError(f"SET_POSITION_TARGET_LOCAL_NED.{name} is {value}")
    n, e, d, vn, ve, vd, an, ae, ad, yaw, yaw_rate = fields
    return Setpoint(
        time_s=msg.time_boot_ms / MS_PER_S,
        position_m=np.array([e, n, -d]),
        velocity_m_s=np.array([ve, vn, -vd]),
        acceleration_m_s2=np.array([ae, an, -ad]),
        yaw_rad=frames.yaw_ned_to_enu(yaw),
        yaw_rate_rad_s=-yaw_rate,
    )


def setpoint_of_row(preview: ReferencePreview, index: int) -> Setpoint:
    """Row `index` of a reference preview as a Setpoint."""
    return Setpoint(
        float(preview.time_s[index]),
        preview.position_m[index],
        preview.velocity_m_s[index],
        preview.acceleration_m_s2[index],
        float(preview.yaw_rad[index]),
        float(preview.yaw_rate_rad_s[index]),
    )


def setpoints_from_preview(preview: ReferencePreview) -> list[Setpoint]:
    """The rows of a reference preview, one Setpoint each (row 0 first)."""
    return [setpoint_of_row(preview, i) for i in range(len(preview))]


def preview_from_setpoints(rows: Sequence[Setpoint]) -> ReferencePreview:
    """A reference preview from setpoint rows, in the order given (row 0 = current step)."""
    if not rows:
        raise ValueError("preview_from_setpoints needs at least one row, got none")
    return ReferencePreview(
        time_s=np.array([r.time_s for r in rows]),
        position_m=np.array([r.position_m for r in rows], dtype=float),
        velocity_m_s=np.array([r.velocity_m_s for r in rows], dtype=float),
        acceleration_m_s2=np.array([r.acceleration_m_s2 for r in rows], dtype=float),
        yaw_rad=np.array([r.yaw_rad for r in rows]),
        yaw_rate_rad_s=np.array([r.yaw_rate_rad_s for r in rows]),
    )
