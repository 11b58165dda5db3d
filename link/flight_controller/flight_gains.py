"""A gain changed in a real-time flight, on the controller's side (docs/mavlink.md §4).

The simulator forwards a ground station's PARAM_SET of one of gain_messages.IN_FLIGHT_GAINS;
a controller with a position PID (pid, parallel) takes it at once and answers PARAM_VALUE with
the new value; any other PARAM_SET gets a STATUSTEXT saying why not (the simulator then tells
the ground station the value is unchanged). Each flight starts from the configured gains.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Controller
from quadcosim.controller.position_loop import PositionLoop
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.gain_messages import IN_FLIGHT_GAINS, gain_value_message


def position_loop_of(controller: Controller) -> PositionLoop | None:
    """The position PID a controller flies with (its own, or its PID half's); None: none."""
    for owner in (controller, getattr(controller, "pid", None)):
        loop = getattr(owner, "position", None)
        if isinstance(loop, PositionLoop):
            return loop
    return None


def set_gain(controller: Controller, name: str, value: float) -> list[mav.MAVLink_message]:
    """Apply a forwarded PARAM_SET: PARAM_VALUE with the new value, or a STATUSTEXT why not."""
    loop = position_loop_of(controller)
    if name not in IN_FLIGHT_GAINS:
        why = f"not a gain changed in flight (those are {', '.join(IN_FLIGHT_GAINS)})"
    elif loop is None:
        why = "this controller has no position PID"
    elif not (math.isfinite(value) and value >= 0.0):
        why = f"a gain must be finite and >= 0, got {value!r}"
    else:
        loop.set_k0(IN_FLIGHT_GAINS[name], value)
        return [gain_value_message(name, value)]
    return session_messages.statustext_messages(
        mav.MAV_SEVERITY_WARNING, f"PARAM_SET {name} refused: {why}"
    )


def restore_gains(controller: Controller) -> None:
    """The configured gains again, for a new flight."""
    if (loop := position_loop_of(controller)) is not None:
        loop.restore_k0()
