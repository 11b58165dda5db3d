"""TOML files read against a declared schema: one table of fields per section, one error style.

A `Section` lists its `Field`s: name, `Kind` (the TOML type and the rules it states), default,
range (a `quadcosim.limits.Limit` or a `Count`) or choices, and meaning. `TomlTable.read` checks
a table against it: unknown keys are refused with a did-you-mean, a missing required key, a
wrong type, a value out of range or not among the choices is one error. Every message is one
line naming the file, the key (dotted from the top of the file, e.g. ``disturbance[1].std_n``)
and the value, in one of these forms::

    FILE: KEY RULE, got VALUE                 e.g. "duration_s must be > 0, got -3.0"
    FILE: KEY is required but missing
    FILE: unknown key KEY = VALUE (did you mean 'NAME'? known keys: A, B, ...)

The error class is the caller's (ScenarioError, CampaignError, or InputError itself), so the
command line ends with exit code 2. `read_toml` finds a shipped file by bare name or a file by
path, refusing what is not a regular file of at most MAX_TOML_BYTES, and parses it.
"""

from __future__ import annotations

import difflib
import math
import os
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any, NoReturn, Protocol

from quadcosim.errors import InputError
from quadcosim.small_file import read_small_file

MAX_TOML_BYTES = 1 << 20
"""A scenario or campaign file is at most 1 MiB (the shipped ones are under 2 KiB)."""
CLOSE_MATCH_CUTOFF = 0.6
"""difflib's similarity ratio from which an unknown name is offered as a did-you-mean."""


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()
"""The default of a field the file must give."""


def is_number(value: object) -> bool:
    """A finite TOML int or float (booleans are not numbers here)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_vector3(value: object) -> bool:
    return isinstance(value, list | tuple) and len(value) == 3 and all(map(is_number, value))


def _is_numbers(value: object) -> bool:
    return isinstance(value, list | tuple) and all(map(is_number, value))


def _is_names(value: object) -> bool:
    return (
        isinstance(value, list | tuple)
        and bool(value)
        and all(isinstance(v, str) and v for v in value)
    )


def _floats(value: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in value)


@dataclass(frozen=True)
class Kind:
    """A TOML value type: its name (for the docs), the checks a value passes in order, each with
    the rule its error states, and how a value that passes converts."""

    name: str
    checks: tuple[tuple[str, Callable[[Any], bool]], ...]
    convert: Callable[[Any], Any] = lambda value: value

    def broken_rule(self, value: object) -> str | None:
        """The rule of the first check `value` fails, None when it passes them all."""
        return next((rule for rule, passes in self.checks if not passes(value)), None)


NUMBER = Kind("number", (("must be a finite number", is_number),), float)
INTEGER = Kind("integer", (("must be an integer", _is_integer),))
STRING = Kind("string", (("must be a string", lambda v: isinstance(v, str)),))
BOOLEAN = Kind("boolean", (("must be true or false", lambda v: isinstance(v, bool)),))
VECTOR3 = Kind("3 numbers", (("must be a list of 3 finite numbers", _is_vector3),), _floats)
NUMBER_OR_VECTOR3 = Kind(
    "a number or 3",
    (
        ("must be a finite number", lambda v: isinstance(v, list) or is_number(v)),
        ("must be a list of 3 finite numbers", lambda v: not isinstance(v, list) or _is_vector3(v)),
    ),
    lambda v: _floats(v) if isinstance(v, list) else float(v),
)
NUMBERS = Kind("list of numbers", (("must be a list of finite numbers", _is_numbers),), _floats)
NAMES = Kind(
    "list of names",
    (
        ("must be a non-empty list of names", _is_names),
        ("must not name anything twice", lambda v: len(set(v)) == len(v)),
    ),
    tuple,
)
TABLE = Kind("table", (("must be a table", lambda v: isinstance(v, Mapping)),))
"""A sub-table: read() gives it as a TomlTable."""
TABLES = Kind(
    "array of tables",
    (
        (
            "must be an array of tables",
            lambda v: isinstance(v, list) and all(isinstance(t, Mapping) for t in v),
        ),
    ),
)
"""An array of tables ([[name]]): read() gives a list of TomlTables."""


class Range(Protocol):
    """A valid range (quadcosim.limits.Limit, Count): the rule a number breaks, None within."""

    def violation(self, value: float) -> str | None: ...


@dataclass(frozen=True)
class Count:
    """A whole number low <= n (<= high, None: no upper bound)."""

    low: int
    high: int | None = None

    def violation(self, value: float) -> str | None:
        if self.high is None:
            return None if value >= self.low else f"must be an integer >= {self.low}"
        return None if self.low <= value <= self.high else f"must be in [{self.low}, {self.high}]"


class _Broken(Exception):
    """A value breaks a field's rule; `shown` is the value the message quotes."""

    def __init__(self, rule: str, shown: object) -> None:
        super().__init__(rule)
        self.rule, self.shown = rule, shown


