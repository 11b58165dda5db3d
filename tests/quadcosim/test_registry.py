"""Every name of the registry builds what it names, and an unknown one is refused."""

from __future__ import annotations

import pytest

from quadcosim.controller.factory import make_controller
from quadcosim.errors import InputError
from quadcosim.registry import ALL_CONTROLLER_NAMES, PAPER_SCENARIOS, TRANSPORT_NAMES
from quadcosim.scenarios.flight.transports import make_transport
from quadcosim.scenarios.spec.scenario import load_scenario


@pytest.mark.parametrize("name", ALL_CONTROLLER_NAMES)
def test_every_controller_name_builds_a_controller(name: str) -> None:
    controller = make_controller(name)
    assert callable(controller.update) and callable(controller.reset)
    assert controller.preview_steps >= 1


@pytest.mark.parametrize("kind", TRANSPORT_NAMES)
def test_every_transport_name_builds_a_transport_without_starting_it(kind: str) -> None:
    transport = make_transport(kind, "pid")
    assert transport.name == kind
    transport.close()


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_every_paper_scenario_is_shipped(name: str) -> None:
    assert load_scenario(name).name == name


def test_unknown_names_are_refused_with_the_known_ones() -> None:
    with pytest.raises(InputError, match="choose one of pid, mpc"):
        make_controller("pdi")
    with pytest.raises(InputError, match="choose one of inproc"):
        make_transport("carrier-pigeon", "pid")
