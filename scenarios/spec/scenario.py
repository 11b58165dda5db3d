"""Scenario files: the typed Scenario and its TOML loader.

The file's keys, types, defaults, ranges and meanings are one table, scenario_fields.py (docs:
docs/scenarios.md); every quantity is in SI units named by the key's suffix. The controllers'
nominal model is ``VehicleParams()``, or with ``[plant] fmu`` the FMU's parameter start values
through the mapping (docs/plant-interface.md). The i-th Dryden disturbance is seeded with
``(seed, i)``. Every problem (TOML syntax, missing file, unknown or missing key, wrong type,
value out of range) raises one ``ScenarioError`` whose message is a single line naming the
file, the key (dotted, e.g. ``disturbance[1].std_n``) and the value (quadcosim/toml_schema.py).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from quadcosim.contract import VehicleState
from quadcosim.controller.config import MpcSettings
from quadcosim.errors import InputError
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S, is_multiple_of_step
from quadcosim.fmu.interface import (
    PLANT_VARIABLES,
    VEHICLE_PARAMETERS,
    PlantInterface,
    check_interface,
)
from quadcosim.registry import COMPILED_STEP
from quadcosim.scenarios.spec.dryden import DrydenForce, DrydenSpec
from quadcosim.scenarios.spec.home import HomePoint
from quadcosim.scenarios.spec.scenario_fields import (
    DEFAULT_DIVERGENCE_ERROR_M,
    FLIGHT_COMPUTER,
    HOME,
    INITIAL_STATE,
    MPC,
    PLANT,
    TOP,
)
from quadcosim.scenarios.spec.scenario_world import Disturbance, read_disturbance, read_trajectory
from quadcosim.scenarios.spec.trajectory import Hover, Lissajous, Trajectory
from quadcosim.scenarios.spec.wind import ForceSum, PulseForce
from quadcosim.timing.deployment import Deployment, flight_computer_target
from quadcosim.toml_schema import TomlTable, parse_toml, read_toml, shipped_names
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
STEP_MULTIPLE_TOLERANCE = 1e-9
"""Relative slack allowed between duration_s and steps · control_period_s."""
INERTIA_FIELDS = ("ixx_kg_m2", "iyy_kg_m2", "izz_kg_m2")
FIELD_PARAMETERS = {field_name: name for name, field_name in VEHICLE_PARAMETERS.items()}
"""VehicleParams field -> the plant interface's parameter name."""


class ScenarioError(InputError):
    """A scenario cannot be loaded or is invalid; the message is one line naming file and key."""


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
            if (rule := PLANT[name].problem(value)) is not None:
                raise ValueError(f"{name} {rule}, got {value!r}")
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
    step: str = COMPILED_STEP
    """How an in-process flight's steps run (`step`, --step): registry.STEP_IMPLEMENTATIONS."""
    flight_computer: Deployment = field(default_factory=Deployment)
    """Where the controller runs ([flight_computer], --flight-computer): ideal by default."""
    home: HomePoint = field(default_factory=HomePoint)
    """Where the world frame's origin is on Earth ([home], --home)."""
    mpc: MpcSettings = field(default_factory=MpcSettings)
    """The MPC's solver, horizons and iteration limit ([mpc]); the other MpcSettings are the
    controllers' own."""
    source: str = "<scenario>"

    def __post_init__(self) -> None:
        def fail(key: str, rule: str, value: object) -> None:
            raise ScenarioError(f"{self.source}: {key} {rule}, got {value!r}")

        for key in ("duration_s", "control_period_s", "divergence_error_m", "seed", "step"):
            value = getattr(self, key)
            if (rule := TOP[key].problem(value)) is not None:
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
        if (problem := self.flight_computer.problem(self.control_period_s)) is not None:
            key, rule, value = problem
            fail(f"flight_computer.{key}", rule, value)
        if (problem := self.home.problem()) is not None:
            key, rule, value = problem
            fail(f"home.{key}", rule, value)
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

    def with_flight_computer(self, target: str | os.PathLike[str] | None) -> Scenario:
        """A copy flying on flight computer `target` (a shipped name or a target file's path,
        the scenario's other [flight_computer] settings kept); None: this one unchanged."""
        if target is None:
            return self
        computer = replace(self.flight_computer, target=flight_computer_target(target))
        return replace(self, flight_computer=computer)

    @property
    def plant_step_s(self) -> float:
        """The plant's fixed communication step [s]: the control period, or on a flight
        computer other than ideal its timing grid."""
        return self.flight_computer.plant_step_s(self.control_period_s)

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

    def with_step(self, step: str | None) -> Scenario:
        """A copy whose in-process steps run `step` (registry.STEP_IMPLEMENTATIONS, checked);
        None: this one unchanged."""
        return self if step is None else replace(self, step=step)

    def with_seed(self, seed: int) -> Scenario:
        """A copy whose random disturbances use `seed`."""
        return replace(self, seed=seed)

    def with_home(self, home: tuple[float, float, float] | None) -> Scenario:
        """A copy whose origin is at (latitude [deg], longitude [deg], altitude [m]) (--home);
        None: this one unchanged. Out-of-range values raise ScenarioError."""
        return self if home is None else replace(self, home=HomePoint(*home))


