"""The TOML schema helper: fields checked as declared, one message style, files read safely."""

from __future__ import annotations

import math
import os
import re
from importlib.resources import files
from pathlib import Path

import pytest

from quadcosim.errors import InputError
from quadcosim.limits import Limit
from quadcosim.toml_schema import (
    INTEGER,
    MAX_TOML_BYTES,
    NAMES,
    NUMBER,
    NUMBER_OR_VECTOR3,
    STRING,
    TABLE,
    TABLES,
    VECTOR3,
    Count,
    Field,
    Section,
    TomlTable,
    known_names,
    limits_of,
    parse_toml,
    read_toml,
)


class FileError(InputError):
    """The caller's own error class."""


SECTION = Section(
    (
        Field("mass_kg", NUMBER, limit=Limit(0.05, 50.0, "kg")),
        Field("force_n", VECTOR3, (0.0, 0.0, 0.0), Limit(-10.0, 10.0, "N")),
        Field("std_n", NUMBER_OR_VECTOR3, 0.5, Limit(0.0, 1.0, "N")),
        Field("count", INTEGER, 1, Count(1, 9)),
        Field("names", NAMES, ("a",), choices=("a", "b", "c")),
        Field("kind", STRING, "x", choices=("x", "y")),
        Field("note", STRING, ""),
        Field("sub", TABLE, None),
        Field("items", TABLES, ()),
    )
)


def read(data: dict) -> dict:
    return TomlTable(data, "f.toml", "top", FileError).read(SECTION)


def message(data: dict) -> str:
    with pytest.raises(FileError) as caught:
        read(data)
    text = str(caught.value)
    assert text.startswith("f.toml: ") and "\n" not in text
    return text.removeprefix("f.toml: ")


def test_a_valid_table_is_converted_and_defaults_fill_in() -> None:
    values = read({"mass_kg": 2, "std_n": [0.1, 0.2, 0.3], "sub": {"k": 1}, "items": [{}, {}]})
    assert values["mass_kg"] == 2.0 and isinstance(values["mass_kg"], float)
    assert values["std_n"] == (0.1, 0.2, 0.3) and values["force_n"] == (0.0, 0.0, 0.0)
    assert (values["count"], values["names"], values["kind"]) == (1, ("a",), "x")
    assert values["sub"].path == "top.sub" and values["sub"].data == {"k": 1}
    assert [t.path for t in values["items"]] == ["top.items[0]", "top.items[1]"]
    assert values["sub"].error is FileError


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({}, "top.mass_kg is required but missing"),
        ({"mass_kg": True}, "top.mass_kg must be a finite number, got True"),
        ({"mass_kg": "1"}, "top.mass_kg must be a finite number, got '1'"),
        ({"mass_kg": math.inf}, "top.mass_kg must be a finite number, got inf"),
        ({"mass_kg": 0}, "top.mass_kg must be >= 0.05 kg, got 0.0"),  # a number as converted
        ({"mass_kg": 1, "force_n": [1, 2]}, "top.force_n must be a list of 3 finite numbers"),
        ({"mass_kg": 1, "force_n": [0, 11, 0]}, "top.force_n must be <= 10 N, got [0, 11, 0]"),
        ({"mass_kg": 1, "std_n": "x"}, "top.std_n must be a finite number, got 'x'"),
        ({"mass_kg": 1, "std_n": [1, "x", 1]}, "top.std_n must be a list of 3 finite numbers"),
        ({"mass_kg": 1, "std_n": [0.5, -1, 0]}, "top.std_n must be >= 0, got [0.5, -1, 0]"),
        ({"mass_kg": 1, "count": 2.0}, "top.count must be an integer, got 2.0"),
        ({"mass_kg": 1, "count": 10}, "top.count must be in [1, 9], got 10"),
        ({"mass_kg": 1, "names": []}, "top.names must be a non-empty list of names, got []"),
        ({"mass_kg": 1, "names": ["a", "a"]}, "top.names must not name anything twice"),
        ({"mass_kg": 1, "names": ["a", "d"]}, "top.names must name a, b, c, got 'd'"),
        ({"mass_kg": 1, "kind": "z"}, "top.kind must be one of x, y, got 'z'"),
        ({"mass_kg": 1, "kind": 3}, "top.kind must be one of x, y, got 3"),
        ({"mass_kg": 1, "note": 3}, "top.note must be a string, got 3"),
        ({"mass_kg": 1, "sub": 3}, "top.sub must be a table, got 3"),
        ({"mass_kg": 1, "items": {}}, "top.items must be an array of tables ([[top.items]])"),
    ],
)
def test_each_broken_rule_is_one_line_naming_the_key_and_value(data, expected) -> None:
    assert message(data).startswith(expected)


