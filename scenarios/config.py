"""Scenario files: the typed Scenario and its TOML loader (schema in docs/scenarios.md).

A scenario file (TOML) has these keys; all quantities in SI units named by the suffix::

    description      = "text"           # optional
    duration_s       = 20.0             # required, > 0, a whole number of control periods
    control_period_s = 0.01             # required, > 0
    seed             = 0                # optional int >= 0 (default 0): seeds random disturbances
    divergence_error_m = 10.0           # optional, > 0: a larger 3-D position error ends the
                                        # flight as "diverged"

    [trajectory]                        # required; kind = "lissajous" | "circle" | "hover"
    kind = "lissajous"                  # p_i = center + amplitude·sin(angular_rate·t + phase)
    center_m, amplitude_m, angular_rate_rad_s, phase_rad = [x, y, z]   (defaults: the figure-8)
    yaw_rad = 0.0                       # all kinds
    # kind = "circle": radius_m, angular_rate_rad_s (numbers), center_m; kind = "hover": position_m

    [[disturbance]]                     # optional, any number; forces add up
    kind = "pulse"                      # force_n = [3] N, start_s, duration_s  (all required)
    kind = "constant"                   # force_n = [3] N  (required)
    kind = "dryden"                     # std_n (number or [3], default 0.5), airspeed_m_s
                                        # (default 2.0), scale_length_m = [3] or altitude_m
                                        # (default 1.0; MIL-F-8785C low-altitude lengths)

    [plant]                             # optional: the simulated vehicle only
    mass_scale, inertia_scale           # > 0, multiply VehicleParams() mass / all three inertias
    <any VehicleParams field> = value   # e.g. mass_kg = 1.68 (not together with mass_scale, nor
                                        # ixx/iyy/izz_kg_m2 with inertia_scale)
    fmu = "My.fmu"                      # optional: a plant FMU of the plant interface instead of
                                        # ours (relative to the scenario file)
    [plant.variables]                   # optional: interface name = "the FMU's name"

    [initial_state]                     # optional; default at rest, level, at the reference's
    position_m, velocity_m_s, euler_rad, body_rates_rad_s = [3]      # first point and yaw

The controllers' nominal model is ``VehicleParams()``, or with ``[plant] fmu`` the FMU's parameter
start values through the mapping (docs/plant-interface.md). The i-th Dryden disturbance is
seeded with ``(seed, i)``. Every problem (TOML syntax, missing file, unknown or missing key, wrong
type, value out of range) raises one ``ScenarioError`` whose message is a single line naming the
file, the key (dotted, e.g. ``disturbance[1].std_n``) and the value.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.errors import InputError
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S, is_multiple_of_step
from quadcosim.fmu.interface import (
    INTERFACE_NAMES,
    VEHICLE_PARAMETERS,
    PlantInterface,
    check_interface,
)
from quadcosim.scenarios.dryden import DrydenForce, DrydenSpec
from quadcosim.scenarios.limits import SCENARIO_LIMITS
from quadcosim.scenarios.toml_table import ScenarioError, TomlTable
from quadcosim.scenarios.trajectory import Hover, Lissajous, Trajectory
from quadcosim.scenarios.wind import ConstantForce, ForceSum, PulseForce
from quadcosim.vehicle import VehicleParams

__all__ = [
    "InitialCondition",
    "PlantOverrides",
    "Scenario",
    "ScenarioError",
    "list_scenarios",
    "load_scenario",
    "scenario_from_toml",
]

PACKAGE = "quadcosim.scenarios"
MAX_SCENARIO_BYTES = 1 << 20
"""A scenario file is at most 1 MiB (the shipped ones are under 1 KiB)."""
STEP_MULTIPLE_TOLERANCE = 1e-9
"""Relative slack allowed between duration_s and steps · control_period_s."""
INERTIA_FIELDS = ("ixx_kg_m2", "iyy_kg_m2", "izz_kg_m2")
DEFAULT_DIVERGENCE_ERROR_M = 10.0
FIELD_PARAMETERS = {field_name: name for name, field_name in VEHICLE_PARAMETERS.items()}
"""VehicleParams field -> the plant interface's parameter name."""


Disturbance = PulseForce | ConstantForce | DrydenSpec


