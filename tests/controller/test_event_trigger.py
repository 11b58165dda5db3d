"""The event trigger: fires exactly when its rule says, replays the shifted plan otherwise."""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.controller.config import EventTriggerSettings
from quadcosim.controller.event_trigger import EventTrigger
from quadcosim.controller.mpc import MpcPlan

NC = 10
DELTA_M, SIGMA = 0.05, 0.15


def plan() -> MpcPlan:
    inputs = np.arange(NC * 4, dtype=float).reshape(NC, 4)
    return MpcPlan(inputs, 0.01, 3)


def trigger() -> EventTrigger:
    return EventTrigger(EventTriggerSettings(delta_m=DELTA_M, sigma=SIGMA), NC)


def test_first_step_solves() -> None:
    assert trigger().should_solve(0.0)


def test_replays_the_stored_sequence_shifted_then_resolves_when_exhausted() -> None:
    t = trigger()
    assert t.should_solve(0.0)
    stored = plan()
    np.testing.assert_array_equal(t.store(stored, 0.0), stored.inputs[0])
    for k in range(1, NC):
        assert not t.should_solve(0.0)
        np.testing.assert_array_equal(t.replay(), stored.inputs[k])
    assert t.should_solve(0.0)  # sequence of Nc inputs used up
    assert t.solves == 1 and t.steps == NC + 1


@pytest.mark.parametrize("error_at_solve_m", [0.0, 0.2, 1.0])
def test_fires_exactly_above_the_threshold(error_at_solve_m: float) -> None:
    threshold = DELTA_M + SIGMA * error_at_solve_m
    for error, fires in ((threshold * (1 - 1e-9), False), (threshold * (1 + 1e-9), True)):
        t = trigger()
        t.should_solve(error_at_solve_m)
        t.store(plan(), error_at_solve_m)
        assert t.should_solve(error) is fires


def test_threshold_follows_the_error_of_the_last_solve() -> None:
    t = trigger()
    t.should_solve(0.4)
    t.store(plan(), 0.4)
    assert t.threshold_m() == pytest.approx(0.05 + 0.15 * 0.4)
    assert not t.should_solve(0.10)  # below 0.11 m
    t.replay()
    assert t.should_solve(0.12)  # above it
    t.store(plan(), 0.12)
    assert t.threshold_m() == pytest.approx(0.05 + 0.15 * 0.12)


def test_trigger_rate_counts_solves_per_step() -> None:
    t = trigger()
    for _ in range(3 * NC):
        if t.should_solve(0.0):
            t.store(plan(), 0.0)
        else:
            t.replay()
    assert t.trigger_rate == pytest.approx(3 / (3 * NC))
