"""Compile the Quadrotor FMU from its C sources with the system compiler and package the .fmu."""

from __future__ import annotations

import hashlib
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import zipfile
from importlib import resources
from pathlib import Path

from quadcosim.cache import cache_dir, is_intact, write_checksum
from quadcosim.errors import QuadcosimError

MODEL_IDENTIFIER = "Quadrotor"
WARNING_FLAGS = ("-Wall", "-Wextra", "-Wpedantic", "-Werror")
COMPILE_FLAGS = ("-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", *WARNING_FLAGS)
SOURCE_GROUPS = ("include", "shared", MODEL_IDENTIFIER)
C_UNITS = ("fmi2_cosim.c", "model.c")


class FmuBuildError(QuadcosimError, RuntimeError):
    """The C compiler failed or is missing; the message holds the command and its output."""


def source_root() -> Path:
    """Folder holding include/, shared/ and the model folder."""
    return Path(str(resources.files("quadcosim.fmu").joinpath("c")))


def source_files() -> list[Path]:
    """Every file the FMU is built from, in a fixed order."""
    root = source_root()
    files = [
        p
        for group in SOURCE_GROUPS
        for p in sorted((root / group).iterdir())
        if p.suffix in (".c", ".h", ".xml")
    ]
    return files


def model_description_path() -> Path:
    return source_root() / MODEL_IDENTIFIER / "modelDescription.xml"


def _platform() -> tuple[str, str]:
    """FMI 2.0 platform folder and shared-library suffix of this machine."""
    if sys.platform.startswith("linux"):
        return "linux64", ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    raise FmuBuildError(f"building the FMU on {sys.platform} is not supported (linux, darwin are)")


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc"))


def source_digest() -> str:
    """Hash of the sources, the compiler command and the platform: names the cached FMU."""
    digest = hashlib.sha256()
    for path in source_files():
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    digest.update(" ".join([*_compiler(), *COMPILE_FLAGS, platform.machine()]).encode())
    return digest.hexdigest()[:16]


def compile_binary(out_dir: Path) -> Path:
    """Compile the shared library into out_dir; raise FmuBuildError with the compiler's output."""
    folder, suffix = _platform()
    root = source_root()
    binary = out_dir / f"{MODEL_IDENTIFIER}{suffix}"
    command = [
        *_compiler(),
        *COMPILE_FLAGS,
        *(f"-I{root / group}" for group in SOURCE_GROUPS),
        *(str(_unit_path(root, unit)) for unit in C_UNITS),
        "-o",
        str(binary),
        "-lm",
    ]
    try:
        result = subprocess.run(command, capture_output=True, text=True, check=False)
    except FileNotFoundError as error:
        raise FmuBuildError(
            f"C compiler not found ({command[0]}); install gcc or set CC"
        ) from error
    if result.returncode != 0:
        raise FmuBuildError(f"compiling the FMU failed: {shlex.join(command)}\n{result.stderr}")
    return binary


def _unit_path(root: Path, unit: str) -> Path:
    for group in SOURCE_GROUPS:
        if (root / group / unit).exists():
            return root / group / unit
    raise FmuBuildError(f"source file {unit} not found under {root}")


def build_fmu(out_path: Path | str) -> Path:
    """Build the FMU at out_path (modelDescription.xml, binaries/<platform>/, sources/); an
    existing folder gets <folder>/Quadrotor.fmu. Nothing is left behind when it fails."""
    out_path = Path(out_path)
    if out_path.is_dir():
        out_path = out_path / f"{MODEL_IDENTIFIER}.fmu"
    folder, suffix = _platform()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    staging = out_path.with_name(f".{out_path.name}.{os.getpid()}.tmp")
    try:
        _package(staging, folder, suffix)
        os.replace(staging, out_path)  # atomic: a concurrent reader never sees half a file
    except BaseException:
        staging.unlink(missing_ok=True)
        raise
    return out_path


def _package(staging: Path, folder: str, suffix: str) -> None:
    with tempfile.TemporaryDirectory(prefix="quadcosim-fmu-") as tmp:
        binary = compile_binary(Path(tmp))
        with zipfile.ZipFile(staging, "w", compression=zipfile.ZIP_DEFLATED) as fmu:
            fmu.write(model_description_path(), "modelDescription.xml")
            fmu.write(binary, f"binaries/{folder}/{MODEL_IDENTIFIER}{suffix}")
            for path in source_files():
                if path.suffix in (".c", ".h"):
                    fmu.write(path, f"sources/{path.name}")
            readme = source_root() / MODEL_IDENTIFIER / "readme.md"
            if readme.exists():
                fmu.write(readme, "documentation/readme.md")


def ensure_fmu() -> Path:
    """The cached FMU for the current sources, built first if missing, stale or corrupt."""
    path = cache_dir() / f"{MODEL_IDENTIFIER}-{source_digest()}.fmu"
    if not is_intact(path):
        build_fmu(path)
        write_checksum(path)
    return path
