"""Run figures sketched before their data: a drawing process, idle while the flight flies,
builds what of its figures needs no data (figure, axes, time label, the ticks a panel draws),
then fills them when the data come (FigureJob.draw(blank)).

The work is the same as a figure built after its data, only earlier: the same calls in the
same order, so the same pixels. What is sketched but not used (a run without MPC solves has no
mpc_triggers.png) is the only work lost, and sketching stops as soon as data arrive: what is
not sketched by then is built after, as without sketches.
"""

from __future__ import annotations

from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from quadcosim.scenarios.output import plots
from quadcosim.scenarios.output.figure_job import FigureJob

TICKS_MADE = (11, 8, 1)
"""Major ticks made on a panel's x (time) and y axes, and minor ticks on each, before the data:
what a 20 s flight's panels draw (11 on the time axis, 5-8 on a value axis; a 3-D axis 11).
A tick is one of a figure's costliest objects (0.4 ms); one made and not drawn costs only that."""


def sketch_jobs() -> list[FigureJob]:
    """plots.RUN_FIGURES as FigureJobs without data: what split_by_cost splits to say which
    figures a drawing process sketches."""
    return [FigureJob(plot, None, Path(), "", cost) for plot, _, cost, _ in plots.RUN_FIGURES]


def sketch(indices: list[int], connections: list[Connection]) -> dict[Any, Any]:
    """The blanks of plots.RUN_FIGURES[i] for i in indices, built in that order until one of
    `connections` has data (plot -> blank)."""
    blanks: dict[Any, Any] = {}
    for index in indices:
        if any(connection.poll() for connection in connections):
            break
        plot, _, _, build = plots.RUN_FIGURES[index]
        blank = build()
        make_ticks(blank[0])
        blanks[plot] = blank
    return blanks


def make_ticks(figure) -> None:
    """Make each axis's TICKS_MADE ticks now (3-D axes: the time axis's count on each)."""
    major_x, major_y, minor = TICKS_MADE
    for axes in figure.axes:
        axis_list = [axes.xaxis, axes.yaxis, *([axes.zaxis] if hasattr(axes, "zaxis") else [])]
        three_d = len(axis_list) == 3
        for i, axis in enumerate(axis_list):
            axis.get_major_ticks(major_x if i == 0 or three_d else major_y)
            axis.get_minor_ticks(minor)
