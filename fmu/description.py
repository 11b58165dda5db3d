"""The Quadrotor FMU's variables in one table, and the model descriptions it renders (FMI 2.0, 3.0).

The table is the one source of both descriptions: names, value references (the position in the
table, equal to config.h's ValueReference enum), causality, variability, units, start values and
descriptions. The build packages `render(fmi_version)`; the checked-in copies in the model folder
(`modelDescription.xml` for FMI 2.0, `modelDescription3.xml` for FMI 3.0) are that render, kept for
reading, and a test checks them byte for byte. After editing the table, write them again:

    python -m quadcosim.fmu.description --write

Start values come from `VehicleParams()` (the one definition of the vehicle's defaults) and the
wrapper's default integration step; model.c's `setStartValues` copies them, and tests compare.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from quadcosim.errors import InputError
from quadcosim.fmu.integration import DEFAULT_INTEGRATION_STEP_S
from quadcosim.vehicle import VehicleParams

MODEL_IDENTIFIER = "Quadrotor"
GUID = "{a7aa374d-238e-4825-856b-fc75dbbee356}"
"""FMI 2.0 guid (config.h MODEL_GUID)."""
INSTANTIATION_TOKEN = "{b8da69c1-14bc-42dc-a871-c94da31fd982}"
"""FMI 3.0 instantiationToken (config.h MODEL_INSTANTIATION_TOKEN): its own, never the GUID."""
FMI_VERSIONS = (2, 3)
SOURCE_FILES = {
    2: ("fmi2_cosim.c", "cosim_common.c", "model.c"),
    3: ("fmi3_cosim.c", "cosim_common.c", "model.c"),
}
"""The C units of each version's build; the FMU lists them (FMI 2.0 in the description, FMI 3.0
in sources/buildDescription.xml)."""
CHECKED_IN_NAMES = {2: "modelDescription.xml", 3: "modelDescription3.xml"}
"""The checked-in render of each version, in the model folder."""

MODEL_DESCRIPTION = (
    "Nonlinear quadrotor rigid body (Newton-Euler, unit-quaternion attitude, world z up), plus "
    "rotor layout, fixed-step RK4"
)
# (unit, its base units): the exponents of kg, m, s, rad.
UNITS = (
    ("m", 'm="1"'),
    ("m/s", 'm="1" s="-1"'),
    ("m/s2", 'm="1" s="-2"'),
    ("rad", 'rad="1"'),
    ("rad/s", 'rad="1" s="-1"'),
    ("N", 'kg="1" m="1" s="-2"'),
    ("N.m", 'kg="1" m="2" s="-2"'),
    ("kg", 'kg="1"'),
    ("kg.m2", 'kg="1" m="2"'),
    ("s", 's="1"'),
    ("1", ""),
)
DEFAULT_EXPERIMENT = 'startTime="0.0" stopTime="5.0" stepSize="0.01"'
# Per causality: (variability, initial); None leaves the attribute out.
_KIND = {
    "input": ("continuous", None),
    "parameter": ("fixed", "exact"),
    "output": ("continuous", "calculated"),
    "independent": ("continuous", None),
}


@dataclass(frozen=True)
class Variable:
    """One Float64 (FMI 2.0: Real) variable of the FMU."""

    name: str
    value_reference: int
    causality: str
    """input, parameter, output or independent."""
    unit: str
    description: str
    start: float | None = None
    """Inputs and parameters have one; outputs are calculated."""

    @property
    def variability(self) -> str:
        return _KIND[self.causality][0]

    @property
    def initial(self) -> str | None:
        return _KIND[self.causality][1]


ROTOR_COMMAND = "thrust command; clamped to [0, f_max]"


def _table() -> tuple[Variable, ...]:
    defaults = VehicleParams()
    parameters = defaults.fmu_parameters()
    hover_n = defaults.hover_thrust_n / 4.0
    rows: list[tuple[str, str, str, str, float | None]] = [
        *(
            (f"f{i}", "input", "N", f"rotor {i} ({where}) {ROTOR_COMMAND}", hover_n)
            for i, where in (
                (1, "front, +x, clockwise"),
                (2, "left, +y, counter-clockwise"),
                (3, "back, -x, clockwise"),
                (4, "right, -y, counter-clockwise"),
            )
        ),
        ("Fx", "input", "N", "external force along world x (wind)", 0.0),
        ("Fy", "input", "N", "external force along world y (wind)", 0.0),
        ("Fz", "input", "N", "external force along world z, up (wind)", 0.0),
        ("m", "parameter", "kg", "mass", parameters["m"]),
        ("g", "parameter", "m/s2", "gravitational acceleration (acts along world -z)",
         parameters["g"]),
        ("Ixx", "parameter", "kg.m2", "inertia about body x", parameters["Ixx"]),
        ("Iyy", "parameter", "kg.m2", "inertia about body y", parameters["Iyy"]),
        ("Izz", "parameter", "kg.m2", "inertia about body z", parameters["Izz"]),
        ("l", "parameter", "m", "arm length, centre to rotor", parameters["l"]),
        ("k_m", "parameter", "m", "rotor reaction torque per unit thrust (yaw)", parameters["k_m"]),
        ("f_max", "parameter", "N", "maximum thrust of one rotor (default: thrust-to-weight 2)",
         parameters["f_max"]),
        ("tau_motor", "parameter", "s", "first-order motor time constant; 0 = no lag",
         parameters["tau_motor"]),
        ("h_internal", "parameter", "s", "fixed RK4 step, within [1e-5, 1e-2] s; the communication "
         "step must be a multiple of it, at most 10000000 steps", DEFAULT_INTEGRATION_STEP_S),
        ("x0", "parameter", "m", "initial x", 0.0),
        ("y0", "parameter", "m", "initial y", 0.0),
        ("z0", "parameter", "m", "initial z (up)", 0.0),
        ("vx0", "parameter", "m/s", "initial world velocity x", 0.0),
        ("vy0", "parameter", "m/s", "initial world velocity y", 0.0),
        ("vz0", "parameter", "m/s", "initial world velocity z", 0.0),
        ("phi0", "parameter", "rad", "initial roll", 0.0),
        ("theta0", "parameter", "rad", "initial pitch, |theta0| <= pi/2", 0.0),
        ("psi0", "parameter", "rad", "initial yaw", 0.0),
        ("p0", "parameter", "rad/s", "initial body rate about x", 0.0),
        ("q0", "parameter", "rad/s", "initial body rate about y", 0.0),
        ("r0", "parameter", "rad/s", "initial body rate about z", 0.0),
        ("x", "output", "m", "position, world x", None),
        ("y", "output", "m", "position, world y", None),
        ("z", "output", "m", "position, world z (up)", None),
        ("vx", "output", "m/s", "velocity, world x", None),
        ("vy", "output", "m/s", "velocity, world y", None),
        ("vz", "output", "m/s", "velocity, world z", None),
        ("phi", "output", "rad",
         "roll (ZYX Euler of the quaternion), in (-pi, pi]; 0 at gimbal lock", None),
        ("theta", "output", "rad", "pitch (ZYX Euler of the quaternion), in [-pi/2, pi/2]", None),
        ("psi", "output", "rad", "yaw (ZYX Euler of the quaternion), in (-pi, pi]; the combined "
         "angle at gimbal lock", None),
        ("phi_dot", "output", "rad/s", "roll angle rate", None),
        ("theta_dot", "output", "rad/s", "pitch angle rate", None),
        ("psi_dot", "output", "rad/s", "yaw angle rate", None),
        ("p", "output", "rad/s", "body rate about body x", None),
        ("q", "output", "rad/s", "body rate about body y", None),
        ("r", "output", "rad/s", "body rate about body z", None),
        ("qw", "output", "1", "attitude quaternion body to world (the integrated state, "
         "continuous in time), scalar part", None),
        ("qx", "output", "1", "attitude quaternion, x", None),
        ("qy", "output", "1", "attitude quaternion, y", None),
        ("qz", "output", "1", "attitude quaternion, z", None),
        ("U1", "output", "N", "applied total thrust along body z", None),
        ("U2", "output", "N.m", "applied torque about body x (roll)", None),
        ("U3", "output", "N.m", "applied torque about body y (pitch)", None),
        ("U4", "output", "N.m", "applied torque about body z (yaw)", None),
        ("ax", "output", "m/s2", "world-frame acceleration x", None),
        ("ay", "output", "m/s2", "world-frame acceleration y", None),
        ("az", "output", "m/s2", "world-frame acceleration z", None),
    ]  # fmt: skip
    return tuple(
        Variable(name, vr, causality, unit, text, start)
        for vr, (name, causality, unit, text, start) in enumerate(rows)
    )


VARIABLES = _table()
"""The model's variables in value-reference order: VARIABLES[vr].value_reference == vr."""
TIME = Variable("time", len(VARIABLES), "independent", "s", "simulation time")
"""FMI 3.0 requires one independent variable; only its description declares it, after the model's
value references (config.h vr_time), so that the FMI 2.0 ones stay as they were."""


