"""Fixtures of the FMU suite: one FMU built per session into a temporary cache, a Plant factory."""

from __future__ import annotations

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


@pytest.fixture(scope="session")
def fmu_cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A fresh cache folder, set as $QUADCOSIM_CACHE_DIR for the whole session."""
    folder = tmp_path_factory.mktemp("quadcosim-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_ENV_VAR, str(folder))
        yield folder


@pytest.fixture(scope="session")
def fmu_path(fmu_cache_dir: Path) -> Path:
    """The Quadrotor.fmu built once from the current sources (in the session's cache folder)."""
    path = ensure_fmu()
    assert path.parent == fmu_cache_dir
    return path


@pytest.fixture
def make_plant(fmu_path: Path) -> Iterator[PlantFactory]:
    """Factory: make_plant(params=None, **Plant keywords) -> an open Plant; closed afterwards."""
    plants: list[Plant] = []

    def factory(params: VehicleParams | None = None, **kwargs: object) -> Plant:
        plant = Plant(params, fmu_path=fmu_path, **kwargs)  # type: ignore[arg-type]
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
