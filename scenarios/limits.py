"""The valid range of every number a scenario file sets: one table, checked as the file is read.

Ranges are generous for a quadrotor test bench and refuse what would make a flight meaningless or
impossible to compute (a 1e300 s flight, a 1e30 N gust). A vector's range applies to each of its
components. The [plant] keys take VehicleParams' own ranges (quadcosim/vehicle.py). The table is
rendered into docs/scenarios.md ("Limits"); a test checks each bound is enforced.
"""

from __future__ import annotations

import math
import re

from quadcosim.limits import Limit

SECONDS_PER_DAY = 86_400.0
MAX_POSITION_M = 1e4
MAX_FORCE_N = 1e3
MAX_RATE_RAD_S = 100.0
MAX_ANGLE_RAD = 100.0


SCENARIO_LIMITS: dict[str, Limit] = {
    "duration_s": Limit(0.0, SECONDS_PER_DAY, "s", low_open=True),
    "control_period_s": Limit(0.0, 1.0, "s", low_open=True),
    "divergence_error_m": Limit(0.0, MAX_POSITION_M, "m", low_open=True),
    "trajectory.center_m": Limit(-MAX_POSITION_M, MAX_POSITION_M, "m"),
    "trajectory.amplitude_m": Limit(0.0, 1e3, "m"),
    "trajectory.angular_rate_rad_s": Limit(-MAX_RATE_RAD_S, MAX_RATE_RAD_S, "rad/s"),
    "trajectory.phase_rad": Limit(-MAX_ANGLE_RAD, MAX_ANGLE_RAD, "rad"),
    "trajectory.yaw_rad": Limit(-MAX_ANGLE_RAD, MAX_ANGLE_RAD, "rad"),
    "trajectory.radius_m": Limit(0.0, 1e3, "m", low_open=True),
    "trajectory.position_m": Limit(-MAX_POSITION_M, MAX_POSITION_M, "m"),
    "disturbance.force_n": Limit(-MAX_FORCE_N, MAX_FORCE_N, "N"),
    "disturbance.start_s": Limit(0.0, SECONDS_PER_DAY, "s"),
    "disturbance.duration_s": Limit(0.0, SECONDS_PER_DAY, "s", low_open=True),
    "disturbance.std_n": Limit(0.0, MAX_FORCE_N, "N"),
    "disturbance.airspeed_m_s": Limit(0.1, 100.0, "m/s"),
    "disturbance.scale_length_m": Limit(0.1, 1e4, "m"),
    "disturbance.altitude_m": Limit(0.0, 304.8, "m", low_open=True),
    "plant.mass_scale": Limit(0.1, 10.0, low_open=False),
    "plant.inertia_scale": Limit(0.1, 10.0, low_open=False),
    "initial_state.position_m": Limit(-MAX_POSITION_M, MAX_POSITION_M, "m"),
    "initial_state.velocity_m_s": Limit(-100.0, 100.0, "m/s"),
    "initial_state.euler_rad": Limit(-2.0 * math.pi, 2.0 * math.pi, "rad"),
    "initial_state.body_rates_rad_s": Limit(-MAX_RATE_RAD_S, MAX_RATE_RAD_S, "rad/s"),
}
"""Dotted scenario key (array-of-tables indices dropped) -> its range."""


def limit_for(dotted_key: str) -> Limit | None:
    """The range of a key as a TOML table names it, e.g. "disturbance[2].force_n"."""
    return SCENARIO_LIMITS.get(re.sub(r"\[\d+\]", "", dotted_key))


def markdown_table() -> str:
    """The limits as the table in docs/scenarios.md ("Limits"), scenario keys then [plant]."""
    from quadcosim.vehicle import VEHICLE_LIMITS

    rows = [*SCENARIO_LIMITS.items(), *((f"plant.{k}", v) for k, v in VEHICLE_LIMITS.items())]
    lines = ["| key | valid range |", "|---|---|"]
    lines += [f"| `{key}` | {limit.text()} |" for key, limit in rows]
    return "\n".join(lines)
