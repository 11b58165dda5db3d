"""Fuzzing the FMU boundary: our real FMUs (FMI 2.0 and 3.0) with their zip members dropped,
replaced, duplicated or added under hostile names, their modelDescription.xml mutated (attribute
values, lines removed, bytes inserted, truncated, entities), or the archive's own bytes damaged.

Every outcome of opening one as a Plant is either an open plant or a one-line InputError naming
the FMU (the interface check's, the archive's or PlantLoadError) — never another exception —
and after either the working directory is unchanged and the temporary folder empty. Hypothesis
runs derandomized (the same examples every run), without a database.
"""

from __future__ import annotations

import itertools
import os
import warnings
import zipfile
from pathlib import Path

from hostile_fmu import DESCRIPTION
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadcosim.errors import InputError
from quadcosim.fmu.plant import Plant

SETTINGS = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
HOSTILE_NAMES = [
    "../evil.so",
    "binaries/linux64/../../../evil.so",
    "/tmp/evil.so",
    "C:/evil.so",
    "binaries\\linux64\\Quadrotor.so",
    "binaries/linux64/",
    "binaries/linux64/Quadrotor.so/",
    "modelDescription.xml/x",
    "resources",
    "resources/",
    ".",
    "./modelDescription.xml",
    "é/ü.txt",
]
HOSTILE_VALUES = [
    "../../../../tmp/evil",
    "Quadrotor/../Quadrotor",
    "/usr/lib/x86_64-linux-gnu/libc",
    "Quadrotor",
    "Other",
    "",
    "Q" * 300,
    "1.0",
    "2.0",
    "3.0",
    "{00000000-0000-0000-0000-000000000000}",
    "-1",
    "4294967296",
    "1e309",
    "nan",
    "output",
    "parameter",
    "local",
    "&amp;",
    "\u00e9",
]
ATTRIBUTES = [
    b"modelIdentifier",
    b"fmiVersion",
    b"guid",
    b"instantiationToken",
    b"valueReference",
    b"causality",
    b"variability",
    b"name",
    b"start",
    b"initial",
]
ENTITIES = b'<!DOCTYPE m [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]>\n'
XXE = b'<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'

xml_edits = st.one_of(
    st.tuples(
        st.just("attribute"),
        st.sampled_from(ATTRIBUTES),
        st.integers(0, 200),
        st.one_of(st.sampled_from(HOSTILE_VALUES), st.text(max_size=12)),
    ),
    st.tuples(st.just("drop-line"), st.integers(0, 10_000)),
    st.tuples(st.just("insert"), st.integers(0, 1 << 20), st.binary(min_size=1, max_size=16)),
    st.tuples(st.just("truncate"), st.integers(0, 1 << 20)),
    st.tuples(st.just("prolog"), st.sampled_from([ENTITIES, XXE, b"\xef\xbb\xbf", b"\x00"])),
)
member_edits = st.one_of(
    st.tuples(st.just("drop"), st.integers(0, 100)),
    st.tuples(st.just("replace"), st.integers(0, 100), st.binary(max_size=64)),
    st.tuples(st.just("duplicate"), st.integers(0, 100)),
    st.tuples(st.just("binary"), st.binary(max_size=64)),
    st.tuples(
        st.just("add"),
        st.one_of(st.sampled_from(HOSTILE_NAMES), st.text(min_size=1, max_size=20)),
        st.binary(max_size=64),
    ),
)
archive_damage = st.one_of(
    st.none(),
    st.tuples(st.just("flip"), st.integers(0, 1 << 20), st.integers(1, 255)),
    st.tuples(st.just("cut"), st.integers(0, 1 << 20)),
)


