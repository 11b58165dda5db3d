"""A campaign folder read back (scenarios/campaign/campaign_folder.py): a real small campaign's
folder, damaged on purpose, is refused by `campaign report` and `--resume` alike, one line
naming the file (and the row), never a traceback or a statistic over an impossible value.

Longer than 400 lines because every test here damages a copy of the one folder its module
fixture flies: split over two files, pytest-xdist's loadfile would fly it on both workers."""

from __future__ import annotations

import json
import math
import os
import shutil
import threading
import zipfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadcosim import cli
from quadcosim.errors import BAD_INPUT_EXIT_CODE, QuadcosimError
from quadcosim.fmu.build import ensure_fmu
from quadcosim.scenarios.campaign.campaign_folder import (
    CAMPAIGN_FILE,
    MAX_CAMPAIGN_FILE_BYTES,
    read_campaign,
    read_flights,
)
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, FlightTable, part_paths
from quadcosim.scenarios.campaign.rows import row_columns
from quadcosim.scenarios.campaign.runner import CampaignRequest, run_campaign, stored_keys
from quadcosim.scenarios.campaign.spec import load_campaign
from quadcosim.scenarios.output.result_folder import MANIFEST_FILE, ResultFolder
from quadcosim.timing.task_stats import DEPLOYMENT_METRICS

CAMPAIGN = """
[campaign]
scenarios = ["figure8", "pulse-wind"]
controllers = ["pid", "parallel"]
samples = 1
duration_s = 0.5
[factors]
"plant.mass_scale" = { uniform = [0.9, 1.1], relative = true }
"link.delay_steps" = { values = [0, 1] }
"""
FLIGHTS = 16
"""2 scenarios x 2 delay levels x 2 samples x 2 controllers."""


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> tuple[Path, Path]:
    """(campaign file, its folder): 16 flights of 0.5 s in two --until-ci batches, stored again
    as two parts of 8 rows (sample 0, then sample 1) whatever the time-based flushes made."""
    root = tmp_path_factory.mktemp("flown")
    campaign = root / "c.toml"
    campaign.write_text(CAMPAIGN, encoding="utf-8")
    folder = root / "out"
    request = CampaignRequest(campaign, folder, workers=1, report=False,
                              until_ci=("rmse_m", 1e-12), max_samples=2)  # fmt: skip
    assert run_campaign(request).flown == FLIGHTS
    rows = read_flights(folder).sort_by("sample").to_pylist()
    for path in part_paths(folder):
        path.unlink()
    spec = load_campaign(campaign)
    table = FlightTable(folder, row_columns([f.key for f in spec.factors]), flush_rows=8)
    table.append(rows[:8])
    table.append(rows[8:])
    assert [pq.read_metadata(path).num_rows for path in part_paths(folder)] == [8, 8]
    return campaign, folder


def copy_of(flown, tmp_path: Path) -> Path:
    folder = tmp_path / "copy"
    shutil.copytree(flown[1], folder)
    return folder


def edit_part(folder: Path, index: int, edit) -> None:
    """Rewrite part `index` as edit(its table) returns it."""
    path = part_paths(folder)[index]
    pq.write_table(edit(pq.read_table(path)), path)


def set_cell(table: pa.Table, name: str, row: int, value: object) -> pa.Table:
    """The table with one cell replaced (the column becomes a string column when the value
    does not fit its type)."""
    values = table.column(name).to_pylist()
    values[row] = value
    try:
        column = pa.array(values, type=table.column(name).type)
    except (pa.ArrowException, OverflowError, TypeError, ValueError):
        column = pa.array([None if v is None else str(v) for v in values], pa.string())
    return table.set_column(table.column_names.index(name), name, column)


def edit_campaign(folder: Path, edit) -> None:
    path = folder / CAMPAIGN_FILE
    document = json.loads(path.read_text("utf-8"))
    edit(document)
    path.write_text(json.dumps(document), "utf-8")


def report_verdict(folder: Path) -> str | None:
    """What `campaign report` makes of the folder's files: None when it reads them, else the
    project's error (anything else raised is a bug, and fails the test)."""
    try:
        read_flights(folder, read_campaign(folder))
    except QuadcosimError as error:
        return str(error)
    return None


def resume_verdict(campaign: Path, folder: Path) -> str | None:
    """What `campaign run --resume` makes of them, reading as the command does."""
    try:
        with ResultFolder(folder, keep_earlier=True):
            stored_keys(folder, load_campaign(campaign))
    except QuadcosimError as error:
        return str(error)
    return None


