"""The Plant's errors: an FMI call the FMU refused (PlantError), a step it refused because the
flight diverged (PlantDiverged), and the FMI statuses they name; the same for FMI 2.0 and 3.0."""

from __future__ import annotations

from quadcosim.errors import QuadcosimError

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
"""fmi2Status and fmi3Status by number (the numbers are equal)."""
FMI_WARNING = 1
"""fmi2Warning and fmi3Warning: a status above it is a failure."""
FMI_ERROR = 3
"""fmi2Error and fmi3Error."""
NON_FINITE_MARK = "became non-finite"
"""How the FMU's log says a step diverged (model.c)."""
CLOSED_MESSAGE = "the Plant is closed: the FMU refused the NULL instance"


class PlantError(QuadcosimError, RuntimeError):
    """An FMI call returned Discard, Error or Fatal; carries the function, status and FMU log."""

    def __init__(self, function: str, status: int, time_s: float, messages: list[str]) -> None:
        self.function = function
        self.status = status
        self.time_s = time_s
        self.messages = messages
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        detail = messages[-1] if messages else "no message logged"
        prefix = function[:4] if function.startswith(("fmi2", "fmi3")) else "fmi2"
        super().__init__(f"{function} returned {prefix}{name} at t = {time_s:.6g} s: {detail}")


class PlantDiverged(PlantError):
    """The FMU refused a step because a state or output became non-finite (it keeps the last
    good state): the flight has diverged, not failed."""


def refusal(function: str, status: int, time_s: float, messages: list[str]) -> PlantError:
    """The error of a refused call at time_s [s]: PlantDiverged when the FMU's last message says a
    value became non-finite, else PlantError."""
    diverged = bool(messages) and NON_FINITE_MARK in messages[-1]
    return (PlantDiverged if diverged else PlantError)(function, status, time_s, messages)
