"""The vehicle's parameters as a ground station reads them: controller gains and scenario values.

One table (PARAMETER_SOURCES) names each parameter (at most 16 characters, as PARAM_VALUE
carries) after the ControllerConfig or Scenario field it reads; a tuple field gives one
parameter per component (_1, _2, ...). Values are float32 on the wire (MAV_PARAM_TYPE_REAL32,
what MAVSDK, MAVProxy and QGroundControl read for a PX4 vehicle), integers and booleans
included. The order of the table is the parameters' index. Here, on the wire, because both
ends read it: the ground-station stream lists the parameters, the controller process
(link/flight_controller/flight_gains.py) finds the field a PARAM_SET names.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

PARAM_ID_CHARS = 16
PARAMETER_SOURCES: tuple[tuple[str, str], ...] = (
    ("PID_KP", "config.position_pid.kp_1_s2"),
    ("PID_KI", "config.position_pid.ki_1_s3"),
    ("PID_KD", "config.position_pid.kd_1_s"),
    ("PID_I_LIM", "config.position_pid.integral_limit_m_s2"),
    ("PID_TILT_MAX", "config.position_pid.max_tilt_rad"),
    ("PID_VACC_MAX", "config.position_pid.max_vertical_accel_m_s2"),
    ("ATT_WN", "config.attitude.natural_frequency_rad_s"),
    ("ATT_ZETA", "config.attitude.damping_ratio"),
    ("MPC_NP", "config.mpc.horizon_steps"),
    ("MPC_NC", "config.mpc.control_horizon_steps"),
    ("MPC_Q_POS", "config.mpc.q_position"),
    ("MPC_Q_ANG", "config.mpc.q_angle"),
    ("MPC_Q_VEL", "config.mpc.q_velocity"),
    ("MPC_Q_RATE", "config.mpc.q_angle_rate"),
    ("MPC_R_DU", "config.mpc.r_increment"),
    ("ET_DELTA", "config.trigger.delta_m"),
    ("ET_SIGMA", "config.trigger.sigma"),
    ("OF_TAU", "config.offset_free.observer_time_constant_s"),
    ("FUZZY_ADAPT", "config.fuzzy_adaptive"),
    ("SIM_PERIOD_S", "config.control_period_s"),
    ("SIM_DURATION_S", "scenario.duration_s"),
    ("SIM_SEED", "scenario.seed"),
    ("SIM_DIVERGE_M", "scenario.divergence_error_m"),
    ("HOME_LAT", "scenario.home.latitude_deg"),
    ("HOME_LON", "scenario.home.longitude_deg"),
    ("HOME_ALT", "scenario.home.altitude_m"),
)
"""Parameter name (tuples: name_1, name_2, ...) -> where its value is read."""


CONFIG_ROOT = "config."
_SOURCE = re.compile(r"^(?P<path>[a-z_.0-9]+?)(\[(?P<component>\d+)\])?$")


def config_field(source: str) -> tuple[str, int | None] | None:
    """(dotted ControllerConfig field, tuple component or None) of a parameter's source
    ("config.attitude.damping_ratio[1]"); None: not the controller's."""
    if not source.startswith(CONFIG_ROOT):
        return None
    match = _SOURCE.match(source.removeprefix(CONFIG_ROOT))
    if match is None:
        return None
    component = match["component"]
    return match["path"], None if component is None else int(component)


@dataclass(frozen=True)
class Parameter:
    name: str
    value: float
    source: str
    """The dotted field it reads, with [i] for a tuple's component."""


def _read(path: str, roots: dict[str, object]) -> object:
    root, *attributes = path.split(".")
    value = roots[root]
    for attribute in attributes:
        value = getattr(value, attribute)
    return value


def vehicle_parameters(config: object, scenario: object | None) -> tuple[Parameter, ...]:
    """The parameters of a flight, in index order (names unique, <= 16 characters), read from
    config (a ControllerConfig) and scenario (a Scenario); without a scenario (the controller
    process knows none) only the controller's. Read by attribute: the wire imports neither."""
    roots = {"config": config, "scenario": scenario}
    parameters: list[Parameter] = []
    for name, path in PARAMETER_SOURCES:
        if roots[path.split(".", 1)[0]] is None:
            continue
        value = _read(path, roots)
        if isinstance(value, tuple):
            parameters += [
                Parameter(f"{name}_{i + 1}", float(v), f"{path}[{i}]") for i, v in enumerate(value)
            ]
        else:
            parameters.append(Parameter(name, float(value), path))
    return tuple(parameters)


def param_value_message(parameters: tuple[Parameter, ...], index: int) -> mav.MAVLink_message:
    """PARAM_VALUE of parameters[index] with the count and index."""
    parameter = parameters[index]
    return mav.MAVLink_param_value_message(
        parameter.name.encode(),
        parameter.value,
        mav.MAV_PARAM_TYPE_REAL32,
        len(parameters),
        index,
    )


def param_index(parameters: tuple[Parameter, ...], param_id: bytes | str, index: int) -> int | None:
    """The index PARAM_REQUEST_READ / PARAM_SET names: by id unless index >= 0 (READ); None:
    no such parameter."""
    if 0 <= index < len(parameters):
        return index
    if index >= 0:
        return None
    name = param_id.decode(errors="replace") if isinstance(param_id, bytes) else param_id
    name = name.rstrip("\x00")
    return next((i for i, p in enumerate(parameters) if p.name == name), None)
