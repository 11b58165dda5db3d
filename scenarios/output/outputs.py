"""A run's files: result.json (docs/experiments.md, "Files of a run") and trajectory.csv (one row
per control step).

result.json keys, always all of them, in this order: scenario, controller, transport, metrics
(every name of METRIC_NAMES), version, seed, status (completed | aborted | diverged |
interrupted, or running while the flight is under way), message (one line: how it ended, with the
step and the value), events (what the flight reported, in order: {kind, step, t_s, message}),
duration_s, steps. NaN ("not applicable", e.g. the MPC solve time of the
PID) is written as JSON null, so the file is standard JSON.

trajectory.csv: a header row of TRAJECTORY_COLUMNS (units in the names, `_n_m` is N·m), then one
row per completed control step k at t_k = k·Ts: the measured state at t_k, the reference at t_k,
the command and wind force applied over [t_k, t_k+1) and the controller diagnostics. World frame
z up, ZYX Euler angles, body rates about body x, y, z (FLU). `mpc_triggered` is 0 or 1; columns
that do not apply to a controller (alpha and the gains of the MPC) hold `nan`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quadcosim.scenarios.flight.flight_record import RECORD_FIELDS, FlightRecord
from quadcosim.scenarios.flight.metrics import METRIC_NAMES

RESULT_KEYS = (
    "scenario",
    "controller",
    "transport",
    "metrics",
    "version",
    "seed",
    "status",
    "message",
    "events",
    "duration_s",
    "steps",
    "plant",
    "timing",
)
"""The keys of result.json and of each summary.json run, in this order."""
LATER_RESULT_KEYS = ("plant", "timing")
"""RESULT_KEYS a result.json written before them lacks: read back as None."""

RESULT_FILE, TRAJECTORY_FILE = "result.json", "trajectory.csv"
FLOAT_FORMAT = "%.10g"

CSV_FORMATS = tuple(
    "%d" if field.dtype is bool else FLOAT_FORMAT
    for field in RECORD_FIELDS
    for _ in field.csv_columns
)
"""How each column is written: a bool as 0 or 1, a float with FLOAT_FORMAT."""

TRAJECTORY_COLUMNS = tuple(name for field in RECORD_FIELDS for name in field.csv_columns)
"""The header of trajectory.csv: each FlightRecord field's columns (flight.RECORD_FIELDS)."""


def _file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_FILE_MODE = _file_mode()
NOT_FINITE = {math.inf: "inf", -math.inf: "-inf"}
"""How a number that is not finite is written: a string, never null (docs/metrics.md)."""


def json_safe(value: Any) -> Any:
    """`value` as strict JSON can hold it, recursively: NaN ("not applicable") becomes None,
    ±inf ("not finite") the string "inf" / "-inf", numpy scalars Python ones."""
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(item) for item in value]
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return None
        return float(value) if math.isfinite(value) else NOT_FINITE[float(value)]
    if isinstance(value, np.integer | np.bool_):
        return value.item()
    return value


def json_text(data: Any) -> str:
    """`data` as strict JSON (NaN -> null), indented, with a final newline."""
    return json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"


def write_json(data: Any, path: Path) -> Path:
    """Write `data` as strict JSON (NaN -> null), indented, UTF-8, atomically; returns the path."""
    return write_atomically(Path(path), lambda tmp: tmp.write_text(json_text(data), "utf-8"))


