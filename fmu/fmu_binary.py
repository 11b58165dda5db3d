"""An FMU's shared library for this machine, as an input boundary: the modelIdentifier that names
it must be a plain name (check_model_identifier), the library must be a file inside the unpacked
FMU's binaries/<platform>/ folder once every symlink is resolved (library_file), and it is
loaded with the working directory kept (loading_library, load_library); each failure is one line
naming the FMU, the file and what the loader said (docs/own-plant.md, "What is checked")."""

from __future__ import annotations

import ctypes
import os
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from quadcosim.errors import InputError
from quadcosim.fmu.plant_errors import PlantLoadError

MODEL_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,199}")
"""FMI 2.0 and 3.0: modelIdentifier is a name in C syntax (letters, digits, '_', not a digit
first); it names the library, so no path separator, '..' or other character gets through.
At most 200 characters: with the suffix, a file name on every file system."""
_WORKING_DIRECTORY = threading.Lock()
"""The working directory is the process's: one library loads at a time, so that two threads
loading FMUs never save and restore each other's (fmpy changes it to load a library)."""


def check_model_identifier(fmu_path: Path, identifier: str | None) -> None:
    """InputError naming the FMU unless `identifier` is a plain name (MODEL_IDENTIFIER)."""
    if identifier is None or not MODEL_IDENTIFIER.fullmatch(identifier):
        raise InputError(
            f"{fmu_path}: modelIdentifier {identifier!r} is not a plain name (a C name: "
            "letters, digits and '_', not a digit first, at most 200): it names the FMU's "
            "library, which must be in the FMU"
        )


def library_member(platform_folder: str, identifier: str) -> str:
    """The library's path in the FMU: binaries/<platform_folder>/<identifier><suffix>."""
    import fmpy  # here: checking a scenario's FMU name needs no fmpy

    return f"binaries/{platform_folder}/{identifier}{fmpy.sharedLibraryExtension}"


def library_file(
    fmu_path: Path, unzip_dir: Path | str, platform_folder: str, identifier: str
) -> Path:
    """The library of `identifier` in the unpacked FMU, binaries/<platform_folder>/<identifier>
    <suffix>, with every symlink resolved; PlantLoadError if it is not there or resolves to a
    place outside that folder."""
    check_model_identifier(fmu_path, identifier)
    root = Path(unzip_dir).resolve()
    folder = root / "binaries" / platform_folder
    member = library_member(platform_folder, identifier)
    library = root / member
    if not library.is_file():
        platforms = sorted(p.name for p in (root / "binaries").glob("*")) or ["none"]
        raise PlantLoadError(
            fmu_path,
            member,
            f"no such file in the FMU, the library of modelIdentifier {identifier!r} for this "
            f"machine (binaries/ holds: {', '.join(platforms)})",
        )
    resolved = library.resolve()
    if not resolved.is_relative_to(folder):
        raise PlantLoadError(
            fmu_path, member, f"resolves to {resolved}, outside binaries/{platform_folder}/"
        )
    return resolved


@contextmanager
def loading_library(library: Path) -> Iterator[None]:
    """While inside: the working directory is the library's folder, as fmpy sets it to load an
    FMU's library (some resolve their dependencies through it); afterwards, and after any
    failure, it is what it was. One thread at a time."""
    with _WORKING_DIRECTORY:
        working_directory = os.getcwd()
        try:
            os.chdir(library.parent)
            yield
        finally:
            os.chdir(working_directory)


def load_library(fmu_path: Path, member: str, library: Path) -> ctypes.CDLL:
    """The library loaded (its constructors run: it is the FMU's own code); PlantLoadError with
    the loader's words if it is not one this machine loads."""
    try:
        return ctypes.CDLL(str(library))
    except OSError as error:
        words = loader_words(error, library)
        raise PlantLoadError(fmu_path, member, f"cannot be loaded: {words}") from None


def loader_words(error: BaseException, library: Path) -> str:
    """What the loader said, on one line, without the path of the unpacked library."""
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    return text.replace(f"{library}: ", "").replace(str(library), Path(library).name)