def list_scenarios() -> tuple[str, ...]:
    """Names of the shipped scenario files, sorted."""
    return shipped_names(resources.files(PACKAGE))


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """A shipped scenario by bare name (e.g. "pulse-wind"), or a TOML file by path.

    Anything with a path separator or a .toml suffix, or a PathLike, is a path.
    """
    source, name, text = read_toml(
        name_or_path, resources.files(PACKAGE), "scenario", ScenarioError
    )
    return scenario_from_toml(text, source=source, name=name)


def scenario_from_toml(text: str, *, source: str = "<string>", name: str = "scenario") -> Scenario:
    """Parse scenario TOML text; `source` names it in error messages."""
    top = TomlTable(parse_toml(text, source, ScenarioError), source, error=ScenarioError)
    values = top.read(TOP)
    plant, initial = values.pop("plant"), values.pop("initial_state")
    computer, home, mpc = values.pop("flight_computer"), values.pop("home"), values.pop("mpc")
    return Scenario(
        home=HomePoint() if home is None else HomePoint(**home.read(HOME)),
        mpc=MpcSettings() if mpc is None else _mpc(mpc),
        flight_computer=(
            Deployment() if computer is None else _flight_computer(computer, _folder(source))
        ),
        name=name,
        trajectory=read_trajectory(values.pop("trajectory")),
        disturbances=tuple(read_disturbance(t) for t in values.pop("disturbance")),
        plant=PlantOverrides() if plant is None else _plant(plant, _folder(source)),
        initial=InitialCondition() if initial is None else _initial(initial),
        source=source,
        **values,
    )


def _folder(source: str) -> Path:
    """The folder a scenario's relative paths are resolved against: its file's, else the
    current one (a scenario given as a string)."""
    return Path(source).absolute().parent if Path(source).is_file() else Path.cwd()


def _plant(table: TomlTable, folder: Path) -> PlantOverrides:
    values = table.read(PLANT)
    fields = [name for name in table.data if name in VehicleParams.field_names()]  # file order
    fmu, mapping = values["fmu"], values["variables"]
    variables = () if mapping is None else _variables(mapping)
    overrides = table.build(
        PlantOverrides,
        values=tuple((name, values[name]) for name in fields),
        mass_scale=values["mass_scale"],
        inertia_scale=values["inertia_scale"],
        fmu=None if fmu is None else str(folder / Path(fmu).expanduser()),
        variables=variables,
    )
    table.build(overrides.apply)  # VehicleParams' own checks (of the scaled values), with the key
    return overrides


def _variables(mapping: TomlTable) -> tuple[tuple[str, str], ...]:
    """[plant.variables] in file order: (interface name, the FMU's name)."""
    names = mapping.read(PLANT_VARIABLES)
    return tuple((name, names[name]) for name in mapping.data)


def _flight_computer(table: TomlTable, folder: Path) -> Deployment:
    values = table.read(FLIGHT_COMPUTER)
    try:
        values["target"] = flight_computer_target(values["target"], folder)
    except InputError as error:
        table.fail("target", str(error).partition(": ")[2] or str(error), values["target"])
    return table.build(Deployment, **values)


def _mpc(table: TomlTable) -> MpcSettings:
    return table.build(MpcSettings, **table.read(MPC))


def _initial(table: TomlTable) -> InitialCondition:
    values = table.read(INITIAL_STATE)
    return InitialCondition(**{k: v for k, v in values.items() if v is not None})
