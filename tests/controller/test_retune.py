"""Gains changed in flight (controller/retune.py): each kind of change flies as a controller built
with it, takes effect at the step it is made, updates the QP solvers in place, and what cannot
change in flight is refused with the reason, the controller untouched."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from quadcosim.contract import Command, ReferencePreview, VehicleState
from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.controller.factory import make_controller
from quadcosim.controller.linear_model import N_STATES
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.mpc import LinearMpc
from quadcosim.controller.mpc_models import full_model
from quadcosim.controller.retune import (
    FIXED_IN_FLIGHT,
    IN_FLIGHT,
    FixedInFlight,
    changed_fields,
    parts_of,
    retune,
    with_field,
)
from quadcosim.scenarios.flight.flight_record import FlightRecord
from quadcosim.scenarios.flight.inproc import InProcessTransport
from quadcosim.scenarios.flight.simulate import simulate
from quadcosim.scenarios.spec.scenario import load_scenario

DURATION_S = 2.0
CHANGE_STEP = 100
DAQP = ControllerConfig(mpc=MpcSettings(solver="daqp"))
CASES = {
    "position PID gain": ("pid", ControllerConfig(), "position_pid.kp_1_s2", 6.0),
    "position PID limit": ("pid", ControllerConfig(), "position_pid.integral_limit_m_s2", 0.05),
    "attitude loop": ("pid", ControllerConfig(), "attitude.natural_frequency_rad_s", (30, 30, 40)),
    "event trigger": ("parallel", ControllerConfig(), "trigger.delta_m", 0.01),
    "MPC weight (OSQP)": ("mpc", ControllerConfig(), "mpc.q_position", (30.0, 30.0, 15.0)),
    "MPC weight (DAQP)": ("mpc", DAQP, "mpc.r_increment", (1.0, 0.1, 0.1, 0.1)),
    "cascade attitude (its MPC model)": (
        "cascade",
        ControllerConfig(),
        "attitude.natural_frequency_rad_s",
        (15.0, 15.0, 10.0),
    ),
    "parallel-of MPC weight": ("parallel-of", ControllerConfig(), "mpc.q_velocity", (3, 3, 3)),
    "observer time constant": (
        "mpc-of",
        ControllerConfig(),
        "offset_free.observer_time_constant_s",
        0.02,
    ),
}


class RetunedAt:
    """A controller flown with `old` that is retuned to `new` just before its step `at`."""

    def __init__(self, name: str, old: ControllerConfig, new: ControllerConfig, at: int) -> None:
        self.inner = make_controller(name, old)
        self.old, self.new, self.at = old, new, at
        self.steps = 0

    def __getattr__(self, attribute: str):
        return getattr(self.inner, attribute)

    def reset(self) -> None:
        self.inner.reset()

    def update(self, t_s: float, state: VehicleState, reference: ReferencePreview) -> Command:
        if self.steps == self.at:
            retune(self.inner, self.old, self.new)
        self.steps += 1
        return self.inner.update(t_s, state, reference)


def fly(controller) -> FlightRecord:
    scenario = load_scenario("continuous-wind").with_duration(DURATION_S)
    return simulate(scenario, InProcessTransport(controller, Mixer(ControllerConfig().vehicle)))


def _configs(case: str) -> tuple[str, ControllerConfig, ControllerConfig]:
    name, old, path, value = CASES[case]
    return name, old, with_field(old, path, value)


@pytest.fixture(scope="module")
def flights() -> dict[str, dict[str, FlightRecord]]:
    """Per case: the flight with the old gains, with the new ones, and changed mid-flight."""
    out = {}
    for case in CASES:
        name, old, new = _configs(case)
        out[case] = {
            "old": fly(make_controller(name, old)),
            "new": fly(make_controller(name, new)),
            "changed": fly(RetunedAt(name, old, new, CHANGE_STEP)),
        }
    return out


@pytest.mark.parametrize("case", CASES)
def test_a_controller_retuned_flies_as_one_built_with_the_change(case, flights):
    """Retuned, then reset (a flight's start sets the solvers up from the QP as it now is), the
    controller flies bit-identical to one built from the new config: every derived quantity
    (gains, thresholds, the model, P and q, the target, the observer) was rebuilt. The old
    gains fly otherwise (negative control)."""
    name, old, new = _configs(case)
    controller = make_controller(name, old)
    retune(controller, old, new)
    retuned = fly(controller)
    runs = flights[case]
    assert np.array_equal(retuned.position_m, runs["new"].position_m)
    assert not np.array_equal(runs["old"].position_m, runs["new"].position_m)


@pytest.mark.parametrize("case", CASES)
def test_a_change_in_flight_takes_effect_at_its_step(case, flights):
    """Changed before step CHANGE_STEP: the flight is the old one's up to that step's state and
    leaves it from the next (the command of that step used the new gain: it moved the state
    that follows). The event trigger changes a command only when the error lies between the two
    thresholds, so a few steps later at most."""
    runs = flights[case]
    changed, old = runs["changed"].position_m, runs["old"].position_m
    assert np.array_equal(changed[: CHANGE_STEP + 1], old[: CHANGE_STEP + 1])
    differs = np.flatnonzero(np.any(changed != old, axis=1))
    first = differs[0] if differs.size else None
    latest = CHANGE_STEP + (20 if "trigger" in case else 1)
    assert first is not None and CHANGE_STEP < first <= latest, first


def test_the_position_gain_shows_in_the_recorded_gains_at_once():
    """Without a fuzzy table (fuzzy_adaptive off) Kp in effect is K0: it steps at the change."""
    old = ControllerConfig(fuzzy_adaptive=False)
    new = with_field(old, "position_pid.kp_1_s2", 6.0)
    kp = fly(RetunedAt("pid", old, new, CHANGE_STEP)).gains[:, 0]
    assert np.all(kp[:CHANGE_STEP] == 4.5) and np.all(kp[CHANGE_STEP:] == 6.0)


def _mpc(settings: MpcSettings) -> tuple[LinearMpc, tuple]:
    model = full_model(ControllerConfig(mpc=settings))
    mpc = LinearMpc(model, settings)
    x0 = np.zeros(N_STATES)
    x0[0], x0[4] = 0.3, -0.1  # off the reference in x and z
    reference = np.zeros((settings.horizon_steps + 1, N_STATES))
    return mpc, (x0, model.equilibrium_input, reference)


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_the_qp_solver_is_updated_in_place_and_solves_the_new_qp(solver):
    """OSQP keeps its set-up solver (update(Px=...): the new P has the old one's sparsity) and
    DAQP its model; each then solves the QP of the new weights as a solver set up with them
    does, to the solvers' tolerance (1e-9 here, so the bound 1e-6 N is far above it); the old
    weights' solution is far from it (negative control)."""
    settings = MpcSettings(solver=solver, eps_abs=1e-9, eps_rel=1e-9)
    new_settings = dataclasses.replace(
        settings, q_position=(40.0, 40.0, 15.0), r_increment=(1,) * 4
    )
    mpc, args = _mpc(settings)
    before = mpc.solve(*args).inputs
    solver_object = mpc._daqp if solver == "daqp" else mpc._solver
    mpc.retune(full_model(ControllerConfig(mpc=new_settings)))
    assert (mpc._daqp if solver == "daqp" else mpc._solver) is solver_object
    fresh, _ = _mpc(new_settings)
    updated, expected = mpc.solve(*args).inputs, fresh.solve(*args).inputs
    assert np.max(np.abs(updated - expected)) < 1e-6
    assert np.max(np.abs(before - expected)) > 1e-2


def test_a_change_of_p_s_sparsity_sets_osqp_up_again():
    """Yaw weights of 0 leave exact zeros in P where there were none: OSQP is set up again
    (its warm start lost) and solves the new QP; the sizes the work counters read follow."""
    settings = MpcSettings(eps_abs=1e-9, eps_rel=1e-9)
    new_settings = dataclasses.replace(
        settings, q_angle=(1.0, 1.0, 0.0), q_angle_rate=(0.05, 0.05, 0.0)
    )
    mpc, args = _mpc(settings)
    mpc.solve(*args)
    solver_object, nonzeros = mpc._solver, mpc.qp_size.hessian_nonzeros
    new_model = full_model(ControllerConfig(mpc=new_settings))
    mpc.retune(new_model)
    fresh, _ = _mpc(new_settings)
    assert fresh.qp_size.hessian_nonzeros != nonzeros  # the premise: the pattern changed
    assert mpc._solver is not solver_object and mpc.qp_size == fresh.qp_size
    assert np.max(np.abs(mpc.solve(*args).inputs - fresh.solve(*args).inputs)) < 1e-6


@pytest.mark.parametrize(
    ("name", "path", "value", "says"),
    [
        ("mpc", "mpc.horizon_steps", 10, "prediction horizon"),
        ("mpc", "mpc.control_horizon_steps", 5, "control horizon"),
        ("pid", "control_period_s", 0.02, "control period"),
        ("pid", "fuzzy_adaptive", False, "fuzzy module"),
        ("cascade", "position_pid.max_tilt_rad", 0.3, "cascade MPC's constraints"),
        ("mpc", "attitude.damping_ratio", (0.5, 0.5, 0.5), "mpc has no attitude loop"),
        ("pid", "mpc.q_angle", (1, 1, 1), "pid has no MPC"),
        ("mpc", "trigger.sigma", 0.3, "mpc has no event trigger"),
        ("parallel", "offset_free.observer_time_constant_s", 0.1, "no disturbance observer"),
        ("pid", "position_pid.kd_1_s", -1.0, "must be finite and >= 0"),
        ("mpc", "mpc.r_increment", (0.0, 0.1, 0.1, 0.1), "must be finite and > 0"),
    ],
)
def test_what_cannot_change_is_refused_with_why_and_nothing_changes(name, path, value, says):
    old = ControllerConfig()
    new = with_field(old, path, value)
    controller = make_controller(name, old)
    with pytest.raises(FixedInFlight, match=says):
        retune(controller, old, new)
    untouched = fly(controller)
    assert np.array_equal(untouched.position_m, fly(make_controller(name, old)).position_m)


def test_weights_that_leave_the_mpc_without_a_terminal_weight_are_refused():
    """No weight on x nor on vx: the Riccati equation of the terminal weight has no solution."""
    old = ControllerConfig(mpc=MpcSettings(q_velocity=(0.0, 1.0, 1.0)))
    new = with_field(old, "mpc.q_position", (0.0, 10.0, 15.0))
    controller = make_controller("mpc", old)
    with pytest.raises(FixedInFlight, match="the new weights give no MPC"):
        retune(controller, old, new)


def test_every_controller_field_is_either_changeable_or_says_why_not():
    """The two tables cover ControllerConfig's fields (the vehicle, the controller's nominal
    model, is not a parameter), and each controller names the parts a change may touch."""
    config = ControllerConfig()
    every = set()
    for section in dataclasses.fields(config):
        value = getattr(config, section.name)
        if section.name == "vehicle":
            continue
        if dataclasses.is_dataclass(value):
            every |= {f"{section.name}.{f.name}" for f in dataclasses.fields(value)}
        else:
            every.add(section.name)
    settable_or_said = IN_FLIGHT | set(FIXED_IN_FLIGHT)
    solver_settings = {
        "mpc.terminal_cost",
        "mpc.r_terminal",
        "mpc.r_terminal_angle",
        "mpc.eps_abs",
        "mpc.eps_rel",
        "mpc.max_iter",
        "mpc.check_termination",
        "mpc.solver",
        "position_pid.acceleration_feedforward",
        "position_pid.attitude_feedforward",
    }  # not parameters a ground station reads: refused as "not a setting changed in flight"
    assert every - settable_or_said == solver_settings
    assert parts_of(make_controller("parallel-of")) == {
        "position_pid",
        "attitude",
        "mpc",
        "trigger",
        "offset_free",
    }
    assert parts_of(make_controller("cascade")) == {"attitude", "mpc"}
    assert changed_fields(config, with_field(config, "trigger.sigma", 0.2)) == ["trigger.sigma"]
