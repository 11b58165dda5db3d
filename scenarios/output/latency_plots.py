"""PNG figures of the latency command: latency histogram, tracking RMSE against injected delay.

matplotlib's object API (Figure, rendered by Agg on save), no pyplot, as in
scenarios/output/plots.py.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from quadcosim.scenarios.output.outputs import write_atomically
from quadcosim.scenarios.output.png_file import save_png

DPI = 120
SIZE_IN = (8.0, 4.5)
BINS = 60
PERCENTILE_STYLES = ((50, "tab:green"), (95, "tab:orange"), (99, "tab:red"))


def _figure():
    from matplotlib.figure import Figure

    return Figure(figsize=SIZE_IN, dpi=DPI, layout="constrained")


def plot_latency_histogram(latency_ms: Sequence[float], path: Path, title: str) -> Path:
    """Histogram of state->actuator latency [ms] with its p50/p95/p99 marked."""
    values = np.asarray(latency_ms, dtype=float)
    figure = _figure()
    axes = figure.add_subplot()
    if values.size:
        axes.hist(values, bins=BINS, color="tab:blue", alpha=0.8, label=f"{values.size} steps")
        for p, color in PERCENTILE_STYLES:
            value = float(np.percentile(values, p))
            axes.axvline(value, color=color, linestyle="--", label=f"p{p} = {value:.3f} ms")
        axes.set_yscale("log")
    axes.set_xlabel("state -> actuator latency [ms]")
    axes.set_ylabel("steps")
    axes.set_title(title)
    axes.legend()
    return write_atomically(Path(path), lambda tmp: save_png(figure, tmp))


def plot_rmse_against_delay(
    delay_ms: Sequence[float],
    rmse_m: Sequence[float],
    p99_ms: Sequence[float],
    path: Path,
    title: str,
) -> Path:
    """Tracking RMSE [m] against injected one-way delay [ms], with the measured p99 latency."""
    figure = _figure()
    axes = figure.add_subplot()
    axes.plot(delay_ms, rmse_m, "o-", color="tab:red", label="tracking RMSE")
    axes.set_xlabel("injected one-way delay [ms]")
    axes.set_ylabel("composite RMSE [m]")
    twin = axes.twinx()
    twin.plot(delay_ms, p99_ms, "s--", color="tab:gray", label="p99 latency")
    twin.set_ylabel("p99 state -> actuator latency [ms]")
    axes.set_title(title)
    lines = axes.get_lines() + twin.get_lines()
    axes.legend(lines, [line.get_label() for line in lines], loc="upper left")
    return write_atomically(Path(path), lambda tmp: save_png(figure, tmp))