DAMAGES = {
    "a negative metric": (
        lambda f: edit_part(f, 1, lambda t: set_cell(t, "rmse_m", 3, -0.25)),
        "row 3: rmse_m = -0.25: must be >= 0",
    ),
    "an unknown status": (
        lambda f: edit_part(f, 0, lambda t: set_cell(t, "status", 2, "flown")),
        "row 2: status = 'flown': must be one of completed, aborted, diverged, failed",
    ),
    "a NaN factor value": (
        lambda f: edit_part(f, 0, lambda t: set_cell(t, "plant.mass_scale", 0, math.nan)),
        "row 0: plant.mass_scale = nan: must be a finite number",
    ),
    "a controller the campaign does not fly": (
        lambda f: edit_part(f, 0, lambda t: set_cell(t, "controller", 1, "mpc")),
        "row 1: controller = 'mpc': must be one of pid, parallel",
    ),
    "a sample as text": (
        lambda f: edit_part(f, 1, lambda t: set_cell(t, "sample", 0, "one")),
        "column 'sample' holds string, not int64",
    ),
    "a dropped column": (
        lambda f: edit_part(f, 1, lambda t: t.drop_columns(["status"])),
        "no column 'status'",
    ),
    "a row stored twice": (
        lambda f: edit_part(f, 1, lambda t: pa.concat_tables([t, t.slice(2, 1)])),
        "row 8: flight key stored twice",
    ),
    "a flight stored twice under another key": (
        lambda f: edit_part(
            f, 1, lambda t: set_cell(pa.concat_tables([t, t.slice(2, 1)]), "key", 8, "a" * 64)
        ),
        "row 8: flight stored twice",
    ),
    "a truncated part": (
        lambda f: part_paths(f)[0].write_bytes(part_paths(f)[0].read_bytes()[:300]),
        "not a readable results part",
    ),
    "campaign.json's scenarios not a list": (
        lambda f: edit_campaign(f, lambda d: d["campaign"].update(scenarios=5)),
        "campaign.json: campaign: ",
    ),
    "campaign.json cut short": (
        lambda f: (f / CAMPAIGN_FILE).write_text('{"campaign": {"sour', "utf-8"),
        "campaign.json: not valid JSON",
    ),
    "campaign.json nested too deep": (  # was a RecursionError traceback
        lambda f: (f / CAMPAIGN_FILE).write_text("[" * 100_000 + "]" * 100_000, "utf-8"),
        "campaign.json: not a campaign document (JSON nested too deep)",
    ),
    "campaign.json over its size limit": (  # was read whole, however big (1 GB sparse: 4 s)
        lambda f: os.truncate(f / CAMPAIGN_FILE, MAX_CAMPAIGN_FILE_BYTES + 1),
        f"campaign.json: {MAX_CAMPAIGN_FILE_BYTES + 1} bytes, more than a campaign.json file",
    ),
    "campaign.json a device": (  # /dev/zero was read until the process was killed
        lambda f: _replace_by_link(f / CAMPAIGN_FILE, Path("/dev/zero")),
        "campaign.json: not a regular file",
    ),
}


def _replace_by_link(path: Path, target: Path) -> None:
    path.unlink()
    path.symlink_to(target)


@pytest.mark.parametrize("damage", DAMAGES)
def test_a_damaged_folder_is_one_line_from_report_and_resume_alike(
    flown, tmp_path, capsys, damage
) -> None:
    """Issue 24, 9: each of these was read back without a check (then counted, or flown
    around) or ended in a traceback; now both commands refuse it, naming file and row."""
    folder = copy_of(flown, tmp_path)
    spoil, words = DAMAGES[damage]
    spoil(folder)
    assert cli.main(["campaign", "report", str(folder)]) == BAD_INPUT_EXIT_CODE
    report = capsys.readouterr().err
    resume = ["campaign", "run", str(flown[0]), "--out", str(folder), "--resume", "--workers", "1"]
    assert cli.main(resume) == BAD_INPUT_EXIT_CODE
    assert capsys.readouterr().err == report
    assert report.startswith(f"quadcosim: error: {folder}/") and words in report, report


def test_the_undamaged_folder_reads_and_resumes_with_nothing_to_fly(flown, tmp_path) -> None:
    folder = copy_of(flown, tmp_path)
    assert report_verdict(folder) is None
    again = run_campaign(CampaignRequest(flown[0], folder, workers=1, resume=True, report=False))
    assert (again.flown, again.skipped) == (0, 8)  # the file's own samples (1): 8 flights


