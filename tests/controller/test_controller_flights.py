"""Every controller in closed loop with the plant FMU: hover, the nominal figure-8, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.registry import CONTROLLER_NAMES
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.flight.metrics import rmse_composite_m
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.spec.scenario import load_scenario


def fly(
    scenario_name: str,
    controller: str,
    duration_s: float | None = None,
    config: ControllerConfig | None = None,
) -> FlightRecord:
    scenario = load_scenario(scenario_name)
    if duration_s is not None:
        scenario = scenario.with_duration(duration_s)
    config = config or ControllerConfig()
    return simulate(
        scenario, InProcessTransport(make_controller(controller, config), Mixer(config.vehicle))
    )


@pytest.fixture(scope="module")
def figure8_flights() -> dict[str, FlightRecord]:
    """The nominal 20 s figure-8 of each controller, flown once for the module."""
    return {name: fly("figure8", name) for name in CONTROLLER_NAMES}


@pytest.fixture(params=CONTROLLER_NAMES)
def figure8(request: pytest.FixtureRequest, figure8_flights) -> tuple[str, FlightRecord]:
    return request.param, figure8_flights[request.param]


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_holds_hover(controller: str) -> None:
    record = fly("hover", controller, duration_s=10.0)
    drift = np.linalg.norm(record.position_m - record.position_m[0], axis=1)
    assert record.completed_steps == 1000
    assert drift.max() < 1e-3


def test_flies_the_nominal_figure8(figure8: tuple[str, FlightRecord]) -> None:
    controller, record = figure8
    assert record.status == "completed" and record.completed_steps == 2000
    assert rmse_composite_m(record.reference_m - record.position_m) < 0.25


def test_two_identical_runs_are_identical(figure8: tuple[str, FlightRecord]) -> None:
    controller, record = figure8
    again = fly("figure8", controller)
    np.testing.assert_array_equal(again.position_m, record.position_m)
    np.testing.assert_array_equal(again.thrust_torque, record.thrust_torque)


def test_parallel_reports_alpha_and_triggers(figure8_flights: dict[str, FlightRecord]) -> None:
    record = figure8_flights["parallel"]
    assert np.all((record.alpha >= 0.3) & (record.alpha <= 0.8))
    assert 0 < record.mpc_triggered.sum() < record.completed_steps
    assert np.all(record.mpc_solve_ms[~record.mpc_triggered] == 0.0)


def test_default_qp_tolerance_flies_like_an_exact_solve() -> None:
    """OSQP's default eps 1e-5 (for speed) against eps 1e-9: once settled the flights agree to 1 mm.

    During the saturated catch-up of the first second the inexact solves differ by up to ~9 mm
    (docs/controllers.md).
    """
    exact = ControllerConfig(mpc=MpcSettings(eps_abs=1e-9, eps_rel=1e-9, max_iter=200_000))
    default = fly("figure8", "mpc")
    tight = fly("figure8", "mpc", config=exact)
    settled = default.time_s >= 2.0
    assert np.abs(default.position_m - tight.position_m)[settled].max() < 1e-3
