"""The FMU as an FMI 2.0 or FMI 3.0 importer sees it: validation, fmpy CLI and API, archive,
sources; each test runs on both versions' builds."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from quadcosim.fmu.build import (
    COMPILE_FLAGS,
    MODEL_IDENTIFIER,
    binary_folder,
    ensure_fmu,
    source_root,
)
from quadcosim.fmu.plant import INITIAL_STATE_NAMES, ROTOR_INPUT_NAMES, Plant
from quadcosim.vehicle import VehicleParams

CONFIG_H = source_root() / MODEL_IDENTIFIER / "config.h"
DEFAULT = VehicleParams()  # the one definition of the FMU's defaults
HOVER_THRUST_N = DEFAULT.hover_thrust_n / 4.0
GRAVITY_M_S2 = DEFAULT.gravity_m_s2
MASS_KG = DEFAULT.mass_kg
EXPORTED_FUNCTIONS = {
    2: ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2FreeInstance"),
    3: (
        "fmi3InstantiateCoSimulation",
        "fmi3DoStep",
        "fmi3GetFloat64",
        "fmi3SetFloat64",
        "fmi3FreeInstance",
    ),
}
SHARED_HEADERS = ("cosim_common.h", "model.h", "config.h")
HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", *SHARED_HEADERS),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h", *SHARED_HEADERS),
}
TOKEN_MACROS = {2: "MODEL_GUID", 3: "MODEL_INSTANTIATION_TOKEN"}
STRICT_FLAGS = (
    "-std=c99",
    "-shared",
    "-fPIC",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Werror",
)


def test_validate_fmu_finds_no_problems(versioned_fmu_path: Path) -> None:
    assert validate_fmu(str(versioned_fmu_path)) == []


def test_ensure_fmu_reuses_the_cached_build(versioned_fmu_path: Path, fmi_version: int) -> None:
    modified_ns = versioned_fmu_path.stat().st_mtime_ns
    assert ensure_fmu(fmi_version=fmi_version) == versioned_fmu_path
    assert versioned_fmu_path.stat().st_mtime_ns == modified_ns


def _fmpy_commands() -> list[object]:
    """`python -m fmpy` and, when installed next to the interpreter, the `fmpy` entry point."""
    commands = [pytest.param([sys.executable, "-m", "fmpy"], id="python-m-fmpy")]
    entry_point = Path(sys.executable).with_name("fmpy")
    if entry_point.exists():
        commands.append(pytest.param([str(entry_point)], id="fmpy-entry-point"))
    return commands


@pytest.mark.parametrize("command", _fmpy_commands())
def test_fmpy_cli_simulates_hover(
    versioned_fmu_path: Path, tmp_path: Path, command: list[str]
) -> None:
    out = tmp_path / "out.csv"
    arguments = ["simulate", str(versioned_fmu_path), "--stop-time", "1", "--output-file", str(out)]
    result = subprocess.run([*command, *arguments], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    trajectory = read_csv(out)
    assert trajectory["time"][-1] == pytest.approx(1.0)
    assert len(trajectory) > 10
    for name in ("x", "y", "z", "vz", "phi", "theta", "psi"):
        np.testing.assert_array_equal(trajectory[name], 0.0, err_msg=name)
    np.testing.assert_allclose(trajectory["U1"], MASS_KG * GRAVITY_M_S2, rtol=1e-15)


def test_simulate_fmu_applies_an_input_signal(versioned_fmu_path: Path) -> None:
    """Climb at 1.1 x hover thrust for 0.5 s, then hover thrust: z is piecewise analytic."""
    climb_n, switch_s, stop_s = 1.1 * HOVER_THRUST_N, 0.5, 1.0
    names = ("time", "f1", "f2", "f3", "f4")
    rows = [
        (0.0, *[climb_n] * 4),
        (switch_s, *[climb_n] * 4),
        (switch_s, *[HOVER_THRUST_N] * 4),
        (stop_s, *[HOVER_THRUST_N] * 4),
    ]
    signal = np.array(rows, dtype=[(n, np.float64) for n in names])
    result = simulate_fmu(
        str(versioned_fmu_path),
        stop_time=stop_s,
        output_interval=0.01,
        input=signal,
        output=["z", "vz", "U1"],
    )
    accel = 4.0 * climb_n / MASS_KG - GRAVITY_M_S2
    t = result["time"]
    z_expected = np.where(
        t <= switch_s,
        0.5 * accel * t**2,
        0.5 * accel * switch_s**2 + accel * switch_s * (t - switch_s),
    )
    np.testing.assert_allclose(result["z"], z_expected, atol=1e-9)
    assert result["vz"][-1] == pytest.approx(accel * switch_s, rel=1e-9)
    assert result["U1"][-1] == pytest.approx(4.0 * HOVER_THRUST_N, rel=1e-15)


def test_archive_holds_description_binary_and_sources(
    versioned_fmu_path: Path, fmi_version: int
) -> None:
    names = set(zipfile.ZipFile(versioned_fmu_path).namelist())
    assert "modelDescription.xml" in names
    assert f"binaries/{binary_folder(fmi_version)[0]}/{MODEL_IDENTIFIER}.so" in names
    sources = {n.removeprefix("sources/") for n in names if n.startswith("sources/")}
    description = read_model_description(str(versioned_fmu_path))
    c_units = description.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert set(c_units) <= sources
    assert set(HEADERS[fmi_version]) <= sources


@pytest.mark.skipif(
    shutil.which("gcc") is None or shutil.which("nm") is None, reason="needs gcc and nm"
)
def test_shipped_sources_alone_build_a_working_binary(
    versioned_fmu_path: Path, fmi_version: int, tmp_path: Path
) -> None:
    """Compile sources/ alone with all warnings as errors; load it in place of the binary."""
    unzipped = Path(extract(str(versioned_fmu_path), unzipdir=str(tmp_path / "fmu")))
    sources = unzipped / "sources"
    description = read_model_description(str(versioned_fmu_path))
    c_units = description.buildConfigurations[0].sourceFileSets[0].sourceFiles
    binary = tmp_path / f"{MODEL_IDENTIFIER}.so"
    assert set(STRICT_FLAGS) <= set(COMPILE_FLAGS)  # the build uses them too
    command = [
        "gcc",
        *STRICT_FLAGS,
        f"-I{sources}",
        *(str(sources / u) for u in c_units),
        "-o",
        str(binary),
        "-lm",
    ]
    compiled = subprocess.run(command, capture_output=True, text=True, check=False)
    assert compiled.returncode == 0, compiled.stderr
    symbols = subprocess.run(
        ["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True, check=True
    ).stdout
    exported = {line.split()[-1] for line in symbols.splitlines() if line.strip()}
    assert set(EXPORTED_FUNCTIONS[fmi_version]) <= exported
    assert "setStartValues" not in exported  # model hooks stay hidden
    shutil.copy(binary, unzipped / "binaries" / binary_folder(fmi_version)[0] / binary.name)
    result = simulate_fmu(str(unzipped), stop_time=0.5, output=["z", "U1"])
    np.testing.assert_array_equal(result["z"], 0.0)
    np.testing.assert_allclose(result["U1"], MASS_KG * GRAVITY_M_S2, rtol=1e-15)


def _c_value_references() -> list[str]:
    """Enumerator names of config.h's ValueReference enum, without the vr_ prefix, in order."""
    text = re.sub(r"/\*.*?\*/", "", CONFIG_H.read_text(), flags=re.DOTALL)
    body = re.search(r"typedef\s+enum\s*\{([^{}]*)\}\s*ValueReference\s*;", text)
    assert body is not None, "no ValueReference enum in config.h"
    items = [item.strip() for item in body.group(1).split(",") if item.strip()]
    assert items[-1] == "N_VARIABLES"
    assert items[0].replace(" ", "") == "vr_f1=0"
    names = [items[0].split("=")[0].strip(), *items[1:-1]]
    for name in names:
        assert re.fullmatch(r"vr_\w+", name), f"unexpected enumerator {name!r}"
    return [name.removeprefix("vr_") for name in names]


