"""Run figures sketched before their data: drawn on its blank, each figure is the PNG drawn
without one, pixel for pixel; sketching stops once data wait in the pipe; the sketched set is
the one a drawing process would be given."""

import multiprocessing

import numpy as np
import pytest
from PIL import Image

from quadcosim.scenarios.executor.flight_worker import run_flight
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.output import figure_blanks, plots
from quadcosim.scenarios.output.figure_drawer import split_by_cost


@pytest.fixture(scope="module")
def record():
    """A 2 s figure-8 of the parallel controller: every per-run figure applies (MPC, alpha)."""
    return run_flight(prepare_scenario("figure8", duration_s=2.0), "parallel").record


def pixels(path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGBA"))


def test_a_figure_drawn_on_its_blank_is_the_one_drawn_without(record, tmp_path) -> None:
    (tmp_path / "plain").mkdir()
    (tmp_path / "sketched").mkdir()
    plain = plots.plot_run(record, tmp_path / "plain", "t")
    reader, writer = multiprocessing.Pipe(duplex=False)  # writer held open: no EOF to read
    blanks = figure_blanks.sketch(list(range(len(plots.RUN_FIGURES))), [reader])
    assert set(blanks) == {plot for plot, *_ in plots.RUN_FIGURES}
    jobs = plots.run_figures(record, tmp_path / "sketched", "t")
    sketched = [job.draw(blanks.pop(job.plot)) for job in jobs]
    assert not blanks  # every blank used
    for a, b in zip(plain, sketched, strict=True):
        assert np.array_equal(pixels(a), pixels(b)), a.name


def test_the_comparison_sees_a_blank_drawn_differently(record, tmp_path) -> None:
    """Negative control: a blank whose time axis lost its label is seen."""
    figure, axes = plots.blank_panels(3)
    axes[-1].set_xlabel("")
    a = plots.plot_position(record, tmp_path / "a.png", "t")
    b = plots.plot_position(record, tmp_path / "b.png", "t", blank=(figure, axes))
    assert not np.array_equal(pixels(a), pixels(b))


def test_sketching_stops_when_data_wait_in_one_of_the_pipes() -> None:
    quiet, _held = multiprocessing.Pipe(duplex=False)
    reader, writer = multiprocessing.Pipe(duplex=False)
    writer.send(["the jobs"])
    assert figure_blanks.sketch([0, 1], [quiet, reader]) == {}


def test_each_drawing_process_sketches_the_figures_a_run_of_all_would_give_it() -> None:
    jobs = figure_blanks.sketch_jobs()
    assert [(job.plot, job.cost) for job in jobs] == [(p, c) for p, _, c, _ in plots.RUN_FIGURES]
    shares = split_by_cost(jobs, 2, here=False)
    assert shares[0] == [] and sorted(shares[1] + shares[2]) == list(range(len(jobs)))