@dataclass(frozen=True)
class Field:
    """One key of a section: its TOML type, default (REQUIRED: the file must give it), valid
    range (each component of a vector) or choices (each name of a list), and meaning."""

    name: str
    kind: Kind
    default: Any = REQUIRED
    limit: Range | None = None
    choices: tuple[str, ...] = ()
    doc: str = ""

    def parse(self, value: object) -> Any:
        """`value` converted; _Broken when it breaks one of the field's rules."""
        if self.choices and self.kind is not NAMES:  # one of the choices, whatever else it is
            if value in self.choices:
                return value
            raise _Broken(f"must be one of {', '.join(self.choices)}", value)
        if (rule := self.kind.broken_rule(value)) is not None:
            raise _Broken(rule, value)
        converted = self.kind.convert(value)
        if self.choices and (wrong := [n for n in converted if n not in self.choices]):
            raise _Broken(f"must name {', '.join(self.choices)}", wrong[0])
        if self.limit is not None:
            vector = isinstance(converted, tuple)
            for number in converted if vector else (converted,):
                if (rule := self.limit.violation(number)) is not None:
                    raise _Broken(rule, value if vector else converted)  # a vector as written
        return converted

    def problem(self, value: object) -> str | None:
        """The rule `value` breaks ("must be > 0"), None when the field accepts it."""
        try:
            self.parse(value)
        except _Broken as broken:
            return broken.rule
        return None


@dataclass(frozen=True)
class Section:
    """The fields of one TOML table, in the order they are read (and documented)."""

    fields: tuple[Field, ...]

    def __post_init__(self) -> None:
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"a section names a field twice: {self.names}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    def __getitem__(self, name: str) -> Field:
        for field in self.fields:
            if field.name == name:
                return field
        raise KeyError(name)

    def __add__(self, other: Section) -> Section:
        return Section(self.fields + other.fields)


def limits_of(sections: Mapping[str, Iterable[Section]]) -> dict[str, Range]:
    """Dotted key ("trajectory.center_m") -> range, over the sections at each path ("" the
    top); a key in several sections (the kinds of one table) must have one range."""
    limits: dict[str, Range] = {}
    for path, group in sections.items():
        for field in (f for section in group for f in section.fields if f.limit is not None):
            key = f"{path}.{field.name}" if path else field.name
            if limits.setdefault(key, field.limit) != field.limit:
                raise ValueError(f"{key} has two ranges: {limits[key]} and {field.limit}")
    return limits


def known_names(name: str, known: Iterable[str]) -> str:
    """What follows an unknown name: "did you mean 'x'? known keys: a, b" (the question only
    when a known name is close, case aside)."""
    known = tuple(known)
    folded = {k.casefold(): k for k in known}
    close = difflib.get_close_matches(name.casefold(), folded, n=1, cutoff=CLOSE_MATCH_CUTOFF)
    hint = f"did you mean {folded[close[0]]!r}? " if close else ""
    return f"{hint}known keys: {', '.join(known)}"