def test_value_references_equal_the_c_enum(versioned_fmu_path: Path, fmi_version: int) -> None:
    description = read_model_description(str(versioned_fmu_path))
    from_xml = {v.name: v.valueReference for v in description.modelVariables}
    from_c = {name: index for index, name in enumerate(_c_value_references())}
    if fmi_version == 3:  # FMI 3.0's independent variable, after the enum (config.h vr_time)
        assert re.search(r"#define\s+vr_time\s+N_VARIABLES\b", CONFIG_H.read_text())
        from_c["time"] = len(from_c)
    assert from_xml == from_c


def test_guid_equals_the_c_guid(versioned_fmu_path: Path, fmi_version: int) -> None:
    """The FMI 2.0 guid is MODEL_GUID, the FMI 3.0 instantiationToken MODEL_INSTANTIATION_TOKEN."""
    macro = TOKEN_MACROS[fmi_version]
    match = re.search(rf'#define\s+{macro}\s+"([^"]+)"', CONFIG_H.read_text())
    assert match is not None
    assert read_model_description(str(versioned_fmu_path)).guid == match.group(1)


def _xml_start_values(fmu_path: Path) -> dict[str, float]:
    """Name -> start value of every variable that has one in the FMU's modelDescription.xml."""
    description = read_model_description(str(fmu_path))
    return {v.name: float(v.start) for v in description.modelVariables if v.start is not None}


