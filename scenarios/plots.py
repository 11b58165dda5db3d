"""PNG figures of runs: per-run plots, and the paper's figures redrawn from a comparison.

Figures are built on matplotlib's object API (`matplotlib.figure.Figure`, rendered by Agg on
save): no pyplot, no backend switch, no global figure registry, so it works headless and leaves
a host program's matplotlib alone. Axes carry units, the reference is drawn dashed, and every
figure has a title and a legend.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from quadcosim.scenarios.flight import FlightRecord
from quadcosim.scenarios.outputs import write_atomically

DPI = 120
PANEL_SIZE_IN = (9.0, 2.6)
MIN_HEIGHT_IN = 3.6
SQUARE_SIZE_IN = (7.5, 6.0)
WIDE_SIZE_IN = (12.0, 5.5)
REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.2, "label": "reference"}
AXIS_NAMES = ("x", "y", "z")
CONTROLLER_LABELS = {
    "pid": "(A) PID",
    "mpc": "(B) MPC",
    "cascade": "(C) cascade PID-MPC",
    "parallel": "(D) parallel PID-MPC",
}
CONTROLLER_COLORS = {
    "pid": "tab:blue",
    "mpc": "tab:orange",
    "cascade": "tab:green",
    "parallel": "tab:red",
}
PULSE_SHADE = {"color": "tab:gray", "alpha": 0.25}
MARGINS_IN = (0.9, 0.25, 0.6, 0.55)
"""Left, right, top (title) and bottom (x label) margins of every figure [in]."""
LEGEND_BELOW_IN = 0.45
"""Extra bottom margin for a figure-wide legend below the panels [in]."""
PANEL_GAP_FRACTION = 0.35
PNG_COMPRESS_LEVEL = 1
MAX_POINTS_PER_LINE = 2 * int(PANEL_SIZE_IN[0] * DPI)
"""Two points per pixel of the widest panel: more cannot be seen."""


def _figure(rows: int = 1, cols: int = 1, size_in: tuple[float, float] | None = None):
    """A figure with fixed margins (in inches, MARGINS_IN): a layout engine (constrained or
    tight) measured half of each figure's drawing time, for no visible gain here."""
    from matplotlib.figure import Figure

    width, height = size_in or (PANEL_SIZE_IN[0], max(PANEL_SIZE_IN[1] * rows, MIN_HEIGHT_IN))
    figure = Figure(figsize=(width, height), dpi=DPI)
    _set_margins(figure)
    return figure


def _set_margins(figure, legend_below: bool = False) -> None:
    width, height = figure.get_size_inches()
    left, right, top, bottom = MARGINS_IN
    bottom += LEGEND_BELOW_IN if legend_below else 0.0
    figure.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        hspace=PANEL_GAP_FRACTION,
        wspace=PANEL_GAP_FRACTION,
    )


def shown(record: FlightRecord) -> FlightRecord:
    """The record as a figure draws its lines: every k-th step, at most MAX_POINTS_PER_LINE
    (a figure cannot show more; a 20 s flight of 2,000 steps is drawn whole)."""
    stride = -(-record.steps // MAX_POINTS_PER_LINE)
    return record if stride <= 1 else record.every(stride)


def _panels(rows: int, title: str):
    figure = _figure(rows)
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    figure.suptitle(title)
    axes[-1].set_xlabel("time t [s]")
    return figure, axes


def _save(figure, path: Path) -> Path:
    """Render with Agg (the Figure's own canvas: no pyplot, no backend) and write atomically."""
    return write_atomically(Path(path), lambda tmp: save_png(figure, tmp))


def save_png(figure, path: Path) -> None:
    """PNG with light compression: ~20 % faster to write than the default, ~25 % larger."""
    figure.savefig(path, format="png", pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})


def _figure_legend(figure, axes_list) -> None:
    """One legend for the whole figure, below it, each label once."""
    entries: dict[str, object] = {}
    for axes in axes_list:
        handles, labels = axes.get_legend_handles_labels()
        for handle, label in zip(handles, labels, strict=True):
            entries.setdefault(label, handle)
    _set_margins(figure, legend_below=True)
    figure.legend(
        list(entries.values()),
        list(entries),
        loc="lower center",
        ncol=min(len(entries), 6),
        fontsize="small",
    )


def _label(controller: str) -> str:
    return CONTROLLER_LABELS.get(controller, controller)


def _color(controller: str) -> str | None:
    return CONTROLLER_COLORS.get(controller)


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
    axes, paths: Mapping[str, np.ndarray], reference_m: np.ndarray, legend: bool = True
) -> None:
    axes.plot(*reference_m.T, **REFERENCE_STYLE)
    for label, (path, color) in paths.items():
        axes.plot(*path.T, label=label, color=color, linewidth=1.4)
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_zlabel("z [m]")
    if legend:
        axes.legend(loc="upper left", fontsize="small")


