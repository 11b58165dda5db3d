"""FlightGains: a forwarded PARAM_SET on the controller's side, answered as docs/mavlink.md §4
says: PARAM_VALUE with the new value, or a STATUSTEXT saying why and the value unchanged."""

import pytest

from quadcosim.controller.config import ControllerConfig
from quadcosim.controller.factory import make_controller
from quadcosim.link.flight_controller.flight_gains import FlightGains
from quadcosim.link.wire.parameters import config_field, vehicle_parameters


def _answers(messages):
    values = [(m.param_id, m.param_value) for m in messages if m.get_type() == "PARAM_VALUE"]
    text = "".join(m.text for m in messages if m.get_type() == "STATUSTEXT")
    return values, text


def test_a_component_of_a_tuple_gain_changes_alone_and_a_new_flight_restores_it():
    controller = make_controller("cascade")
    gains = FlightGains(controller, ControllerConfig())
    values, text = _answers(gains.set("ATT_WN_2", 18.0))
    assert values == [("ATT_WN_2", 18.0)] and text == ""
    assert gains.config.attitude.natural_frequency_rad_s == (25.0, 18.0, 10.0)
    assert controller.attitude.kp == (625.0, 324.0, 100.0)
    gains.restore()
    assert gains.config == ControllerConfig() and controller.attitude.kp == (625.0, 625.0, 100.0)


@pytest.mark.parametrize(
    ("controller", "name", "value", "lockstep", "why"),
    [
        ("mpc", "MPC_NP", 10.0, False, "PARAM_SET MPC_NP refused: the prediction horizon"),
        ("mpc", "MPC_NP", 5.0, False, "PARAM_SET MPC_NP refused: the prediction horizon"),
        ("pid", "SIM_PERIOD_S", 0.02, False, "PARAM_SET SIM_PERIOD_S refused: the control period"),
        ("mpc", "ET_DELTA", 0.1, False, "PARAM_SET ET_DELTA refused: mpc has no event trigger"),
        ("pid", "PID_KP", 6.0, True, "PARAM_SET PID_KP refused: a lockstep flight stays"),
        ("mpc-of", "OF_TAU", 0.0, False, "PARAM_SET OF_TAU refused: OffsetFreeSettings"),
    ],
)
def test_a_refused_change_says_why_and_answers_the_value_unchanged(
    controller, name, value, lockstep, why
):
    gains = FlightGains(make_controller(controller), ControllerConfig())
    before = {p: v for p, v in _listed(gains)}
    values, text = _answers(gains.set(name, value, lockstep))
    assert text.startswith(why), text
    assert values == [(name, before[name])] and gains.config == ControllerConfig()


def _listed(gains):
    return [(p.name, p.value) for p in vehicle_parameters(gains.config, None)]


def test_an_unknown_name_gets_a_statustext_alone():
    values, text = _answers(FlightGains(make_controller("pid"), ControllerConfig()).set("NOPE", 1))
    assert values == [] and "no such controller parameter" in text


def test_a_parameter_source_names_its_config_field():
    assert config_field("config.attitude.damping_ratio[1]") == ("attitude.damping_ratio", 1)
    assert config_field("config.trigger.delta_m") == ("trigger.delta_m", None)
    assert config_field("scenario.seed") is None
