"""The paper's figures of a comparison: which flights each is drawn from, and how to draw it.

DIR/fig3_trajectories_3d.png (figure8, every controller), fig4_altitude_wind.png (pulse-wind
and continuous-wind), fig5_triggers.png (figure8, parallel), alpha.png (parallel, every
scenario). A figure whose flights are all missing is skipped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from quadcosim.scenarios.output import plots
from quadcosim.scenarios.spec.scenario import Scenario
from quadcosim.scenarios.spec.wind import PulseForce

if TYPE_CHECKING:
    from quadcosim.scenarios.experiments.comparison import Comparison

FIGURE_FILES = {
    "fig3": "fig3_trajectories_3d.png",
    "fig4": "fig4_altitude_wind.png",
    "fig5": "fig5_triggers.png",
    "alpha": "alpha.png",
}
Place = Callable[[str], Path]
"""place(file name) -> the path to write it at (ResultFolder.claim)."""


def pulse_interval_s(scenario: Scenario) -> tuple[float, float] | None:
    """[start, end) of the scenario's first pulse disturbance [s], None without one."""
    pulses = sorted(
        (d for d in scenario.disturbances if isinstance(d, PulseForce)), key=lambda d: d.start_s
    )
    return (pulses[0].start_s, pulses[0].end_s) if pulses else None


def _fig3(comparison: Comparison, place: Place) -> Path | None:
    nominal = comparison.records("figure8")
    return plots.plot_fig3(nominal, place(FIGURE_FILES["fig3"])) if nominal else None


def _fig4(comparison: Comparison, place: Place) -> Path | None:
    pulse, continuous = comparison.records("pulse-wind"), comparison.records("continuous-wind")
    if not (pulse or continuous):
        return None
    scenario = next((s for s in comparison.scenarios if s.name == "pulse-wind"), None)
    interval = pulse_interval_s(scenario) if scenario is not None else None
    return plots.plot_fig4(pulse, continuous, place(FIGURE_FILES["fig4"]), interval)


def _fig5(comparison: Comparison, place: Place) -> Path | None:
    nominal = comparison.records("figure8", ["parallel"])
    return plots.plot_fig5(nominal["parallel"], place(FIGURE_FILES["fig5"])) if nominal else None


def _alpha(comparison: Comparison, place: Place) -> Path | None:
    alphas = {
        s.name: r
        for s in comparison.scenarios
        if (r := comparison.records(s.name, ["parallel"]).get("parallel")) is not None
    }
    return plots.plot_alpha_by_scenario(alphas, place(FIGURE_FILES["alpha"])) if alphas else None


@dataclass(frozen=True)
class FigureSpec:
    """One of the paper's figures: its key in FIGURE_FILES, the flights it is drawn from
    (scenario and controller names; None: every one of the comparison's) and how to draw it
    (None when none of its flights is there)."""

    key: str
    scenarios: tuple[str, ...] | None
    controllers: tuple[str, ...] | None
    draw: Callable[[Comparison, Place], Path | None]

    def flights(self, plan: Sequence[tuple[str, str]]) -> set[tuple[str, str]]:
        """The (scenario, controller) pairs of `plan` this figure is drawn from."""
        return {
            (s, c)
            for s, c in plan
            if (self.scenarios is None or s in self.scenarios)
            and (self.controllers is None or c in self.controllers)
        }


FIGURES = (
    FigureSpec("fig3", ("figure8",), None, _fig3),
    FigureSpec("fig4", ("pulse-wind", "continuous-wind"), None, _fig4),
    FigureSpec("fig5", ("figure8",), ("parallel",), _fig5),
    FigureSpec("alpha", None, ("parallel",), _alpha),
)
"""In FIGURE_FILES' order, the order summary.md lists them in."""


def draw_figures(comparison: Comparison, place: Place) -> list[Path]:
    """The paper's figures redrawn from the comparison, each at place(file name); each skipped
    if its flights are missing."""
    return [path for spec in FIGURES if (path := spec.draw(comparison, place)) is not None]
