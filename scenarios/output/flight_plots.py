"""A run's figures, each in two phases: its sketch (the figure, axes, labels, title, empty lines
and legend: all that is known before the flight) and its fill (the data, the limits, the PNG).

`plot_X(record, path, title)` sketches and fills at once. A FigureDrawer (figure_drawer.py)
sketches each figure of `run_sketches` in a drawing process while the flight flies, renders the
sketch once there (ticks created, text laid out), then fills it with the record: the same calls
in the same order, so the PNG is the same pixel for pixel, and a sketch not used costs nothing
but its time. A figure's drawing time is its ticks and text, not its points, so this moves most
of it before the data exists.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.output.figure_job import FigureJob, FigurePlan
from quadcosim.scenarios.output.plots import (
    AXIS_NAMES,
    REFERENCE_STYLE,
    SQUARE_SIZE_IN,
    draw_triggers,
    error_norm_m,
    has_alpha,
    has_mpc,
    new_figure,
    new_panels,
    save_figure,
    shown,
)

MPC_FREE_CONTROLLERS = ("pid", "betaflight-pid")
"""Controllers that never solve an MPC: run_sketches expects no mpc_triggers.png of them."""
FUSING_PREFIX = "parallel"
"""Controllers named so report a fusion weight α: run_sketches expects alpha.png of them."""
LEGEND = {"loc": "upper right", "fontsize": "small"}
FLOWN = {"color": "tab:red", "label": "flown"}


@dataclass(frozen=True)
class Sketch:
    """A figure before its data: its axes, and its lines in the order their fill sets them."""

    figure: Any
    axes: tuple[Any, ...]
    lines: tuple[Any, ...]
    levels: tuple[tuple[Any, float], ...] = ()
    """(horizontal line across its axes, its y): counted in its axes' limits at y exactly."""


