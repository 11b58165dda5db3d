"""A campaign folder read back, checked: DIR/campaign.json and DIR/flights.parquet.

campaign.json is what `campaign run` was asked (runner.campaign_document); flights.parquet is
the results table (journal.py). Both `campaign report` and `campaign run --resume` read a
folder through read_campaign and read_flights, so they agree on what is damaged: a file that
is not what quadcosim wrote is one InputError naming it (and, in the table, the row), never a
statistic over an impossible value or a traceback.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadcosim.errors import InputError
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, joined, read_parts
from quadcosim.scenarios.campaign.row_check import check_unique
from quadcosim.scenarios.campaign.rows import row_columns
from quadcosim.scenarios.campaign.sampling import salib_problem
from quadcosim.scenarios.campaign.spec import CampaignSpec
from quadcosim.small_file import read_small_file

if TYPE_CHECKING:
    import pyarrow as pa

CAMPAIGN_FILE = "campaign.json"
MAX_CAMPAIGN_FILE_BYTES = 16 << 20
"""campaign.json is at most 16 MiB: it holds a campaign file (at most 1 MiB of TOML) and its
SALib problem; a bigger one is not ours, and a device or FIFO is never read."""
TEXT_KEYS = ("version", "source_hash", "started")
"""campaign.json's keys beside "campaign" and "salib_problem": strings."""


def read_campaign(directory: Path) -> dict[str, Any]:
    """DIR/campaign.json as a dict, once its campaign is a valid one (CampaignSpec.from_json,
    checked as a campaign file is), its salib_problem that campaign's and its other keys
    strings; InputError naming the file if not."""
    path = Path(directory) / CAMPAIGN_FILE
    if not path.exists():
        raise InputError(f"no campaign file {path}: not a campaign folder")
    data = read_small_file(path, MAX_CAMPAIGN_FILE_BYTES, "campaign.json", "a JSON file")
    try:
        document = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: not valid JSON ({error})") from None
    except RecursionError:
        raise InputError(f"{path}: not a campaign document (JSON nested too deep)") from None
    if not isinstance(document, dict):
        raise InputError(f"{path}: not a campaign document (a JSON object), got {document!r:.80}")
    try:
        spec = CampaignSpec.from_json(document.get("campaign"))
    except InputError as error:
        raise InputError(f"{path}: campaign: {error}") from None
    problem = salib_problem(spec)
    if document.get("salib_problem") != json.loads(json.dumps(problem)):
        raise InputError(f"{path}: salib_problem is not the problem of its campaign")
    for key in TEXT_KEYS:
        if not isinstance(document.get(key), str):
            raise InputError(f"{path}: {key} must be a string, got {document.get(key)!r:.80}")
    return {**document, "campaign": spec.to_json(), "salib_problem": problem}


def campaign_spec(document: dict[str, Any]) -> CampaignSpec:
    """The campaign of a document read_campaign returned."""
    return CampaignSpec.from_json(document["campaign"])


def read_flights(directory: Path, document: dict[str, Any] | None = None) -> pa.Table:
    """DIR/flights.parquet (a dataset folder of part files) as one pyarrow Table, every part
    checked against the columns of the campaign of `document` (None: read_campaign(DIR)), and
    every flight (key; scenario, controller, grid levels and sample) stored once."""
    directory = Path(directory)
    if not (directory / TABLE_FOLDER).exists():
        raise InputError(
            f"no flights table {directory / TABLE_FOLDER}: fly the campaign first (campaign run)"
        )
    spec = campaign_spec(read_campaign(directory) if document is None else document)
    columns = row_columns([f.key for f in spec.factors], spec.scenarios, spec.controllers)
    parts = read_parts(directory, columns)
    grid = [f.key for f in spec.grid_factors]
    check_unique(parts, ("scenario", "controller", *grid, "sample"), "flight")
    return joined(parts, columns)
