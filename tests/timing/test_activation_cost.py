"""An activation's cost: every flight computer a user may name prices work, in whole
nanoseconds rounded up."""

from __future__ import annotations

import pytest

from quadcosim.errors import InputError
from quadcosim.registry import FLIGHT_COMPUTER_NAMES
from quadcosim.timing.activation_cost import activation_cost, cost_ns
from quadcosim.timing.targets import flight_computer_names
from quadcosim.timing.work import KernelWork, StepWork

WORK = StepWork(KernelWork(position_pid=1, mixer=1))


def test_the_names_users_type_are_the_targets_that_exist() -> None:
    assert set(FLIGHT_COMPUTER_NAMES) == set(flight_computer_names())


@pytest.mark.parametrize("name", FLIGHT_COMPUTER_NAMES)
def test_every_named_target_prices_work(name: str) -> None:
    cost = activation_cost(name)
    if name == "ideal":
        assert cost(WORK) == 0.0
    else:
        assert cost(WORK) > 0.0 and cost(StepWork()) == 0.0


def test_a_cost_is_whole_nanoseconds_rounded_up() -> None:
    assert cost_ns(lambda work: 1.0001, WORK) == 1001
    assert cost_ns(lambda work: 0.0, WORK) == 0
    with pytest.raises(ValueError, match="must be >= 0"):
        cost_ns(lambda work: -1.0, WORK)


def test_an_unknown_target_lists_the_known_ones() -> None:
    with pytest.raises(InputError, match="stm32f405"):
        activation_cost("stm32")
