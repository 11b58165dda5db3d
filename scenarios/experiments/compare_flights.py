"""A comparison's flights on the flight executor: results in the plan's order, however flown.

One worker flies them one after another in this process (executor InProcess), a progress bar
per control step. More fly on a ProcessPool of that many (one progress line per flight as it
lands), each result spooled as a file (executor/spool.py), the pairs in `first` handed out
first (the figures' flights, so every figure is drawn while the others still fly); the parent
loads fly.py (and with it every controller and scipy) only as the first result lands, while the
workers fly. Either way the results, in the plan's order, are the same. A worker process that
dies is a SetupError at once (max_attempts 1): unlike a campaign, a comparison does not go on
without a flight.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from quadcosim.errors import SetupError
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.landed import (
    Executor,
    Finish,
    FlightLost,
    FlightsInterrupted,
    Landed,
    keep_result,
)
from quadcosim.scenarios.executor.process_pool import ProcessPool
from quadcosim.scenarios.executor.spool import ResultSpool
from quadcosim.scenarios.executor.worker_kit import WorkerKit
from quadcosim.scenarios.output.progress_bar import ProgressBar

if TYPE_CHECKING:
    from quadcosim.scenarios.flight.fly import RunResult

RunCallback = Callable[["RunResult"], None]
"""on_run(result), in this process, as each flight lands."""


class PlanInterrupted(KeyboardInterrupt):
    """The flights were stopped; `results` is in the plan's order, None for a flight not flown
    (an interrupted one holds the steps it flew, status interrupted)."""

    def __init__(self, results: list[RunResult | None]) -> None:
        super().__init__(f"{results.count(None)} flights not flown")
        self.results = results


def pair(spec: FlightSpec) -> tuple[str, str]:
    """(scenario, controller) of a comparison's flight."""
    return spec.scenario.name, spec.controller


def fly_plan(
    plan: Sequence[FlightSpec],
    *,
    workers: int,
    fmu_path: Path | None = None,
    stream: TextIO | None = None,
    on_run: RunCallback | None = None,
    first: Collection[tuple[str, str]] = (),
) -> list[RunResult]:
    """Fly every spec of `plan` on `workers` (1: in this process), on_run(result) as each
    lands, progress on `stream` (default stderr); returns the results in the plan's order.

    fmu_path: the plant FMU (default: the cached one). An interrupt raises PlanInterrupted
    with what was flown; a worker process that dies raises SetupError.
    """
    pooled = workers > 1
    order = list(range(len(plan)))
    if pooled:
        order.sort(key=lambda i: pair(plan[i]) not in first)
    results: list[RunResult | None] = [None] * len(plan)
    bar = ProgressBar(len(plan), stream)

    def fly(executor: Executor, finish: Finish[Any], load: Callable[[Any], RunResult]) -> None:
        def landed(flight: Landed[Any]) -> None:
            run = results[order[flight.index]] = load(flight.value)
            if pooled:
                bar.flight(flight.spec.key)(run.steps, flight.spec.scenario.steps)
            if on_run is not None:
                on_run(run)

        try:
            executor.run([plan[i] for i in order], finish, landed)
        except FlightsInterrupted as stopped:
            for flight in stopped.landed:
                results[order[flight.index]] = load(flight.value)
            raise PlanInterrupted(results) from None
        except FlightLost as lost:
            raise SetupError(
                f"a compare worker process died while flying {lost.spec.key} ({lost}); try "
                "--workers 1 (a script calling run_compare needs if __name__ == '__main__':)"
            ) from None

    try:
        if pooled:
            with ResultSpool(prefix="quadcosim-compare-") as spool:
                pool = ProcessPool(WorkerKit.build(fmu_path), workers, max_attempts=1)
                fly(pool, spool.finish, spool.load)
        else:
            from quadcosim.scenarios.executor.in_process import InProcess

            here = InProcess(fmu_path=fmu_path, progress=lambda spec: bar.flight(spec.key))
            fly(here, keep_result, lambda run: run)
    finally:
        bar.close()
    return results  # type: ignore[return-value]  # every flight landed: no None left