class TomlTable:
    """One table of a TOML file, read against a Section; errors (of class `error`) name the
    file (`source`), the dotted key (`path` is the table's own) and the value."""

    def __init__(
        self,
        data: Mapping[str, Any],
        source: str,
        path: str = "",
        error: type[InputError] = InputError,
    ) -> None:
        self.data, self.source, self.path, self.error = data, source, path, error

    def key(self, name: str) -> str:
        """The dotted key of `name` in this table."""
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, rule: str, value: object) -> NoReturn:
        """Raise "FILE: KEY RULE, got VALUE"."""
        raise self.error(f"{self.source}: {self.key(name)} {rule}, got {value!r}")

    def allow(self, names: Iterable[str]) -> None:
        """Refuse a key not in `names`, offering the closest known one."""
        names = tuple(names)
        for name, value in self.data.items():
            if name not in names:
                raise self.error(
                    f"{self.source}: unknown key {self.key(name)} = {value!r} "
                    f"({known_names(name, names)})"
                )

    def get(self, field: Field) -> Any:
        """The field's value, checked and converted (a TABLE a TomlTable, TABLES a list of
        them), or its default when the table does not give it."""
        if field.name not in self.data:
            if field.default is REQUIRED:
                raise self.error(f"{self.source}: {self.key(field.name)} is required but missing")
            return field.default
        value, key = self.data[field.name], self.key(field.name)
        if field.kind is TABLES:
            if (rule := TABLES.broken_rule(value)) is not None:
                self.fail(field.name, f"{rule} ([[{key}]])", value)
            return [self._sub(table, f"{key}[{i}]") for i, table in enumerate(value)]
        try:
            parsed = field.parse(value)
        except _Broken as broken:
            self.fail(field.name, broken.rule, broken.shown)
        return self._sub(parsed, key) if field.kind is TABLE else parsed

    def read(self, section: Section) -> dict[str, Any]:
        """Every field of `section` by name (unknown keys refused first)."""
        self.allow(section.names)
        return {field.name: self.get(field) for field in section.fields}

    def variant(self, kinds: Mapping[str, Section], key: str = "kind") -> tuple[str, dict]:
        """A table whose `key` chooses its section: (the choice, read() of that section)."""
        kind = self.get(Field(key, STRING, choices=tuple(kinds)))
        return kind, self.read(Section((Field(key, STRING),)) + kinds[kind])

    def exclusive(self, first: str, second: str) -> None:
        """Refuse `second` given together with `first`."""
        if first in self.data and second in self.data:
            self.fail(second, f"cannot be given together with {first}", self.data[second])

    def build(self, factory: Callable[..., Any], **kwargs: Any) -> Any:
        """factory(**kwargs), its ValueError ("<field> must ...") re-raised naming file and key."""
        try:
            return factory(**kwargs)
        except self.error:
            raise
        except ValueError as exc:
            message = str(exc).removeprefix("VehicleParams.")
            raise self.error(f"{self.source}: {self.key(message)}") from None

    def _sub(self, data: Mapping[str, Any], path: str) -> TomlTable:
        return TomlTable(data, self.source, path, self.error)


# ------------------------------------------------------------------------------- files


def is_toml_path(text: str) -> bool:
    """Whether a name the user typed is a path (a separator or a .toml suffix), not a bare name."""
    return "/" in text or os.sep in text or text.endswith(".toml")


def shipped_names(folder: Traversable) -> tuple[str, ...]:
    """The bare names of the .toml files shipped in `folder`, sorted."""
    files = folder.iterdir()
    return tuple(sorted(f.name.removesuffix(".toml") for f in files if f.name.endswith(".toml")))


def read_toml(
    name_or_path: str | os.PathLike[str], shipped: Traversable, what: str, error: type[InputError]
) -> tuple[str, str, str]:
    """(source, name, text) of a shipped `what` file by bare name, or of a file by path (or
    PathLike): source names it in messages, name is its stem; problems raise `error`."""
    text = os.fspath(name_or_path)
    if isinstance(name_or_path, os.PathLike) or is_toml_path(text):
        source, name, data = (
            text,
            Path(text).stem,
            read_small_file(Path(text), MAX_TOML_BYTES, what, "a .toml file", error),
        )
    else:
        resource = shipped.joinpath(f"{text}.toml")
        if not text or not resource.is_file():
            names = shipped_names(shipped)
            close = difflib.get_close_matches(text, names, n=1, cutoff=CLOSE_MATCH_CUTOFF)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise error(
                f"unknown {what} {text!r}: expected one of {', '.join(names)} "
                f"or a path to a .toml file{hint}"
            )
        source, name, data = str(resource), text, resource.read_bytes()
    try:
        return source, name, data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{source}: not UTF-8 ({exc.reason} at byte {exc.start})") from None


def parse_toml(text: str, source: str, error: type[InputError]) -> dict[str, Any]:
    """The TOML document of `text`; a syntax error raises `error` naming `source` and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: invalid TOML: nested too deeply") from None
