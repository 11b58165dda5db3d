"""Loading a plant FMU is a boundary: the library its modelIdentifier names must be a plain name
inside the FMU's binaries/<platform>/ folder, and nothing else is loaded; a binary that will not
load or instantiate (missing, text, garbage, another library, wrong GUID; FMI 2.0 and 3.0) is one
PlantLoadError naming the FMU, the file and what the loader said; the working directory and the
temporary folders are as they were after every failure (docs/own-plant.md, "What is checked")."""

from __future__ import annotations

import gc
import os
import pickle
import random
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hostile_fmu import binary_member, planted_library, rewritten, with_model_identifier

from quadcosim import cli
from quadcosim.errors import BAD_INPUT_EXIT_CODE, InputError
from quadcosim.fmu import description, fmu_binary
from quadcosim.fmu.plant import Plant
from quadcosim.fmu.plant_errors import PlantLoadError

VERSIONS = (2, 3)
GARBAGE = random.Random(24).randbytes(4096)


@pytest.fixture(scope="module")
def planted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(library, marker): a library outside every FMU whose constructor writes `marker` when it
    is loaded; the fixture checks that it does (in a child process), then removes the marker."""
    folder = tmp_path_factory.mktemp("planted")
    marker = folder / "marker"
    library = planted_library(folder, marker)
    load = f"import ctypes; ctypes.CDLL({str(library)!r})"
    subprocess.run([sys.executable, "-c", load], check=True, timeout=60)
    assert marker.read_text(encoding="utf-8") == "the planted library ran\n"
    marker.unlink()
    return library, marker


def _fmu(version: int, fmu_path: Path, fmu3_path: Path) -> Path:
    return fmu_path if version == 2 else fmu3_path


@pytest.mark.parametrize("version", VERSIONS)
def test_a_model_identifier_that_leaves_the_fmu_is_refused_and_never_loaded(
    version: int, planted, fmu_path: Path, fmu3_path: Path, tmp_path: Path, private_tmp: Path
) -> None:
    """`../../…/planted` names a real library outside the FMU: refused before anything is
    unpacked or loaded, so its constructor never runs."""
    library, marker = planted
    identifier = "../" * 64 + str(library.with_suffix("")).lstrip("/")
    hostile = rewritten(
        _fmu(version, fmu_path, fmu3_path),
        tmp_path / "Traversal.fmu",
        description=lambda xml: with_model_identifier(xml, identifier),
    )
    cwd = os.getcwd()
    with pytest.raises(
        InputError, match=r"modelIdentifier '\.\./\.\./.*/planted' is not"
    ) as caught:
        Plant(fmu_path=hostile).open()
    assert not marker.exists()
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{hostile}: ")
    assert os.getcwd() == cwd and list(private_tmp.iterdir()) == []


@pytest.mark.parametrize(
    "identifier", ["a/b", "..", "/abs/lib", "Quad rotor", "Quad-rotor", "1Quad", "", "Q" * 201]
)
def test_a_model_identifier_is_a_c_name(identifier: str, tmp_path: Path) -> None:
    """FMI: modelIdentifier is a C name (letters, digits, '_', not a digit first); it names the
    library, so nothing else is let through."""
    with pytest.raises(InputError, match="modelIdentifier .* is not a plain name"):
        fmu_binary.check_model_identifier(tmp_path / "X.fmu", identifier)
    fmu_binary.check_model_identifier(tmp_path / "X.fmu", "Quadrotor_2")


def test_a_library_reached_through_a_symlink_out_of_its_folder_is_refused(
    planted, tmp_path: Path
) -> None:
    """The library resolved (symlinks followed) must be in binaries/<platform>/ of the unpacked
    FMU: a link to a library elsewhere is refused, and so is a platform folder that is a link;
    a link within the folder is followed."""
    library, _ = planted
    unpacked, fmu = tmp_path / "unpacked", tmp_path / "X.fmu"
    folder = unpacked / "binaries" / "linux64"
    folder.mkdir(parents=True)
    (folder / "Escape.so").symlink_to(library)
    with pytest.raises(PlantLoadError, match=r"binaries/linux64/Escape\.so: .* outside") as caught:
        fmu_binary.library_file(fmu, unpacked, "linux64", "Escape")
    assert caught.value.member == "binaries/linux64/Escape.so"
    (folder / "Real.so").write_bytes(b"\x7fELF")
    (folder / "Alias.so").symlink_to("Real.so")
    assert fmu_binary.library_file(fmu, unpacked, "linux64", "Alias") == (folder / "Real.so")
    (unpacked / "binaries" / "darwin64").symlink_to(library.parent, target_is_directory=True)
    with pytest.raises(PlantLoadError, match="outside"):
        fmu_binary.library_file(fmu, unpacked, "darwin64", "planted")


def _other_binary(version: int, fmu_path: Path, fmu3_path: Path) -> bytes:
    """The other FMI version's Quadrotor library: a valid library without this version's
    functions."""
    other = 3 if version == 2 else 2
    with zipfile.ZipFile(_fmu(other, fmu_path, fmu3_path)) as archive:
        return archive.read(binary_member(other))


def _wrong_token(version: int):
    token = (description.GUID if version == 2 else description.INSTANTIATION_TOKEN).encode()
    return lambda xml: xml.replace(token, b"{00000000-0000-0000-0000-000000000000}")


BROKEN = {
    "missing": r"no such file in the FMU",
    "text": r"cannot be loaded: (file too short|invalid ELF header)",
    "garbage": r"cannot be loaded: invalid ELF header",
    "other-library": r"not an FMI [23]\.0 library: undefined symbol: fmi[23]",
    "wrong-guid": r"(fmi2Instantiate|fmi3InstantiateCoSimulation) refused to instantiate it: .*"
    r"wrong (GUID|instantiationToken) \{00000000",
}
"""What breaks the binary, and the words of its error."""


def broken_fmu(kind: str, version: int, fmu_path: Path, fmu3_path: Path, folder: Path) -> Path:
    """A copy of our FMU of `version` broken as `kind` says (BROKEN)."""
    source, target = _fmu(version, fmu_path, fmu3_path), folder / f"{kind}-fmi{version}.fmu"
    if kind == "wrong-guid":
        return rewritten(source, target, description=_wrong_token(version))
    if kind == "other-library":
        binary = _other_binary(version, fmu_path, fmu3_path)
    else:
        binary = {"missing": None, "text": b"this is not a library\n", "garbage": GARBAGE}[kind]
    return rewritten(source, target, {binary_member(version): binary})


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("kind", list(BROKEN))
def test_a_binary_that_will_not_load_is_one_clear_error_and_leaves_nothing(
    kind: str, version: int, fmu_path: Path, fmu3_path: Path, tmp_path: Path, private_tmp: Path
) -> None:
    broken = broken_fmu(kind, version, fmu_path, fmu3_path, tmp_path)
    cwd = os.getcwd()
    with pytest.raises(PlantLoadError, match=BROKEN[kind]) as caught:
        Plant(fmu_path=broken).open()
    assert os.getcwd() == cwd  # fmpy changes into binaries/<platform>/ to load the library
    assert list(private_tmp.iterdir()) == []  # the unpacked FMU is removed
    error = caught.value
    assert isinstance(error, InputError) and error.exit_code == BAD_INPUT_EXIT_CODE
    assert (error.fmu_path, error.member) == (broken, binary_member(version))
    message = str(error)
    assert "\n" not in message and message.startswith(f"{broken}: {binary_member(version)}: ")
    assert str(private_tmp) not in message  # the loader's words, without the unpacked path
    assert str(pickle.loads(pickle.dumps(error))) == message  # from a campaign worker, whole


def test_a_campaign_with_a_relative_out_and_a_broken_plant_stops_before_writing(
    fmu_path: Path, fmu3_path: Path, tmp_path: Path, private_tmp: Path, monkeypatch, capsys
) -> None:
    """`campaign run --out rel --plant-fmu BROKEN` from the folder the user is in: one error line
    naming the FMU, exit code 2, nothing written anywhere (fmpy's chdir used to leave the process
    in the unpacked FMU, where every flight's failed row then went, and --resume would have kept
    those rows after the FMU was mended); with the FMU mended, the rows go into rel/."""
    broken = broken_fmu("garbage", 2, fmu_path, fmu3_path, tmp_path)
    (tmp_path / "c.toml").write_text(
        '[campaign]\nscenarios = ["hover"]\ncontrollers = ["pid"]\nsamples = 2\nduration_s = 0.1\n',
        encoding="utf-8",
    )
    monkeypatch.chdir(tmp_path)
    arguments = "campaign run c.toml --out rel --workers 1 --no-report --plant-fmu".split()
    capsys.readouterr()
    code = cli.main([*arguments, str(broken)])
    said = f"{broken}: {binary_member(2)}: cannot be loaded: invalid ELF header"
    assert (code, capsys.readouterr().err.strip()) == (2, f"quadcosim: error: {said}")
    assert os.getcwd() == str(tmp_path) and not (tmp_path / "rel").exists()
    assert list(private_tmp.iterdir()) == []
    assert cli.main([*arguments, str(fmu_path)]) == 0
    from quadcosim.scenarios.campaign.journal import read_table

    rows = read_table(tmp_path / "rel").to_pylist()
    assert [row["status"] for row in rows] == ["completed", "completed"]


def test_a_plant_dropped_without_close_leaves_no_unpacked_fmu(
    fmu_path: Path, private_tmp: Path
) -> None:
    """A Plant collected while open (or still open when the interpreter exits) removes its
    unpacked FMU; only a process killed outright leaves it."""
    plant = Plant(fmu_path=fmu_path).open()
    (unpacked,) = private_tmp.iterdir()
    del plant
    gc.collect()
    assert not unpacked.exists()
