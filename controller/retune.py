"""Gains changed in a real-time flight: a built controller retuned to a new ControllerConfig.

What may change in flight (IN_FLIGHT) is what changes no size and no schedule: the position
PID's gains and its integral and vertical limits, the attitude loop's natural frequencies and
damping, the event trigger's threshold, the MPC's weights (the QP's P and q terms are built again
and the solver updated in place, mpc.LinearMpc.retune; the cascade's outer model follows its
attitude gains) and the offset-free observer's time constant. The rest is fixed for the flight
(FIXED_IN_FLIGHT says why). A controller refuses a change to a part it does not have. The
change takes effect at the controller's next step. docs/mavlink.md §4, "Gains in flight".
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from quadcosim.contract import Controller
from quadcosim.controller.attitude import AttitudeLoop
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.event_trigger import EventTrigger
from quadcosim.controller.position_loop import PositionLoop

PARTS = {
    "position_pid": "position PID",
    "attitude": "attitude loop",
    "mpc": "MPC",
    "trigger": "event trigger",
    "offset_free": "disturbance observer (offset-free MPC)",
}
"""The config sections a change may touch -> the controller part that uses it."""
IN_FLIGHT = frozenset(
    {
        "position_pid.kp_1_s2",
        "position_pid.ki_1_s3",
        "position_pid.kd_1_s",
        "position_pid.integral_limit_m_s2",
        "position_pid.max_vertical_accel_m_s2",
        "attitude.natural_frequency_rad_s",
        "attitude.damping_ratio",
        "mpc.q_position",
        "mpc.q_angle",
        "mpc.q_velocity",
        "mpc.q_angle_rate",
        "mpc.r_increment",
        "trigger.delta_m",
        "trigger.sigma",
        "offset_free.observer_time_constant_s",
    }
)
"""ControllerConfig fields (dotted) a real-time flight may change."""
POSITIVE = frozenset(
    {
        "attitude.natural_frequency_rad_s",
        "attitude.damping_ratio",
        "mpc.r_increment",
        "offset_free.observer_time_constant_s",
    }
)
"""Of IN_FLIGHT, those that must be > 0 (the others >= 0)."""
FIXED_IN_FLIGHT = {
    "mpc.horizon_steps": "the prediction horizon sets the QP's size and the reference preview",
    "mpc.control_horizon_steps": "the control horizon sets the QP's size",
    "position_pid.max_tilt_rad": "a limit that also bounds the cascade MPC's constraints",
    "fuzzy_adaptive": "it switches the fuzzy module, the controller's structure and work",
    "control_period_s": "the control period is the flight's schedule and the MPC's model",
}
"""ControllerConfig fields that cannot change in flight -> why (STATUSTEXT)."""


class FixedInFlight(ValueError):
    """A change a controller refuses in flight; the message says why."""


def fixed_reason(path: str) -> str | None:
    """Why the ControllerConfig field `path` (dotted) cannot change in flight; None: it can."""
    if path in IN_FLIGHT:
        return None
    return FIXED_IN_FLIGHT.get(path, "not a setting changed in flight")


def read_field(config: ControllerConfig, path: str) -> Any:
    """The value of the dotted field `path` of config."""
    value: Any = config
    for attribute in path.split("."):
        value = getattr(value, attribute)
    return value


def with_field(config: ControllerConfig, path: str, value: Any) -> ControllerConfig:
    """config with the dotted field `path` replaced by value (the dataclasses validate it)."""
    head, _, rest = path.partition(".")
    if not rest:
        return dataclasses.replace(config, **{head: value})
    return dataclasses.replace(config, **{head: with_field(getattr(config, head), rest, value)})


def changed_fields(old: ControllerConfig, new: ControllerConfig) -> list[str]:
    """The dotted fields whose values differ (one level of nesting, as ControllerConfig's)."""
    changed = []
    for section in dataclasses.fields(old):
        a, b = getattr(old, section.name), getattr(new, section.name)
        if a == b:
            continue
        if dataclasses.is_dataclass(a):
            changed += [
                f"{section.name}.{f.name}"
                for f in dataclasses.fields(a)
                if getattr(a, f.name) != getattr(b, f.name)
            ]
        else:
            changed.append(section.name)
    return changed


def _position_loops(controller: Controller) -> list[PositionLoop]:
    owners = (controller, getattr(controller, "pid", None))
    return [o.position for o in owners if isinstance(getattr(o, "position", None), PositionLoop)]


def _attitude_loops(controller: Controller) -> list[AttitudeLoop]:
    owners = (controller, getattr(controller, "pid", None))
    return [o.attitude for o in owners if isinstance(getattr(o, "attitude", None), AttitudeLoop)]


def _channel(controller: Controller) -> Any:
    """The controller's MPC channel (MpcChannel or OffsetFreeChannel); None: no MPC."""
    for name in ("channel", "mpc"):
        channel = getattr(controller, name, None)
        if channel is not None and hasattr(channel, "retune"):
            return channel
    return None


def parts_of(controller: Controller) -> set[str]:
    """The PARTS sections this controller flies with."""
    parts = set()
    if _position_loops(controller):
        parts.add("position_pid")
    if _attitude_loops(controller):
        parts.add("attitude")
    if isinstance(getattr(controller, "trigger", None), EventTrigger):
        parts.add("trigger")
    channel = _channel(controller)
    if channel is not None:
        parts.add("mpc")
        if hasattr(channel, "observer"):
            parts.add("offset_free")
    return parts


def _check(controller: Controller, old: ControllerConfig, new: ControllerConfig) -> list[str]:
    changed = changed_fields(old, new)
    parts = parts_of(controller)
    for path in changed:
        why = fixed_reason(path)
        if why is not None:
            raise FixedInFlight(why)
        section = path.split(".")[0]
        if section not in parts:
            raise FixedInFlight(f"{controller.name} has no {PARTS[section]}")
        value = read_field(new, path)
        values = value if isinstance(value, tuple) else (value,)
        low = "> 0" if path in POSITIVE else ">= 0"
        if not all(
            math.isfinite(v) and (v > 0.0 if path in POSITIVE else v >= 0.0) for v in values
        ):
            raise FixedInFlight(f"{path} must be finite and {low}, got {value!r}")
    return changed


def retune(controller: Controller, old: ControllerConfig, new: ControllerConfig) -> None:
    """Fly `controller`, built from `old`, with `new` from its next step on.

    FixedInFlight (nothing changed) when new differs from old in a field that cannot change in
    flight, in a part the controller does not have, or to a value it cannot take (a weight < 0;
    an MPC model the new weights leave without a terminal weight)."""
    changed = _check(controller, old, new)
    sections = {path.split(".")[0] for path in changed}
    channel = _channel(controller)
    from_model = {"mpc", "offset_free"} | ({"attitude"} if _is_cascade(controller) else set())
    model = _mpc_model(controller, new) if channel is not None and sections & from_model else None
    if "position_pid" in sections:
        gains = new.position_pid
        for loop in _position_loops(controller):
            loop.set_gains(gains)
    if "attitude" in sections:
        for attitude in _attitude_loops(controller):
            attitude.set_gains(new.attitude)
    if "trigger" in sections:
        controller.trigger.set_threshold(new.trigger)
    if model is not None:
        channel.retune(new, model)
    for owner in (controller, getattr(controller, "pid", None)):
        if isinstance(getattr(owner, "config", None), ControllerConfig):
            owner.config = new


def _is_cascade(controller: Controller) -> bool:
    """Whether the controller's MPC model closes its attitude loop (cascade, cascade-of)."""
    return _channel(controller) is not None and isinstance(
        getattr(controller, "attitude", None), AttitudeLoop
    )


def _mpc_model(controller: Controller, config: ControllerConfig) -> Any:
    """The controller's MPC model for config: the cascade's (its attitude loop closed) or the
    full one; FixedInFlight when it cannot be built (no terminal weight for these weights)."""
    from quadcosim.controller.mpc_models import cascade_model, full_model

    build = cascade_model if _is_cascade(controller) else full_model
    try:
        return build(config)
    except (ValueError, ArithmeticError) as error:  # scipy's LinAlgError is a ValueError
        raise FixedInFlight(f"the new weights give no MPC: {error}") from error
