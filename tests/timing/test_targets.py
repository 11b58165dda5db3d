"""Flight computers by name or file: the shipped ones load, a bad file names file and key."""

from __future__ import annotations

import re

import pytest

from quadcosim.errors import InputError
from quadcosim.timing.cost_model import IDEAL, QP_KEYS, cost_us, solver_keys
from quadcosim.timing.targets import (
    SHIPPED_FOLDER,
    FlightComputerError,
    flight_computer_names,
    flight_computer_toml,
    load_flight_computer,
)
from quadcosim.timing.work import DAQP, KERNEL_NAMES, OSQP, QpWork

SHIPPED = ("paper", "stm32f405", "stm32h743")


def test_every_shipped_target_loads_with_every_figure_positive() -> None:
    assert flight_computer_names() == (IDEAL, *SHIPPED)
    for name in SHIPPED:
        target = load_flight_computer(name)
        assert target.name == name and not target.ideal
        assert target.clock_mhz > 0 and target.source
        assert all(f > 0 for f in target.qp_cycles[OSQP])
        assert all(f > 0 for f in target.kernel_cycles)
    assert load_flight_computer(IDEAL).ideal


def test_the_paper_target_is_the_f405_with_its_qp_scaled() -> None:
    paper, f405 = load_flight_computer("paper"), load_flight_computer("stm32f405")
    ratios = {p / f for p, f in zip(paper.qp_cycles[OSQP], f405.qp_cycles[OSQP], strict=True)}
    assert max(ratios) == pytest.approx(min(ratios), rel=1e-12)
    assert paper.kernel_cycles == f405.kernel_cycles and paper.clock_mhz == f405.clock_mhz


def test_the_calibrated_targets_price_daqp_and_the_paper_target_says_it_cannot() -> None:
    solve = QpWork(DAQP, 40, 40, 820, 1600, 3)
    f405, h743 = load_flight_computer("stm32f405"), load_flight_computer("stm32h743")
    assert all(f >= 0 for f in f405.qp_cycles[DAQP]) and len(f405.qp_cycles[DAQP]) == len(
        solver_keys(DAQP)
    )
    assert 0 < cost_us(h743, solve) < cost_us(f405, solve)  # the faster clock
    more = QpWork(DAQP, 40, 40, 820, 1600, 4)
    assert cost_us(f405, more) > cost_us(f405, solve)  # an active-set change costs
    with pytest.raises(ValueError, match="'paper' has no figures for QP solver 'daqp'"):
        cost_us(load_flight_computer("paper"), solve)


def test_an_unknown_name_lists_the_known_ones() -> None:
    with pytest.raises(FlightComputerError, match="unknown flight computer 'stm32f4'.*ideal"):
        load_flight_computer("stm32f4")
    assert issubclass(FlightComputerError, InputError)


def test_a_written_target_reads_back_equal(tmp_path) -> None:
    target = load_flight_computer("stm32h743")
    path = tmp_path / "stm32h743.toml"
    path.write_text(flight_computer_toml(target, "a header"))
    assert load_flight_computer(path) == target
    assert load_flight_computer(str(path)) == target


def _shipped_text() -> str:
    return SHIPPED_FOLDER.joinpath("stm32f405.toml").read_text()


DAQP_ONLY_KEYS = [k for k in solver_keys(DAQP) if k not in QP_KEYS]
"""The [daqp] keys a text substitution finds only there (the others are [osqp]'s too)."""


@pytest.mark.parametrize(
    "section, key",
    [("osqp", k) for k in QP_KEYS]
    + [("daqp", k) for k in DAQP_ONLY_KEYS]
    + [("kernels", k) for k in KERNEL_NAMES],
)
@pytest.mark.parametrize(
    "value, message",
    [
        ("0.0", "must be > 0, got 0.0"),
        ("-3.5", "must be > 0, got -3.5"),
        (None, "is required but missing"),
        ('"fast"', "must be a finite number, got 'fast'"),
    ],
)
def test_a_bad_figure_names_the_file_and_the_key(tmp_path, section, key, value, message) -> None:
    pattern = re.compile(rf"^{key} = .*$", re.M)
    text = _shipped_text()
    assert pattern.search(text), key
    replaced = pattern.sub("" if value is None else f"{key} = {value}", text)
    path = tmp_path / "mine.toml"
    path.write_text(replaced)
    with pytest.raises(FlightComputerError) as caught:
        load_flight_computer(path)
    assert str(caught.value) == f"{path}: {section}.{key} {message}"


def test_an_unknown_key_a_zero_clock_and_the_ideal_name_are_refused(tmp_path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(_shipped_text().replace("[kernels]", "[kernels]\nlookup_table = 3.0"))
    with pytest.raises(FlightComputerError, match=r"unknown key kernels\.lookup_table"):
        load_flight_computer(path)
    path.write_text(_shipped_text().replace("clock_mhz = 168.0", "clock_mhz = 0"))
    with pytest.raises(FlightComputerError, match="clock_mhz must be > 0, got 0.0"):
        load_flight_computer(path)
    ideal = tmp_path / "ideal.toml"
    ideal.write_text(_shipped_text())
    with pytest.raises(FlightComputerError, match="built-in"):
        load_flight_computer(ideal)
