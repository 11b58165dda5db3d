"""A scenario file's [trajectory] and [[disturbance]] tables read into what flies: the reference
and the wind forces (keys: scenario_fields.TRAJECTORY_KINDS, DISTURBANCE_KINDS)."""

from __future__ import annotations

from quadcosim.scenarios.spec.dryden import DrydenSpec
from quadcosim.scenarios.spec.scenario_fields import DISTURBANCE_KINDS, TRAJECTORY_KINDS
from quadcosim.scenarios.spec.trajectory import Hover, Lissajous
from quadcosim.scenarios.spec.wind import ConstantForce, PulseForce
from quadcosim.toml_schema import TomlTable

Disturbance = PulseForce | ConstantForce | DrydenSpec
TRAJECTORY_FACTORIES = {"lissajous": Lissajous, "circle": Lissajous.circle, "hover": Hover}
"""[trajectory] kind -> what builds it from the kind's keys (scenario_fields.TRAJECTORY_KINDS)."""


def read_trajectory(table: TomlTable) -> Lissajous | Hover:
    kind, values = table.variant(TRAJECTORY_KINDS)
    del values["kind"]
    return table.build(TRAJECTORY_FACTORIES[kind], **values)


def read_disturbance(table: TomlTable) -> Disturbance:
    kind, values = table.variant(DISTURBANCE_KINDS)
    if kind == "pulse":
        return table.build(
            PulseForce,
            amplitude_n=values["force_n"],
            start_s=values["start_s"],
            duration_s=values["duration_s"],
        )
    if kind == "constant":
        return table.build(ConstantForce, bias_n=values["force_n"])
    std, airspeed = values["std_n"], values["airspeed_m_s"]
    if values["scale_length_m"] is not None:
        table.exclusive("scale_length_m", "altitude_m")
        return table.build(
            DrydenSpec, std_n=std, airspeed_m_s=airspeed, scale_length_m=values["scale_length_m"]
        )
    return table.build(
        DrydenSpec.at_altitude, std_n=std, airspeed_m_s=airspeed, altitude_m=values["altitude_m"]
    )
