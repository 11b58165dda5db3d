"""Gains changed in a real-time flight, on the controller's side (docs/mavlink.md §4).

The simulator forwards a ground station's PARAM_SET of a controller parameter (the names of
link/wire/parameters.py's table that read the ControllerConfig); FlightGains applies it with
controller/retune.py from the controller's next step on and answers PARAM_VALUE with the new
value. A change the controller cannot make (a horizon, a part it does not have, a value out of
range, a lockstep flight) is answered with a STATUSTEXT saying why and PARAM_VALUE with the
value unchanged. Each flight starts from the configured gains.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from quadcosim.contract import Controller
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.retune import FixedInFlight, fixed_reason, read_field, retune, with_field
from quadcosim.link.wire import session_messages
from quadcosim.link.wire.gain_messages import gain_value_message
from quadcosim.link.wire.parameters import config_field, param_index, vehicle_parameters

LOCKSTEP_REFUSAL = "a lockstep flight stays reproducible"


class FlightGains:
    """The gains of a controller process's controller, built from `config`: as configured,
    and as the flight has changed them (config)."""

    def __init__(self, controller: Controller, config: ControllerConfig) -> None:
        self.controller = controller
        self.configured = config
        self.config = config

    def set(self, name: str, value: float, lockstep: bool = False) -> list[mav.MAVLink_message]:
        """A forwarded PARAM_SET: PARAM_VALUE with the new value, or a STATUSTEXT why not and
        PARAM_VALUE with the value unchanged (no such parameter: the STATUSTEXT alone)."""
        parameters = vehicle_parameters(self.config, None)
        index = param_index(parameters, name, -1)
        if index is None:
            return self._refused(name, None, "no such controller parameter")
        parameter = parameters[index]
        if lockstep:
            return self._refused(name, parameter.value, LOCKSTEP_REFUSAL)
        field = config_field(parameter.source)
        if field is None:
            return self._refused(name, parameter.value, "not a controller parameter")
        path, component = field
        why = fixed_reason(path)  # before building the new config: its checks would say less
        if why is not None:
            return self._refused(name, parameter.value, why)
        try:
            new = with_field(
                self.config, path, _replaced(read_field(self.config, path), component, value)
            )
            retune(self.controller, self.config, new)
        except (FixedInFlight, ValueError, TypeError) as error:
            return self._refused(name, parameter.value, str(error))
        self.config = new
        return [gain_value_message(name, value)]

    def restore(self) -> None:
        """The configured gains again, for a new flight."""
        if self.config != self.configured:
            retune(self.controller, self.config, self.configured)
            self.config = self.configured

    @staticmethod
    def _refused(name: str, old: float | None, why: str) -> list[mav.MAVLink_message]:
        messages = list(
            session_messages.statustext_messages(
                mav.MAV_SEVERITY_WARNING, f"PARAM_SET {name} refused: {why}"
            )
        )
        return messages if old is None else [*messages, gain_value_message(name, old)]


def _replaced(current: object, component: int | None, value: float) -> object:
    """The field's new value: value, in its type (a tuple: with component `component` set)."""
    if component is None:
        if isinstance(current, bool) or isinstance(current, int):
            if value != int(value):
                raise ValueError(f"an integer parameter, got {value!r}")
            return type(current)(int(value))
        return float(value)
    items = list(current)  # type: ignore[call-overload]
    items[component] = float(value)
    return tuple(items)
