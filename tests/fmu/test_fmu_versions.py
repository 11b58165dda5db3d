"""FMI 2.0 and FMI 3.0 from one model: both descriptions rendered from one table and checked in as
rendered, cached apart, built by the command line, and driven alike by the Plant."""

from __future__ import annotations

import re
import zipfile
from collections.abc import Callable
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_helpers import run_plant
from reference_model import sinusoidal_inputs

from quadcosim import cli
from quadcosim.contract import VehicleState
from quadcosim.errors import InputError
from quadcosim.fmu import description, plant
from quadcosim.fmu.build import (
    COMPILE_FLAGS,
    EXTRA_CFLAGS_ENV_VAR,
    MODEL_IDENTIFIER,
    FmuBuildError,
    binary_folder,
    build_fmu,
    compile_flags,
    ensure_fmu,
    source_digest,
    source_files,
    source_root,
)
from quadcosim.fmu.interface import FMI_VERSIONS
from quadcosim.fmu.plant import STATE_OUTPUT_NAMES, Plant
from quadcosim.fmu.variables import read_variables
from quadcosim.vehicle import VehicleParams

CONFIG_H = source_root() / MODEL_IDENTIFIER / "config.h"
VERSIONS = (2, 3)


@pytest.mark.parametrize("version", VERSIONS)
def test_the_checked_in_description_is_the_render(version: int) -> None:
    """After editing the table: python -m quadcosim.fmu.description --write."""
    path = description.checked_in_path(version)
    assert path.read_bytes() == description.render(version).encode("utf-8")


def test_the_description_tool_finds_nothing_stale() -> None:
    assert description.main(["--check"]) == 0


def test_each_fmu_packages_the_render(fmu_path: Path, fmu3_path: Path) -> None:
    for fmi_version, path in ((2, fmu_path), (3, fmu3_path)):
        with zipfile.ZipFile(path) as archive:
            packaged = archive.read("modelDescription.xml").decode("utf-8")
        assert packaged == description.render(fmi_version)
    with zipfile.ZipFile(fmu3_path) as archive:
        build = archive.read("sources/buildDescription.xml").decode("utf-8")
    assert build == description.render_build_description()


def _variables(path: Path) -> dict[str, tuple[object, ...]]:
    return {
        v.name: (
            v.valueReference, v.causality, v.variability, v.initial, v.unit, v.start,
            v.description, v.type,
        )
        for v in read_model_description(str(path)).modelVariables
    }  # fmt: skip


def test_both_descriptions_declare_the_same_variables(fmu_path: Path, fmu3_path: Path) -> None:
    """The same names, references, causalities, units, start values and texts; FMI 3.0 adds its
    independent variable, and calls Real Float64."""
    fmi2, fmi3 = _variables(fmu_path), _variables(fmu3_path)
    time = fmi3.pop("time")
    assert time[:2] == (len(fmi2), "independent")
    assert fmi3.keys() == fmi2.keys()
    for name, row in fmi2.items():
        assert row[:-1] == fmi3[name][:-1], name
        assert (row[-1], fmi3[name][-1]) == ("Real", "Float64")


def test_the_table_is_the_c_enum_and_its_identifiers() -> None:
    text = re.sub(r"/\*.*?\*/", "", CONFIG_H.read_text(), flags=re.DOTALL)
    enum = re.search(r"typedef\s+enum\s*\{([^{}]*)\}\s*ValueReference\s*;", text)
    assert enum is not None
    names = [item.split("=")[0].strip().removeprefix("vr_") for item in enum.group(1).split(",")]
    assert names[-1] == "N_VARIABLES"
    assert [v.name for v in description.VARIABLES] == names[:-1]
    assert [v.value_reference for v in description.VARIABLES] == list(range(len(names) - 1))
    assert description.TIME.value_reference == len(description.VARIABLES)
    macros = dict(re.findall(r'#define\s+(MODEL_GUID|MODEL_INSTANTIATION_TOKEN)\s+"([^"]+)"', text))
    assert macros == {
        "MODEL_GUID": description.GUID,
        "MODEL_INSTANTIATION_TOKEN": description.INSTANTIATION_TOKEN,
    }
    assert description.GUID != description.INSTANTIATION_TOKEN  # never reuse a GUID