@dataclass(frozen=True)
class PlantOverrides:
    """How the simulated vehicle differs from VehicleParams(): field values, then scales."""

    values: tuple[tuple[str, float], ...] = ()
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    fmu: str | None = None
    """A plant FMU of the plant interface to fly instead of ours (an absolute path)."""
    variables: tuple[tuple[str, str], ...] = ()
    """Plant-interface name -> the FMU's variable name ([plant.variables])."""

    def __post_init__(self) -> None:
        names = dict(self.values)
        for name in names:
            if name not in VehicleParams.field_names():
                raise ValueError(f"{name} is not a VehicleParams field, got {name!r}")
        for name in ("mass_scale", "inertia_scale"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if self.mass_scale != 1.0 and "mass_kg" in names:
            raise ValueError(f"mass_scale cannot be combined with mass_kg, got {self.mass_scale!r}")
        if self.inertia_scale != 1.0 and any(n in names for n in INERTIA_FIELDS):
            raise ValueError(
                "inertia_scale cannot be combined with ixx/iyy/izz_kg_m2, "
                f"got {self.inertia_scale!r}"
            )

    def interface_overrides(self) -> tuple[str, ...]:
        """The plant-interface parameters these overrides set (each must be the FMU's)."""
        names = [FIELD_PARAMETERS[name] for name, _ in self.values if name in FIELD_PARAMETERS]
        if self.mass_scale != 1.0:
            names.append("m")
        if self.inertia_scale != 1.0:
            names.extend(("Ixx", "Iyy", "Izz"))
        return tuple(names)

    def apply(self, base: VehicleParams | None = None) -> VehicleParams:
        """`base` (default VehicleParams()) with the values set, then mass and inertia scaled."""
        params = replace(base or VehicleParams(), **dict(self.values))
        return params.scaled(self.mass_scale, self.inertia_scale)


@dataclass(frozen=True)
class InitialCondition:
    """Initial vehicle state; None position/attitude: at the reference's first point, level."""

    position_m: tuple[float, float, float] | None = None
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    euler_rad: tuple[float, float, float] | None = None
    body_rates_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def state(self, trajectory: Trajectory) -> VehicleState:
        """The VehicleState to start from, filling defaults from trajectory.sample(0)."""
        start = trajectory.sample(0.0)
        position = start.position_m if self.position_m is None else self.position_m
        euler = (0.0, 0.0, start.yaw_rad) if self.euler_rad is None else self.euler_rad
        return VehicleState(
            *(
                np.array(v, dtype=float)
                for v in (position, self.velocity_m_s, euler, self.body_rates_rad_s)
            )
        )


@dataclass(frozen=True)
class Scenario:
    """One experiment: reference, timing, disturbances, plant and initial state (see module doc)."""

    name: str
    duration_s: float
    control_period_s: float
    trajectory: Lissajous | Hover = field(default_factory=Lissajous)
    disturbances: tuple[Disturbance, ...] = ()
    plant: PlantOverrides = field(default_factory=PlantOverrides)
    initial: InitialCondition = field(default_factory=InitialCondition)
    seed: int = 0
    description: str = ""
    divergence_error_m: float = DEFAULT_DIVERGENCE_ERROR_M
    """A flight whose 3-D position error passes this [m] ends as diverged."""
    source: str = "<scenario>"

    def __post_init__(self) -> None:
        def fail(key: str, rule: str, value: object) -> None:
            raise ScenarioError(f"{self.source}: {key} {rule}, got {value!r}")

        for key in ("duration_s", "control_period_s", "divergence_error_m"):
            value = getattr(self, key)
            if not isinstance(value, int | float) or isinstance(value, bool):
                fail(key, "must be a number", value)
            if (rule := SCENARIO_LIMITS[key].violation(value)) is not None:
                fail(key, rule, value)
        if not is_multiple_of_step(self.control_period_s):
            fail(
                "control_period_s",
                f"must be a whole multiple of the plant's internal step "
                f"{DEFAULT_INTEGRATION_STEP_S:g} s",
                self.control_period_s,
            )
        steps = round(self.duration_s / self.control_period_s)
        if (
            steps < 1
            or abs(steps * self.control_period_s - self.duration_s)
            > STEP_MULTIPLE_TOLERANCE * self.duration_s
        ):
            fail(
                "duration_s",
                f"must be a whole multiple of control_period_s = {self.control_period_s!r}",
                self.duration_s,
            )
        if not (isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0):
            fail("seed", "must be an integer >= 0", self.seed)
        if self.plant.fmu is not None:
            self.plant_interface()  # before anything flies: the FMU meets the plant interface

    @property
    def plant_fmu(self) -> Path | None:
        """The foreign plant FMU of `[plant] fmu` / --plant-fmu; None: ours."""
        return None if self.plant.fmu is None else Path(self.plant.fmu)

    @property
    def plant_variables(self) -> dict[str, str]:
        """Plant-interface name -> the FMU's name, from `[plant.variables]`."""
        return dict(self.plant.variables)

    def plant_interface(self) -> PlantInterface | None:
        """The foreign FMU checked against the plant interface (None for ours); a problem is a
        one-line ScenarioError naming the scenario, the FMU and the variable."""
        if self.plant.fmu is None:
            return None
        try:
            return check_interface(
                self.plant.fmu, self.plant_variables, self.plant.interface_overrides()
            )
        except InputError as error:
            raise ScenarioError(f"{self.source}: {error}") from None

    def with_plant_fmu(self, fmu_path: str | os.PathLike[str] | None) -> Scenario:
        """A copy flying the plant FMU at `fmu_path` (checked); None: this one unchanged."""
        if fmu_path is None:
            return self
        return replace(self, plant=replace(self.plant, fmu=str(Path(fmu_path).absolute())))

    @property
    def steps(self) -> int:
        """Number of control steps, duration_s / control_period_s."""
        return round(self.duration_s / self.control_period_s)

    @property
    def pulse_onset_s(self) -> float | None:
        """Start of the earliest pulse disturbance [s], None without pulses (for the metrics)."""
        starts = [d.start_s for d in self.disturbances if isinstance(d, PulseForce)]
        return min(starts) if starts else None

    def build_trajectory(self) -> Trajectory:
        """The reference trajectory (immutable, so it can be shared)."""
        return self.trajectory

    def build_wind(self) -> ForceSum:
        """A fresh wind model: the sum of the disturbances (Dryden i seeded with (seed, i))."""
        models = [
            DrydenForce(d, self.control_period_s, (self.seed, i), self.steps + 1)
            if isinstance(d, DrydenSpec)
            else d
            for i, d in enumerate(self.disturbances)
        ]
        return ForceSum(tuple(models))

    def plant_params(self) -> VehicleParams:
        """Parameters of the simulated vehicle (the FMU): the nominal ones with the overrides."""
        return self.plant.apply(self.nominal_params())

    def nominal_params(self) -> VehicleParams:
        """Parameters the controllers are designed with: VehicleParams(), or for a foreign FMU
        its parameter start values through the mapping (VehicleParams' defaults where it has
        none)."""
        interface = self.plant_interface()
        return VehicleParams() if interface is None else interface.vehicle_params()

    def initial_state(self) -> VehicleState:
        """Vehicle state at t = 0."""
        return self.initial.state(self.trajectory)

    def with_duration(self, duration_s: float) -> Scenario:
        """A copy lasting duration_s [s] (a whole number of control periods)."""
        return replace(self, duration_s=duration_s)

    def with_seed(self, seed: int) -> Scenario:
        """A copy whose random disturbances use `seed`."""
        return replace(self, seed=seed)


def list_scenarios() -> tuple[str, ...]:
    """Names of the shipped scenario files, sorted."""
    files = resources.files(PACKAGE).iterdir()
    return tuple(sorted(f.name.removesuffix(".toml") for f in files if f.name.endswith(".toml")))


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """A shipped scenario by bare name (e.g. "pulse-wind"), or a TOML file by path.

    Anything with a path separator or a .toml suffix, or a PathLike, is a path.
    """
    text = os.fspath(name_or_path)
    if (
        isinstance(name_or_path, os.PathLike)
        or "/" in text
        or os.sep in text
        or text.endswith(".toml")
    ):
        source, name = text, Path(text).stem
        data = _read_scenario_file(Path(text))
    else:
        resource = resources.files(PACKAGE).joinpath(f"{text}.toml")
        if not text or not resource.is_file():
            raise ScenarioError(
                f"unknown scenario {text!r}: expected one of "
                f"{', '.join(list_scenarios())} or a path to a .toml file"
            )
        source, name, data = str(resource), text, resource.read_bytes()
    try:
        return scenario_from_toml(data.decode("utf-8"), source=source, name=name)
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{source}: not UTF-8 ({exc.reason} at byte {exc.start})") from None


def _read_scenario_file(path: Path) -> bytes:
    """The bytes of a scenario file: a regular file (never a FIFO or a device, which could block
    or never end) of at most MAX_SCENARIO_BYTES."""
    try:
        status = path.stat()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the file ({exc.strerror})") from None
    if not stat.S_ISREG(status.st_mode):
        raise ScenarioError(f"{path}: not a regular file (a scenario is a .toml file)")
    if status.st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            f"{path}: {status.st_size} bytes, more than a scenario file may have "
            f"({MAX_SCENARIO_BYTES} bytes)"
        )
    try:
        with path.open("rb") as stream:
            return stream.read(MAX_SCENARIO_BYTES + 1)[:MAX_SCENARIO_BYTES]
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the file ({exc.strerror})") from None


