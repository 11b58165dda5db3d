"""What the analysis reads from a campaign folder: DIR/campaign.json and DIR/flights.parquet.

campaign.json is what `campaign run` was asked (runner.campaign_document); flights.parquet is
the results table (journal.py, read with journal.read_table). Both raise InputError naming the
file when the folder is not a campaign's.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, read_table

CAMPAIGN_FILE = "campaign.json"


def read_flights(directory: Path) -> pa.Table:
    """DIR/flights.parquet (a dataset folder of part files) as one pyarrow Table."""
    path = Path(directory) / TABLE_FOLDER
    if not path.exists():
        raise InputError(f"no flights table {path}: fly the campaign first (campaign run)")
    return read_table(directory)


def read_campaign(directory: Path) -> dict[str, Any]:
    """DIR/campaign.json as a dict."""
    path = Path(directory) / CAMPAIGN_FILE
    try:
        return json.loads(path.read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"no campaign file {path}: not a campaign folder") from None
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON ({error})") from None
