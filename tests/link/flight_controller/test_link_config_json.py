"""ControllerConfig travels to a spawned controller as JSON: round trip, and bad keys named."""

import pytest

from quadcosim.controller.config import ControllerConfig, MpcSettings
from quadcosim.link.flight_controller.config_json import config_from_json, config_to_json


def test_controller_config_round_trips_through_json():
    config = ControllerConfig(
        control_period_s=0.004,
        fuzzy_adaptive=False,
        mpc=MpcSettings(solver="daqp", horizon_steps=15, q_angle=(2.0, 2.0, 3.0)),
    )
    assert config_from_json(config_to_json(config)) == config


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('{"horizon": 3}', "config.horizon"),
        ('{"mpc": {"q_angle": [1, 2]}}', "config.mpc.q_angle"),
        ('{"fuzzy_adaptive": 1}', "config.fuzzy_adaptive"),
        ('{"mpc": {"solver": 1}}', "config.mpc.solver"),
        ("not json", "not JSON"),
    ],
)
def test_bad_controller_config_json_names_the_key(text, match):
    with pytest.raises(ValueError, match=match):
        config_from_json(text)