def variables(fmi_version: int) -> tuple[Variable, ...]:
    """The variables the version's description declares, in its order."""
    check_fmi_version(fmi_version)
    return VARIABLES if fmi_version == 2 else (TIME, *VARIABLES)


def render(fmi_version: int) -> str:
    """modelDescription.xml of the FMI version (2 or 3)."""
    check_fmi_version(fmi_version)
    return _render_fmi2() if fmi_version == 2 else _render_fmi3()


def render_build_description() -> str:
    """sources/buildDescription.xml of the FMI 3.0 FMU: the C units to compile."""
    files = "\n".join(f'      <SourceFile name="{name}"/>' for name in SOURCE_FILES[3])
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">

  <BuildConfiguration modelIdentifier="{MODEL_IDENTIFIER}">
    <SourceFileSet language="C99">
{files}
    </SourceFileSet>
    <Library name="m" description="the C math library (libm)"/>
  </BuildConfiguration>

</fmiBuildDescription>
"""


def checked_in_path(fmi_version: int) -> Path:
    """The checked-in render of the version, in the model folder of the C sources."""
    check_fmi_version(fmi_version)
    return Path(__file__).parent / "c" / MODEL_IDENTIFIER / CHECKED_IN_NAMES[fmi_version]


def check_fmi_version(fmi_version: int) -> None:
    """Raise InputError (a ValueError) unless fmi_version is one this FMU is built for, 2 or 3."""
    if fmi_version not in FMI_VERSIONS:
        raise InputError(f"fmi_version must be 2 or 3, got {fmi_version!r}")


def _text(value: str) -> str:
    return escape(value, {'"': "&quot;"})


def _header(version_attributes: str) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
{version_attributes}
  description="{_text(MODEL_DESCRIPTION)}"
  author="quadcosim"
  version="0.1.0"
  generationTool="quadcosim"
  variableNamingConvention="flat\""""


