"""Flights in this process, one after another, on one FlightWorker (`--workers 1`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.flight_worker import FlightWorker
from quadcosim.scenarios.executor.landed import (
    Finish,
    FlightsInterrupted,
    Landed,
    LandedCallback,
)
from quadcosim.scenarios.executor.worker_kit import WorkerKit
from quadcosim.scenarios.flight.simulate import ProgressCallback

ProgressFactory = Callable[[FlightSpec], ProgressCallback | None]
"""progress(spec) just before each flight: its per-step callback (e.g. ProgressBar.flight)."""


class InProcess:
    """An executor flying every spec in the calling process.

    kit: fly the kit's FMU and table (FlightWorker.from_kit: one BLAS thread); without one,
    `fmu_path` (default: the cached FMU) and the cached table. progress: see ProgressFactory.
    A Ctrl-C or SIGTERM (a KeyboardInterrupt) ends the flight under way at its step and raises
    FlightsInterrupted with what it flew, also when it lands between two flights.
    """

    def __init__(
        self,
        kit: WorkerKit | None = None,
        *,
        fmu_path: Path | None = None,
        progress: ProgressFactory | None = None,
    ) -> None:
        self.kit, self.fmu_path, self.progress = kit, fmu_path, progress

    def run(
        self, specs: Sequence[FlightSpec], finish: Finish[Any], on_landed: LandedCallback
    ) -> None:
        """Fly every spec in order; on_landed(landed) after each."""
        worker = (
            FlightWorker.from_kit(self.kit) if self.kit is not None else FlightWorker(self.fmu_path)
        )
        try:
            for index, spec in enumerate(specs):
                progress = self.progress(spec) if self.progress is not None else None
                value, interruption = worker.fly_for(spec, finish, progress=progress)
                landed = Landed(index, spec, value, interruption is not None)
                if interruption is not None:
                    raise FlightsInterrupted(interruption, [landed])
                on_landed(landed)
        except FlightsInterrupted:
            raise
        except KeyboardInterrupt as stopped:  # between two flights, or in on_landed
            raise FlightsInterrupted(str(stopped)) from None
        finally:
            worker.close()