def _fill(sketch: Sketch, series: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
    """Each line's (x, y), then each axes' limits from its data, as plotting them would. A
    level is left out of `relim`, which would take its y back from the axes' fraction through
    the current limits (1e-17 off, enough to rescale an axis whose data are all 0), and its y
    counted as given."""
    for line, (x, y) in zip(sketch.lines, series, strict=True):
        line.set_data(x, y)
    for line, _ in sketch.levels:
        line.set_visible(False)
    for axes in sketch.axes:
        axes.relim(visible_only=True)
    for line, y in sketch.levels:
        line.set_visible(True)
        line.axes.update_datalim([(0.0, y)], updatex=False)
    for axes in sketch.axes:
        axes.autoscale(enable=None)  # autoscaled where it was (not where a limit was set)


def _legends(axes: Sequence[Any], **keywords: Any) -> None:
    for ax in axes:
        ax.legend(**LEGEND, **keywords)


# ---- 3-D trajectory -------------------------------------------------------------------------
def sketch_trajectory_3d(title: str) -> Sketch:
    figure = new_figure(size_in=SQUARE_SIZE_IN)
    axes = figure.add_subplot(projection="3d")
    reference = axes.plot([], [], [], **REFERENCE_STYLE)[0]
    flown = axes.plot([], [], [], **FLOWN, linewidth=1.4)[0]
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_zlabel("z [m]")
    axes.legend(loc="upper left", fontsize="small")
    axes.set_title(f"{title}: 3-D trajectory")
    return Sketch(figure, (axes,), (reference, flown))


def plot_trajectory_3d(
    record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None
) -> Path:
    """3-D flown path against the reference."""
    sketch = sketch or sketch_trajectory_3d(title)
    axes = sketch.axes[0]
    for line, points, had_data in zip(
        sketch.lines, (record.reference_m, record.position_m), (False, True), strict=True
    ):
        line.set_data_3d(*points.T)
        axes.auto_scale_xyz(*points.T, had_data)
    return save_figure(sketch.figure, path)


# ---- position -------------------------------------------------------------------------------
def sketch_position(title: str) -> Sketch:
    figure, axes = new_panels(3, f"{title}: position")
    lines = []
    for i, ax in enumerate(axes):
        lines += ax.plot([], [], **REFERENCE_STYLE)
        lines += ax.plot([], [], **FLOWN)
        ax.set_ylabel(f"{AXIS_NAMES[i]} [m]")
        ax.legend(**LEGEND)
    return Sketch(figure, tuple(axes), tuple(lines))


def plot_position(
    record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None
) -> Path:
    """x, y, z against time, each with its reference dashed."""
    sketch = sketch or sketch_position(title)
    t = record.time_s
    series = []
    for i in range(3):
        series += [(t, record.reference_m[:, i]), (t, record.position_m[:, i])]
    _fill(sketch, series)
    return save_figure(sketch.figure, path)


# ---- tracking error -------------------------------------------------------------------------
def sketch_error(title: str) -> Sketch:
    figure, axes = new_panels(2, f"{title}: tracking error")
    lines = []
    for name in AXIS_NAMES:
        lines += axes[0].plot([], [], label=f"{name} − {name}_ref")
    zero = axes[0].axhline(0.0, **{**REFERENCE_STYLE, "label": "zero error"})
    axes[0].set_ylabel("error [m]")
    lines += axes[1].plot([], [], color="tab:purple", label="|p − p_ref|")
    axes[1].set_ylabel("3-D error [m]")
    _legends(axes)
    return Sketch(figure, tuple(axes), tuple(lines), ((zero, 0.0),))


def plot_error(record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None) -> Path:
    """Per-axis error and the 3-D error norm against time."""
    sketch = sketch or sketch_error(title)
    t, error = record.time_s, record.position_m - record.reference_m
    _fill(sketch, [(t, error[:, i]) for i in range(3)] + [(t, error_norm_m(record))])
    return save_figure(sketch.figure, path)


# ---- inputs ---------------------------------------------------------------------------------
def sketch_inputs(title: str) -> Sketch:
    figure, axes = new_panels(4, f"{title}: inputs")
    lines = axes[0].plot([], [], label="U1 total thrust")
    axes[0].set_ylabel("U1 [N]")
    for name in ("U2 roll", "U3 pitch", "U4 yaw"):
        lines += axes[1].plot([], [], label=f"{name} torque")
    axes[1].set_ylabel("torque [N·m]")
    for i in range(4):
        lines += axes[2].plot([], [], label=f"f{i + 1}")
    axes[2].set_ylabel("rotor thrust [N]")
    for name in AXIS_NAMES:
        lines += axes[3].plot([], [], label=f"F{name}")
    axes[3].set_ylabel("external force [N]")
    _legends(axes, ncol=4)
    return Sketch(figure, tuple(axes), tuple(lines))


def plot_inputs(record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None) -> Path:
    """U1, U2..U4, rotor thrusts f1..f4 and the external (wind) force against time."""
    sketch = sketch or sketch_inputs(title)
    t = record.time_s
    columns = [record.thrust_torque[:, i] for i in range(4)]
    columns += [record.rotor_thrusts_n[:, i] for i in range(4)]
    columns += [record.wind_force_n[:, i] for i in range(3)]
    _fill(sketch, [(t, y) for y in columns])
    return save_figure(sketch.figure, path)


# ---- MPC solves -----------------------------------------------------------------------------
def sketch_mpc_triggers(title: str) -> Sketch:
    figure, axes = new_panels(3, f"{title}: MPC solves")
    axes[0].set_yticks([])
    axes[0].set_ylabel("MPC solve")
    lines = axes[1].plot([], [], ".", markersize=3, color="tab:orange", label="solve time")
    axes[1].set_ylabel("solve [ms]")
    lines += axes[2].plot([], [], color="tab:purple", label="|p − p_ref|")
    lines += axes[2].plot([], [], ".", color="tab:red", markersize=3, label="MPC solved")
    axes[2].set_ylabel("3-D error [m]")
    _legends(axes[1:])
    return Sketch(figure, tuple(axes), tuple(lines))


def plot_mpc_triggers(
    record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None
) -> Path:
    """When the MPC solved (its events drawn here: their count is in the panel's title), how
    long each solve took, and the 3-D error."""
    sketch = sketch or sketch_mpc_triggers(title)
    solved, t, error = record.mpc_triggered, record.time_s, error_norm_m(record)
    _fill(
        sketch, [(t[solved], record.mpc_solve_ms[solved]), (t, error), (t[solved], error[solved])]
    )
    draw_triggers(sketch.axes[0], record)
    return save_figure(sketch.figure, path)


# ---- fusion weight --------------------------------------------------------------------------
def sketch_alpha(title: str) -> Sketch:
    figure, axes = new_panels(2, f"{title}: fusion weight and PID gains")
    lines = axes[0].plot([], [], color="tab:red", label="α (MPC share)")
    axes[0].set_ylabel("α [-]")
    axes[0].set_ylim(-0.02, 1.02)
    for name in ("Kp [1/s²]", "Ki [1/s³]", "Kd [1/s]"):
        lines += axes[1].plot([], [], label=name)
    axes[1].set_ylabel("gain")
    _legends(axes)
    return Sketch(figure, tuple(axes), tuple(lines))


def plot_alpha(record: FlightRecord, path: Path, title: str, sketch: Sketch | None = None) -> Path:
    """Fusion weight alpha and the position-loop gains against time."""
    sketch = sketch or sketch_alpha(title)
    t = record.time_s
    _fill(sketch, [(t, record.alpha)] + [(t, record.gains[:, i]) for i in range(3)])
    return save_figure(sketch.figure, path)


# ---- the run's figures ----------------------------------------------------------------------
BASE = (
    (plot_trajectory_3d, sketch_trajectory_3d, "trajectory_3d.png", 2),
    (plot_position, sketch_position, "position.png", 3),
    (plot_error, sketch_error, "error.png", 2),
    (plot_inputs, sketch_inputs, "inputs.png", 4),
)
"""(plot, sketch, file, cost) of the figures every run draws; cost: its panels (the 3-D one
counts two), as measured: a figure's time is its axes' ticks and text, not its points."""
MPC = (plot_mpc_triggers, sketch_mpc_triggers, "mpc_triggers.png", 3)
ALPHA = (plot_alpha, sketch_alpha, "alpha.png", 2)


def run_sketches(controller: str, title: str) -> list[FigurePlan]:
    """The figures a run of `controller` is expected to draw (run_figures decides from its
    record: a wrong guess costs a sketch's time, never a figure)."""
    figures = [*BASE]
    if controller not in MPC_FREE_CONTROLLERS:
        figures.append(MPC)
    if controller.startswith(FUSING_PREFIX):
        figures.append(ALPHA)
    return [FigurePlan(sketch, title, cost) for _, sketch, _, cost in figures]


def plot_run(record: FlightRecord, place: Path | Callable[[str], Path], title: str) -> list[Path]:
    """All per-run PNGs, drawn here (run_figures says which)."""
    return [job.draw() for job in run_figures(record, place, title)]


def run_figures(
    record: FlightRecord, place: Path | Callable[[str], Path], title: str
) -> list[FigureJob]:
    """The per-run PNGs as FigureJobs (a FigureDrawer draws them beside this process);
    mpc_triggers.png and alpha.png only where they apply. `place` is the folder, or a function
    giving each file's path from its name (ResultFolder.claim). Lines are drawn from
    `shown(record)`; the MPC solves, which a stride could skip, from the whole."""
    path_of = (lambda name: Path(place) / name) if isinstance(place, str | Path) else place
    lines = shown(record)
    figures = [(*figure, lines) for figure in BASE]
    if has_mpc(record):
        figures.append((*MPC, record))
    if has_alpha(record):
        figures.append((*ALPHA, lines))
    return [
        FigureJob(plot, data, path_of(name), title, cost, sketch)
        for plot, sketch, name, cost, data in figures
    ]
