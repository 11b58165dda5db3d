"""The scenario file's schema: each section's keys with type, default, valid range and meaning.

The one table of a scenario file (docs/scenarios.md): the loader (config.py) reads and checks
a file against it, and SCENARIO_LIMITS (the campaign's factor ranges) and the docs' "Limits"
table are derived from it. Ranges are generous for a quadrotor test bench and refuse what would
make a flight meaningless or impossible to compute (a 1e300 s flight, a 1e30 N gust); a
vector's range applies to each component. The [plant] fields take VehicleParams' own ranges
(quadcosim/vehicle.py); [plant.variables] is the plant interface's (fmu/interface.py).
"""

from __future__ import annotations

import math

from quadcosim.controller.config import MpcSettings
from quadcosim.fmu.interface import PLANT_VARIABLES
from quadcosim.limits import Limit
from quadcosim.registry import (
    COMPILED_STEP,
    FLIGHT_COMPUTER_NAMES,
    IDEAL_FLIGHT_COMPUTER,
    MPC_TASK_MODES,
    STEP_IMPLEMENTATIONS,
)
from quadcosim.scenarios.spec.dryden import (
    DEFAULT_AIRSPEED_M_S,
    DEFAULT_ALTITUDE_M,
    DEFAULT_STD_N,
    LOW_ALTITUDE_LIMIT_FT,
    M_PER_FT,
)
from quadcosim.scenarios.spec.trajectory import (
    CIRCLE_ANGULAR_RATE_RAD_S,
    CIRCLE_RADIUS_M,
    FIGURE8_AMPLITUDE_M,
    FIGURE8_ANGULAR_RATE_RAD_S,
    FIGURE8_CENTER_M,
    FIGURE8_PHASE_RAD,
    HOVER_POSITION_M,
)
from quadcosim.timing.deployment import DEFAULT_GRID_S, INLINE, MIN_RESOLUTION_S
from quadcosim.timing.tasks import OVERRUN_POLICIES, SKIP
from quadcosim.timing.work import QP_SOLVERS
from quadcosim.toml_schema import (
    INTEGER,
    NUMBER,
    NUMBER_OR_VECTOR3,
    STRING,
    TABLE,
    TABLES,
    VECTOR3,
    Count,
    Field,
    Kind,
    Section,
    limits_of,
)
from quadcosim.vehicle import VEHICLE_LIMITS, VehicleParams

SECONDS_PER_DAY = 86_400.0
MAX_POSITION_M = 1e4
MAX_FORCE_N = 1e3
MAX_RATE_RAD_S = 100.0
MAX_ANGLE_RAD = 100.0
DEFAULT_DIVERGENCE_ERROR_M = 10.0

POSITION = Limit(-MAX_POSITION_M, MAX_POSITION_M, "m")
DURATION = Limit(0.0, SECONDS_PER_DAY, "s", low_open=True)
RATE = Limit(-MAX_RATE_RAD_S, MAX_RATE_RAD_S, "rad/s")
ANGLE = Limit(-MAX_ANGLE_RAD, MAX_ANGLE_RAD, "rad")
SCALE = Limit(0.1, 10.0)
FMU_PATH = Kind(
    "path",
    (
        ("must be a string", lambda v: isinstance(v, str)),
        ("must be the path of an .fmu file", lambda v: bool(v.strip())),
    ),
)

TOP = Section(
    (
        Field("description", STRING, "", doc="free text"),
        Field("duration_s", NUMBER, limit=DURATION, doc="a whole number of control periods"),
        Field(
            "control_period_s",
            NUMBER,
            limit=Limit(0.0, 1.0, "s", low_open=True),
            doc="a whole multiple of the plant's internal step",
        ),
        Field("seed", INTEGER, 0, Count(0), doc="seeds the random disturbances"),
        Field(
            "divergence_error_m",
            NUMBER,
            DEFAULT_DIVERGENCE_ERROR_M,
            Limit(0.0, MAX_POSITION_M, "m", low_open=True),
            doc='a larger 3-D position error ends the flight as "diverged"',
        ),
        Field(
            "step",
            STRING,
            COMPILED_STEP,
            choices=STEP_IMPLEMENTATIONS,
            doc="in process: the compiled step where it applies, or the Python reference",
        ),
        Field("trajectory", TABLE, doc="the reference (TRAJECTORY_KINDS)"),
        Field("disturbance", TABLES, (), doc="forces that add up (DISTURBANCE_KINDS)"),
        Field("plant", TABLE, None, doc="the simulated vehicle (PLANT)"),
        Field("initial_state", TABLE, None, doc="the state at t = 0 (INITIAL_STATE)"),
        Field("flight_computer", TABLE, None, doc="where the controller runs (FLIGHT_COMPUTER)"),
        Field("home", TABLE, None, doc="the world frame's origin on Earth (HOME)"),
        Field("mpc", TABLE, None, doc="the MPC's QP solver, horizons, iteration limit (MPC)"),
    )
)

