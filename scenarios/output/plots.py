"""PNG figures of runs: per-run plots, and the paper's figures redrawn from a comparison.

Figures are built on matplotlib's object API (`matplotlib.figure.Figure`, rendered by Agg on
save): no pyplot, no backend switch, no global figure registry, so it works headless and leaves
a host program's matplotlib alone. Axes carry units, the reference is drawn dashed, and every
figure has a title and a legend.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.output.controller_looks import line_keywords
from quadcosim.scenarios.output.figure_frames import (
    DPI,
    PANEL_SIZE_IN,
    WIDE_SIZE_IN,
    blank_3d,
    blank_panels,
    new_figure,
    set_margins,
)
from quadcosim.scenarios.output.figure_job import FigureJob
from quadcosim.scenarios.output.outputs import write_atomically
from quadcosim.scenarios.output.png_file import save_png

if TYPE_CHECKING:
    from matplotlib.figure import Figure

REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.2, "label": "reference"}
AXIS_NAMES = ("x", "y", "z")
PULSE_SHADE = {"color": "tab:gray", "alpha": 0.25}
LEGEND_CHAR_IN, LEGEND_ENTRY_IN = 0.06, 0.6
"""Width of a legend label's character at fontsize "small", and of an entry's line sample and
gaps [in]: how many columns fit across a figure."""
PNG_COMPRESS_LEVEL = 1
"""zlib level of the PNGs Pillow writes (the campaign report's figures)."""
MAX_POINTS_PER_LINE = 2 * int(PANEL_SIZE_IN[0] * DPI)
"""Two points per pixel of the widest panel: more cannot be seen."""


def shown(record: FlightRecord) -> FlightRecord:
    """The record as a figure draws its lines: every k-th step, at most MAX_POINTS_PER_LINE
    (a figure cannot show more; a 20 s flight of 2,000 steps is drawn whole)."""
    stride = -(-record.steps // MAX_POINTS_PER_LINE)
    return record if stride <= 1 else record.every(stride)


def _panels(rows: int, title: str, blank=None):
    """(figure, axes) of `rows` time-series panels titled `title` (blank: blank_panels's)."""
    figure, axes = blank or blank_panels(rows)
    figure.suptitle(title)
    return figure, axes


def _save(figure, path: Path) -> Path:
    """Render with Agg (the Figure's own canvas: no pyplot, no backend) and write atomically."""
    return write_atomically(Path(path), lambda tmp: save_png(figure, tmp))


def _figure_legend(figure, axes_list) -> None:
    """One legend for the whole figure, below it, each label once, in as many columns of the
    longest label as fit across the figure."""
    entries: dict[str, object] = {}
    for axes in axes_list:
        handles, labels = axes.get_legend_handles_labels()
        for handle, label in zip(handles, labels, strict=True):
            entries.setdefault(label, handle)
    entry_in = LEGEND_ENTRY_IN + LEGEND_CHAR_IN * max(map(len, entries))
    columns = max(1, min(len(entries), int(figure.get_size_inches()[0] // entry_in)))
    set_margins(figure, legend_rows=-(-len(entries) // columns))
    figure.legend(
        list(entries.values()), list(entries), loc="lower center", ncol=columns, fontsize="small"
    )


def _count(count: int, noun: str) -> str:
    return f"{count} {noun}" + ("" if count == 1 else "s")


def error_norm_m(record: FlightRecord) -> np.ndarray:
    """|p − p_ref| per step [m], shape (N,)."""
    return np.linalg.norm(record.position_m - record.reference_m, axis=1)


def has_mpc(record: FlightRecord) -> bool:
    """Whether an MPC solved at least once in this flight."""
    return bool(np.any(record.mpc_triggered))


def has_alpha(record: FlightRecord) -> bool:
    """Whether the controller reported a fusion weight alpha."""
    return bool(np.any(np.isfinite(record.alpha)))


def _draw_3d(
    axes,
    paths: list[tuple[np.ndarray, dict[str, str]]],
    reference_m: np.ndarray,
    legend: bool = True,
) -> None:
    """The reference and each path (N, 3) [m] with its line keywords (label, color, ...)."""
    axes.plot(*reference_m.T, **REFERENCE_STYLE)
    for path, look in paths:
        axes.plot(*path.T, **look, linewidth=1.4)
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_zlabel("z [m]")
    if legend:
        axes.legend(loc="upper left", fontsize="small")


def plot_trajectory_3d(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """3-D flown path against the reference (blank: blank_3d()'s, or built here)."""
    figure, axes = blank or blank_3d()
    flown = {"label": "flown", "color": "tab:red"}
    _draw_3d(axes, [(record.position_m, flown)], record.reference_m)
    axes.set_title(f"{title}: 3-D trajectory")
    return _save(figure, path)


def plot_position(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """x, y, z against time, each with its reference dashed."""
    figure, axes = _panels(3, f"{title}: position", blank)
    for i, ax in enumerate(axes):
        ax.plot(record.time_s, record.reference_m[:, i], **REFERENCE_STYLE)
        ax.plot(record.time_s, record.position_m[:, i], color="tab:red", label="flown")
        ax.set_ylabel(f"{AXIS_NAMES[i]} [m]")
        ax.legend(loc="upper right", fontsize="small")
    return _save(figure, path)


def plot_error(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """Per-axis error and the 3-D error norm against time."""
    figure, axes = _panels(2, f"{title}: tracking error", blank)
    error = record.position_m - record.reference_m
    for i, name in enumerate(AXIS_NAMES):
        axes[0].plot(record.time_s, error[:, i], label=f"{name} − {name}_ref")
    axes[0].axhline(0.0, **{**REFERENCE_STYLE, "label": "zero error"})
    axes[0].set_ylabel("error [m]")
    axes[1].plot(record.time_s, error_norm_m(record), color="tab:purple", label="|p − p_ref|")
    axes[1].set_ylabel("3-D error [m]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize="small")
    return _save(figure, path)


def plot_inputs(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """U1, U2..U4, rotor thrusts f1..f4 and the external (wind) force against time."""
    figure, axes = _panels(4, f"{title}: inputs", blank)
    t = record.time_s
    axes[0].plot(t, record.thrust_torque[:, 0], label="U1 total thrust")
    axes[0].set_ylabel("U1 [N]")
    for i, name in enumerate(("U2 roll", "U3 pitch", "U4 yaw"), start=1):
        axes[1].plot(t, record.thrust_torque[:, i], label=f"{name} torque")
    axes[1].set_ylabel("torque [N·m]")
    for i in range(4):
        axes[2].plot(t, record.rotor_thrusts_n[:, i], label=f"f{i + 1}")
    axes[2].set_ylabel("rotor thrust [N]")
    for i, name in enumerate(AXIS_NAMES):
        axes[3].plot(t, record.wind_force_n[:, i], label=f"F{name}")
    axes[3].set_ylabel("external force [N]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize="small", ncol=4)
    return _save(figure, path)


def _draw_triggers(axes, record: FlightRecord) -> None:
    times = record.time_s[record.mpc_triggered]
    steps = len(record.mpc_triggered)
    axes.eventplot(
        times,
        colors="tab:red",
        lineoffsets=0.5,
        linelengths=1.0,
        linewidths=0.6,
        label="MPC solved",
    )
    axes.set_yticks([])
    axes.set_ylabel("MPC solve")
    axes.set_title(
        f"MPC solved on {len(times)} of {steps} steps ({100.0 * len(times) / max(steps, 1):.1f} %)",
        fontsize="medium",
    )
    axes.legend(loc="upper right", fontsize="small")


def _draw_error_with_triggers(axes, record: FlightRecord, label: str) -> None:
    error = error_norm_m(record)
    axes.plot(record.time_s, error, color="tab:purple", label=label)
    axes.plot(
        record.time_s[record.mpc_triggered],
        error[record.mpc_triggered],
        ".",
        color="tab:red",
        markersize=3,
        label="MPC solved",
    )
    axes.set_ylabel("3-D error [m]")
    axes.legend(loc="upper right", fontsize="small")


def plot_mpc_triggers(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """When the MPC solved, how long each solve took, and the 3-D error."""
    figure, axes = _panels(3, f"{title}: MPC solves", blank)
    _draw_triggers(axes[0], record)
    solved = record.mpc_triggered
    axes[1].plot(
        record.time_s[solved],
        record.mpc_solve_ms[solved],
        ".",
        markersize=3,
        color="tab:orange",
        label="solve time",
    )
    axes[1].set_ylabel("solve [ms]")
    axes[1].legend(loc="upper right", fontsize="small")
    _draw_error_with_triggers(axes[2], record, "|p − p_ref|")
    return _save(figure, path)


def plot_alpha(record: FlightRecord, path: Path, title: str, blank=None) -> Path:
    """Fusion weight alpha and the position-loop gains against time."""
    figure, axes = _panels(2, f"{title}: fusion weight and PID gains", blank)
    axes[0].plot(record.time_s, record.alpha, color="tab:red", label="α (MPC share)")
    axes[0].set_ylabel("α [-]")
    axes[0].set_ylim(-0.02, 1.02)
    for i, name in enumerate(("Kp [1/s²]", "Ki [1/s³]", "Kd [1/s]")):
        axes[1].plot(record.time_s, record.gains[:, i], label=name)
    axes[1].set_ylabel("gain")
    for ax in axes:
        ax.legend(loc="upper right", fontsize="small")
    return _save(figure, path)


def plot_run(record: FlightRecord, place: Path | Callable[[str], Path], title: str) -> list[Path]:
    """All per-run PNGs, drawn here (run_figures says which)."""
    return [job.draw() for job in run_figures(record, place, title)]


RUN_FIGURES = (
    (plot_trajectory_3d, "trajectory_3d.png", 2, blank_3d),
    (plot_position, "position.png", 3, partial(blank_panels, 3)),
    (plot_error, "error.png", 2, partial(blank_panels, 2)),
    (plot_inputs, "inputs.png", 4, partial(blank_panels, 4)),
    (plot_mpc_triggers, "mpc_triggers.png", 3, partial(blank_panels, 3)),
    (plot_alpha, "alpha.png", 2, partial(blank_panels, 2)),
)
"""Each per-run figure, in their order: plot function, file, cost (its panels, the 3-D one
counts two, as measured: a figure's time is its axes' ticks and text, not its points) and the
builder of its blank (the figure before its data: figure_blanks.py)."""


def run_figures(
    record: FlightRecord, place: Path | Callable[[str], Path], title: str
) -> list[FigureJob]:
    """The per-run PNGs of RUN_FIGURES as FigureJobs (a FigureDrawer draws them beside this
    process); mpc_triggers.png and alpha.png only where they apply. `place` is the folder, or a
    function giving each file's path from its name (ResultFolder.claim). Lines are drawn from
    `shown(record)`; the MPC solves, which a stride could skip, from the whole."""
    path_of = (lambda name: Path(place) / name) if isinstance(place, str | Path) else place
    applies = {plot_mpc_triggers: has_mpc(record), plot_alpha: has_alpha(record)}
    data = {plot_mpc_triggers: record}
    lines = shown(record)
    return [
        FigureJob(plot, data.get(plot, lines), path_of(name), title, cost)
        for plot, name, cost, _ in RUN_FIGURES
        if applies.get(plot, True)
    ]


# ---- the paper's figures, from a comparison ---------------------------------------------------
def plot_fig3(records: Mapping[str, FlightRecord], path: Path) -> Path:
    """Fig. 3: the controllers' 3-D figure-8 paths (controller -> record) and the reference."""
    return _save(fig3_figure(records), path)


def fig3_figure(records: Mapping[str, FlightRecord]) -> Figure:
    """The Figure of plot_fig3, unsaved."""
    figure = new_figure(1, 2, WIDE_SIZE_IN)
    reference = next(iter(records.values())).reference_m
    paths = [(r.position_m, line_keywords(c)) for c, r in records.items()]
    view = figure.add_subplot(1, 2, 1, projection="3d")
    _draw_3d(view, paths, reference, legend=False)
    top = figure.add_subplot(1, 2, 2)
    top.plot(reference[:, 0], reference[:, 1], **REFERENCE_STYLE)
    for position, look in paths:
        top.plot(position[:, 0], position[:, 1], **look, linewidth=1.2)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view", fontsize="medium")
    _figure_legend(figure, [top])
    figure.suptitle(f"Fig. 3: 3-D figure-8 tracking of {_count(len(records), 'controller')}")
    return figure


def plot_fig4(
    pulse: Mapping[str, FlightRecord],
    continuous: Mapping[str, FlightRecord],
    path: Path,
    pulse_interval_s: tuple[float, float] | None,
) -> Path:
    """Fig. 4: altitude z(t) under pulse wind (interval shaded) and under continuous wind."""
    return _save(fig4_figure(pulse, continuous, pulse_interval_s), path)


def fig4_figure(
    pulse: Mapping[str, FlightRecord],
    continuous: Mapping[str, FlightRecord],
    pulse_interval_s: tuple[float, float] | None,
) -> Figure:
    """The Figure of plot_fig4, unsaved."""
    panels = [
        (name, records)
        for name, records in (("pulse wind", pulse), ("continuous wind", continuous))
        if records
    ]
    figure, axes = _panels(len(panels), "Fig. 4: altitude under wind disturbances")
    for ax, (name, records) in zip(axes, panels, strict=True):
        first = next(iter(records.values()))
        ax.plot(first.time_s, first.reference_m[:, 2], **REFERENCE_STYLE)
        for controller, record in records.items():
            ax.plot(
                record.time_s, record.position_m[:, 2], **line_keywords(controller), linewidth=1.1
            )
        ax.set_ylabel("z [m]")
        ax.set_title(name, fontsize="medium")
        if name == "pulse wind" and pulse_interval_s is not None:
            _shade_pulse(ax, pulse_interval_s, flown_until_s=float(first.time_s[-1]))
    _figure_legend(figure, axes)
    return figure


def _shade_pulse(axes, interval_s: tuple[float, float], flown_until_s: float) -> None:
    """Shade the pulse [start, end) s; one that starts after the flight ends is named in the
    panel's title instead (a shade there would stretch the time axis past the flight)."""
    start_s, end_s = interval_s
    if start_s < flown_until_s:
        axes.axvspan(start_s, min(end_s, flown_until_s), **PULSE_SHADE, label="pulse on")
        return
    axes.set_title(
        f"pulse wind (its pulse at {start_s:g}–{end_s:g} s comes after the flight ends)",
        fontsize="medium",
    )


def plot_fig5(record: FlightRecord, path: Path) -> Path:
    """Fig. 5: the parallel controller's MPC solves over time and its 3-D tracking error."""
    figure, axes = _panels(2, "Fig. 5: event-triggered MPC on the nominal figure-8 (parallel)")
    _draw_triggers(axes[0], record)
    _draw_error_with_triggers(axes[1], record, "|p − p_ref| (parallel)")
    return _save(figure, path)


def plot_alpha_by_scenario(records: Mapping[str, FlightRecord], path: Path) -> Path:
    """α(t) of the parallel controller, one line per scenario (scenario -> record)."""
    figure, axes = _panels(1, "Fusion weight α of the parallel controller")
    for scenario, record in records.items():
        axes[0].plot(record.time_s, record.alpha, label=scenario, linewidth=1.0)
    axes[0].set_ylabel("α [-]")
    axes[0].set_ylim(-0.02, 1.02)
    _figure_legend(figure, axes)
    return _save(figure, path)
