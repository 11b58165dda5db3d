"""A task table's rate-monotonic priorities and the analysis bounds they are judged by."""

from __future__ import annotations

import pytest

from quadcosim.timing.tasks import (
    LATE,
    TaskDecl,
    rate_monotonic,
    response_time_bound_ns,
    utilisation,
)


def test_rate_monotonic_puts_the_shorter_period_first_and_keeps_data_flow_order_on_ties() -> None:
    decls = [TaskDecl("mpc", 2), TaskDecl("position"), TaskDecl("attitude", writes_motors=True)]
    tasks = rate_monotonic(decls, 10_000_000, LATE)
    assert [(t.name, t.priority, t.period_ns) for t in tasks] == [
        ("position", 0, 10_000_000),
        ("attitude", 1, 10_000_000),
        ("mpc", 2, 20_000_000),
    ]
    assert all(t.deadline_ns == t.period_ns and t.policy == LATE for t in tasks)


@pytest.mark.parametrize(
    ("decls", "policy", "message"),
    [
        ([], "skip", "at least one task"),
        ([TaskDecl("a"), TaskDecl("a")], "skip", "names a task twice"),
        ([TaskDecl("a")], "drop", "overrun policy must be one of skip, cap, late"),
    ],
)
def test_a_bad_table_is_refused(decls, policy, message) -> None:
    with pytest.raises(ValueError, match=message):
        rate_monotonic(decls, 1_000, policy)


def test_a_declaration_needs_a_whole_period() -> None:
    with pytest.raises(ValueError, match="period_steps must be a whole number >= 1"):
        TaskDecl("a", 0)


def test_response_time_analysis_of_a_textbook_set() -> None:
    # C = (1, 2, 6), T = (5, 10, 20): R1 = 1; R2 = 2 + ceil(3/5) 1 = 3;
    # R3 = 6 + ceil(R3/5) 1 + ceil(R3/10) 2 from 6: 6 + 2 + 2 = 10, again 10: R3 = 10.
    assert response_time_bound_ns([1, 2, 6], [5, 10, 20]) == [1, 3, 10]
    assert utilisation([1, 2, 6], [5, 10, 20]) == pytest.approx(0.2 + 0.2 + 0.3)
    # A third task of C = 13 cannot meet T = 20: 13 + 3 + 4 = 20, then 13 + 4 + 4 = 21 > 20.
    assert response_time_bound_ns([1, 2, 13], [5, 10, 20]) == [1, 3, None]
