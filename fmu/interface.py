"""The plant interface (docs/plant-interface.md): the variables a plant FMU must offer, and the
check of an FMU's model description against it, through a name mapping, before anything flies."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from xml.etree import ElementTree

from quadcosim.errors import InputError
from quadcosim.fmu.fmu_archive import check_archive, read_member
from quadcosim.fmu.fmu_binary import check_model_identifier
from quadcosim.toml_schema import STRING, Field, Section, TomlTable
from quadcosim.vehicle import VehicleParams

ROTOR_INPUT_NAMES = ("f1", "f2", "f3", "f4")
INPUT_NAMES = (*ROTOR_INPUT_NAMES, "Fx", "Fy", "Fz")
"""Rotor thrusts f1..f4 [N] and the external world-frame force Fx, Fy, Fz [N]: required inputs."""
STATE_OUTPUT_NAMES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")
"""Required outputs, in VehicleState's order: world ENU position [m], world velocity [m/s], ZYX
Euler angles [rad], body FLU rates [rad/s]."""
INITIAL_STATE_NAMES = tuple(f"{name}0" for name in STATE_OUTPUT_NAMES)
"""Optional parameters: the initial state, as the outputs."""
VEHICLE_PARAMETERS = {
    "m": "mass_kg",
    "g": "gravity_m_s2",
    "Ixx": "ixx_kg_m2",
    "Iyy": "iyy_kg_m2",
    "Izz": "izz_kg_m2",
    "l": "arm_length_m",
    "k_m": "torque_coeff_m",
    "f_max": "max_rotor_thrust_n",
    "tau_motor": "motor_time_constant_s",
}
"""Optional parameters: interface name -> the VehicleParams field it carries."""
PARAMETER_NAMES = (*VEHICLE_PARAMETERS, "h_internal", *INITIAL_STATE_NAMES)
"""Every optional parameter of the interface (h_internal: the FMU's fixed internal step [s])."""
INTERFACE_NAMES = (*INPUT_NAMES, *STATE_OUTPUT_NAMES, *PARAMETER_NAMES)
PLANT_VARIABLES = Section(
    tuple(
        Field(name, STRING, None, doc="the FMU's variable name for it") for name in INTERFACE_NAMES
    )
)
"""The name mapping ([plant.variables] of a scenario): interface name = the FMU's name."""
FMI_VERSIONS = ("2.0", "3.0")
FLOAT_TYPES = ("Real", "Float64")


@dataclass(frozen=True)
class PlantInterface:
    """What the check found: the FMU, its version, and for each interface name the FMU has (all
    inputs and outputs, the parameters it offers) the FMU's name and, for parameters, its start."""

    fmu_path: Path
    fmi_version: str
    model_identifier: str
    names: dict[str, str]
    """Interface name -> the FMU's variable name, for every interface variable the FMU has."""
    starts: dict[str, float] = field(default_factory=dict)
    """Interface parameter name -> the FMU's start value (those that declare one)."""

    def vehicle_params(self) -> VehicleParams:
        """The vehicle the FMU describes: its mass, inertia, … parameter start values, through the
        mapping; VehicleParams' defaults for those it does not have."""
        values = {
            VEHICLE_PARAMETERS[name]: start
            for name, start in self.starts.items()
            if name in VEHICLE_PARAMETERS
        }
        try:
            return VehicleParams(**values)
        except ValueError as error:
            raise InputError(f"{self.fmu_path}: its parameter start values: {error}") from None


def check_interface(
    fmu_path: Path | str,
    variables: Mapping[str, str] | None = None,
    overrides: Iterable[str] = (),
) -> PlantInterface:
    """Check an FMU's model description against the plant interface, through `variables`
    (interface name -> FMU name; a name not mapped is looked up as it is). `overrides` are the
    interface parameters the scenario sets, each of which the FMU must have. Raises a one-line
    InputError naming the FMU and the variable."""
    path = Path(fmu_path)
    given = dict(variables or {})
    TomlTable(given, str(path), "plant.variables").read(PLANT_VARIABLES)
    mapping = tuple(sorted(given.items()))
    try:
        status = path.stat()
        stamp = (status.st_mtime_ns, status.st_size)  # a file rewritten in place is read again
    except OSError:
        stamp = None
    return _check(path, stamp, mapping, tuple(sorted(set(overrides))))


@lru_cache(maxsize=16)
def _check(
    fmu_path: Path,
    _stamp: tuple[int, int] | None,
    mapping: tuple[tuple[str, str], ...],
    overrides: tuple[str, ...],
) -> PlantInterface:
    names = dict(mapping)
    if not fmu_path.is_file():
        if fmu_path.exists():  # a folder, a FIFO, a device: never opened
            raise InputError(f"{fmu_path}: not a regular file (an FMU is a zip archive)")
        raise InputError(f"{fmu_path}: no such FMU file")
    check_archive(fmu_path)  # its members inside it and within the limits, before reading any
    version = _fmi_version(fmu_path)
    if version not in FMI_VERSIONS:
        raise InputError(
            f"{fmu_path} is an FMI {version} FMU; the Plant drives FMI {' and '.join(FMI_VERSIONS)}"
        )
    from fmpy import read_model_description  # here: loading a scenario file needs no fmpy

    try:
        description = read_model_description(str(fmu_path), validate=False)
    except Exception as error:  # fmpy raises whatever the zip or XML parser raises
        detail = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise InputError(f"{fmu_path}: cannot read its model description: {detail}") from None
    if description.coSimulation is None:
        kind = "only Model Exchange" if description.modelExchange is not None else "no interface"
        raise InputError(f"{fmu_path} has no Co-Simulation interface ({kind}); the Plant steps one")
    check_model_identifier(fmu_path, description.coSimulation.modelIdentifier)
    if not description.guid:
        token = "instantiationToken" if description.fmiVersion == "3.0" else "guid"
        raise InputError(f"{fmu_path}: its model description has no {token}, which the FMU needs")
    declared = {variable.name: variable for variable in description.modelVariables}
    found: dict[str, str] = {}
    starts: dict[str, float] = {}
    for name in INTERFACE_NAMES:
        fmu_name = names.get(name, name)
        variable = declared.get(fmu_name)
        required = name not in PARAMETER_NAMES
        where = f"{name!r}" if fmu_name == name else f"{name!r} (mapped to {fmu_name!r})"
        if variable is None and name in overrides:
            raise InputError(
                f"{fmu_path} has no parameter {where}, which the scenario's "
                f"plant.{VEHICLE_PARAMETERS.get(name, name)} sets; map it in [plant.variables] "
                "or leave it out"
            )
        if variable is None and name in INPUT_NAMES:
            inputs = [v.name for v in description.modelVariables if v.causality == "input"]
            raise InputError(
                f"{fmu_path} has the inputs {', '.join(inputs) or 'none'}; the Plant interface "
                f"needs {where}, which it lacks"
            )
        if variable is None:
            if required or name in names:
                raise InputError(f"{fmu_path} has no variable {where} of the plant interface")
            continue
        causality = "input" if name in INPUT_NAMES else "output" if required else "parameter"
        if variable.causality != causality:
            raise InputError(
                f"{fmu_path}: variable {where} has causality {variable.causality}, "
                f"the plant interface needs {causality}"
            )
        if variable.type not in FLOAT_TYPES:
            raise InputError(
                f"{fmu_path}: variable {where} is of type {variable.type}, "
                f"the plant interface needs {FLOAT_TYPES[description.fmiVersion == '3.0']}"
            )
        found[name] = fmu_name
        if causality == "parameter" and variable.start is not None:
            starts[name] = _start_value(fmu_path, where, variable.start)
    return PlantInterface(
        fmu_path, description.fmiVersion, description.coSimulation.modelIdentifier, found, starts
    )


def _start_value(fmu_path: Path, where: str, start: object) -> float:
    """A parameter's start value as a number; InputError naming the FMU and the variable."""
    try:
        return float(start)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(
            f"{fmu_path}: variable {where} has the start {start!r}, not a number"
        ) from None


def _fmi_version(fmu_path: Path) -> str:
    """The fmiVersion attribute of the FMU's modelDescription.xml, read before fmpy parses it
    (fmpy refuses a version it does not know with its own message)."""
    try:
        root = ElementTree.fromstring(read_member(fmu_path, "modelDescription.xml"))
    except ElementTree.ParseError as error:
        raise InputError(f"{fmu_path}: cannot read its model description: {error}") from None
    return root.get("fmiVersion", "(none)")
