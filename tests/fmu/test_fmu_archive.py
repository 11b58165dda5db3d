"""The FMU archive as a boundary: its member table is checked before anything is read or written
(relative names inside the FMU, at most so many members, at most so many bytes unpacked), the
limits come from the environment with documented defaults, and an FMU is unpacked into a fresh
temporary folder that no failure leaves behind."""

from __future__ import annotations

import filecmp
import re
import zipfile
from pathlib import Path

import pytest
from hostile_fmu import rewritten

from quadcosim.errors import InputError
from quadcosim.fmu import fmu_archive
from quadcosim.fmu.fmu_archive import (
    DEFAULT_MAX_MEMBERS,
    DEFAULT_MAX_UNPACKED_MB,
    MAX_MEMBERS_ENV,
    MAX_UNPACKED_MB_ENV,
    UnpackLimits,
    unpack_fmu,
)
from quadcosim.fmu.interface import check_interface
from quadcosim.fmu.plant import Plant

OWN_PLANT_DOC = Path(__file__).resolve().parents[2] / "docs" / "own-plant.md"
MB = 1_000_000


def test_an_fmu_unpacks_whole_into_a_fresh_temporary_folder(
    fmu_path: Path, tmp_path: Path, private_tmp: Path
) -> None:
    unpacked = unpack_fmu(fmu_path)
    assert unpacked.parent == private_tmp and unpacked.name.startswith("quadcosim-fmu-")
    reference = tmp_path / "reference"
    with zipfile.ZipFile(fmu_path) as archive:
        archive.extractall(reference)
        names = [name for name in archive.namelist() if not name.endswith("/")]
    match, mismatch, errors = filecmp.cmpfiles(reference, unpacked, names, shallow=False)
    assert (sorted(match), mismatch, errors) == (sorted(names), [], [])


def test_a_zip_bomb_is_refused_before_a_byte_is_written(
    fmu_path: Path, tmp_path: Path, private_tmp: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """3 MB of zeros (a few kB packed) against a 2 MB limit: refused from the member table, by
    the interface check and by the Plant; a limit of 10 MB lets the same FMU fly."""
    bomb = rewritten(fmu_path, tmp_path / "Bomb.fmu", {"resources/zeros.bin": bytes(3 * MB)})
    assert bomb.stat().st_size < fmu_path.stat().st_size + 50_000
    monkeypatch.setenv(MAX_UNPACKED_MB_ENV, "2")
    words = rf"^{re.escape(str(bomb))}: unpacks to 3\.\d MB, more than the limit of 2 MB"
    with pytest.raises(InputError, match=words + rf" \(\${MAX_UNPACKED_MB_ENV} raises it\)$"):
        check_interface(bomb)
    with pytest.raises(InputError, match=words):
        Plant(fmu_path=bomb).open()
    assert list(private_tmp.iterdir()) == []
    monkeypatch.setenv(MAX_UNPACKED_MB_ENV, "10")
    with Plant(fmu_path=bomb) as plant:
        plant.reset()
    assert list(private_tmp.iterdir()) == []


def test_an_fmu_of_too_many_members_is_refused(
    fmu_path: Path, tmp_path: Path, private_tmp: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with zipfile.ZipFile(fmu_path) as archive:
        count = len(archive.infolist())
    crowded = rewritten(
        fmu_path, tmp_path / "Crowded.fmu", {f"resources/{i}.txt": b"" for i in range(5)}
    )
    monkeypatch.setenv(MAX_MEMBERS_ENV, str(count + 4))
    with pytest.raises(
        InputError,
        match=rf"{re.escape(str(crowded))}: has {count + 5} members, more than the limit of "
        rf"{count + 4} \(\${MAX_MEMBERS_ENV} raises it\)",
    ):
        Plant(fmu_path=crowded).open()
    monkeypatch.setenv(MAX_MEMBERS_ENV, str(count + 5))
    Plant(fmu_path=crowded).open().close()
    assert list(private_tmp.iterdir()) == []


@pytest.mark.parametrize(
    "name",
    ["../evil", "resources/../../evil", "/tmp/evil", "C:/evil", "resources\\..\\evil", "a/../b"],
)
def test_a_member_outside_the_fmu_is_refused(
    name: str, fmu_path: Path, tmp_path: Path, private_tmp: Path
) -> None:
    hostile = rewritten(fmu_path, tmp_path / "Member.fmu", {name: b"x"})
    with pytest.raises(
        InputError,
        match=rf"^{re.escape(str(hostile))}: member {re.escape(repr(name))} is not a relative "
        "path inside the FMU",
    ):
        unpack_fmu(hostile)
    with pytest.raises(InputError, match="is not a relative path inside the FMU"):
        check_interface(hostile)
    assert list(private_tmp.iterdir()) == [] and not (tmp_path / "evil").exists()


@pytest.mark.parametrize("value", ["many", "0", "-3", "nan", "inf", "1e9"])
@pytest.mark.parametrize("variable", [MAX_UNPACKED_MB_ENV, MAX_MEMBERS_ENV])
def test_a_bad_limit_in_the_environment_is_one_line_naming_it(
    variable: str, value: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(variable, value)
    with pytest.raises(InputError, match=rf"^\${variable} = {re.escape(repr(value))} must be "):
        UnpackLimits.from_environment()


def test_the_limits_default_to_the_documented_values(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(MAX_UNPACKED_MB_ENV, raising=False)
    monkeypatch.delenv(MAX_MEMBERS_ENV, raising=False)
    limits = UnpackLimits.from_environment()
    assert limits == UnpackLimits(DEFAULT_MAX_UNPACKED_MB * MB, DEFAULT_MAX_MEMBERS)
    monkeypatch.setenv(MAX_UNPACKED_MB_ENV, "")  # empty: unset, as for $QUADCOSIM_CACHE_DIR
    assert UnpackLimits.from_environment() == limits
    monkeypatch.setenv(MAX_UNPACKED_MB_ENV, "2.5")
    monkeypatch.setenv(MAX_MEMBERS_ENV, "12")
    assert UnpackLimits.from_environment() == UnpackLimits(2_500_000, 12)
    doc = OWN_PLANT_DOC.read_text(encoding="utf-8")
    assert f"`{MAX_UNPACKED_MB_ENV}` | {DEFAULT_MAX_UNPACKED_MB} MB" in doc
    assert f"`{MAX_MEMBERS_ENV}` | {DEFAULT_MAX_MEMBERS:,}" in doc


def test_a_file_that_is_not_a_zip_is_one_line(tmp_path: Path, private_tmp: Path) -> None:
    path = tmp_path / "Text.fmu"
    path.write_text("not a zip archive\n", encoding="utf-8")
    with pytest.raises(InputError, match=rf"^{re.escape(str(path))}: not an FMU \(a zip archive\)"):
        fmu_archive.unpack_fmu(path)
    assert list(private_tmp.iterdir()) == []
