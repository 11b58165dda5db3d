"""The figures: every controller in a look of its own, titles that say what is drawn, and a run's
figures pinned (panels, series, pixel size)."""

import colorsys

import pytest
from PIL import Image

from quadcosim.registry import (
    ALL_CONTROLLER_NAMES,
    CONTROLLER_NAMES,
    OFFSET_FREE_CONTROLLER_NAMES,
    OFFSET_FREE_SUFFIX,
)
from quadcosim.scenarios.executor.flight_worker import run_flight
from quadcosim.scenarios.experiments.compare import run_compare
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.output import plots
from quadcosim.scenarios.output.controller_looks import CONTROLLER_COLORS, CONTROLLER_LOOKS
from quadcosim.scenarios.output.plots import fig3_figure, fig4_figure

HUE_RESOLUTION = 1.0 / 255.0
"""Hue [0, 1) a colour's 8-bit channels resolve: a darker shade, rounded to 8 bits, moves the hue
by less than this; two colours closer than this are one hue."""


@pytest.fixture(scope="module")
def comparison():
    """Every controller flown for 0.3 s on the scenarios figures 3 and 4 draw."""
    scenarios = ["figure8", "pulse-wind", "continuous-wind"]
    return run_compare(scenarios, list(ALL_CONTROLLER_NAMES), duration_s=0.3)


def hue_distance(a: str, b: str) -> float:
    """How far apart two colours' hues lie on the hue circle [0, 0.5]."""
    from matplotlib.colors import to_rgb  # here, in each helper: collection needs no matplotlib

    turn = abs(colorsys.rgb_to_hsv(*to_rgb(a))[0] - colorsys.rgb_to_hsv(*to_rgb(b))[0])
    return min(turn, 1.0 - turn)


def drawn_looks(axes) -> dict[str, tuple[str, str]]:
    """Legend label -> (colour #rrggbb, line style) of each labelled line but the reference."""
    from matplotlib.colors import to_hex

    return {
        line.get_label(): (to_hex(line.get_color()), line.get_linestyle())
        for line in axes.get_lines()
        if line.get_label() != "reference" and not line.get_label().startswith("_")
    }


def expected_looks(controllers) -> dict[str, tuple[str, str]]:
    from matplotlib.colors import to_hex

    looks = (CONTROLLER_LOOKS[c] for c in controllers)
    return {look.label: (to_hex(look.color), look.linestyle) for look in looks}


def test_every_controller_has_a_colour_of_its_own() -> None:
    from matplotlib.colors import to_hex

    assert tuple(CONTROLLER_LOOKS) == ALL_CONTROLLER_NAMES
    colors = [to_hex(CONTROLLER_COLORS[c]) for c in ALL_CONTROLLER_NAMES]
    assert len(set(colors)) == len(ALL_CONTROLLER_NAMES), colors
    assert len({look.label for look in CONTROLLER_LOOKS.values()}) == len(ALL_CONTROLLER_NAMES)


@pytest.mark.parametrize("variant", OFFSET_FREE_CONTROLLER_NAMES)
def test_an_offset_free_variant_is_its_paper_controllers_hue_dashed(variant: str) -> None:
    paper = CONTROLLER_LOOKS[variant.removesuffix(OFFSET_FREE_SUFFIX)]
    look = CONTROLLER_LOOKS[variant]
    assert hue_distance(look.color, paper.color) <= HUE_RESOLUTION
    other_papers = [CONTROLLER_LOOKS[c] for c in CONTROLLER_NAMES if CONTROLLER_LOOKS[c] != paper]
    assert all(hue_distance(look.color, o.color) > HUE_RESOLUTION for o in other_papers)
    assert (paper.linestyle, look.linestyle) == ("-", "--")
    assert look.label.startswith(paper.label)


