"""Run figures' frames: their pixel size, margins and panels, everything of a figure built
before its data (plots.py draws into them; figure_blanks.py builds them ahead)."""

from __future__ import annotations

DPI = 120
PANEL_SIZE_IN = (9.0, 2.6)
MIN_HEIGHT_IN = 3.6
SQUARE_SIZE_IN = (7.5, 6.0)
WIDE_SIZE_IN = (12.0, 5.5)
MARGINS_IN = (0.9, 0.25, 0.6, 0.55)
"""Left, right, top (title) and bottom (x label) margins of every figure [in]."""
LEGEND_ROW_IN = 0.22
"""Extra bottom margin per row of a figure-wide legend below the panels [in]."""
PANEL_GAP_FRACTION = 0.35


def new_figure(rows: int = 1, cols: int = 1, size_in: tuple[float, float] | None = None):
    """A figure with fixed margins (in inches, MARGINS_IN): a layout engine (constrained or
    tight) measured half of each figure's drawing time, for no visible gain here."""
    from matplotlib.figure import Figure

    width, height = size_in or (PANEL_SIZE_IN[0], max(PANEL_SIZE_IN[1] * rows, MIN_HEIGHT_IN))
    figure = Figure(figsize=(width, height), dpi=DPI)
    set_margins(figure)
    return figure


def set_margins(figure, legend_rows: int = 0) -> None:
    """MARGINS_IN around the panels, and LEGEND_ROW_IN below them per row of a legend."""
    width, height = figure.get_size_inches()
    left, right, top, bottom = MARGINS_IN
    bottom += LEGEND_ROW_IN * legend_rows
    figure.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        hspace=PANEL_GAP_FRACTION,
        wspace=PANEL_GAP_FRACTION,
    )


def blank_panels(rows: int):
    """(figure, axes) of `rows` time-series panels before their data: shared time axis, labelled."""
    figure = new_figure(rows)
    axes = figure.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    axes[-1].set_xlabel("time t [s]")
    return figure, axes


def blank_3d():
    """(figure, 3-D axes) of plot_trajectory_3d before its data."""
    figure = new_figure(size_in=SQUARE_SIZE_IN)
    return figure, figure.add_subplot(projection="3d")
