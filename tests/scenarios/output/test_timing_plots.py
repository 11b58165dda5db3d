"""The flight computer's figures: the timeline centres on the MPC's slowest activation, and
both figures are written."""

from __future__ import annotations

from pathlib import Path

from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.output.timing_plots import focus_job, plot_timing, window_ns
from quadcosim.timing.executive import Timeline

MS = 1_000_000


def _timeline() -> Timeline:
    # attitude every 10 ms; the MPC's job released at 20 ms is the slowest (15 ms, a miss)
    jobs = [
        ("attitude", k * 10 * MS, (k + 1) * 10 * MS, k * 10 * MS, k * 10 * MS + MS, 0)
        for k in range(6)
    ]
    mpc = [
        ("mpc", 0, 10 * MS, MS, 4 * MS, 0),
        ("mpc", 20 * MS, 30 * MS, 21 * MS, 35 * MS, 1),
    ]
    segments = [("attitude", j[1], j[3], j[4]) for j in jobs] + [
        ("mpc", 0, MS, 4 * MS),
        ("mpc", 20 * MS, 21 * MS, 30 * MS),
        ("mpc", 20 * MS, 31 * MS, 35 * MS),
    ]
    return Timeline(
        tasks=("attitude", "mpc"),
        segments=tuple(sorted(segments, key=lambda s: s[2])),
        jobs=tuple(jobs + mpc),
        skips=(("mpc", 30 * MS),),
        solves_ns=(4 * MS, 35 * MS),
        control_period_ns=10 * MS,
    )


def test_the_timeline_centres_on_the_mpcs_slowest_activation() -> None:
    timeline = _timeline()
    assert focus_job(timeline)[1] == 20 * MS
    assert window_ns(timeline) == (10 * MS, 50 * MS)  # a period before it, three after


def test_both_figures_are_written(tmp_path: Path) -> None:
    record = FlightRecord(6)
    record.completed_steps = 6
    record.response_ms[:] = [1.0, 1.0, 2.0, 15.0, 15.0, 1.0]
    written = plot_timing(_timeline(), record, lambda name: tmp_path / name, "test")
    assert [p.name for p in written] == ["timeline.png", "response_times.png"]
    assert all(p.stat().st_size > 1000 for p in written)
