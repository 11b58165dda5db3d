"""The flight computer's figures of a run: its tasks on the core over a few periods around the
MPC's slowest activation (timeline.png), and the distribution of the response times
(response_times.png). Drawn from the executive's Timeline (timing/executive.py)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.output.figure_frames import DPI
from quadcosim.scenarios.output.figure_job import FigureJob
from quadcosim.scenarios.output.outputs import write_atomically
from quadcosim.scenarios.output.png_file import save_png
from quadcosim.timing.executive import Timeline
from quadcosim.units import NS_PER_MS

WIDTH_IN, ROW_IN, HISTOGRAM_HEIGHT_IN = 12.0, 0.7, 5.0
MARGINS = {"left": 0.09, "right": 0.98, "top": 0.88}
LEGEND_IN = 0.9
"""The margin below the axes for the x label and the legend [in]."""

WINDOW_PERIODS = 4
"""Control periods the timeline shows: one before the job it centres on, the rest after."""
BAR_HEIGHT = 0.6
HISTOGRAM_BINS = 40
MISS_STYLE = {"color": "tab:red", "marker": "x", "linestyle": "none", "markersize": 8}
RELEASE_STYLE = {"color": "black", "marker": "^", "linestyle": "none", "markersize": 5}
PREEMPT_STYLE = {"color": "tab:orange", "marker": "v", "linestyle": "none", "markersize": 6}


def focus_job(timeline: Timeline) -> tuple[str, int, int, int | None, int | None, int]:
    """The job the timeline centres on: the MPC's (else any task's) slowest to respond, an
    unfinished one counting as slowest."""
    jobs = [j for j in timeline.jobs if j[0] == "mpc"] or list(timeline.jobs)

    def response(job) -> float:
        return np.inf if job[4] is None else job[4] - job[1]

    return max(jobs, key=response)


def window_ns(timeline: Timeline, periods: int = WINDOW_PERIODS) -> tuple[int, int]:
    """[start, end) [ns] of the periods around focus_job's release."""
    period = timeline.control_period_ns
    start = max(0, (focus_job(timeline)[1] // period - 1) * period)
    return start, start + periods * period


def plot_timeline(timeline: Timeline, path: Path, title: str) -> Path:
    """Each task's execution on the core (a row per task, highest priority on top) over
    WINDOW_PERIODS periods: releases (^), preemptions (v, where a job lost the core), missed
    deadlines and skipped releases (x)."""
    start, end = window_ns(timeline)
    figure, axes = _figure(1.6 + ROW_IN * len(timeline.tasks))
    row = {name: len(timeline.tasks) - 1 - i for i, name in enumerate(timeline.tasks)}
    to_ms = lambda ns: (ns - start) / NS_PER_MS  # noqa: E731
    for name, _, seg_start, seg_end in timeline.segments:
        if seg_end > start and seg_start < end:
            bar = [(to_ms(seg_start), (seg_end - seg_start) / NS_PER_MS)]
            axes.broken_barh(
                bar, (row[name] - BAR_HEIGHT / 2, BAR_HEIGHT), color=_color(timeline, name)
            )
    _mark_jobs(axes, timeline, row, start, end, to_ms)
    axes.set_yticks(list(row.values()), list(row))
    axes.set_xlim(0.0, (end - start) / NS_PER_MS)
    axes.set_xlabel(f"time since t = {start / 1e9:g} s [ms]")
    axes.set_title(title)
    for tick in range(start, end + 1, timeline.control_period_ns):
        axes.axvline(to_ms(tick), color="gray", linewidth=0.6, linestyle=":")
    return _save(figure, axes, path)


def _mark_jobs(axes, timeline: Timeline, row, start: int, end: int, to_ms) -> None:
    """Releases, preemptions, misses and skips inside [start, end)."""
    released, preempted, missed = [], [], []
    ends = {}
    for name, release, _, seg_end in timeline.segments:
        ends.setdefault((name, release), []).append(seg_end)
    for name, release, deadline, _, finish, _ in timeline.jobs:
        if start <= release < end:
            released.append((to_ms(release), row[name]))
        for cut in ends.get((name, release), [])[:-1]:  # a segment ended before the job did
            if start <= cut < end:
                preempted.append((to_ms(cut), row[name] + BAR_HEIGHT / 2))
        due = finish is None or finish > deadline
        if due and start <= deadline < end:
            missed.append((to_ms(deadline), row[name]))
    skipped = [(to_ms(at), row[name]) for name, at in timeline.skips if start <= at < end]
    for points, style, label in (
        (released, RELEASE_STYLE, "release"),
        (preempted, PREEMPT_STYLE, "preempted"),
        (missed + skipped, MISS_STYLE, "deadline missed / release skipped"),
    ):
        if points:
            xs, ys = zip(*points, strict=True)
            axes.plot(xs, ys, label=label, **style)


def plot_response_times(timeline: Timeline, record: FlightRecord, path: Path, title: str) -> Path:
    """Histograms of each task's response times (release to completion) and of the applied
    commands' (sample to taking effect on the grid), the control period marked."""
    figure, axes = _figure(HISTOGRAM_HEIGHT_IN)
    responses = {name: [] for name in timeline.tasks}
    for name, release, _, _, finish, _ in timeline.jobs:
        if finish is not None:
            responses[name].append((finish - release) / NS_PER_MS)
    applied = record.response_ms[: record.completed_steps]
    series = {**responses, "applied command": applied[np.isfinite(applied)].tolist()}
    values = [v for v in series.values() if v]
    top = max(max(v) for v in values) if values else 1.0
    bins = np.linspace(0.0, top * 1.05 or 1.0, HISTOGRAM_BINS + 1)
    for i, (name, times) in enumerate(series.items()):
        if times:
            axes.hist(times, bins=bins, histtype="step", linewidth=1.5, label=name, color=f"C{i}")
    # (the tasks' colours are their priority's, as in the timeline; the command's the next)
    axes.axvline(
        timeline.control_period_ns / NS_PER_MS, color="black", linestyle="--", label="period"
    )
    axes.set_yscale("log")
    axes.set_xlabel("response time [ms]")
    axes.set_ylabel("activations")
    axes.set_title(title)
    return _save(figure, axes, path)


def _color(timeline: Timeline, task: str) -> str:
    """A task's colour in both figures: its priority's."""
    return f"C{timeline.tasks.index(task)}"


def _figure(height_in: float):
    """A figure of WIDTH_IN by height_in with one axes, room below it for the legend."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(WIDTH_IN, height_in), dpi=DPI)
    figure.subplots_adjust(bottom=LEGEND_IN / height_in, **MARGINS)
    return figure, figure.subplots()


def _save(figure, axes, path: Path) -> Path:
    """The legend below the axes, then the PNG, written atomically."""
    handles, labels = axes.get_legend_handles_labels()
    if handles:
        figure.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize="small")
    return write_atomically(Path(path), lambda tmp: save_png(figure, tmp))


def plot_timing(
    timeline: Timeline, record: FlightRecord, place: Callable[[str], Path], title: str
) -> list[Path]:
    """timeline.png and response_times.png of a flight on a flight computer, drawn here."""
    return [job.draw() for job in timing_figures(timeline, record, place, title)]


def timing_figures(
    timeline: Timeline, record: FlightRecord, place: Callable[[str], Path], title: str
) -> list[FigureJob]:
    """timeline.png and response_times.png as FigureJobs (figure_drawer.py)."""
    return [
        FigureJob(plot_timeline, timeline, place("timeline.png"), f"{title}: the core", 2),
        FigureJob(_response_times, (timeline, record), place("response_times.png"), title, 2),
    ]


def _response_times(data: tuple[Timeline, FlightRecord], path: Path, title: str) -> Path:
    return plot_response_times(*data, path, title)
