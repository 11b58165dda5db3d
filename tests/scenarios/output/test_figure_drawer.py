"""Figures drawn beside the flight: the same PNGs (panels, series, pixel size) as drawn here,
every one written before draw returns, a plot's error raised here, a dead drawer's share drawn
here, the shares split by cost."""

import copy
import multiprocessing
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from quadcosim.scenarios.executor.flight_worker import run_flight
from quadcosim.scenarios.experiments.run import prepare_scenario
from quadcosim.scenarios.output import plots
from quadcosim.scenarios.output.figure_drawer import FigureDrawer, split_by_cost
from quadcosim.scenarios.output.figure_job import FigureJob


@pytest.fixture(scope="module")
def record():
    """A 2 s figure-8 of the parallel controller: every per-run figure applies (MPC, alpha)."""
    return run_flight(prepare_scenario("figure8", duration_s=2.0), "parallel").record


@pytest.fixture(scope="module")
def here(record, tmp_path_factory) -> list[Path]:
    """The record's figures as plot_run draws them in this process: the PNGs each drawing
    process's figures are compared with, drawn once for both (read only)."""
    return plots.plot_run(record, tmp_path_factory.mktemp("here"), "t")


def pixels(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGBA"))


@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
@pytest.mark.parametrize(("method", "processes"), [("fork", 2), ("spawn", 1)])
def test_the_drawn_figures_are_todays_pixel_for_pixel(
    record, here, tmp_path, method, processes
) -> None:
    """Drawn in forked processes (the second forked from the first: one child of this
    process) or in a spawned one, each figure is the PNG plot_run draws here: same size, same
    panels, same series, every pixel."""
    (tmp_path / "beside").mkdir()
    with FigureDrawer(processes=processes, method=method) as drawer:
        assert len(multiprocessing.active_children()) == 1
        beside = drawer.draw(plots.run_figures(record, tmp_path / "beside", "t"))
    assert [p.name for p in beside] == [p.name for p in here]
    assert {p.name for p in here} == {
        "trajectory_3d.png", "position.png", "error.png", "inputs.png", "mpc_triggers.png",
        "alpha.png",
    }  # fmt: skip
    for a, b in zip(here, beside, strict=True):
        assert np.array_equal(pixels(a), pixels(b)), a.name
    width, height = plots.PANEL_SIZE_IN[0] * plots.DPI, plots.PANEL_SIZE_IN[1] * 4 * plots.DPI
    assert pixels(tmp_path / "beside" / "inputs.png").shape == (round(height), round(width), 4)


def test_the_comparison_sees_a_changed_series(record, tmp_path) -> None:
    """Negative control: one series moved by a centimetre changes the picture."""
    moved = copy.deepcopy(record)
    moved.position_m[:, 2] += 0.01
    assert not np.array_equal(moved.position_m, record.position_m)
    a = plots.plot_position(plots.shown(record), tmp_path / "a.png", "t")
    b = plots.plot_position(plots.shown(moved), tmp_path / "b.png", "t")
    assert pixels(a).shape == pixels(b).shape
    assert not np.array_equal(pixels(a), pixels(b))


def _raise(data, path, title):
    raise ValueError(f"cannot draw {path.name}")


def test_a_plot_that_raises_is_raised_here_after_the_others_are_written(tmp_path) -> None:
    jobs = [FigureJob(_raise, None, tmp_path / "bad.png", "t", cost=9.0)]
    jobs += plots.run_figures(_short_record(), tmp_path, "t")[:2]
    with FigureDrawer(processes=2) as drawer, pytest.raises(ValueError, match="bad.png"):
        drawer.draw(jobs)
    assert (tmp_path / "trajectory_3d.png").exists() and (tmp_path / "position.png").exists()
    assert multiprocessing.active_children() == []


def test_a_drawing_process_that_died_leaves_its_share_to_this_one(record, tmp_path) -> None:
    with FigureDrawer(processes=1) as drawer:
        process = multiprocessing.active_children()[0]
        os.kill(process.pid, signal.SIGKILL)
        process.join()
        paths = drawer.draw(plots.run_figures(record, tmp_path, "t"))
    assert all(path.exists() for path in paths) and len(paths) == 6


def _dies_beside(data, path, title):
    """A plot that ends any process but the test's own (there it writes its file)."""
    if os.getpid() != data:
        os._exit(1)
    path.write_bytes(b"drawn here")
    return path


def test_drawing_processes_that_die_forked_from_another_leave_their_shares_here(tmp_path):
    """Three jobs that kill whichever drawing process draws them: the first process's and the
    one it forked; each share is drawn here instead, nothing lost."""
    jobs = [
        FigureJob(_dies_beside, os.getpid(), tmp_path / f"{i}.png", "t", cost=10.0)
        for i in range(3)
    ]
    with FigureDrawer(processes=2, method="fork") as drawer:
        paths = drawer.draw(jobs)
    assert [p.read_bytes() for p in paths] == [b"drawn here"] * 3
    assert multiprocessing.active_children() == []


def test_without_drawing_processes_this_one_draws_them_all(record, tmp_path) -> None:
    with FigureDrawer(processes=0) as drawer:
        assert multiprocessing.active_children() == []
        paths = drawer.draw(plots.run_figures(record, tmp_path, "t"))
    assert [p.exists() for p in paths] == [True] * 6


def test_shares_go_costliest_first_to_the_least_loaded() -> None:
    jobs = [
        FigureJob(_raise, None, Path(f"{i}.png"), "t", cost)
        for i, cost in enumerate([4, 3, 3, 2, 2, 2])
    ]
    here, one, two = split_by_cost(jobs, 2, here=True)
    assert (here, one, two) == ([0, 5], [1, 3], [2, 4])
    assert split_by_cost(jobs, 1, here=False)[0] == []
    with pytest.raises(ValueError, match="processes must be >= 0"):
        FigureDrawer(processes=-1)


def _short_record():
    return run_flight(prepare_scenario("hover", duration_s=0.2), "pid").record
