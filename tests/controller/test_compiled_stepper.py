"""The controller process's compiled step (controller/compiled_stepper.py) against timed_step,
the Python reference: step after step with the state kept in C, across release() (a new
flight, a gain changed in flight), the parallel controller's solves flown by Python."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from quadcosim.contract import ReferencePreview, VehicleState
from quadcosim.controller import controller_library
from quadcosim.controller.compiled_stepper import compiled_stepper
from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.controller.mixer import Mixer
from quadcosim.controller.retune import retune
from quadcosim.controller.step import timed_step
from quadcosim.registry import COMPILED_STEP, PYTHON_STEP

EPS = np.finfo(np.float64).eps
ROUNDINGS = 256
"""As tests/scenarios/flight/test_compiled_step.py's bound: the rounded operations from a state
to its rotor thrusts (about 150, libm calls at one rounding each), each step's C and Python
differ by at most that many roundings of its largest magnitude."""
STEPS = 60
PERIOD_S = 0.01
CHANGE = 1.01


def _step_inputs(rng: np.random.Generator, rows: int, k: int):
    """A state near a moving reference (the parallel controller's trigger fires on some steps,
    not all) and the reference's preview for step k."""
    t_s = k * PERIOD_S
    times = t_s + PERIOD_S * np.arange(rows)
    position = np.stack([np.sin(times), np.cos(times), 0.1 * times], axis=1)
    preview = ReferencePreview(
        times,
        position,
        np.stack([np.cos(times), -np.sin(times), np.full(rows, 0.1)], axis=1),
        np.stack([-np.sin(times), -np.cos(times), np.zeros(rows)], axis=1),
        0.1 * times,
        np.full(rows, 0.1),
    )
    state = VehicleState(
        position[0] + rng.normal(0.0, 0.03, 3),
        rng.normal(0.0, 0.3, 3),
        rng.normal(0.0, 0.1, 3),
        rng.normal(0.0, 0.5, 3),
    )
    return t_s, state, preview


def _pair(name: str, config: ControllerConfig):
    """The Python reference (controller, mixer) and a stepper over a second controller."""
    python, flown = make_controller(name, config), make_controller(name, config)
    python.reset()
    flown.reset()
    stepper = compiled_stepper(flown, Mixer(config.vehicle), COMPILED_STEP)
    assert stepper is not None, "the compiled controllers did not build on a machine with cc"
    return (python, Mixer(config.vehicle)), stepper


def _fly_both(reference, stepper, rng, start: int, steps: int) -> tuple[float, int]:
    """steps steps both ways from step start: the worst |compiled - Python| in units of the
    rounding bound, and the steps where the MPC solved."""
    worst, solves = 0.0, 0
    for k in range(start, start + steps):
        t_s, state, preview = _step_inputs(rng, reference[0].preview_steps, k)
        expected = timed_step(*reference, t_s, state, preview)
        flown = stepper.step(t_s, state, preview)
        assert flown.command.mpc_triggered == expected.command.mpc_triggered
        solves += expected.command.mpc_triggered
        want = np.concatenate([expected.command.thrust_torque, expected.rotor_thrusts_n])
        got = np.concatenate([flown.command.thrust_torque, flown.rotor_thrusts_n])
        tolerance = ROUNDINGS * EPS * max(1.0, float(np.max(np.abs(want))))
        worst = max(worst, float(np.max(np.abs(got - want))) / tolerance)
        for a, b in zip(flown.command.gains, expected.command.gains, strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b))
        assert (math.isnan(flown.command.alpha) and math.isnan(expected.command.alpha)) or abs(
            flown.command.alpha - expected.command.alpha
        ) <= ROUNDINGS * EPS
    return worst, solves


@pytest.mark.parametrize(
    ("name", "fuzzy_adaptive"), [("pid", True), ("pid", False), ("parallel", True)]
)
def test_the_compiled_step_is_timed_step_step_after_step(name, fuzzy_adaptive):
    config = ControllerConfig(fuzzy_adaptive=fuzzy_adaptive)
    reference, stepper = _pair(name, config)
    worst, solves = _fly_both(reference, stepper, np.random.default_rng(7), 0, STEPS)
    assert worst <= 1.0
    assert stepper.compiled_steps == STEPS - solves
    if name == "parallel":
        assert 0 < solves < STEPS  # both paths flown: the solves are Python's
    stepper.release()  # the Python controller holds what Python would have left
    python, flown = reference[0], stepper.controller
    python_pid = python if name == "pid" else python.pid
    flown_pid = flown if name == "pid" else flown.pid
    np.testing.assert_allclose(
        flown_pid.position.pid.integral, python_pid.position.pid.integral, rtol=1e-12, atol=1e-15
    )
    assert flown_pid.clock.last_s == python_pid.clock.last_s


@pytest.mark.parametrize("name", ["pid", "parallel"])
def test_a_gain_changed_after_release_is_flown(name):
    """A new attitude gain (the twin's constants, not its state) after release: the next
    compiled step flies it, as Python does."""
    config = ControllerConfig()
    reference, stepper = _pair(name, config)
    rng = np.random.default_rng(11)
    _fly_both(reference, stepper, rng, 0, 10)
    attitude = config.attitude
    frequency = tuple(CHANGE * f for f in attitude.natural_frequency_rad_s)
    new = replace(config, attitude=replace(attitude, natural_frequency_rad_s=frequency))
    stepper.release()
    retune(stepper.controller, config, new)
    retune(reference[0], config, new)
    worst, _ = _fly_both(reference, stepper, rng, 10, 20)
    assert worst <= 1.0


def test_a_gain_changed_without_release_is_not_flown():
    """The negative control: the twin's constants are its own until release()."""
    config = ControllerConfig()
    reference, stepper = _pair("pid", config)
    rng = np.random.default_rng(11)
    _fly_both(reference, stepper, rng, 0, 10)
    attitude = config.attitude
    frequency = tuple(CHANGE * f for f in attitude.natural_frequency_rad_s)
    new = replace(config, attitude=replace(attitude, natural_frequency_rad_s=frequency))
    retune(stepper.controller, config, new)
    retune(reference[0], config, new)
    worst, _ = _fly_both(reference, stepper, rng, 10, 20)
    assert worst > 1.0


def test_which_controllers_and_steps_fly_compiled():
    config = ControllerConfig()
    mixer = Mixer(config.vehicle)
    assert compiled_stepper(make_controller("pid", config), mixer, PYTHON_STEP) is None
    for name in ("mpc", "cascade"):  # every step solves: Python's
        assert compiled_stepper(make_controller(name, config), mixer, COMPILED_STEP) is None
    with pytest.raises(ValueError, match="step must be one of compiled, python, got 'c'"):
        compiled_stepper(make_controller("pid", config), mixer, "c")


def test_no_compiler_flies_python_after_a_one_line_notice(monkeypatch, capsys):
    config = ControllerConfig()
    monkeypatch.setenv("CC", str(Path("/nonexistent") / "cc"))
    controller_library.load_library.cache_clear()
    try:
        capsys.readouterr()
        stepper = compiled_stepper(
            make_controller("pid", config), Mixer(config.vehicle), "compiled"
        )
        notice = capsys.readouterr().err.strip().splitlines()
    finally:
        controller_library.load_library.cache_clear()
    assert stepper is None
    assert len(notice) == 1 and "/nonexistent/cc" in notice[0]
    assert notice[0].startswith("quadcosim: the compiled controllers are not available")
