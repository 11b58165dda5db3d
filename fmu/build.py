"""Compile the Quadrotor FMU, FMI 2.0 or 3.0, from its C sources with the system compiler and
package the .fmu."""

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

from quadcosim.c_library import LIBRARY_FLAGS, compiler
from quadcosim.cache import cache_dir, is_intact, write_checksum
from quadcosim.errors import QuadcosimError
from quadcosim.fmu.description import (
    MODEL_IDENTIFIER,
    SOURCE_FILES,
    check_fmi_version,
    checked_in_path,
    render,
    render_build_description,
)

DEFAULT_FMI_VERSION = 2
COMPILE_FLAGS = LIBRARY_FLAGS
EXTRA_CFLAGS_ENV_VAR = "QUADCOSIM_FMU_CFLAGS"
"""Extra C flags appended to COMPILE_FLAGS (shell words), part of the cache hash: a build variant
such as `-march=native -ffp-contract=fast` (FMA in the plant, tools/pin_tolerance.py) is cached
apart from the default build."""
SOURCE_GROUPS = ("include", "shared", MODEL_IDENTIFIER)
# The FMI headers of each version in include/; every other .c/.h file is the model's or shared.
_HEADER_PREFIX = {2: "fmi2", 3: "fmi3"}


class FmuBuildError(QuadcosimError, RuntimeError):
    """The C compiler failed or is missing; the message holds the command and its output."""


def source_root() -> Path:
    """Folder holding include/, shared/ and the model folder."""
    return Path(str(resources.files("quadcosim.fmu").joinpath("c")))


def source_files(fmi_version: int = DEFAULT_FMI_VERSION) -> list[Path]:
    """Every C file the version's FMU is built from and ships in sources/, in a fixed order: that
    version's FMI headers and boilerplate, model.h, and the model folder's .c and .h files."""
    check_fmi_version(fmi_version)
    root = source_root()
    other = {prefix for version, prefix in _HEADER_PREFIX.items() if version != fmi_version}
    units = set(SOURCE_FILES[fmi_version])
    files = []
    for group in SOURCE_GROUPS:
        for path in sorted((root / group).iterdir()):
            if path.suffix not in (".c", ".h") or path.name[:4] in other:
                continue
            if path.suffix == ".c" and path.name not in units:
                continue
            files.append(path)
    return files


def model_description_path(fmi_version: int = DEFAULT_FMI_VERSION) -> Path:
    """The checked-in model description of the version (the build packages its render, equal)."""
    return checked_in_path(fmi_version)


def binary_folder(fmi_version: int = DEFAULT_FMI_VERSION) -> tuple[str, str]:
    """The binaries/ folder of this machine for the version and the shared-library suffix:
    FMI 2.0 linux64 / darwin64, FMI 3.0 the platform tuple <arch>-<os> (x86_64-linux, ...)."""
    check_fmi_version(fmi_version)
    if sys.platform.startswith("linux"):
        system, fmi2_folder, suffix = "linux", "linux64", ".so"
    elif sys.platform == "darwin":
        system, fmi2_folder, suffix = "darwin", "darwin64", ".dylib"
    else:
        raise FmuBuildError(
            f"building the FMU on {sys.platform} is not supported (linux, darwin are)"
        )
    if fmi_version == 2:
        return fmi2_folder, suffix
    machine = platform.machine().lower()
    architecture = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    return f"{architecture}-{system}", suffix


def compile_flags() -> list[str]:
    """COMPILE_FLAGS, then the extra flags of $QUADCOSIM_FMU_CFLAGS (none when unset)."""
    return [*COMPILE_FLAGS, *shlex.split(os.environ.get(EXTRA_CFLAGS_ENV_VAR, ""))]


def _generated(fmi_version: int) -> dict[str, str]:
    """The archive's generated files by their path in it."""
    files = {"modelDescription.xml": render(fmi_version)}
    if fmi_version == 3:
        files["sources/buildDescription.xml"] = render_build_description()
    return files


def source_digest(fmi_version: int = DEFAULT_FMI_VERSION) -> str:
    """Hash of the version's sources and generated descriptions, the compiler command (with the
    extra flags) and the platform: names the cached FMU."""
    digest = hashlib.sha256()
    digest.update(f"fmi{fmi_version}".encode())
    for path in source_files(fmi_version):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    for name, text in _generated(fmi_version).items():
        digest.update(name.encode())
        digest.update(text.encode())
    digest.update(" ".join([*compiler(), *compile_flags(), platform.machine()]).encode())
    return digest.hexdigest()[:16]


def compile_binary(out_dir: Path, fmi_version: int = DEFAULT_FMI_VERSION) -> Path:
    """Compile the version's shared library into out_dir; raise FmuBuildError with the compiler's
    output."""
    _, suffix = binary_folder(fmi_version)
    root = source_root()
    binary = out_dir / f"{MODEL_IDENTIFIER}{suffix}"
    command = [
        *compiler(),
        *compile_flags(),
        *(f"-I{root / group}" for group in SOURCE_GROUPS),
        *(str(_unit_path(root, unit)) for unit in SOURCE_FILES[fmi_version]),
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


def build_fmu(out_path: Path | str, fmi_version: int = DEFAULT_FMI_VERSION) -> Path:
    """Build the FMI 2.0 or 3.0 FMU at out_path (modelDescription.xml, binaries/<platform>/,
    sources/); an existing folder gets <folder>/Quadrotor.fmu. Nothing is left behind when it
    fails."""
    out_path = Path(out_path)
    if out_path.is_dir():
        out_path = out_path / f"{MODEL_IDENTIFIER}.fmu"
    folder, suffix = binary_folder(fmi_version)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    staging = out_path.with_name(f".{out_path.name}.{os.getpid()}.tmp")
    try:
        _package(staging, fmi_version, folder, suffix)
        os.replace(staging, out_path)  # atomic: a concurrent reader never sees half a file
    except BaseException:
        staging.unlink(missing_ok=True)
        raise
    return out_path


def _package(staging: Path, fmi_version: int, folder: str, suffix: str) -> None:
    with tempfile.TemporaryDirectory(prefix="quadcosim-fmu-") as tmp:
        binary = compile_binary(Path(tmp), fmi_version)
        with zipfile.ZipFile(staging, "w", compression=zipfile.ZIP_DEFLATED) as fmu:
            for name, text in _generated(fmi_version).items():
                fmu.writestr(name, text.encode("utf-8"))
            fmu.write(binary, f"binaries/{folder}/{MODEL_IDENTIFIER}{suffix}")
            for path in source_files(fmi_version):
                fmu.write(path, f"sources/{path.name}")
            readme = source_root() / MODEL_IDENTIFIER / "readme.md"
            if readme.exists():
                fmu.write(readme, "documentation/readme.md")


def ensure_fmu(fmi_version: int = DEFAULT_FMI_VERSION) -> Path:
    """The cached FMU of the version (2 or 3) for the current sources, built first if missing,
    stale or corrupt. The versions are cached apart: Quadrotor-<hash>.fmu for FMI 2.0,
    Quadrotor-fmi3-<hash>.fmu for FMI 3.0."""
    tag = "" if fmi_version == 2 else f"fmi{fmi_version}-"
    path = cache_dir() / f"{MODEL_IDENTIFIER}-{tag}{source_digest(fmi_version)}.fmu"
    if not is_intact(path):
        build_fmu(path, fmi_version)
        write_checksum(path)
    return path
