"""Hostile copies of a real FMU for the loading tests: members replaced, removed or added, the
model description edited, and a tiny shared library compiled with the system C compiler."""

from __future__ import annotations

import subprocess
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

from quadcosim.fmu.build import MODEL_IDENTIFIER, binary_folder

DESCRIPTION = "modelDescription.xml"
PLANTED_LIBRARY_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void planted(void) {
    FILE *marker = fopen(MARKER_PATH, "w");
    if (marker) { fputs("the planted library ran\n", marker); fclose(marker); }
}
int planted_answer(void) { return 42; }
"""
"""A library without a single FMI function whose constructor writes MARKER_PATH when loaded."""


def binary_member(fmi_version: int) -> str:
    """The path in the FMU of this machine's binary, e.g. binaries/linux64/Quadrotor.so."""
    folder, suffix = binary_folder(fmi_version)
    return f"binaries/{folder}/{MODEL_IDENTIFIER}{suffix}"


def rewritten(
    source: Path,
    target: Path,
    members: Mapping[str, bytes | None] = {},  # noqa: B006 - read only
    description: Callable[[bytes], bytes] | None = None,
) -> Path:
    """A copy of the FMU `source` at `target`: each member named in `members` replaced by its
    bytes (None: left out; a name the FMU lacks: added), the model description passed through
    `description`."""
    with (
        zipfile.ZipFile(source) as original,
        zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy,
    ):
        for item in original.infolist():
            data = members.get(item.filename, original.read(item))
            if data is None:
                continue
            if item.filename == DESCRIPTION and description is not None:
                data = description(data)
            copy.writestr(item, data)
        known = set(original.namelist())
        for name, data in members.items():
            if name not in known and data is not None:
                copy.writestr(name, data)
    return target


def planted_library(folder: Path, marker: Path) -> Path:
    """folder/planted.so: compiled from PLANTED_LIBRARY_C, writing `marker` when loaded."""
    source, library = folder / "planted.c", folder / "planted.so"
    source.write_text(PLANTED_LIBRARY_C, encoding="utf-8")
    subprocess.run(
        ["cc", "-shared", "-fPIC", f'-DMARKER_PATH="{marker}"', "-o", str(library), str(source)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    return library


def with_model_identifier(xml: bytes, identifier: str) -> bytes:
    """The description with the Co-Simulation modelIdentifier replaced."""
    old = f'modelIdentifier="{MODEL_IDENTIFIER}"'.encode()
    assert old in xml
    return xml.replace(old, f'modelIdentifier="{identifier}"'.encode())
