"""Reading one TOML table with typed getters whose errors name the file, the key and the value."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NoReturn

from quadcosim.errors import InputError
from quadcosim.scenarios.limits import limit_for

MISSING = object()


class ScenarioError(InputError):
    """A scenario cannot be loaded or is invalid; the message is one line naming file and key."""


class TomlTable:
    """A TOML table being read: typed getters raising ScenarioError that name file, key, value."""

    def __init__(self, data: dict[str, Any], source: str, path: str = "") -> None:
        self.data, self.source, self.path = data, source, path

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, rule: str, value: object) -> NoReturn:
        raise ScenarioError(f"{self.source}: {self.key(name)} {rule}, got {value!r}")

    def allow(self, *names: str) -> None:
        for name, value in self.data.items():
            if name not in names:
                raise ScenarioError(
                    f"{self.source}: unknown key {self.key(name)} = {value!r} "
                    f"(known keys: {', '.join(names)})"
                )

    def exclusive(self, first: str, second: str) -> None:
        if first in self.data and second in self.data:
            self.fail(second, f"cannot be given together with {first}", self.data[second])

    def _raw(self, name: str, default: object) -> object:
        if name in self.data:
            return self.data[name]
        if default is MISSING:
            raise ScenarioError(f"{self.source}: {self.key(name)} is required but missing")
        return default

    def number(self, name: str, default: object = MISSING) -> float:
        """A finite number within the key's range (limits.SCENARIO_LIMITS)."""
        value = self._raw(name, default)
        if not is_number(value):
            self.fail(name, "must be a finite number", value)
        self._check_limit(name, float(value), float(value))
        return float(value)

    def integer(self, name: str, default: object = MISSING) -> int:
        value = self._raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(name, "must be an integer", value)
        return value

    def string(self, name: str, default: object = MISSING) -> str:
        value = self._raw(name, default)
        if not isinstance(value, str):
            self.fail(name, "must be a string", value)
        return value

    def vector(self, name: str, default: object = MISSING) -> tuple[float, float, float]:
        value = self._raw(name, default)
        if not (
            isinstance(value, list | tuple) and len(value) == 3 and all(is_number(v) for v in value)
        ):
            self.fail(name, "must be a list of 3 finite numbers", value)
        for component in value:
            self._check_limit(name, float(component), value)
        return tuple(float(v) for v in value)

    def _check_limit(self, name: str, number: float, value: object) -> None:
        limit = limit_for(self.key(name))
        if limit is not None and (rule := limit.violation(number)) is not None:
            self.fail(name, rule, value)

    def number_or_vector(self, name: str, default: object = MISSING) -> float | tuple:
        value = self._raw(name, default)
        return self.vector(name) if isinstance(value, list) else self.number(name, default)

    def choice(self, name: str, options: tuple[str, ...]) -> str:
        value = self.string(name)
        if value not in options:
            self.fail(name, f"must be one of {', '.join(options)}", value)
        return value

    def table(self, name: str, required: bool = False) -> TomlTable | None:
        value = self._raw(name, MISSING if required else None)
        if value is None:
            return None
        if not isinstance(value, dict):
            self.fail(name, "must be a table", value)
        return TomlTable(value, self.source, self.key(name))

    def tables(self, name: str) -> list[TomlTable]:
        value = self._raw(name, [])
        if not (isinstance(value, list) and all(isinstance(v, dict) for v in value)):
            self.fail(name, "must be an array of tables ([[disturbance]])", value)
        return [TomlTable(v, self.source, f"{self.key(name)}[{i}]") for i, v in enumerate(value)]

    def build(self, factory: Callable[..., Any], **kwargs: Any) -> Any:
        """factory(**kwargs), its ValueError ("<field> must ...") re-raised with file and key."""
        try:
            return factory(**kwargs)
        except ScenarioError:
            raise
        except ValueError as exc:
            message = str(exc).removeprefix("VehicleParams.")
            raise ScenarioError(f"{self.source}: {self.key(message)}") from None


def is_number(value: object) -> bool:
    """A finite TOML int or float (booleans are not numbers here)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
