"""A gain changed in flight on the control link: PARAM_SET (simulator -> controller) and the
controller's PARAM_VALUE answer (docs/mavlink.md §4, "Gains in flight").

The simulator forwards a ground station's PARAM_SET in a real-time flight; the controller
answers one PARAM_VALUE with the value in effect (the new one, or the unchanged one with a
STATUSTEXT saying why). On this link PARAM_VALUE is not indexed (param_count 0, index 65535).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from quadcosim.link.wire.codec import Identity, LinkDecodeError

NOT_INDEXED = 65535


@dataclass(frozen=True, slots=True)
class GainUpdate:
    """name (<= 16 characters) and value of a PARAM_SET (answer False) or PARAM_VALUE (True)."""

    name: str
    value: float
    answer: bool


def gain_from_message(msg: mav.MAVLink_message) -> GainUpdate:
    """The GainUpdate of a PARAM_SET or PARAM_VALUE; LinkDecodeError for a non-finite value."""
    value = float(msg.param_value)
    if not math.isfinite(value):
        raise LinkDecodeError(f"{msg.get_type()} {msg.param_id!r} = {value!r} is not finite")
    return GainUpdate(str(msg.param_id).rstrip("\x00"), value, msg.get_type() == "PARAM_VALUE")


def gain_set_message(name: str, value: float, target: Identity) -> mav.MAVLink_param_set_message:
    return mav.MAVLink_param_set_message(
        target.system_id, target.component_id, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32
    )


def gain_value_message(name: str, value: float) -> mav.MAVLink_param_value_message:
    return mav.MAVLink_param_value_message(
        name.encode(), value, mav.MAV_PARAM_TYPE_REAL32, 0, NOT_INDEXED
    )
