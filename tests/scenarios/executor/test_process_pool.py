"""The process pool: the serial rows on two processes, dead workers replaced, flights retried,
an error raised where it flew raised here, a SIGTERM to the workers a stop."""

import dataclasses
import multiprocessing
import os
import signal

import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.rows import FAILED, NOT_FLOWN, finish_row, same_outcome
from quadcosim.scenarios.executor.flight_spec import FlightSpec
from quadcosim.scenarios.executor.landed import FlightsInterrupted, keep_result
from quadcosim.scenarios.executor.process_pool import ProcessPool
from quadcosim.scenarios.executor.spool import ResultSpool
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.flight.flight_record import COMPLETED, INTERRUPTED
from quadcosim.threads import usable_cores

CAMPAIGN = """
[campaign]
scenarios = ["figure8", "pulse-wind"]
controllers = ["pid", "parallel"]
samples = 2
duration_s = 1.0
"""


def test_two_workers_give_the_serial_rows(kit, flights, serial_rows) -> None:
    rows = []
    ProcessPool(kit, workers=2).run(flights, finish_row, lambda landed: rows.append(landed.value))
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)
    assert len({r["worker"] for r in rows}) == 2
    assert multiprocessing.active_children() == []


def test_flying_here_too_gives_the_serial_rows(kit, flights, serial_rows) -> None:
    """fly_here: this process is one of the two workers (one spawned), and each of them flies
    some of the flights; the rows are the serial ones."""
    rows = []
    pool = ProcessPool(kit, workers=2, fly_here=True)
    pool.run(flights, finish_row, lambda landed: rows.append(landed.value))
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)
    here = {r["worker"] for r in rows if r["worker"].endswith(f":{os.getpid()}")}
    assert len(here) == 1 and len({r["worker"] for r in rows}) == 2
    assert multiprocessing.active_children() == []


def test_flying_here_a_killed_worker_is_replaced(kit, flights, serial_rows) -> None:
    rows: list = []

    def on_row(landed) -> None:
        rows.append(landed.value)
        if len(rows) == 1 and multiprocessing.active_children():
            os.kill(multiprocessing.active_children()[0].pid, signal.SIGKILL)

    ProcessPool(kit, workers=2, fly_here=True).run(flights, finish_row, on_row)
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)


def kill_a_worker(rows: list) -> None:
    """After the first row: SIGKILL one live worker (it is flying, or about to)."""
    if len(rows) == 1:
        os.kill(multiprocessing.active_children()[0].pid, signal.SIGKILL)


def test_a_killed_worker_is_replaced_and_its_flight_flown_again(kit, flights, serial_rows) -> None:
    rows: list = []

    def on_row(landed) -> None:
        rows.append(landed.value)
        kill_a_worker(rows)

    ProcessPool(kit, workers=2).run(flights, finish_row, on_row)
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)  # each exactly once
    assert all(r["status"] == "completed" for r in rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)


def test_a_flight_whose_workers_keep_dying_is_not_flown_not_failed(kit, flights) -> None:
    """Issue 24: a worker killed under a flight is the machine's fault, not the flight's: its
    row is `not flown` (a campaign stores none and --resume flies it), never a `failed` row."""
    rows: list = []

    def on_row(landed) -> None:
        rows.append(landed.value)
        kill_a_worker(rows)

    ProcessPool(kit, workers=2, max_attempts=1).run(flights, finish_row, on_row)
    assert sorted(r["key"] for r in rows) == sorted(f.key for f in flights)
    assert FAILED not in {r["status"] for r in rows}
    lost = [r for r in rows if r["status"] == NOT_FLOWN]
    assert len(lost) <= 1  # the killed worker may have been idle between two flights
    for row in lost:
        assert "died 1 times (exit code -9)" in row["message"]


def test_workers_default_to_the_cores_of_this_process() -> None:
    assert usable_cores() == len(os.sched_getaffinity(0))
    with pytest.raises(ValueError, match="workers"):
        ProcessPool(None, workers=0)


def hover_specs(count: int, duration_s: float) -> list[FlightSpec]:
    scenario = prepare_scenario("hover", duration_s=duration_s)
    return [FlightSpec(f"hover/{i}", scenario, "pid") for i in range(count)]


def where_the_worker_is(spec, flown, worker) -> tuple[str | None, str]:
    """A finish: the worker's QUADCOSIM_TEST_MARK and working directory."""
    return os.environ.get("QUADCOSIM_TEST_MARK"), os.getcwd()


def test_a_worker_has_the_environment_and_directory_of_its_pool_s_start(
    kit, monkeypatch, tmp_path
) -> None:
    """Workers fork from a fork server started by the first pool, with that moment's environment
    and directory; a later pool's workers still see the caller's as they are then (a spawned
    worker did; a cache folder set after the first pool was not seen before)."""
    specs = hover_specs(1, 0.05)
    seen = []
    ProcessPool(kit, workers=1).run(
        specs, where_the_worker_is, lambda landed: seen.append(landed.value)
    )
    monkeypatch.setenv("QUADCOSIM_TEST_MARK", "set after the first pool")
    monkeypatch.chdir(tmp_path)
    ProcessPool(kit, workers=1).run(
        specs, where_the_worker_is, lambda landed: seen.append(landed.value)
    )
    assert seen[1] == ("set after the first pool", str(tmp_path)), seen


def test_an_error_where_the_flight_flew_is_raised_here(kit) -> None:
    specs = hover_specs(3, 0.5)
    specs[1] = dataclasses.replace(specs[1], controller="no-such-controller")
    with pytest.raises(InputError, match="no-such-controller"):
        ProcessPool(kit, workers=2).run(specs, keep_result, lambda landed: None)
    assert multiprocessing.active_children() == []


def test_a_sigterm_to_the_workers_stops_every_flight_at_its_step(kit) -> None:
    specs = hover_specs(8, 20.0)
    landed: list = []

    def stop_the_workers(flight) -> None:
        landed.append(flight)
        for worker in multiprocessing.active_children():
            os.kill(worker.pid, signal.SIGTERM)

    with ResultSpool() as spool:
        with pytest.raises(FlightsInterrupted) as stopped:
            ProcessPool(kit, workers=2).run(specs, spool.finish, stop_the_workers)
        assert multiprocessing.active_children() == []
        assert stopped.value.reason.endswith("was interrupted")
        # The first landing sends the SIGTERM; the other worker's flight, of the same length,
        # may land in the moment before the signal reaches it: at most one per worker.
        assert 1 <= len(landed) <= 2
        after = stopped.value.landed
        indices = [flight.index for flight in landed + after]
        assert len(set(indices)) == len(indices) < len(specs)
        for flight in after:  # each value is the spooled result's file: read it back
            result = spool.load(flight.value)
            # a flight the SIGTERM reached after its last step (at the end of its last
            # compiled chunk, on a busy machine) carried the stop but flew every step: completed
            assert result.status in (COMPLETED, INTERRUPTED)
            assert flight.interrupted or result.status == COMPLETED
            if result.status == INTERRUPTED:
                assert 0 < result.steps < specs[0].scenario.steps
                assert result.message.endswith("signal SIGTERM"), result.message