def write_atomically(target: Path, writer: Callable[[Path], None]) -> Path:
    """writer(tmp) writes a temporary file beside target, which then replaces target (with the
    permissions a plain open() would give it, not mkstemp's private 0600)."""
    handle, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(handle)
    tmp = Path(name)
    try:
        writer(tmp)
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def result_document(
    *,
    scenario: str,
    controller: str,
    transport: str,
    metrics: dict[str, float],
    version: str,
    seed: int,
    status: str,
    message: str,
    duration_s: float,
    steps: int,
    plant: dict[str, Any],
    timing: dict[str, Any],
    events: tuple[dict[str, Any], ...] | list[dict[str, Any]] = (),
) -> dict[str, Any]:
    """The result.json object with RESULT_KEYS in order; metrics in METRIC_NAMES order; plant:
    the FMU flown (flown_plant.plant_identity); timing: the flight computer's block
    (docs/scheduling.md)."""
    missing = [name for name in METRIC_NAMES if name not in metrics]
    if missing:
        raise ValueError(f"metrics is missing {', '.join(missing)}")
    return {
        "scenario": scenario,
        "controller": controller,
        "transport": transport,
        "metrics": {name: float(metrics[name]) for name in METRIC_NAMES},
        "version": version,
        "seed": int(seed),
        "status": status,
        "message": message,
        "events": [dict(event) for event in events],
        "duration_s": float(duration_s),
        "steps": int(steps),
        "plant": dict(plant),
        "timing": dict(timing),
    }


def run_document(result: Any) -> dict[str, Any]:
    """The result.json object of a flight's RunResult (RESULT_KEYS are its attributes)."""
    return result_document(**{key: getattr(result, key) for key in RESULT_KEYS})


def read_result_json(path: Path) -> dict[str, Any]:
    """A result.json back as a dict (null metrics become NaN); ValueError if keys are missing
    (but LATER_RESULT_KEYS)."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    for key in LATER_RESULT_KEYS:
        data.setdefault(key, None)
    missing = [key for key in RESULT_KEYS if key not in data]
    if missing:
        raise ValueError(f"{path}: missing keys {', '.join(missing)}")
    data["metrics"] = {k: _number(v) for k, v in data["metrics"].items()}
    return data


def _number(value: Any) -> float:
    """A metric as read back: null is NaN (not applicable), "inf"/"-inf" infinite."""
    if value is None:
        return math.nan
    return float(value)


def trajectory_table(record: FlightRecord) -> np.ndarray:
    """The record's completed steps as a (N, len(TRAJECTORY_COLUMNS)) float array."""
    n = record.completed_steps
    parts = [
        np.asarray(getattr(record, field.name)[:n], dtype=float).reshape(n, field.width)
        for field in RECORD_FIELDS
    ]
    return np.hstack(parts) if parts else np.empty((n, 0))


def write_trajectory_csv(record: FlightRecord, path: Path) -> Path:
    """Write trajectory.csv (header TRAJECTORY_COLUMNS, one row per completed step)."""
    row_format = ",".join(CSV_FORMATS)
    # one formatted string, as np.savetxt would write it row by row (2x faster)
    lines = [",".join(TRAJECTORY_COLUMNS)]
    lines += [row_format % tuple(row) for row in trajectory_table(record).tolist()]
    text = "\n".join(lines) + "\n"
    write_atomically(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return path


def read_trajectory_csv(path: Path) -> FlightRecord:
    """A trajectory.csv back as a FlightRecord (message "read from <path>", wall_s 0).

    Raises ValueError naming the file if the header is not TRAJECTORY_COLUMNS.
    """
    path = Path(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    header = tuple(lines[0].strip().split(",")) if lines else ()
    if header != TRAJECTORY_COLUMNS:
        unexpected = [name for name in header if name not in TRAJECTORY_COLUMNS]
        raise ValueError(
            f"{path}: header is not a quadcosim trajectory "
            f"(unexpected columns {unexpected or 'none'}, "
            f"{len(header)} columns, expected {len(TRAJECTORY_COLUMNS)})"
        )
    rows = [line for line in lines[1:] if line.strip()]
    table = (
        np.loadtxt(rows, delimiter=",", ndmin=2) if rows else np.empty((0, len(TRAJECTORY_COLUMNS)))
    )
    record = FlightRecord(len(table))
    column = 0
    for field in RECORD_FIELDS:
        block = table[:, column : column + field.width]
        column += field.width
        target = getattr(record, field.name)
        values = block.reshape(target.shape)
        target[...] = values != 0.0 if field.dtype is bool else values
    record.completed_steps, record.message = len(table), f"read from {path}"
    return record