def _units() -> str:
    lines = [
        f'    <Unit name="{name}"><BaseUnit{" " + base if base else ""}/></Unit>'
        for name, base in UNITS
    ]
    return "  <UnitDefinitions>\n" + "\n".join(lines) + "\n  </UnitDefinitions>"


def _attributes(variable: Variable) -> str:
    initial = f' initial="{variable.initial}"' if variable.initial else ""
    return (
        f'name="{variable.name}" valueReference="{variable.value_reference}" '
        f'causality="{variable.causality}" variability="{variable.variability}"{initial} '
        f'description="{_text(variable.description)}"'
    )


def _start(variable: Variable) -> str:
    return "" if variable.start is None else f' start="{variable.start!r}"'


def _render_fmi2() -> str:
    files = "\n".join(f'      <File name="{name}"/>' for name in SOURCE_FILES[2])
    scalars = "\n".join(
        f"    <ScalarVariable {_attributes(v)}>\n"
        f'      <Real unit="{v.unit}"{_start(v)}/>\n'
        f"    </ScalarVariable>"
        for v in VARIABLES
    )
    # FMI 2.0 ModelStructure names variables by their 1-based index in ModelVariables.
    outputs = [i + 1 for i, v in enumerate(VARIABLES) if v.causality == "output"]
    unknowns = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    version = f'  fmiVersion="2.0"\n  modelName="{MODEL_IDENTIFIER}"\n  guid="{GUID}"'
    return f"""{_header(version)}
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false">
    <SourceFiles>
{files}
    </SourceFiles>
  </CoSimulation>

{_units()}

  <DefaultExperiment {DEFAULT_EXPERIMENT}/>

  <ModelVariables>
{scalars}
  </ModelVariables>

  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
"""


def _render_fmi3() -> str:
    floats = "\n".join(
        f'    <Float64 {_attributes(v)} unit="{v.unit}"{_start(v)}/>' for v in variables(3)
    )
    # FMI 3.0 ModelStructure names variables by value reference.
    outputs = [v.value_reference for v in VARIABLES if v.causality == "output"]
    output_lines = "\n".join(f'    <Output valueReference="{vr}"/>' for vr in outputs)
    initial_lines = "\n".join(f'    <InitialUnknown valueReference="{vr}"/>' for vr in outputs)
    version = (
        f'  fmiVersion="3.0"\n  modelName="{MODEL_IDENTIFIER}"\n'
        f'  instantiationToken="{INSTANTIATION_TOKEN}"'
    )
    return f"""{_header(version)}>

  <CoSimulation
    modelIdentifier="{MODEL_IDENTIFIER}"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="false"
    canSerializeFMUState="false"
    providesDirectionalDerivatives="false"
    providesAdjointDerivatives="false"
    hasEventMode="false"/>

{_units()}

  <LogCategories>
    <Category name="logStatusError" description="a refused call: what was expected, what came"/>
  </LogCategories>

  <DefaultExperiment {DEFAULT_EXPERIMENT}/>

  <ModelVariables>
{floats}
  </ModelVariables>

  <ModelStructure>
{output_lines}
{initial_lines}
  </ModelStructure>

</fmiModelDescription>
"""


def main(argv: list[str] | None = None) -> int:
    """Print a version's render, or --write (--check) the checked-in copies."""
    parser = argparse.ArgumentParser(
        prog="python -m quadcosim.fmu.description", description=__doc__
    )
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--write", action="store_true", help="rewrite the checked-in copies")
    action.add_argument("--check", action="store_true", help="exit 1 if a copy is stale")
    parser.add_argument("--fmi-version", type=int, choices=FMI_VERSIONS, default=2)
    args = parser.parse_args(argv)
    if not (args.write or args.check):
        sys.stdout.write(render(args.fmi_version))
        return 0
    stale = []
    for version in FMI_VERSIONS:
        path, text = checked_in_path(version), render(version)
        if path.exists() and path.read_text(encoding="utf-8") == text:
            continue
        if args.write:
            path.write_text(text, encoding="utf-8", newline="\n")
            print(f"wrote {path}")
        else:
            stale.append(str(path))
    if stale:
        print(f"stale, run with --write: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
