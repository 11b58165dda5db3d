"""A scenario's [flight_computer] table: what it sets, and the one-line errors of a wrong one."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from quadcosim.cli_values import flight_computer
from quadcosim.errors import InputError
from quadcosim.scenarios.experiments.run import RunRequest, run_and_write
from quadcosim.scenarios.spec.scenario import ScenarioError, load_scenario, scenario_from_toml
from quadcosim.timing.deployment import Deployment

BASE = 'duration_s = 1.0\ncontrol_period_s = 0.01\n[trajectory]\nkind = "hover"\n'


def _load(table: str, source: str = "s.toml"):
    return scenario_from_toml(BASE + "[flight_computer]\n" + table, source=source)


def test_no_table_is_ideal_and_the_plant_steps_once_a_period() -> None:
    scenario = load_scenario("figure8")
    assert scenario.flight_computer == Deployment() and scenario.flight_computer.ideal
    assert scenario.plant_step_s == scenario.control_period_s


def test_a_target_steps_the_plant_on_its_grid() -> None:
    scenario = _load('target = "stm32h743"\nresolution_s = 0.0005\nmpc = "async"\noverrun = "cap"')
    computer = scenario.flight_computer
    assert (computer.target, computer.mpc, computer.overrun) == ("stm32h743", "async", "cap")
    assert scenario.plant_step_s == 0.0005
    assert _load('target = "paper"').plant_step_s == 0.001


def test_a_target_file_is_resolved_against_the_scenarios_folder(tmp_path: Path) -> None:
    (tmp_path / "boards").mkdir()
    (tmp_path / "boards" / "mine.toml").write_text("", encoding="utf-8")
    scenario_file = tmp_path / "s.toml"
    scenario_file.write_text(BASE + '[flight_computer]\ntarget = "boards/mine.toml"\n', "utf-8")
    target = load_scenario(scenario_file).flight_computer.target
    assert target == str(tmp_path / "boards" / "mine.toml")


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            'target = "stm32"',
            "flight_computer.target must be one of ideal, stm32f405, stm32h743, paper",
        ),
        ('target = "no/such.toml"', "flight_computer.target names no file"),
        (
            'target = "paper"\nresolution_s = 0.0003',
            "flight_computer.resolution_s (the plant's grid, 0.0003 s) must divide the control "
            "period control_period_s = 0.01 s",
        ),
        ("resolution_s = 0.002", "flight_computer.resolution_s must be <= 0.001 s"),
        ('mpc = "later"', "flight_computer.mpc must be one of inline, async"),
        (
            "mpc_period_s = 0.02",
            "flight_computer.mpc_period_s is the async MPC's period; it needs mpc = 'async'",
        ),
        (
            'mpc = "async"\nmpc_period_s = 0.015',
            "flight_computer.mpc_period_s must be a whole number of control periods",
        ),
        ('overrun = "drop"', "flight_computer.overrun must be one of skip, cap, late"),
        ("priority = 1", "unknown key flight_computer.priority"),
    ],
)
def test_a_wrong_table_is_one_error_naming_the_key(table: str, message: str) -> None:
    with pytest.raises(
        ScenarioError, match="^s.toml: " + message.replace("(", r"\(").replace(")", r"\)")
    ):
        _load(table)


def test_the_flag_takes_a_name_or_a_file_and_lists_the_names_otherwise(tmp_path: Path) -> None:
    assert flight_computer("stm32f405") == "stm32f405"
    with pytest.raises(argparse.ArgumentTypeError, match="one of ideal, stm32f405, stm32h743"):
        flight_computer("f405")


def test_someone_elses_controller_with_a_target_fails_before_anything_is_written(tmp_path) -> None:
    out = tmp_path / "run"
    request = RunRequest(
        "hover",
        "external",
        out,
        transport="lockstep",
        controller_endpoint="127.0.0.1:9",
        flight_computer="stm32f405",
    )
    with pytest.raises(InputError, match="is someone else's and has its own timing"):
        run_and_write(request)
    assert not out.exists()