def _edit_xml(xml: bytes, edit: tuple) -> bytes:
    kind, *arguments = edit
    if kind == "attribute":
        attribute, occurrence, value = arguments
        starts = [i for i in _find_all(xml, b" " + attribute + b'="')]
        if not starts:
            return xml
        start = starts[occurrence % len(starts)] + len(attribute) + 3
        end = xml.find(b'"', start) % (len(xml) + 1)  # the value's end, or the text's
        return xml[:start] + value.encode("utf-8").replace(b'"', b"&quot;") + xml[end:]
    if kind == "drop-line":
        lines = xml.splitlines(keepends=True)
        if lines:
            del lines[arguments[0] % len(lines)]
        return b"".join(lines)
    if kind == "insert":
        at = arguments[0] % (len(xml) + 1)
        return xml[:at] + arguments[1] + xml[at:]
    if kind == "truncate":
        return xml[: arguments[0] % (len(xml) + 1)]
    declaration_end = xml.find(b"?>") + 3 if b"?>" in xml else 0
    return xml[:declaration_end] + arguments[0] + xml[declaration_end:]


def _find_all(data: bytes, needle: bytes):
    at = data.find(needle)
    while at >= 0:
        yield at
        at = data.find(needle, at + 1)


def _mutant(source: Path, target: Path, members: list, xml: list, damage) -> Path:
    with zipfile.ZipFile(source) as original:
        entries = [(item.filename, original.read(item)) for item in original.infolist()]
    for edit in members:
        kind, *arguments = edit
        index = arguments[0] % len(entries) if entries and kind not in ("add", "binary") else 0
        if kind == "drop" and entries:
            del entries[index]
        elif kind == "replace" and entries:
            entries[index] = (entries[index][0], arguments[1])
        elif kind == "duplicate" and entries:
            entries.append(entries[index])
        elif kind == "add":
            entries.append((arguments[0], arguments[1]))
        elif kind == "binary":  # this machine's library replaced
            entries = [(n, arguments[0] if n.startswith("binaries/") else d) for n, d in entries]
    entries = [(name, _apply(data, xml) if name == DESCRIPTION else data) for name, data in entries]
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as copy, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a duplicate name, on purpose
        for name, data in entries:
            copy.writestr(zipfile.ZipInfo(name), data)
    if damage is not None:
        data = bytearray(target.read_bytes())
        at = damage[1] % len(data)
        if damage[0] == "flip":
            data[at] ^= damage[2]
        else:
            del data[at:]
        target.write_bytes(bytes(data))
    return target


def _apply(xml: bytes, edits: list) -> bytes:
    for edit in edits:
        xml = _edit_xml(xml, edit)
    return xml


def test_a_mutated_fmu_opens_or_is_one_clear_error(
    fmu_path: Path, fmu3_path: Path, tmp_path: Path, private_tmp: Path
) -> None:
    names = itertools.count()
    outcomes: dict[str, int] = {}

    @SETTINGS
    @given(
        version=st.sampled_from([2, 3]),
        members=st.lists(member_edits, max_size=3),
        xml=st.lists(xml_edits, max_size=3),
        damage=archive_damage,
    )
    def opens_or_refuses(version: int, members: list, xml: list, damage) -> None:
        source = fmu_path if version == 2 else fmu3_path
        mutant = _mutant(source, tmp_path / f"Mutant{next(names)}.fmu", members, xml, damage)
        cwd = os.getcwd()
        try:
            Plant(fmu_path=mutant).open().close()
            outcomes["opened"] = outcomes.get("opened", 0) + 1
        except InputError as error:
            message = str(error)
            assert "\n" not in message and str(mutant) in message, message
            kind = type(error).__name__
            outcomes[kind] = outcomes.get(kind, 0) + 1
        assert os.getcwd() == cwd
        assert list(private_tmp.iterdir()) == []
        mutant.unlink()

    opens_or_refuses()
    # Both outcomes were reached, and refusals of more than one kind: the fuzzing got past the
    # first check as well as being refused by it.
    assert outcomes.get("opened", 0) > 0 and len(outcomes) >= 3, outcomes
