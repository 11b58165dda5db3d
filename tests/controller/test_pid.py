"""The PID primitive: anti-windup, derivative on measurement, explicit dt."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.pid import Pid


def test_integral_term_is_held_at_its_limit() -> None:
    pid = Pid(1, integral_limit=2.0)
    for _ in range(10_000):
        out = pid.update(np.array([1.0]), np.array([0.0]), 0.01, kp=0.0, ki=0.8, kd=0.0)
    assert 0.8 * pid.integral[0] == pytest.approx(2.0)
    assert out[0] == pytest.approx(2.0)


def test_integral_recovers_at_once_when_the_error_reverses() -> None:
    pid = Pid(1, integral_limit=2.0)
    for _ in range(10_000):
        pid.update(np.array([1.0]), np.array([0.0]), 0.01, kp=0.0, ki=0.8, kd=0.0)
    pid.update(np.array([-1.0]), np.array([0.0]), 0.01, kp=0.0, ki=0.8, kd=0.0)
    assert 0.8 * pid.integral[0] < 2.0  # no stored excess to unwind


def test_integral_does_not_grow_while_the_output_saturates() -> None:
    pid = Pid(1, integral_limit=100.0, output_limit=1.0)
    for _ in range(1000):
        out = pid.update(np.array([5.0]), np.array([0.0]), 0.01, kp=1.0, ki=1.0, kd=0.0)
    assert out[0] == 1.0
    assert pid.integral[0] == 0.0  # conditional integration: nothing wound up


def test_no_derivative_kick_on_a_setpoint_step() -> None:
    """The D term sees (reference rate - measured rate): a setpoint step leaves it alone."""
    pid = Pid(1, integral_limit=10.0)
    measured_rate = np.array([0.3])
    before = pid.update(np.array([0.0]), -measured_rate, 0.01, kp=0.0, ki=0.0, kd=2.1)
    after = pid.update(np.array([1.0]), -measured_rate, 0.01, kp=0.0, ki=0.0, kd=2.1)  # step of 1 m
    assert after[0] == pytest.approx(before[0])
    with_p = Pid(1, integral_limit=10.0).update(
        np.array([1.0]), -measured_rate, 0.01, 4.5, 0.0, 2.1
    )
    assert with_p[0] == pytest.approx(4.5 * 1.0 - 2.1 * 0.3)  # only P reacts to the step


@pytest.mark.parametrize("dt", [0.0, -0.01, float("nan")])
def test_non_positive_dt_raises(dt: float) -> None:
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        Pid(3, 1.0).update(np.zeros(3), np.zeros(3), dt, 1.0, 1.0, 1.0)


def test_axes_are_independent() -> None:
    pid = Pid(3, integral_limit=np.array([1.0, 2.0, 3.0]))
    for _ in range(1000):
        pid.update(np.array([1.0, -1.0, 0.0]), np.zeros(3), 0.01, 0.0, 1.0, 0.0)
    np.testing.assert_allclose(pid.integral, [1.0, -2.0, 0.0])