YAW = Field("yaw_rad", NUMBER, 0.0, ANGLE, doc="constant yaw reference")
CENTER = Field("center_m", VECTOR3, FIGURE8_CENTER_M, POSITION, doc="centre")
TRAJECTORY_KINDS = {
    "lissajous": Section(
        (
            YAW,
            CENTER,
            Field("amplitude_m", VECTOR3, FIGURE8_AMPLITUDE_M, Limit(0.0, 1e3, "m")),
            Field("angular_rate_rad_s", VECTOR3, FIGURE8_ANGULAR_RATE_RAD_S, RATE),
            Field("phase_rad", VECTOR3, FIGURE8_PHASE_RAD, ANGLE),
        )
    ),
    "circle": Section(
        (
            Field("radius_m", NUMBER, CIRCLE_RADIUS_M, Limit(0.0, 1e3, "m", low_open=True)),
            Field("angular_rate_rad_s", NUMBER, CIRCLE_ANGULAR_RATE_RAD_S, RATE),
            CENTER,
            YAW,
        )
    ),
    "hover": Section((Field("position_m", VECTOR3, HOVER_POSITION_M, POSITION), YAW)),
}
"""[trajectory] kind -> its keys (the factory's arguments, trajectory.py)."""

FORCE = Field("force_n", VECTOR3, limit=Limit(-MAX_FORCE_N, MAX_FORCE_N, "N"), doc="world frame")
DISTURBANCE_KINDS = {
    "pulse": Section(
        (
            FORCE,
            Field("start_s", NUMBER, limit=Limit(0.0, SECONDS_PER_DAY, "s")),
            Field("duration_s", NUMBER, limit=DURATION),
        )
    ),
    "constant": Section((FORCE,)),
    "dryden": Section(
        (
            Field("std_n", NUMBER_OR_VECTOR3, DEFAULT_STD_N, Limit(0.0, MAX_FORCE_N, "N")),
            Field("airspeed_m_s", NUMBER, DEFAULT_AIRSPEED_M_S, Limit(0.1, 100.0, "m/s")),
            Field("scale_length_m", VECTOR3, None, Limit(0.1, 1e4, "m"), doc="or altitude_m"),
            Field(
                "altitude_m",
                NUMBER,
                DEFAULT_ALTITUDE_M,
                Limit(0.0, LOW_ALTITUDE_LIMIT_FT * M_PER_FT, "m", low_open=True),
                doc="MIL-F-8785C low-altitude scale lengths",
            ),
        )
    ),
}
"""[[disturbance]] kind -> its keys."""

PLANT = Section(
    (
        Field("mass_scale", NUMBER, 1.0, SCALE, doc="multiplies the mass (not with mass_kg)"),
        Field("inertia_scale", NUMBER, 1.0, SCALE, doc="multiplies all three inertias"),
        *(
            Field(name, NUMBER, None, VEHICLE_LIMITS[name], doc=f"VehicleParams.{name}")
            for name in VehicleParams.field_names()
        ),
        Field("fmu", FMU_PATH, None, doc="a plant FMU of the plant interface instead of ours"),
        Field("variables", TABLE, None, doc="interface name = the FMU's (PLANT_VARIABLES)"),
    )
)

INITIAL_STATE = Section(
    (
        Field("position_m", VECTOR3, None, POSITION, doc="default: the reference's first point"),
        Field("velocity_m_s", VECTOR3, None, Limit(-100.0, 100.0, "m/s"), doc="default: 0"),
        Field("euler_rad", VECTOR3, None, Limit(-2.0 * math.pi, 2.0 * math.pi, "rad")),
        Field("body_rates_rad_s", VECTOR3, None, RATE, doc="body FLU; default: 0"),
    )
)

