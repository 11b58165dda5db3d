"""The flight computer as a categorical campaign factor: levels by name, stored as each name's
index, applied to the scenario; and what it refuses."""

from __future__ import annotations

import pytest

from quadcosim.registry import FLIGHT_COMPUTER_NAMES
from quadcosim.scenarios.campaign.plan import plan_flights
from quadcosim.scenarios.campaign.sampling import draw_samples
from quadcosim.scenarios.campaign.spec import CampaignError, CampaignSpec, campaign_from_toml

HEAD = """
[campaign]
scenarios = ["hover"]
controllers = ["pid"]
samples = 2
"""


def _spec(factor: str) -> CampaignSpec:
    return campaign_from_toml(HEAD + "[factors]\n" + factor, "c.toml")


def test_levels_by_name_are_stored_as_their_index_and_fly_that_computer() -> None:
    spec = _spec('flight_computer = { values = ["ideal", "stm32h743", "paper"] }')
    (factor,) = spec.factors
    assert factor.params == tuple(
        float(FLIGHT_COMPUTER_NAMES.index(n)) for n in ("ideal", "stm32h743", "paper")
    )
    flights = plan_flights(spec, draw_samples(spec))
    assert [f.scenario.flight_computer.target for f in flights] == [
        "ideal",
        "ideal",
        "stm32h743",
        "stm32h743",
        "paper",
        "paper",
    ]
    assert [f.factors["flight_computer"] for f in flights] == [0.0, 0.0, 2.0, 2.0, 3.0, 3.0]
    assert len({f.key for f in flights}) == 6


def test_campaign_json_keeps_the_levels() -> None:
    spec = _spec('flight_computer = { values = ["stm32f405"] }')
    again = CampaignSpec.from_json(spec.to_json())
    assert again.factors == spec.factors


@pytest.mark.parametrize(
    ("factor", "message"),
    [
        ('flight_computer = { values = ["stm32"] }', "must name levels among ideal, stm32f405"),
        ("flight_computer = { uniform = [0, 2] }", "unknown key"),
        ('flight_computer = { values = ["paper"], relative = true }', "categorical"),
        ("flight_computer = { values = [7] }", "must be <= 3"),
    ],
)
def test_a_bad_level_is_refused(factor: str, message: str) -> None:
    with pytest.raises(CampaignError, match=message):
        _spec(factor)


def test_the_flag_cannot_choose_what_the_factor_varies() -> None:
    spec = _spec('flight_computer = { values = ["ideal", "paper"] }')
    with pytest.raises(CampaignError, match="cannot choose it too"):
        spec.with_flight_computer("stm32f405")
    plain = campaign_from_toml(HEAD, "c.toml").with_flight_computer("stm32f405")
    flights = plan_flights(plain, draw_samples(plain))
    assert {f.scenario.flight_computer.target for f in flights} == {"stm32f405"}