def test_a_part_from_before_the_timing_columns_reads_them_as_nan(flown, tmp_path) -> None:
    folder = copy_of(flown, tmp_path)
    stored = read_flights(folder)
    assert set(stored.column("deadline_miss_fraction").to_pylist()) == {0.0}  # flown on ideal
    edit_part(folder, 0, lambda t: t.drop_columns(list(DEPLOYMENT_METRICS)))
    read = read_flights(folder).sort_by("sample")
    assert read.num_rows == FLIGHTS and read.column_names == stored.column_names
    assert np.isnan(read.column("cpu_demand").to_numpy()[:8]).all()
    edit_part(folder, 1, lambda t: t.drop_columns(["cpu_demand"]))  # only some: damaged
    assert report_verdict(folder).endswith("no column 'cpu_demand'")


def test_a_campaign_json_that_is_a_fifo_is_one_line_and_never_blocks(flown, tmp_path) -> None:
    """A FIFO named campaign.json held `campaign report` and `--resume` for ever (reading waited
    for a writer); now it is refused before it is opened. The 60 s bound only turns the old hang
    into a failure: the refusal takes milliseconds."""
    folder = copy_of(flown, tmp_path)
    (folder / CAMPAIGN_FILE).unlink()
    os.mkfifo(folder / CAMPAIGN_FILE)
    verdicts: list[str | None] = []
    thread = threading.Thread(target=lambda: verdicts.append(report_verdict(folder)), daemon=True)
    thread.start()
    thread.join(60.0)
    if thread.is_alive():
        os.close(os.open(folder / CAMPAIGN_FILE, os.O_WRONLY | os.O_NONBLOCK))  # unblock it
        pytest.fail("reading a campaign.json FIFO was still blocked after 60 s")
    assert verdicts == [
        f"{folder / CAMPAIGN_FILE}: not a regular file (a campaign.json is a JSON file)"
    ]


def test_a_damaged_manifest_is_not_a_traceback(flown, tmp_path) -> None:
    folder = copy_of(flown, tmp_path)
    (folder / MANIFEST_FILE).write_text('{"files": 5}', "utf-8")
    assert resume_verdict(flown[0], folder) is None


# ---- fuzz --------------------------------------------------------------------------------
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=6),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner),
    max_leaves=4,
)
CELL_VALUES = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | (st.text(max_size=8))
)
TYPES = st.sampled_from(["string", "int64", "double", "bool"])
PART_EDITS = st.one_of(
    st.tuples(st.just("cell"), st.integers(0, 99), st.integers(0, 99), CELL_VALUES),
    st.tuples(st.just("cast"), st.integers(0, 99), TYPES),
    st.tuples(st.just("drop"), st.integers(0, 99)),
    st.tuples(st.just("rename"), st.integers(0, 99), st.text(max_size=12)),
    st.tuples(st.just("duplicate"), st.integers(0, 99)),
)  # fmt: skip
BYTE_EDITS = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)),
                                        min_size=1, max_size=8)),
)  # fmt: skip
JSON_EDITS = st.one_of(
    st.tuples(st.just("set"), st.integers(0, 999), JSON_VALUES),
    st.tuples(st.just("delete"), st.integers(0, 999)),
)
DAMAGE = st.one_of(
    st.tuples(st.sampled_from(["part 0", "part 1"]), PART_EDITS),
    st.tuples(st.sampled_from(["part 0", "part 1", CAMPAIGN_FILE, MANIFEST_FILE]), BYTE_EDITS),
    st.tuples(st.just(CAMPAIGN_FILE), JSON_EDITS),
    st.tuples(st.just("copy part"), st.integers(0, 1)),
)


def spoil(folder: Path, damage: tuple) -> None:
    """Apply one drawn damage to the folder's files."""
    target, edit = damage
    if target == "copy part":
        source = part_paths(folder)[edit]
        shutil.copy(source, source.with_name("part-99999999999999999999-copy.parquet"))
    elif edit[0] in ("truncate", "flip"):
        path = part_paths(folder)[int(target[-1])] if target.startswith("part") else folder / target
        path.write_bytes(_bytes_edited(path.read_bytes(), edit))
    elif target == CAMPAIGN_FILE:
        edit_campaign(folder, lambda document: _json_edited(document, edit))
    else:
        edit_part(folder, int(target[-1]), lambda table: _table_edited(table, edit))


def _bytes_edited(data: bytes, edit: tuple) -> bytes:
    if edit[0] == "truncate":
        return data[: int(edit[1] * len(data))]
    spoilt = bytearray(data)
    for where, mask in edit[1]:
        spoilt[min(int(where * len(data)), len(data) - 1)] ^= mask
    return bytes(spoilt)


