"""The event trigger: fires exactly when its rule says, replays the shifted plan otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.config import EventTriggerSettings
from quadcosim.controller.event_trigger import EventTrigger
from quadcosim.controller.mpc import MpcPlan

NC = 10


def plan(predicted_x: float = 0.0) -> MpcPlan:
    inputs = np.arange(NC * 4, dtype=float).reshape(NC, 4)
    predicted = np.zeros((20, 12))
    predicted[:, 0] = predicted_x
    return MpcPlan(inputs, predicted, 0.01, 3)


def trigger() -> EventTrigger:
    return EventTrigger(EventTriggerSettings(delta_m=0.05, sigma=0.15), NC)


def test_first_step_solves() -> None:
    assert trigger().should_solve(np.zeros(3), 0.0)


def test_replays_the_stored_sequence_shifted_then_resolves_when_exhausted() -> None:
    t = trigger()
    assert t.should_solve(np.zeros(3), 0.0)
    stored = plan()
    np.testing.assert_array_equal(t.store(stored), stored.inputs[0])
    for k in range(1, NC):
        assert not t.should_solve(np.zeros(3), 0.0)
        np.testing.assert_array_equal(t.replay(), stored.inputs[k])
    assert t.should_solve(np.zeros(3), 0.0)          # sequence of Nc inputs used up
    assert t.solves == 1 and t.steps == NC + 1


@pytest.mark.parametrize("tracking_error_m", [0.0, 0.2, 1.0])
def test_fires_exactly_above_the_threshold(tracking_error_m: float) -> None:
    threshold = 0.15 * tracking_error_m + 0.05
    for deviation, fires in ((threshold * (1 - 1e-9), False), (threshold * (1 + 1e-9), True)):
        t = trigger()
        t.should_solve(np.zeros(3), 0.0)
        t.store(plan(predicted_x=0.0))
        position = np.array([deviation, 0.0, 0.0])            # off the plan's prediction
        assert t.should_solve(position, tracking_error_m) is fires


def test_deviation_is_measured_against_the_prediction_for_this_step() -> None:
    t = trigger()
    t.should_solve(np.zeros(3), 0.0)
    stored = plan()
    stored.predicted[:, 0] = np.arange(20) * 0.1               # plan moves 0.1 m per step
    t.store(stored)
    assert not t.should_solve(np.array([0.0, 0.0, 0.0]), 0.0)   # step j+1: predicted x_1 = 0.0
    t.replay()
    assert not t.should_solve(np.array([0.1, 0.0, 0.0]), 0.0)   # step j+2: predicted 0.1
    t.replay()
    assert t.should_solve(np.array([0.1, 0.0, 0.0]), 0.0)       # step j+3: predicted 0.2, 0.1 off


def test_trigger_rate_counts_solves_per_step() -> None:
    t = trigger()
    for _ in range(3 * NC):
        if t.should_solve(np.zeros(3), 0.0):
            t.store(plan())
        else:
            t.replay()
    assert t.trigger_rate == pytest.approx(3 / (3 * NC))
