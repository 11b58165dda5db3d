"""Fixtures of the FMU suite: the FMI 2.0 and FMI 3.0 FMUs built once per session into a temporary
cache, and a Plant factory that runs each Plant test on both."""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fmi2_raw import Fmi2Library
from fmpy import extract

from quadcosim.cache import CACHE_ENV_VAR
from quadcosim.fmu.build import ensure_fmu
from quadcosim.fmu.plant import Plant
from quadcosim.fmu.variables import FmuVariables, read_variables
from quadcosim.vehicle import VehicleParams

PlantFactory = Callable[..., Plant]
FMI_VERSIONS = (2, 3)


@pytest.fixture(scope="session")
def fmu_cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A fresh cache folder, set as $QUADCOSIM_CACHE_DIR for the whole session."""
    folder = tmp_path_factory.mktemp("quadcosim-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_ENV_VAR, str(folder))
        yield folder


@pytest.fixture
def private_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The test's own temporary-files folder (tempfile's, in place of $TMPDIR): what a Plant
    unpacks lands there, so the test sees whatever is left behind."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


@pytest.fixture(scope="session")
def fmu_path(fmu_cache_dir: Path) -> Path:
    """The Quadrotor.fmu built once from the current sources (in the session's cache folder)."""
    path = ensure_fmu()
    assert path.parent == fmu_cache_dir
    return path


@pytest.fixture(scope="session")
def fmu3_path(fmu_cache_dir: Path) -> Path:
    """The FMI 3.0 Quadrotor.fmu built once from the same sources (in the session's cache)."""
    path = ensure_fmu(fmi_version=3)
    assert path.parent == fmu_cache_dir
    return path


@pytest.fixture(scope="session", params=FMI_VERSIONS, ids=[f"fmi{v}" for v in FMI_VERSIONS])
def fmi_version(request: pytest.FixtureRequest) -> int:
    """Each FMI version the FMU is built for: a test asking for it runs once per version."""
    return request.param


@pytest.fixture(scope="session")
def versioned_fmu_path(fmi_version: int, fmu_path: Path, fmu3_path: Path) -> Path:
    """The session's FMU of the test's FMI version."""
    return fmu_path if fmi_version == 2 else fmu3_path


@pytest.fixture
def make_plant(versioned_fmu_path: Path) -> Iterator[PlantFactory]:
    """Factory: make_plant(params=None, **Plant keywords) -> an open Plant on the FMU of the
    test's FMI version (each test using it runs on both); closed afterwards."""
    plants: list[Plant] = []

    def factory(params: VehicleParams | None = None, **kwargs: object) -> Plant:
        plant = Plant(params, fmu_path=versioned_fmu_path, **kwargs)  # type: ignore[arg-type]
        plants.append(plant)
        return plant.open()

    yield factory
    for plant in plants:
        plant.close()


@pytest.fixture(scope="session")
def fmu_variables(fmu_path: Path) -> FmuVariables:
    """Value references and GUID of the session's FMU, from its modelDescription.xml."""
    return read_variables(fmu_path)


@pytest.fixture(scope="session")
def fmu_library(fmu_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Fmi2Library:
    """The session's FMU extracted once, its library loaded with a prototype per function."""
    unzipped = extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("fmu-raw")))
    return Fmi2Library(Path(unzipped))