def _json_edited(document: dict, edit: tuple) -> None:
    places = list(_places(document))
    parent, key = places[edit[1] % len(places)]
    if edit[0] == "delete" and isinstance(parent, dict):
        del parent[key]
    elif edit[0] == "set":
        parent[key] = edit[2]


def _places(value):
    """(container, key) of every value inside a JSON document."""
    items = value.items() if isinstance(value, dict) else enumerate(value)
    for key, item in items:
        yield value, key
        if isinstance(item, dict | list) and item:
            yield from _places(item)


def _table_edited(table: pa.Table, edit: tuple) -> pa.Table:
    name = table.column_names[edit[1] % table.num_columns]
    if edit[0] == "cell":
        return set_cell(table, name, edit[2] % table.num_rows, edit[3])
    if edit[0] == "cast":
        try:
            column = table.column(name).cast(edit[2], safe=False)
        except pa.ArrowException:
            column = pa.array([str(v) for v in table.column(name).to_pylist()])
        return table.set_column(edit[1] % table.num_columns, name, column)
    if edit[0] == "drop":
        return table.drop_columns([name])
    if edit[0] == "rename":
        return table.rename_columns([edit[2] if n == name else n for n in table.column_names])
    return pa.concat_tables([table, table.slice(edit[1] % table.num_rows, 1)])


@settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(damage=DAMAGE)
def test_report_and_resume_agree_on_any_damaged_folder(flown, tmp_path, damage) -> None:
    """Whatever the damage, both read the folder or both refuse it with the same error, naming
    a file of the folder; --resume alone also refuses a campaign.json edited into another
    valid campaign ("another campaign") and a row edited into a flight it does not plan (a key
    or a sample: "are not flights")."""
    folder = tmp_path / "fuzzed"
    shutil.rmtree(folder, ignore_errors=True)
    shutil.copytree(flown[1], folder)
    spoil(folder, damage)
    report, resume = report_verdict(folder), resume_verdict(flown[0], folder)
    if report is not None:
        assert resume == report
        assert report.startswith(f"{folder}/") or f" {folder}/" in report, report
        assert CAMPAIGN_FILE in report or TABLE_FOLDER in report, report
    elif resume is not None:
        another = damage[0] == CAMPAIGN_FILE and "holds another campaign" in resume
        assert another or " are not flights " in resume, resume


def test_resume_refuses_flights_flown_from_other_inputs(tmp_path, capsys) -> None:
    """A flight key hashes everything that decides the row (quadcosim's source, the scenario,
    the plant FMU's bytes). After the plant FMU was rebuilt, `--resume` used to find none of its
    keys stored, fly every flight again and exit 0, leaving each flight in the table twice (which
    `campaign report` then refused as damaged); now it refuses, naming the folder, and stores
    nothing. The same FMU resumes with nothing to fly."""
    plant = tmp_path / "plant.fmu"
    shutil.copyfile(ensure_fmu(), plant)
    campaign = tmp_path / "c.toml"
    campaign.write_text(
        '[campaign]\nscenarios = ["hover"]\ncontrollers = ["pid"]\nsamples = 2\nduration_s = 0.1\n',
        encoding="utf-8",
    )
    folder = tmp_path / "out"
    run = ["campaign", "run", str(campaign), "--out", str(folder), "--workers", "1"]
    run += ["--no-report", "--plant-fmu", str(plant)]
    assert cli.main(run) == 0
    assert cli.main([*run, "--resume"]) == 0
    assert "0 flights flown (none), 0 not flown, 2 already stored" in capsys.readouterr().out
    with zipfile.ZipFile(plant, "a") as archive:
        archive.comment = b"rebuilt"  # other bytes, so other keys; the same model
    assert cli.main([*run, "--resume"]) == BAD_INPUT_EXIT_CODE
    said = capsys.readouterr().err
    assert said.startswith(f"quadcosim: error: {folder}: 2 of its 2 flights"), said
    assert "are not flights" in said and "\n" not in said.strip()
    assert read_flights(folder).num_rows == 2


def test_resume_refuses_a_stored_sample_index_its_key_was_not_planned_for(flown, tmp_path):
    """A row whose sample was edited (to 10^9) keeps a planned key under another sample: it is
    refused at once, without drawing the samples up to it."""
    folder = copy_of(flown, tmp_path)
    edit_part(folder, 0, lambda t: set_cell(t, "sample", 0, 10**9))
    said = resume_verdict(flown[0], folder)
    assert said is not None and said.startswith(
        f"{folder}: 1 of its {FLIGHTS} flights (the first: sample 1000000000"
    )
