"""Flight computers by name or file: the shipped targets' figures, read by one typed loader.

A target file (timing/flight_computers/NAME.toml, or any path to a .toml file) holds a
description, the clock [MHz], the source of its figures, and two tables of cycles: [osqp], one
figure per term of a QP solve (cost_model.QP_TERMS), and [kernels], one per fixed-cost piece
(work.KERNEL_NAMES). docs/timing.md, "Target files", shows one. Every figure is required and
> 0; an error names the file and the key. `ideal` is built in (no file): zero compute time.
"""

from __future__ import annotations

import json
import math
import os
from importlib.resources import files

from quadcosim.errors import InputError
from quadcosim.limits import Limit
from quadcosim.timing.cost_model import IDEAL, IDEAL_COMPUTER, FlightComputer, solver_keys
from quadcosim.timing.work import DAQP, KERNEL_NAMES, OSQP, QP_SOLVERS
from quadcosim.toml_schema import (
    NUMBER,
    STRING,
    TABLE,
    Field,
    Section,
    TomlTable,
    is_toml_path,
    parse_toml,
    read_toml,
    shipped_names,
)

SHIPPED_FOLDER = files("quadcosim.timing").joinpath("flight_computers")
"""The shipped target files."""
CYCLES = Limit(0.0, math.inf, "cycles", low_open=True)
CLOCK = Limit(0.0, 1.0e5, "MHz", low_open=True)


class FlightComputerError(InputError):
    """A flight computer name or file that cannot be used; the message names file and key."""


def _cycle_fields(keys: tuple[str, ...], meaning: str) -> Section:
    return Section(tuple(Field(key, NUMBER, limit=CYCLES, doc=meaning) for key in keys))


SOLVER_SECTIONS = {
    solver: _cycle_fields(solver_keys(solver), f"CPU cycles per unit of a {solver} solve's term")
    for solver in QP_SOLVERS
}
KERNEL_SECTION = _cycle_fields(KERNEL_NAMES, "CPU cycles per call")
TOP_SECTION = Section(
    (
        Field("description", STRING, doc="what the target is"),
        Field("clock_mhz", NUMBER, limit=CLOCK, doc="CPU clock [MHz]"),
        Field("source", STRING, doc="where the figures come from"),
        Field("core", STRING, "", doc="the CPU core (informative)"),
        Field("calibration", STRING, "", doc="the calibration run the figures come from"),
        Field(OSQP, TABLE, doc="cycles of an OSQP solve, per term"),
        Field(DAQP, TABLE, None, doc="cycles of a DAQP solve, per term (optional)"),
        Field("kernels", TABLE, doc="cycles of each fixed-cost piece, per call"),
    )
)


def flight_computer_names() -> tuple[str, ...]:
    """Every target name a user may type: `ideal` and the shipped files' names."""
    return (IDEAL, *shipped_names(SHIPPED_FOLDER))


def load_flight_computer(name_or_path: str | os.PathLike[str]) -> FlightComputer:
    """The target of a bare name (`ideal` or a shipped file) or of a path to a .toml file;
    FlightComputerError naming the known targets, or the file and key, otherwise."""
    text = os.fspath(name_or_path)
    if text == IDEAL and not isinstance(name_or_path, os.PathLike):
        return IDEAL_COMPUTER
    if not isinstance(name_or_path, os.PathLike) and not is_toml_path(text):
        if text not in flight_computer_names():
            raise FlightComputerError(
                f"unknown flight computer {text!r}: expected one of "
                f"{', '.join(flight_computer_names())} or a path to a .toml file"
            )
    source, name, body = read_toml(
        name_or_path, SHIPPED_FOLDER, "flight computer", FlightComputerError
    )
    return parse_flight_computer(body, source, name)


def parse_flight_computer(text: str, source: str, name: str) -> FlightComputer:
    """The target a file's text describes (source names it in errors, name is the target's)."""
    if name == IDEAL:
        raise FlightComputerError(f"{source}: the name {IDEAL!r} is the built-in target's")
    top = TomlTable(parse_toml(text, source, FlightComputerError), source, "", FlightComputerError)
    values = top.read(TOP_SECTION)
    qp_cycles = {}
    for solver in QP_SOLVERS:
        if values[solver] is not None:
            figures = values[solver].read(SOLVER_SECTIONS[solver])
            qp_cycles[solver] = tuple(figures[key] for key in solver_keys(solver))
    kernels = values["kernels"].read(KERNEL_SECTION)
    return FlightComputer(
        name=name,
        description=values["description"],
        clock_mhz=values["clock_mhz"],
        source=values["source"],
        qp_cycles=qp_cycles,
        kernel_cycles=tuple(kernels[key] for key in KERNEL_NAMES),
        core=values["core"],
        calibration=values["calibration"],
    )


def flight_computer_toml(target: FlightComputer, header: str = "") -> str:
    """The text of a target file for `target` (what parse_flight_computer reads back), the
    figures written with repr so they read back exactly; `header` lines become comments."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    lines += [
        f"description = {_string(target.description)}",
        f"clock_mhz = {target.clock_mhz!r}",
        f"source = {_string(target.source)}",
        f"core = {_string(target.core)}",
        f"calibration = {_string(target.calibration)}",
    ]
    for solver, figures in target.qp_cycles.items():
        lines += ["", f"[{solver}]  # CPU cycles per unit of each term of a solve (docs/timing.md)"]
        lines += [f"{k} = {v!r}" for k, v in zip(solver_keys(solver), figures, strict=True)]
    lines += ["", "[kernels]  # CPU cycles per call"]
    lines += [f"{k} = {v!r}" for k, v in zip(KERNEL_NAMES, target.kernel_cycles, strict=True)]
    return "\n".join(lines) + "\n"


def _string(value: str) -> str:
    """A TOML basic string (JSON's escapes are TOML's)."""
    return json.dumps(value, ensure_ascii=False)