def plot_trajectory_3d(record: FlightRecord, path: Path, title: str) -> Path:
    """3-D flown path against the reference."""
    figure = _figure(size_in=SQUARE_SIZE_IN)
    axes = figure.add_subplot(projection="3d")
    _draw_3d(axes, {"flown": (record.position_m, "tab:red")}, record.reference_m)
    axes.set_title(f"{title}: 3-D trajectory")
    return _save(figure, path)


def plot_position(record: FlightRecord, path: Path, title: str) -> Path:
    """x, y, z against time, each with its reference dashed."""
    figure, axes = _panels(3, f"{title}: position")
    for i, ax in enumerate(axes):
        ax.plot(record.time_s, record.reference_m[:, i], **REFERENCE_STYLE)
        ax.plot(record.time_s, record.position_m[:, i], color="tab:red", label="flown")
        ax.set_ylabel(f"{AXIS_NAMES[i]} [m]")
        ax.legend(loc="upper right", fontsize="small")
    return _save(figure, path)


def plot_error(record: FlightRecord, path: Path, title: str) -> Path:
    """Per-axis error and the 3-D error norm against time."""
    figure, axes = _panels(2, f"{title}: tracking error")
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


def plot_inputs(record: FlightRecord, path: Path, title: str) -> Path:
    """U1, U2..U4, rotor thrusts f1..f4 and the external (wind) force against time."""
    figure, axes = _panels(4, f"{title}: inputs")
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


def plot_mpc_triggers(record: FlightRecord, path: Path, title: str) -> Path:
    """When the MPC solved, how long each solve took, and the 3-D error."""
    figure, axes = _panels(3, f"{title}: MPC solves")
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


def plot_alpha(record: FlightRecord, path: Path, title: str) -> Path:
    """Fusion weight alpha and the position-loop gains against time."""
    figure, axes = _panels(2, f"{title}: fusion weight and PID gains")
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
    """All per-run PNGs; mpc_triggers.png and alpha.png only where they apply. `place` is the
    folder, or a function giving each file's path from its name (ResultFolder.claim). Lines are
    drawn from `shown(record)`; the MPC solves, which a stride could skip, from the whole."""
    path_of = (lambda name: Path(place) / name) if isinstance(place, str | Path) else place
    lines = shown(record)
    plots = [
        (plot_trajectory_3d, lines, "trajectory_3d.png"),
        (plot_position, lines, "position.png"),
        (plot_error, lines, "error.png"),
        (plot_inputs, lines, "inputs.png"),
    ]
    if has_mpc(record):
        plots.append((plot_mpc_triggers, record, "mpc_triggers.png"))
    if has_alpha(record):
        plots.append((plot_alpha, lines, "alpha.png"))
    return [plot(data, path_of(name), title) for plot, data, name in plots]


# ---- the paper's figures, from a comparison ---------------------------------------------------
def plot_fig3(records: Mapping[str, FlightRecord], path: Path) -> Path:
    """Fig. 3: the controllers' 3-D figure-8 paths (controller -> record) and the reference."""
    figure = _figure(1, 2, WIDE_SIZE_IN)
    reference = next(iter(records.values())).reference_m
    paths = {_label(c): (r.position_m, _color(c)) for c, r in records.items()}
    view = figure.add_subplot(1, 2, 1, projection="3d")
    _draw_3d(view, paths, reference, legend=False)
    top = figure.add_subplot(1, 2, 2)
    top.plot(reference[:, 0], reference[:, 1], **REFERENCE_STYLE)
    for label, (position, color) in paths.items():
        top.plot(position[:, 0], position[:, 1], label=label, color=color, linewidth=1.2)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("top view", fontsize="medium")
    _figure_legend(figure, [top])
    figure.suptitle("Fig. 3: 3-D figure-8 tracking of the four controllers")
    return _save(figure, path)


def plot_fig4(
    pulse: Mapping[str, FlightRecord],
    continuous: Mapping[str, FlightRecord],
    path: Path,
    pulse_interval_s: tuple[float, float] | None,
) -> Path:
    """Fig. 4: altitude z(t) under pulse wind (interval shaded) and under continuous wind."""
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
                record.time_s,
                record.position_m[:, 2],
                label=_label(controller),
                color=_color(controller),
                linewidth=1.1,
            )
        if name == "pulse wind" and pulse_interval_s is not None:
            ax.axvspan(*pulse_interval_s, **PULSE_SHADE, label="pulse on")
        ax.set_ylabel("z [m]")
        ax.set_title(name, fontsize="medium")
    _figure_legend(figure, axes)
    return _save(figure, path)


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