def test_the_start_values_come_from_vehicle_params() -> None:
    defaults = VehicleParams()
    starts = {v.name: v.start for v in description.VARIABLES if v.start is not None}
    assert {n: starts[n] for n in defaults.fmu_parameters()} == defaults.fmu_parameters()
    assert starts["f1"] == defaults.hover_thrust_n / 4


def test_the_versions_are_cached_apart(fmu_path: Path, fmu3_path: Path) -> None:
    assert fmu_path != fmu3_path
    assert fmu_path.name == f"{MODEL_IDENTIFIER}-{source_digest(2)}.fmu"
    assert fmu3_path.name == f"{MODEL_IDENTIFIER}-fmi3-{source_digest(3)}.fmu"
    assert ensure_fmu() == fmu_path and ensure_fmu(fmi_version=3) == fmu3_path


def test_extra_c_flags_reach_the_compiler_and_are_cached_apart(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    default = source_digest(2)
    monkeypatch.setenv(EXTRA_CFLAGS_ENV_VAR, "-ffp-contract=off --no-such-flag")
    assert compile_flags() == [*COMPILE_FLAGS, "-ffp-contract=off", "--no-such-flag"]
    assert source_digest(2) != default
    with pytest.raises(FmuBuildError, match="--no-such-flag"):
        build_fmu(tmp_path / "variant.fmu")
    assert not (tmp_path / "variant.fmu").exists()
    monkeypatch.delenv(EXTRA_CFLAGS_ENV_VAR)
    assert compile_flags() == list(COMPILE_FLAGS) and source_digest(2) == default


def test_each_version_builds_its_own_sources() -> None:
    fmi2 = {p.name for p in source_files(2)}
    fmi3 = {p.name for p in source_files(3)}
    model = {"model.c", "model.h", "config.h"}
    common = {"cosim_common.c", "cosim_common.h"}  # what both boilerplates share
    assert fmi2 & fmi3 == model | common  # each once
    assert {n for n in fmi2 if n.startswith("fmi")} == {
        "fmi2_cosim.c", "fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h",
    }  # fmt: skip
    assert {n for n in fmi3 if n.startswith("fmi")} == {
        "fmi3_cosim.c", "fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h",
    }  # fmt: skip


def test_the_binary_folders_are_those_fmpy_loads() -> None:
    assert binary_folder(2)[0] == fmpy.platform
    assert binary_folder(3)[0] == fmpy.platform_tuple


@pytest.mark.parametrize("bad", [1, 4, "3"])
def test_an_unknown_version_is_an_input_error(tmp_path: Path, bad: object) -> None:
    with pytest.raises(InputError, match="fmi_version must be 2 or 3"):
        build_fmu(tmp_path / "x.fmu", fmi_version=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fmi_version must be 2 or 3"):
        ensure_fmu(fmi_version=bad)  # type: ignore[arg-type]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(("flags", "version"), [([], "2.0"), (["--fmi-version", "3"], "3.0")])
def test_the_command_line_builds_either_version(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str], version: str
) -> None:
    out = tmp_path / "Q.fmu"
    assert cli.main(["fmu", "build", "--out", str(out), *flags]) == 0
    assert capsys.readouterr().out == f"built {out}\n"
    assert read_model_description(str(out)).fmiVersion == version
    assert validate_fmu(str(out)) == []


def test_the_plant_reads_the_version_and_both_fly_alike(fmu_path: Path, fmu3_path: Path) -> None:
    """The same inputs through each version's Plant, twice with a reset in between: all four runs
    are bit for bit the same, and each Plant knows its version."""
    params = VehicleParams(motor_time_constant_s=0.02)
    commands, force = sinusoidal_inputs(params, np.arange(200) * 0.01)
    initial = VehicleState(np.array([1.0, -2.0, 3.0]), np.zeros(3), np.array([0.1, -0.2, 0.3]),
                           np.zeros(3))  # fmt: skip
    runs = []
    for path, version in ((fmu_path, "2.0"), (fmu3_path, "3.0")):
        with Plant(params, fmu_path=path) as opened:
            assert opened.fmi_version == version
            for _ in range(2):
                opened.reset(initial)
                runs.append(run_plant(opened, commands, force).values)
    for run in runs[1:]:
        np.testing.assert_array_equal(run, runs[0])


def _with_description(source: Path, target: Path, edit: Callable[[bytes], bytes]) -> Path:
    """A copy of the FMU at target whose modelDescription.xml is edit(the original's)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data)
            zout.writestr(item, data)
    return target


def test_the_plant_refuses_an_fmu_it_cannot_step(fmu3_path: Path, tmp_path: Path) -> None:
    no_cs = _with_description(
        fmu3_path,
        tmp_path / "NoCs.fmu",
        lambda xml: re.sub(rb"<CoSimulation.*?/>", b"", xml, flags=re.DOTALL),
    )
    with pytest.raises(InputError, match="has no Co-Simulation interface"):
        Plant(fmu_path=no_cs).open()
    fmi1 = _with_description(
        fmu3_path,
        tmp_path / "Fmi1.fmu",
        lambda xml: xml.replace(b'fmiVersion="3.0"', b'fmiVersion="1.0"', 1),
    )
    with pytest.raises(InputError, match=r"is an FMI 1\.0 FMU; the Plant drives FMI 2\.0 and 3\.0"):
        Plant(fmu_path=fmi1).open()


def test_the_plant_has_an_adapter_for_each_version_it_accepts() -> None:
    """check_interface accepts the versions of interface.FMI_VERSIONS; open() picks the adapter of
    the version by it (keyed by the version each adapter drives)."""
    assert tuple(plant.ADAPTERS) == FMI_VERSIONS


def test_a_plant_keeps_its_attributes_inline(versioned_fmu_path: Path) -> None:
    """CPython 3.11 keeps at most 29 attributes inline, where the per-step loads are cheaper, and
    none may shadow a method (that slows every Plant's method calls)."""
    with Plant(fmu_path=versioned_fmu_path) as opened:
        opened.reset()
        opened.step(np.full(4, VehicleParams().hover_thrust_n / 4))
        assert len(vars(opened)) <= 29
        assert not set(vars(opened)) & set(dir(Plant))


def _x_last(xml: bytes) -> bytes:
    """An FMI 3.0 description with the output x declared last: the outputs in another order."""
    line = re.search(rb'    <Float64 name="x" [^\n]*\n', xml)
    assert line is not None
    xml = xml.replace(line.group(0), b"")
    return xml.replace(b"  </ModelVariables>", line.group(0) + b"  </ModelVariables>")


def test_the_state_is_read_by_name_in_any_output_order(fmu3_path: Path, tmp_path: Path) -> None:
    """With x declared last, the Plant asks the FMU for the state outputs first."""
    shuffled = _with_description(fmu3_path, tmp_path / "Shuffled.fmu", _x_last)
    assert tuple(read_variables(shuffled).outputs)[-1] == "x"
    commands, force = sinusoidal_inputs(VehicleParams(), np.arange(50) * 0.01)
    runs = []
    for path in (fmu3_path, shuffled):
        with Plant(fmu_path=path) as opened:
            opened.reset(VehicleState.hover_at(np.array([1.0, 2.0, 3.0])))
            states = [
                opened.step(command, wind) for command, wind in zip(commands, force, strict=True)
            ]
            runs.append(
                (
                    opened.output_names,
                    states,
                    dict(zip(opened.output_names, opened.outputs(), strict=True)),
                )
            )
    (ours, our_states, our_outputs), (names, states, outputs) = runs
    assert names[:12] == STATE_OUTPUT_NAMES and set(names) == set(ours)
    assert outputs == our_outputs  # every output, by name
    for our_state, state in zip(our_states, states, strict=True):
        for mine, theirs in zip(our_state, state, strict=True):
            np.testing.assert_array_equal(theirs, mine)
    assert states[-1].position_m[0] != 1.0  # it moved: x is really read
