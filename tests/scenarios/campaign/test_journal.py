"""flights.parquet: whole part files, read back as one table, broken parts named."""

import hashlib
import math
import re

import pyarrow.parquet as pq
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, FlightTable, read_table
from quadcosim.scenarios.campaign.rows import row_columns
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.timing.task_stats import DEPLOYMENT_METRICS

FACTORS = ("plant.mass_scale", "link.delay_steps")


def key(i: int) -> str:
    return hashlib.sha256(str(i).encode()).hexdigest()


def row(i: int) -> dict:
    return {
        "key": key(i),
        "scenario": "figure8",
        "controller": "pid",
        "sample": i,
        "seed": i,
        "plant.mass_scale": 1.0 + i / 100,
        "link.delay_steps": float(i % 3),
        "status": "completed",
        "message": "",
        **{name: i / 10 for name in (*METRIC_NAMES, *DEPLOYMENT_METRICS)},
        "worker": "here",
    }


def test_rows_come_back_in_parts_of_flush_rows(tmp_path) -> None:
    table = FlightTable(tmp_path, row_columns(FACTORS), flush_rows=4, flush_s=1e9)
    for i in range(10):
        table.append([row(i)])
    parts = sorted((tmp_path / TABLE_FOLDER).glob("part-*.parquet"))
    assert [pq.read_metadata(p).num_rows for p in parts] == [4, 4]
    table.flush()
    stored = read_table(tmp_path)
    assert sorted(stored.column("sample").to_pylist()) == list(range(10))
    assert set(stored.column("key").to_pylist()) == {key(i) for i in range(10)}
    assert stored.schema.field("link.delay_steps").type == "double"
    assert read_table(tmp_path, row_columns(FACTORS)).equals(stored)


def test_an_empty_folder_has_no_rows(tmp_path) -> None:
    assert read_table(tmp_path).num_rows == 0
    assert read_table(tmp_path, row_columns(FACTORS)).column_names[5:7] == list(FACTORS)


def test_a_part_being_written_is_not_read(tmp_path) -> None:
    table = FlightTable(tmp_path, row_columns(FACTORS))
    table.append([row(1)])
    table.flush()
    (tmp_path / TABLE_FOLDER / ".part-0002.parquet.tmp").write_bytes(b"half a file")
    assert read_table(tmp_path).num_rows == 1


def test_a_broken_part_is_named(tmp_path) -> None:
    folder = tmp_path / TABLE_FOLDER
    folder.mkdir()
    (folder / "part-0001.parquet").write_bytes(b"not parquet")
    with pytest.raises(InputError, match="part-0001.parquet"):
        read_table(tmp_path)


def test_nan_metrics_are_stored_as_nan(tmp_path) -> None:
    table = FlightTable(tmp_path, row_columns(FACTORS))
    failed = {
        **row(0),
        "status": "failed",
        **{name: math.nan for name in (*METRIC_NAMES, *DEPLOYMENT_METRICS)},
    }
    table.append([failed])
    table.flush()
    assert math.isnan(read_table(tmp_path).column("rmse_m")[0].as_py())


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"rmse_m": -0.5}, "row 1: rmse_m = -0.5: must be >= 0"),
        ({"mpc_trigger_rate": 1.5}, "row 1: mpc_trigger_rate = 1.5: must be <= 1"),
        ({"plant.mass_scale": math.nan}, "row 1: plant.mass_scale = nan: must be a finite"),
        ({"link.delay_steps": 1.5}, "row 1: link.delay_steps = 1.5: must be a whole number"),
        ({"status": "flown"}, "row 1: status = 'flown': must be one of completed, aborted,"),
        ({"controller": "lqr"}, "row 1: controller = 'lqr': must be one of pid, mpc"),
        ({"sample": -1}, "row 1: sample = -1: must be >= 0"),
        ({"key": "k1"}, "row 1: key = 'k1': must match the regular expression"),
        ({"message": None}, "row 1: message is missing (null)"),
        ({"key": key(0)}, "row 1: flight key stored twice"),
    ],
)
def test_a_row_with_an_impossible_value_is_named(tmp_path, change, words) -> None:
    table = FlightTable(tmp_path, row_columns(FACTORS))
    table.append([row(0), {**row(1), **change}])
    table.flush()
    with pytest.raises(InputError, match="part-.*parquet: " + re.escape(words)):
        read_table(tmp_path)