def test_fig3_draws_each_flown_controller_in_its_look_and_counts_them(comparison) -> None:
    records = comparison.records("figure8")
    assert tuple(records) == ALL_CONTROLLER_NAMES
    figure = fig3_figure(records)
    view, top = figure.axes
    for axes in (view, top):
        assert drawn_looks(axes) == expected_looks(ALL_CONTROLLER_NAMES)
    assert figure.get_suptitle().endswith(f"tracking of {len(ALL_CONTROLLER_NAMES)} controllers")


def test_fig3_title_counts_what_was_flown_not_a_fixed_number(comparison) -> None:
    records = comparison.records("figure8", ["pid", "parallel-of"])
    assert fig3_figure(records).get_suptitle().endswith("tracking of 2 controllers")
    one = comparison.records("figure8", ["mpc"])
    assert fig3_figure(one).get_suptitle().endswith("tracking of 1 controller")


def test_fig4_draws_both_panels_in_the_same_looks(comparison) -> None:
    pulse, continuous = comparison.records("pulse-wind"), comparison.records("continuous-wind")
    figure = fig4_figure(pulse, continuous, pulse_interval_s=None)
    assert len(figure.axes) == 2
    for axes in figure.axes:
        assert drawn_looks(axes) == expected_looks(ALL_CONTROLLER_NAMES)


def test_fig4_names_a_pulse_after_the_flight_instead_of_shading_it(comparison) -> None:
    pulse = comparison.records("pulse-wind", ["pid"])
    flown_s = float(pulse["pid"].time_s[-1])
    after = fig4_figure(pulse, {}, pulse_interval_s=(flown_s + 1.0, flown_s + 1.5))
    assert "comes after the flight ends" in after.axes[0].get_title()
    assert after.axes[0].get_xlim()[1] < flown_s + 1.0
    during = fig4_figure(pulse, {}, pulse_interval_s=(0.0, 0.1))
    assert during.axes[0].get_title() == "pulse wind"
    assert "pulse on" in during.axes[0].get_legend_handles_labels()[1]


RUN_FIGURES = {
    "trajectory_3d.png": ((720, 900), [["reference", "flown"]]),
    "position.png": ((936, 1080), [["reference", "flown"]] * 3),
    "error.png": (
        (624, 1080),
        [["x − x_ref", "y − y_ref", "z − z_ref", "zero error"], ["|p − p_ref|"]],
    ),
    "inputs.png": (
        (1248, 1080),
        [
            ["U1 total thrust"],
            ["U2 roll torque", "U3 pitch torque", "U4 yaw torque"],
            ["f1", "f2", "f3", "f4"],
            ["Fx", "Fy", "Fz"],
        ],
    ),
    "mpc_triggers.png": (
        (936, 1080),
        [["MPC solved"], ["solve time"], ["|p − p_ref|", "MPC solved"]],
    ),
    "alpha.png": ((624, 1080), [["α (MPC share)"], ["Kp [1/s²]", "Ki [1/s³]", "Kd [1/s]"]]),
}
"""Each per-run figure of a parallel flight: its pixel size (height, width) and, per panel, the
series its legend names (what `quadcosim run` has drawn since the figures were made; a change
here is a change users see)."""


def test_a_runs_figures_keep_their_panels_series_and_pixel_size(tmp_path, monkeypatch) -> None:
    """Each PNG's size, and each figure's panels and their legends' series, as pinned. The
    Figure is caught on its way to the file (the real save runs)."""
    record = run_flight(prepare_scenario("figure8", duration_s=0.5), "parallel").record
    drawn, save = {}, plots._save

    def keep_and_save(figure, path):
        drawn[path.name] = figure
        return save(figure, path)

    monkeypatch.setattr(plots, "_save", keep_and_save)
    paths = plots.plot_run(record, tmp_path, "t")
    assert [p.name for p in paths] == list(RUN_FIGURES)
    for path in paths:
        size, series = RUN_FIGURES[path.name]
        with Image.open(path) as image:
            assert (image.height, image.width) == size, path.name
        legends = [axes.get_legend() for axes in drawn[path.name].axes]
        assert [[t.get_text() for t in legend.get_texts()] for legend in legends] == series, (
            path.name
        )