FLIGHT_COMPUTER = Section(
    (
        Field(
            "target",
            STRING,
            IDEAL_FLIGHT_COMPUTER,
            doc=f"{', '.join(FLIGHT_COMPUTER_NAMES)} or a target file's path",
        ),
        Field(
            "resolution_s",
            NUMBER,
            None,
            Limit(MIN_RESOLUTION_S, DEFAULT_GRID_S, "s"),
            doc="the plant's timing grid; default the FMU's h_internal; divides control_period_s",
        ),
        Field("mpc", STRING, INLINE, choices=MPC_TASK_MODES, doc="parallel, cascade: the MPC task"),
        Field(
            "mpc_period_s",
            NUMBER,
            None,
            Limit(0.0, 1.0, "s", low_open=True),
            doc="the async MPC's period; default control_period_s",
        ),
        Field("overrun", STRING, SKIP, choices=OVERRUN_POLICIES, doc="skip, cap or late"),
        Field(
            "attitude_period_s",
            NUMBER,
            None,
            Limit(0.0, 1.0, "s", low_open=True),
            doc="the attitude task's period (e.g. 0.002: 500 Hz); divides control_period_s",
        ),
    )
)
"""[flight_computer]: target, grid, MPC task, overrun policy (docs/scheduling.md)."""

HOME = Section(
    (
        Field("latitude_deg", NUMBER, 47.397742, Limit(-90.0, 90.0, "deg"), doc="WGS-84"),
        Field("longitude_deg", NUMBER, 8.545594, Limit(-180.0, 180.0, "deg"), doc="WGS-84"),
        Field(
            "altitude_m",
            NUMBER,
            488.0,
            Limit(-500.0, 9_000.0, "m"),
            doc="above the WGS-84 ellipsoid",
        ),
    )
)
"""[home] / --home: where the world frame's origin (local ENU) is on Earth, for the ground-station
stream (docs/mavlink.md §9); default PX4 SITL's home, which QGroundControl and MAVSDK users know."""

MPC = Section(
    (
        Field(
            "solver",
            STRING,
            MpcSettings.solver,
            choices=QP_SOLVERS,
            doc="the QP solver of every MPC (osqp, daqp)",
        ),
        Field(
            "horizon_steps",
            INTEGER,
            MpcSettings.horizon_steps,
            Count(1, 200),
            doc="prediction horizon Np [control periods]",
        ),
        Field(
            "control_horizon_steps",
            INTEGER,
            MpcSettings.control_horizon_steps,
            Count(1, 200),
            doc="control horizon Nc, 1 <= Nc <= Np",
        ),
        Field(
            "max_iter",
            INTEGER,
            MpcSettings.max_iter,
            Count(1, 100_000),
            doc="the solver's iteration limit (a solve that reaches it fails the flight)",
        ),
    )
)
"""[mpc]: the controllers' MPC settings a scenario may set (controller.config.MpcSettings;
defaults are its own)."""

SECTIONS = {
    "": (TOP,),
    "trajectory": tuple(TRAJECTORY_KINDS.values()),
    "disturbance": tuple(DISTURBANCE_KINDS.values()),
    "plant": (PLANT,),
    "plant.variables": (PLANT_VARIABLES,),
    "initial_state": (INITIAL_STATE,),
    "flight_computer": (FLIGHT_COMPUTER,),
    "home": (HOME,),
    "mpc": (MPC,),
}
"""Every section of a scenario file by its dotted path ("" the top)."""

SCENARIO_LIMITS: dict[str, Limit] = {
    key: limit for key, limit in limits_of(SECTIONS).items() if isinstance(limit, Limit)
}
"""Dotted scenario key (array-of-tables indices dropped) -> the range of its numbers."""


def markdown_table() -> str:
    """The limits as the table in docs/scenarios.md ("Limits")."""
    lines = ["| key | valid range |", "|---|---|"]
    lines += [f"| `{key}` | {limit.text()} |" for key, limit in SCENARIO_LIMITS.items()]
    return "\n".join(lines)
