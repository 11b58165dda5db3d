"""Deterministic disturbance forces: pulse edges on the control grid, bias, sums."""

import math

import numpy as np
import pytest

from quadcosim.scenarios.spec.wind import ConstantForce, ForceSum, PulseForce

POSITION_M = np.array([0.0, 0.0, 1.0])


def active_steps(pulse: PulseForce, dt_s: float, steps: int) -> list[int]:
    return [k for k in range(steps) if np.any(pulse.force_n(k * dt_s, POSITION_M))]


def test_paper_pulse_is_on_for_exactly_fifty_steps_from_step_800() -> None:
    pulse = PulseForce(amplitude_n=(3.0, 2.0, 1.5), start_s=8.0, duration_s=0.5)
    on = active_steps(pulse, 0.01, 2000)
    assert on == list(range(800, 850))
    np.testing.assert_array_equal(pulse.force_n(8.0, POSITION_M), [3.0, 2.0, 1.5])
    np.testing.assert_array_equal(pulse.force_n(8.5, POSITION_M), [0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("dt_s", "first", "count"),
    [(0.001, 8000, 500), (0.004, 2000, 125), (0.02, 400, 25), (0.1, 80, 5)],
)
def test_pulse_edges_hold_on_other_grids(dt_s: float, first: int, count: int) -> None:
    on = active_steps(PulseForce(start_s=8.0, duration_s=0.5), dt_s, round(20.0 / dt_s))
    assert on == list(range(first, first + count))


def test_pulse_edges_between_grid_points() -> None:
    pulse = PulseForce(start_s=1.005, duration_s=0.02)
    assert active_steps(pulse, 0.01, 300) == [101, 102]


def test_returned_forces_are_fresh_arrays() -> None:
    pulse, bias = PulseForce(), ConstantForce((1.0, 2.0, 3.0))
    for model, t in ((pulse, 8.1), (bias, 0.0)):
        first = model.force_n(t, POSITION_M)
        first[:] = 99.0
        assert not np.any(model.force_n(t, POSITION_M) == 99.0)


def test_constant_force_is_its_bias_at_every_time() -> None:
    bias = ConstantForce((0.8, 0.6, 0.0))
    for t in (0.0, 3.21, 20.0):
        np.testing.assert_array_equal(bias.force_n(t, POSITION_M), [0.8, 0.6, 0.0])


def test_sum_adds_the_models_and_empty_sum_is_zero() -> None:
    total = ForceSum(
        (PulseForce(), ConstantForce((0.8, 0.6, 0.0)), ConstantForce((0.0, 0.0, -1.0)))
    )
    np.testing.assert_allclose(total.force_n(8.2, POSITION_M), [3.8, 2.6, 0.5])
    np.testing.assert_allclose(total.force_n(9.0, POSITION_M), [0.8, 0.6, -1.0])
    np.testing.assert_array_equal(ForceSum().force_n(8.2, POSITION_M), np.zeros(3))


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"duration_s": 0.0}, "duration_s"),
        ({"duration_s": -0.5}, "duration_s"),
        ({"start_s": -1.0}, "start_s"),
        ({"start_s": math.nan}, "start_s"),
        ({"amplitude_n": (1.0, 2.0)}, "amplitude_n"),
        ({"amplitude_n": (1.0, math.inf, 0.0)}, "amplitude_n"),
    ],
)
def test_pulse_rejects_bad_parameters(kwargs: dict, key: str) -> None:
    with pytest.raises(ValueError, match=key):
        PulseForce(**kwargs)


def test_constant_rejects_bad_vector() -> None:
    with pytest.raises(ValueError, match="bias_n"):
        ConstantForce((1.0, 2.0, 3.0, 4.0))
