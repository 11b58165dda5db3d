"""The link items of the compiled reader's values (step_codec.read), by message id.

Each builder returns what the Python reader of its type (codec.odometry_from_message,
setpoints.setpoint_from_message, codec.actuator_from_message; DEBUG_FLOAT_ARRAY's QCS_CTRL is
codec.internals_of_values, which its reader ends with) returns for the same packet; the C has
already made every check that reader makes, so these only put the values into the codec's
dataclasses. The tests hold the two paths equal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import VehicleState
from quadcosim.link.wire import codec, setpoints


def odometry(time_us: int, values: Sequence[float]) -> codec.Odometry:
    """values: position (3) [m], velocity (3) [m/s], Euler angles (3) [rad], body rates (3)
    [rad/s]; world ENU, body FLU."""
    state = np.array(values[:12])
    return codec.Odometry(time_us, VehicleState(state[0:3], state[3:6], state[6:9], state[9:12]))


def setpoint(time_ms: int, values: Sequence[float]) -> setpoints.Setpoint:
    """values: time [s], position (3), velocity (3), acceleration (3), yaw, yaw rate (ENU)."""
    row = np.array(values[1:10])
    return setpoints.Setpoint(values[0], row[0:3], row[3:6], row[6:9], values[10], values[11])


def actuator(time_us: int, values: Sequence[float]) -> codec.ActuatorControls:
    """values: the 4 rotor fractions f_i / f_max, the LOCKSTEP flag, the armed bit (1 or 0)."""
    return codec.ActuatorControls(
        time_us=time_us,
        rotor_fractions=np.array(values[:4]),
        lockstep=bool(values[4]),
        armed=bool(values[5]),
    )


READERS: dict[int, tuple[str, Callable[[int, Sequence[float]], object]]] = {
    mav.MAVLINK_MSG_ID_ODOMETRY: ("ODOMETRY", odometry),
    mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: ("SET_POSITION_TARGET_LOCAL_NED", setpoint),
    mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS: ("HIL_ACTUATOR_CONTROLS", actuator),
    mav.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY: ("DEBUG_FLOAT_ARRAY", codec.internals_of_values),
}
"""Message id -> (its name, the builder of its item)."""
