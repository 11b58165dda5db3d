"""The campaign report's figures as PNG bytes: metric boxes per controller, metric against a factor.

Each function takes the numbers to draw (already grouped by panel = scenario, then controller)
and returns a PNG. matplotlib's object API with its Agg canvas (no pyplot, no backend switch, no
layout engine: fixed margins), imported only when a figure is drawn.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from quadcosim.scenarios.output.controller_looks import CONTROLLER_COLORS
from quadcosim.scenarios.output.plots import PNG_COMPRESS_LEVEL

DPI = 100
PANEL_SIZE_IN = (4.0, 3.2)
MAX_COLUMNS = 3
MARGIN_LEFT_IN, MARGIN_RIGHT_IN, MARGIN_TOP_IN, MARGIN_BOTTOM_IN = 0.8, 0.2, 0.6, 0.55
LEGEND_IN = 0.45
GAP_FRACTION = 0.35
FALLBACK_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")
BAND_ALPHA = 0.2
POINT_ALPHA = 0.35
JITTER_WIDTH = 0.15
AXIS_MARGIN_FRACTION = 0.05


@dataclass(frozen=True)
class Series:
    """One controller's numbers in one panel.

    Box plots use `values`; factor plots draw the points (x, values) if any, and a line of
    `centres` -> `medians` with the band lows..highs (NaN where undefined).
    """

    controller: str
    values: np.ndarray
    x: np.ndarray | None = None
    centres: np.ndarray | None = None
    medians: np.ndarray | None = None
    lows: np.ndarray | None = None
    highs: np.ndarray | None = None
    marker_x: float | None = None
    """A level to mark with a dashed vertical line (where the controller first diverged)."""


@dataclass(frozen=True)
class Panel:
    """One scenario (and grid level) of a figure: its title and one Series per controller."""

    title: str
    series: Sequence[Series]
    y_max: float | None = None
    """Top of the value axis (e.g. the largest value of a completed flight); values above it
    are drawn as triangles on the top edge and counted in the panel."""


def controller_colors(controllers: Sequence[str]) -> dict[str, str]:
    """The house colour of each known controller, a fallback colour for the others."""
    spare = iter(FALLBACK_COLORS * (1 + len(controllers) // len(FALLBACK_COLORS)))
    return {name: CONTROLLER_COLORS.get(name) or next(spare) for name in controllers}


def _figure(panels: int, legend: bool):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    columns = min(panels, MAX_COLUMNS)
    rows = math.ceil(panels / columns)
    width = PANEL_SIZE_IN[0] * columns
    height = PANEL_SIZE_IN[1] * rows + (LEGEND_IN if legend else 0.0)
    figure = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(figure)
    bottom = MARGIN_BOTTOM_IN + (LEGEND_IN if legend else 0.0)
    figure.subplots_adjust(
        left=MARGIN_LEFT_IN / width,
        right=1.0 - MARGIN_RIGHT_IN / width,
        top=1.0 - MARGIN_TOP_IN / height,
        bottom=bottom / height,
        hspace=GAP_FRACTION * 1.6,
        wspace=GAP_FRACTION,
    )
    axes = figure.subplots(rows, columns, squeeze=False).ravel()
    for unused in axes[panels:]:
        unused.set_visible(False)
    return figure, axes[:panels]


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return buffer.getvalue()


def _legend(figure, colors: dict[str, str]) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=color, linewidth=3) for color in colors.values()]
    figure.legend(
        handles, list(colors), loc="lower center", ncol=min(len(colors), 6), fontsize="small"
    )


def _clip_above(axes, panel: Panel, colors: dict[str, str], positions: Sequence) -> None:
    """Cut the value axis at panel.y_max: what lies above becomes a triangle on the edge."""
    if panel.y_max is None:
        return
    above = 0
    for series, position in zip(panel.series, positions, strict=True):
        over = series.values > panel.y_max
        if position is None or not np.any(over):
            continue
        above += int(np.count_nonzero(over))
        x = np.full(np.count_nonzero(over), position) if np.isscalar(position) else position[over]
        axes.scatter(
            x,
            np.full(len(x), panel.y_max),
            marker="^",
            s=30,
            clip_on=False,
            color=colors[series.controller],
            zorder=3,
        )
    if above:
        shown = [s.values[s.values <= panel.y_max] for s in panel.series]
        shown += [part for s in panel.series for part in (s.medians, s.lows) if part is not None]
        finite = np.concatenate([part[np.isfinite(part)] for part in shown] or [np.empty(0)])
        lowest = float(np.min(finite)) if len(finite) else 0.0
        axes.set_ylim(lowest - AXIS_MARGIN_FRACTION * (panel.y_max - lowest), panel.y_max)
        axes.text(
            0.02,
            0.97,
            f"\N{BLACK UP-POINTING TRIANGLE} {above} above the axis",
            transform=axes.transAxes,
            ha="left",
            va="top",
            fontsize="small",
        )


def _no_data(axes) -> None:
    axes.text(0.5, 0.5, "no finite values", ha="center", va="center", transform=axes.transAxes)
    axes.set_xticks([])
    axes.set_yticks([])


def box_plot(title: str, ylabel: str, panels: Sequence[Panel]) -> bytes:
    """A box per controller (finite values only, points overlaid), one panel per scenario."""
    figure, axes_list = _figure(len(panels), legend=False)
    figure.suptitle(title)
    names = list(dict.fromkeys(s.controller for panel in panels for s in panel.series))
    colors = controller_colors(names)
    jitter = np.random.default_rng(0)
    for axes, panel in zip(axes_list, panels, strict=True):
        shown = [(i, s) for i, s in enumerate(panel.series, start=1) if len(s.values)]
        axes.set_title(panel.title, fontsize="medium")
        axes.set_ylabel(ylabel)
        if not shown:
            _no_data(axes)
            continue
        boxes = axes.boxplot(
            [s.values for _, s in shown],
            positions=[i for i, _ in shown],
            widths=0.6,
            patch_artist=True,
            showfliers=False,
            medianprops={"color": "black"},
        )
        for patch, (_, series) in zip(boxes["boxes"], shown, strict=True):
            patch.set_facecolor(colors[series.controller])
            patch.set_alpha(0.45)
        for i, series in shown:
            spread = jitter.uniform(-JITTER_WIDTH, JITTER_WIDTH, len(series.values))
            axes.scatter(i + spread, series.values, s=8, color=colors[series.controller], alpha=0.7)
        _clip_above(axes, panel, colors, range(1, len(panel.series) + 1))
        axes.set_xticks(range(1, len(panel.series) + 1))
        axes.set_xticklabels([s.controller for s in panel.series])
    return _png(figure)


def factor_plot(title: str, xlabel: str, ylabel: str, panels: Sequence[Panel]) -> bytes:
    """Per panel and controller: the points (x, value), the median line over `centres` and its
    95 % CI band, and a dashed line at marker_x; one legend of controllers below."""
    figure, axes_list = _figure(len(panels), legend=True)
    figure.suptitle(title)
    names = list(dict.fromkeys(s.controller for panel in panels for s in panel.series))
    colors = controller_colors(names)
    for axes, panel in zip(axes_list, panels, strict=True):
        axes.set_title(panel.title, fontsize="medium")
        axes.set_xlabel(xlabel)
        axes.set_ylabel(ylabel)
        drawn = False
        for series in panel.series:
            color = colors[series.controller]
            if series.x is not None and len(series.x):
                axes.scatter(series.x, series.values, s=8, color=color, alpha=POINT_ALPHA)
                drawn = True
            if series.centres is not None and np.any(np.isfinite(series.medians)):
                axes.plot(series.centres, series.medians, "o-", color=color, markersize=4)
                band = np.isfinite(series.lows) & np.isfinite(series.highs)
                axes.fill_between(
                    series.centres[band],
                    series.lows[band],
                    series.highs[band],
                    color=color,
                    alpha=BAND_ALPHA,
                    linewidth=0,
                )
                drawn = True
            if series.marker_x is not None:
                axes.axvline(series.marker_x, color=color, linestyle="--", linewidth=1.2)
        if not drawn:
            _no_data(axes)
        else:
            _clip_above(axes, panel, colors, [s.x for s in panel.series])
    _legend(figure, colors)
    return _png(figure)
