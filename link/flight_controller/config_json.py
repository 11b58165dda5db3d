"""ControllerConfig (and a flight computer) to and from JSON, so a spawned controller process
gets the same settings.

Generic over the frozen-dataclass tree of ControllerConfig (floats, ints, bools, tuples and
nested dataclasses): values are read back onto the defaults, so a key the defaults do not have
is an error naming its dotted path, and tuples stay tuples.
"""

from __future__ import annotations

import dataclasses
import json
from typing import TYPE_CHECKING, Any

from quadcosim.controller.config import ControllerConfig
from quadcosim.errors import InputError

if TYPE_CHECKING:  # loaded only for a flight computer: an ideal controller process does without
    from quadcosim.timing.deployment import Deployment


def config_to_json(config: ControllerConfig) -> str:
    """Compact JSON of every field of config."""
    return json.dumps(dataclasses.asdict(config), separators=(",", ":"))


def config_from_json(text: str) -> ControllerConfig:
    """The ControllerConfig that config_to_json wrote; ValueError naming a bad key or value."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(f"controller config is not JSON: {error}") from None
    return _apply(ControllerConfig(), data, "config")


def _apply(default: Any, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise InputError(f"{path} must be an object, got {data!r}")
    names = {f.name for f in dataclasses.fields(default)}
    changes = {}
    for key, value in data.items():
        if key not in names:
            raise InputError(f"unknown controller config key {path}.{key}")
        current = getattr(default, key)
        if dataclasses.is_dataclass(current):
            changes[key] = _apply(current, value, f"{path}.{key}")
        elif isinstance(current, tuple):
            if not isinstance(value, list) or len(value) != len(current):
                raise InputError(f"{path}.{key} must be a list of {len(current)}, got {value!r}")
            changes[key] = tuple(value)
        elif isinstance(current, str):
            if not isinstance(value, str):
                raise InputError(f"{path}.{key} must be a string like {current!r}, got {value!r}")
            changes[key] = value
        else:
            if isinstance(current, bool) != isinstance(value, bool) or not isinstance(
                value, int | float
            ):
                raise InputError(f"{path}.{key} must be like {current!r}, got {value!r}")
            changes[key] = type(current)(value) if isinstance(current, float) else value
    return dataclasses.replace(default, **changes)


def deployment_to_json(computer: Deployment) -> str:
    """Compact JSON of a flight computer (timing/deployment.py) for a spawned controller."""
    return json.dumps(dataclasses.asdict(computer), separators=(",", ":"))


def deployment_from_json(text: str) -> Deployment:
    """The Deployment deployment_to_json wrote; InputError naming what is wrong."""
    from quadcosim.timing.deployment import Deployment

    try:
        data = json.loads(text)
        return Deployment(**data)
    except (json.JSONDecodeError, TypeError, ValueError) as error:
        raise InputError(f"flight computer JSON {text!r}: {error}") from None