def scenario_from_toml(text: str, *, source: str = "<string>", name: str = "scenario") -> Scenario:
    """Parse scenario TOML text; `source` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: invalid TOML: nested too deeply") from None
    return _scenario(TomlTable(data, source), name)


def _scenario(top: TomlTable, name: str) -> Scenario:
    top.allow(
        "description",
        "duration_s",
        "control_period_s",
        "seed",
        "divergence_error_m",
        "trajectory",
        "disturbance",
        "plant",
        "initial_state",
    )
    plant, initial = top.table("plant"), top.table("initial_state")
    return Scenario(
        name=name,
        duration_s=top.number("duration_s"),
        control_period_s=top.number("control_period_s"),
        seed=top.integer("seed", 0),
        description=top.string("description", ""),
        divergence_error_m=top.number("divergence_error_m", DEFAULT_DIVERGENCE_ERROR_M),
        trajectory=_trajectory(top.table("trajectory", required=True)),
        disturbances=tuple(_disturbance(t) for t in top.tables("disturbance")),
        plant=_plant(plant, _folder(top.source)) if plant else PlantOverrides(),
        initial=_initial(initial) if initial else InitialCondition(),
        source=top.source,
    )


def _trajectory(table: TomlTable) -> Lissajous | Hover:
    kind = table.choice("kind", ("lissajous", "circle", "hover"))
    if kind == "lissajous":
        keys = ("center_m", "amplitude_m", "angular_rate_rad_s", "phase_rad")
        table.allow("kind", "yaw_rad", *keys)
        default = Lissajous()
        values = {k: table.vector(k, getattr(default, k)) for k in keys}
        return table.build(Lissajous, yaw_rad=table.number("yaw_rad", 0.0), **values)
    if kind == "circle":
        table.allow("kind", "radius_m", "angular_rate_rad_s", "center_m", "yaw_rad")
        return table.build(
            Lissajous.circle,
            radius_m=table.number("radius_m", 2.0),
            angular_rate_rad_s=table.number("angular_rate_rad_s", 0.5),
            center_m=table.vector("center_m", (0.0, 0.0, 1.0)),
            yaw_rad=table.number("yaw_rad", 0.0),
        )
    table.allow("kind", "position_m", "yaw_rad")
    return table.build(
        Hover,
        position_m=table.vector("position_m", Hover().position_m),
        yaw_rad=table.number("yaw_rad", 0.0),
    )


def _disturbance(table: TomlTable) -> Disturbance:
    kind = table.choice("kind", ("pulse", "constant", "dryden"))
    if kind == "pulse":
        table.allow("kind", "force_n", "start_s", "duration_s")
        return table.build(
            PulseForce,
            amplitude_n=table.vector("force_n"),
            start_s=table.number("start_s"),
            duration_s=table.number("duration_s"),
        )
    if kind == "constant":
        table.allow("kind", "force_n")
        return table.build(ConstantForce, bias_n=table.vector("force_n"))
    table.allow("kind", "std_n", "airspeed_m_s", "scale_length_m", "altitude_m")
    std, airspeed = table.number_or_vector("std_n", 0.5), table.number("airspeed_m_s", 2.0)
    if "scale_length_m" in table.data:
        table.exclusive("scale_length_m", "altitude_m")
        return table.build(
            DrydenSpec,
            std_n=std,
            airspeed_m_s=airspeed,
            scale_length_m=table.vector("scale_length_m"),
        )
    return table.build(
        DrydenSpec.at_altitude,
        std_n=std,
        airspeed_m_s=airspeed,
        altitude_m=table.number("altitude_m", 1.0),
    )


def _folder(source: str) -> Path:
    """The folder a scenario's relative paths are resolved against: its file's, else the
    current one (a scenario given as a string)."""
    return Path(source).absolute().parent if Path(source).is_file() else Path.cwd()


def _plant(table: TomlTable, folder: Path) -> PlantOverrides:
    table.allow("mass_scale", "inertia_scale", *VehicleParams.field_names(), "fmu", "variables")
    values = tuple((k, table.number(k)) for k in table.data if k in VehicleParams.field_names())
    fmu = table.string("fmu") if "fmu" in table.data else None
    if fmu is not None and not fmu.strip():
        table.fail("fmu", "must be the path of an .fmu file", fmu)
    mapping = table.table("variables")
    variables: tuple[tuple[str, str], ...] = ()
    if mapping is not None:
        mapping.allow(*INTERFACE_NAMES)
        variables = tuple((name, mapping.string(name)) for name in mapping.data)
    overrides = table.build(
        PlantOverrides,
        values=values,
        mass_scale=table.number("mass_scale", 1.0),
        inertia_scale=table.number("inertia_scale", 1.0),
        fmu=None if fmu is None else str(folder / Path(fmu).expanduser()),
        variables=variables,
    )
    table.build(overrides.apply)  # VehicleParams' own range checks, reported with the key
    return overrides


def _initial(table: TomlTable) -> InitialCondition:
    keys = ("position_m", "velocity_m_s", "euler_rad", "body_rates_rad_s")
    table.allow(*keys)
    return InitialCondition(**{k: table.vector(k) for k in keys if k in table.data})