def _c_start_values(fmu_path: Path, tmp_path: Path) -> dict[str, float]:
    """The same variables as the C instance reports them right after instantiation, before any
    set: the values of model.c's setStartValues."""
    description = read_model_description(str(fmu_path))
    unzipped = extract(str(fmu_path), unzipdir=str(tmp_path / "fmu"))
    fmi3 = description.fmiVersion == "3.0"
    slave = (FMU3Slave if fmi3 else FMU2Slave)(
        guid=description.guid,
        unzipDirectory=unzipped,
        modelIdentifier=MODEL_IDENTIFIER,
        instanceName="start-values",
    )
    slave.instantiate()
    try:
        with_start = [v for v in description.modelVariables if v.start is not None]
        refs = [v.valueReference for v in with_start]
        reported = slave.getFloat64(refs) if fmi3 else slave.getReal(refs)
    finally:
        slave.freeInstance()
    return {v.name: value for v, value in zip(with_start, reported, strict=True)}


def _python_defaults() -> dict[str, float]:
    """What the FMU's defaults must be: VehicleParams(), hover commands f1..f4 = m g / 4, and
    the Plant's default integration step as h_internal."""
    hover_rotor_n = DEFAULT.hover_thrust_n / len(ROTOR_INPUT_NAMES)
    return {
        **DEFAULT.fmu_parameters(),
        **dict.fromkeys(ROTOR_INPUT_NAMES, hover_rotor_n),
        "h_internal": Plant().integration_step_s,
    }


def test_xml_start_values_are_what_the_instance_reports(
    versioned_fmu_path: Path, tmp_path: Path
) -> None:
    description = read_model_description(str(versioned_fmu_path))
    causalities = {v.causality for v in description.modelVariables if v.start is not None}
    assert causalities == {"input", "parameter"}
    assert _c_start_values(versioned_fmu_path, tmp_path) == _xml_start_values(versioned_fmu_path)


def test_every_fmu_parameter_has_a_python_default(versioned_fmu_path: Path) -> None:
    description = read_model_description(str(versioned_fmu_path))
    parameters = {v.name for v in description.modelVariables if v.causality == "parameter"}
    assert parameters == {*DEFAULT.fmu_parameters(), "h_internal", *INITIAL_STATE_NAMES}


@pytest.mark.parametrize("source", ["xml", "c"])
def test_fmu_defaults_equal_vehicle_params(
    versioned_fmu_path: Path, tmp_path: Path, source: str
) -> None:
    """VehicleParams is the one definition; the XML start values and model.c copy it exactly."""
    if source == "xml":
        values = _xml_start_values(versioned_fmu_path)
    else:
        values = _c_start_values(versioned_fmu_path, tmp_path)
    expected = _python_defaults()
    assert {name: values.get(name) for name in expected} == expected
