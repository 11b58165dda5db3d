"""Reading a campaign folder for the analysis (scenarios/campaign/campaign_folder.py)."""

from __future__ import annotations

import json

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.campaign_folder import read_campaign, read_flights


def test_the_flights_table_is_read_from_its_part_files(tmp_path):
    parts = tmp_path / "flights.parquet"
    parts.mkdir()
    pq.write_table(pa.table({"key": ["a", "b"]}), parts / "part-0000.parquet")
    pq.write_table(pa.table({"key": ["c"]}), parts / "part-0001.parquet")
    assert read_flights(tmp_path).column("key").to_pylist() == ["a", "b", "c"]


def test_a_folder_that_is_not_a_campaign_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no flights table"):
        read_flights(tmp_path)
    with pytest.raises(InputError, match="no campaign file"):
        read_campaign(tmp_path)
    (tmp_path / "campaign.json").write_text("{not json")
    with pytest.raises(InputError, match="campaign.json: not valid JSON"):
        read_campaign(tmp_path)
    (tmp_path / "campaign.json").write_text(json.dumps({"campaign": {}}))
    assert read_campaign(tmp_path) == {"campaign": {}}
