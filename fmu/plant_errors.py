"""The Plant's errors: an FMU whose library would not load or instantiate (PlantLoadError), an
FMI call the FMU refused (PlantError), a step it refused because the flight diverged
(PlantDiverged), and the FMI statuses they name; the same for FMI 2.0 and 3.0."""

from __future__ import annotations

from pathlib import Path

from quadcosim.errors import InputError, QuadcosimError

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
"""fmi2Status and fmi3Status by number (the numbers are equal)."""
FMI_WARNING = 1
"""fmi2Warning and fmi3Warning: a status above it is a failure."""
FMI_ERROR = 3
"""fmi2Error and fmi3Error."""
NON_FINITE_MARK = "became non-finite"
"""How the FMU's log says a step diverged (model.c)."""
CLOSED_MESSAGE = "the Plant is closed: the FMU refused the NULL instance"


class PlantLoadError(InputError):
    """The FMU's library is missing, not a library this machine loads, lacks the FMI functions,
    or the FMU refused to instantiate: bad input (exit code 2), in one line naming the FMU, the
    file in it and what the loader or the FMU said."""

    def __init__(self, fmu_path: Path | str, member: str, detail: str) -> None:
        self.fmu_path = Path(fmu_path)
        self.member = member
        """The file in the FMU, e.g. binaries/linux64/Quadrotor.so."""
        self.detail = detail
        super().__init__(f"{fmu_path}: {member}: {detail}")

    def __reduce__(self) -> tuple[type[PlantLoadError], tuple[Path, str, str]]:
        return type(self), (self.fmu_path, self.member, self.detail)  # to a worker and back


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
