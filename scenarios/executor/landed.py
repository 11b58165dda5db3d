"""What every executor takes and hands back: the caller's finish, each Landed flight, a stop.

An executor flies FlightSpecs and calls on_landed(Landed) in the calling process as each flight
finishes, in the order they finish. What travels back is the caller's: `finish(spec, flown,
worker)` runs where the flight flew (a worker process, a Dask worker, this process) and returns
it, from the RunResult or the exception the flight raised (a campaign's row; compare's result
as a spooled file). A finish that raises stops the flights, and the executor raises it.

A stop (Ctrl-C, SIGTERM, a worker's flight interrupted) ends every flight under way at its next
control step and raises FlightsInterrupted with what they gave; a flight not started by then is
not flown. A flight whose workers kept dying is a FlightLost, handed to finish in the calling
process (worker "-"), so a campaign records it and a comparison raises.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar

from quadcosim.errors import SetupError
from quadcosim.scenarios.executor.flight_spec import FlightSpec

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult

T = TypeVar("T")
LOST_WORKER = "-"
"""The worker name finish is given for a FlightLost (no worker flew it to the end)."""

Finish = Callable[[FlightSpec, "RunResult | Exception", str], T]
"""finish(spec, the flight's RunResult or the exception it raised, worker name) -> what
travels back to the caller; runs where the flight flew, so it must pickle (a module's function,
or a functools.partial of one)."""


@dataclass(frozen=True)
class Landed(Generic[T]):
    """One flight's outcome: `index` in the specs given, the spec, what finish returned, and
    whether the flight was interrupted (then finish saw the steps flown)."""

    index: int
    spec: FlightSpec
    value: T
    interrupted: bool = False


LandedCallback = Callable[[Landed[Any]], None]
"""on_landed(landed), in the calling process, as each flight finishes."""


class FlightsInterrupted(KeyboardInterrupt):
    """The flights were stopped: `reason` (empty for Ctrl-C) and `landed`, what the flights
    under way gave after the stop (interrupted ones hold the steps they flew; one may have
    completed in the meantime). Flights never handed to on_landed and not in `landed` were not
    flown."""

    def __init__(self, reason: str, landed: Sequence[Landed[Any]] = ()) -> None:
        super().__init__(reason)
        self.reason = reason
        self.landed = list(landed)


class FlightLost(SetupError):
    """The flight could not be flown: its worker processes died (`max_attempts` times), or a
    Dask cluster gave up on it. The message says how; `spec` is the flight."""

    def __init__(self, spec: FlightSpec, message: str) -> None:
        super().__init__(message)
        self.spec = spec

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.spec, str(self)))


class Executor(Protocol):
    """Flies specs: InProcess, ProcessPool, DaskCluster."""

    def run(
        self, specs: Sequence[FlightSpec], finish: Finish[Any], on_landed: LandedCallback
    ) -> None:
        """Fly every spec (module docstring); every worker has ended when it returns or raises."""


def keep_result(spec: FlightSpec, flown: RunResult | Exception, worker: str) -> RunResult:
    """The finish that hands back the RunResult itself, raising the flight's exception."""
    if isinstance(flown, Exception):
        raise flown
    return flown
