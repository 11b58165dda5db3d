"""flights.parquet: whole part files, read back as one table, broken parts named."""

import math

import pyarrow.parquet as pq
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, FlightTable, read_table, row_schema
from quadcosim.scenarios.flight.metrics import METRIC_NAMES

FACTORS = ("plant.mass_scale", "link.delay_steps")


def row(i: int) -> dict:
    return {
        "key": f"k{i}",
        "scenario": "figure8",
        "controller": "pid",
        "sample": i,
        "seed": i,
        "plant.mass_scale": 1.0 + i / 100,
        "link.delay_steps": float(i % 3),
        "status": "completed",
        "message": "",
        **{name: float(i) for name in METRIC_NAMES},
        "worker": "here",
    }


def test_rows_come_back_in_parts_of_flush_rows(tmp_path) -> None:
    table = FlightTable(tmp_path, row_schema(FACTORS), flush_rows=4, flush_s=1e9)
    for i in range(10):
        table.append([row(i)])
    parts = sorted((tmp_path / TABLE_FOLDER).glob("part-*.parquet"))
    assert [pq.read_metadata(p).num_rows for p in parts] == [4, 4]
    table.flush()
    stored = read_table(tmp_path)
    assert sorted(stored.column("sample").to_pylist()) == list(range(10))
    assert table.stored_keys() == {f"k{i}" for i in range(10)}
    assert stored.schema.field("link.delay_steps").type == "double"


def test_an_empty_folder_has_no_rows(tmp_path) -> None:
    assert read_table(tmp_path).num_rows == 0
    assert FlightTable(tmp_path, row_schema(())).stored_keys() == set()


def test_a_part_being_written_is_not_read(tmp_path) -> None:
    table = FlightTable(tmp_path, row_schema(FACTORS))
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
    table = FlightTable(tmp_path, row_schema(FACTORS))
    failed = {**row(0), "status": "failed", **{name: math.nan for name in METRIC_NAMES}}
    table.append([failed])
    table.flush()
    assert math.isnan(read_table(tmp_path).column("rmse_m")[0].as_py())
