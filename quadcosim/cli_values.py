"""What the command line's flags take: each value's parser, its error one line that
argparse prefixes with the flag (quadcosim/cli_flags.py wires them to the flags)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from quadcosim.scenarios.executor.scheduler_address import scheduler_address

T = TypeVar("T")


def _parsed(parse: Callable[[str], T], text: str) -> T:
    """parse(text); its ValueError (an InputError is one) as argparse's one-line flag error."""
    try:
        return parse(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def address(text: str) -> tuple[str, int]:
    from quadcosim.link.wire.udp import parse_address

    return _parsed(parse_address, text)


def scheduler(text: str) -> str:
    return _parsed(scheduler_address, text)


def seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0, got {text!r}")
    return value


def folder(text: str) -> str:
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string")
    return text


def delays(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers like 0,5,10, got {text!r}") from None
    if not values or any(not v >= 0.0 for v in values):
        raise argparse.ArgumentTypeError(f"delays must be >= 0 ms, got {text!r}")
    return values


def until_ci(text: str) -> tuple[str, float]:
    from quadcosim.scenarios.flight.metrics import FLIGHT_METRICS

    metric, _, width = text.partition("=")
    if metric not in FLIGHT_METRICS:
        raise argparse.ArgumentTypeError(
            f"{metric!r} is not a flight metric ({', '.join(FLIGHT_METRICS)})"
        )
    try:
        value = float(width)
    except ValueError:
        value = float("nan")
    if not value > 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected METRIC=WIDTH with a width > 0, got {text!r}")
    return metric, value


def home(text: str) -> tuple[float, float, float]:
    """LAT,LON,ALT_M: the world frame's origin, in the ranges of the scenario's [home]."""
    from quadcosim.scenarios.spec.scenario_fields import HOME

    try:
        values = tuple(float(item) for item in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3:
        raise argparse.ArgumentTypeError(
            f"expected LAT,LON,ALT_M (degrees, degrees, metres), got {text!r}"
        )
    for field, value in zip(HOME.fields, values, strict=True):
        if (rule := field.problem(value)) is not None:
            raise argparse.ArgumentTypeError(f"{field.name} {rule}, got {value!r}")
    return values


def non_negative_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds >= 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def flight_computer(text: str) -> str:
    """A shipped flight computer's name or a target file's path (made absolute)."""
    from quadcosim.timing.deployment import flight_computer_target

    return _parsed(flight_computer_target, text)


def file_path(text: str) -> Path:
    """A flag's file path; an empty one is refused (Path("") would name the working folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a file path, got {text!r}")
    return Path(text)
