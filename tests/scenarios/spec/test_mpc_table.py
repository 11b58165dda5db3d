"""A scenario's [mpc] table: the MPC's solver, horizons and iteration limit, and its errors."""

from __future__ import annotations

import pytest

from quadcosim.controller.config import MpcSettings
from quadcosim.scenarios.flight.fly import controller_config
from quadcosim.scenarios.spec.scenario import ScenarioError, load_scenario, scenario_from_toml

BASE = 'duration_s = 1.0\ncontrol_period_s = 0.01\n[trajectory]\nkind = "hover"\n'


def _load(table: str):
    return scenario_from_toml(BASE + "[mpc]\n" + table, source="s.toml")


def test_no_table_flies_the_controllers_own_settings() -> None:
    assert load_scenario("figure8").mpc == MpcSettings()
    assert controller_config(load_scenario("figure8")).mpc == MpcSettings()


def test_the_table_sets_the_controllers_mpc() -> None:
    table = 'solver = "daqp"\nhorizon_steps = 10\ncontrol_horizon_steps = 4\nmax_iter = 50'
    scenario = _load(table)
    mpc = controller_config(scenario).mpc
    assert (mpc.solver, mpc.horizon_steps, mpc.control_horizon_steps, mpc.max_iter) == (
        "daqp",
        10,
        4,
        50,
    )
    assert controller_config(scenario).preview_steps == 11
    assert mpc.q_position == MpcSettings().q_position  # what the table does not set: defaults


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('solver = "qpoases"', r"s\.toml: mpc\.solver must be one of osqp, daqp"),
        ("horizon_steps = 0", r"s\.toml: mpc\.horizon_steps must be in \[1, 200\]"),
        (
            "horizon_steps = 5\ncontrol_horizon_steps = 8",
            r"s\.toml: .*need 1 <= control_horizon_steps <= horizon_steps, got Nc=8, Np=5",
        ),
        ("r_terminal = 1.0", r"s\.toml: unknown key mpc\.r_terminal = 1\.0 \(known keys: solver"),
    ],
)
def test_a_wrong_table_is_one_error_naming_the_key(table: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        _load(table)