@pytest.mark.parametrize(
    ("name", "hint"),
    [("mass_k", "did you mean 'mass_kg'? "), ("MASS_KG", "did you mean 'mass_kg'? "), ("zz", "")],
)
def test_an_unknown_key_is_refused_with_the_closest_known_one(name, hint) -> None:
    text = message({"mass_kg": 1, name: 2})
    assert text == f"unknown key top.{name} = 2 ({hint}known keys: {', '.join(SECTION.names)})"


def test_known_names_offers_only_a_close_match() -> None:
    assert known_names("seeds", ("seed", "duration_s")).startswith("did you mean 'seed'?")
    assert known_names("wind", ("seed", "duration_s")) == "known keys: seed, duration_s"


def test_problem_is_the_rule_a_value_breaks_outside_a_file() -> None:
    field = SECTION["mass_kg"]
    assert field.problem(1.4) is None
    assert field.problem(100) == "must be <= 50 kg"
    assert field.problem(math.nan) == "must be a finite number"
    assert Count(0).violation(-1) == "must be an integer >= 0"
    with pytest.raises(KeyError):
        SECTION["nothing"]


def test_variant_reads_the_section_its_kind_chooses() -> None:
    kinds = {"a": Section((Field("x", NUMBER, 1.0),)), "b": Section((Field("y", NUMBER),))}
    table = TomlTable({"kind": "a", "x": 2}, "f.toml", "t", FileError)
    assert table.variant(kinds) == ("a", {"kind": "a", "x": 2.0})
    for data, expected in (
        ({}, "t.kind is required but missing"),
        ({"kind": "c"}, "t.kind must be one of a, b, got 'c'"),
        ({"kind": "a", "y": 1}, "unknown key t.y = 1 (known keys: kind, x)"),
        ({"kind": "b"}, "t.y is required but missing"),
    ):
        with pytest.raises(FileError, match=f"^f.toml: {re.escape(expected)}$"):
            TomlTable(data, "f.toml", "t", FileError).variant(kinds)


def test_a_section_names_each_field_once_and_a_key_has_one_range() -> None:
    with pytest.raises(ValueError, match="twice"):
        Section((Field("a", NUMBER), Field("a", STRING)))
    one, other = Limit(0.0, 1.0), Limit(0.0, 2.0)
    same = {
        "t": (Section((Field("x", NUMBER, limit=one),)), Section((Field("x", VECTOR3, limit=one),)))
    }
    assert limits_of(same) == {"t.x": one}
    assert limits_of({"": (Section((Field("x", NUMBER, limit=one),)),)}) == {"x": one}
    clash = {
        "t": (
            Section((Field("x", NUMBER, limit=one),)),
            Section((Field("x", NUMBER, limit=other),)),
        )
    }
    with pytest.raises(ValueError, match="t.x has two ranges"):
        limits_of(clash)


def test_a_factory_value_error_is_re_raised_naming_the_key() -> None:
    def factory(radius_m: float) -> None:
        raise ValueError(f"radius_m must be > 0, got {radius_m!r}")

    table = TomlTable({}, "f.toml", "trajectory", FileError)
    with pytest.raises(FileError, match=r"^f.toml: trajectory.radius_m must be > 0, got -1$"):
        table.build(factory, radius_m=-1)


SHIPPED = files("quadcosim.scenarios")


def test_read_toml_finds_a_shipped_file_by_name_and_a_file_by_path(tmp_path) -> None:
    source, name, text = read_toml("hover", SHIPPED, "scenario", FileError)
    assert name == "hover" and Path(source).name == "hover.toml" and "kind" in text
    path = tmp_path / "mine.toml"
    path.write_text("a = 1\n", encoding="utf-8")
    assert read_toml(path, SHIPPED, "scenario", FileError) == (str(path), "mine", "a = 1\n")
    assert parse_toml("a = 1\n", str(path), FileError) == {"a": 1}


def test_read_toml_refuses_what_is_not_a_small_regular_utf8_file(tmp_path) -> None:
    huge, latin = tmp_path / "huge.toml", tmp_path / "latin.toml"
    huge.write_bytes(b"#" * (MAX_TOML_BYTES + 1))
    latin.write_bytes(b"a = '\xe9'\n")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it would block
    for path, expected in (
        (tmp_path / "none.toml", f"^{tmp_path / 'none.toml'}: no such scenario file$"),
        (fifo, "not a regular file \\(a scenario is a .toml file\\)"),
        (huge, f"{MAX_TOML_BYTES + 1} bytes, more than a scenario file may have"),
        (latin, "not UTF-8"),
    ):
        with pytest.raises(FileError, match=expected):
            read_toml(path, SHIPPED, "scenario", FileError)
    with pytest.raises(FileError, match=r"unknown scenario 'hovr': .* \(did you mean 'hover'\?\)$"):
        read_toml("hovr", SHIPPED, "scenario", FileError)
    with pytest.raises(FileError, match=r"^x.toml: invalid TOML: .*line 1"):
        parse_toml("a = = 1\n", "x.toml", FileError)
