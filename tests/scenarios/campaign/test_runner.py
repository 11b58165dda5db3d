"""`quadcosim campaign run` end to end: the table, resume after a kill, refusals, --until-ci."""

import dataclasses
import json
import math
import os
import random
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadcosim import cli
from quadcosim.errors import InputError
from quadcosim.registry import CAMPAIGN_MAX_SAMPLES
from quadcosim.scenarios.campaign.journal import TABLE_FOLDER, read_table
from quadcosim.scenarios.campaign.rows import VARYING_COLUMNS
from quadcosim.scenarios.campaign.runner import (
    CAMPAIGN_FILE,
    CampaignRequest,
    run_campaign,
)

BIG = """
[campaign]
description = "resume test"
scenarios = ["figure8", "continuous-wind"]
controllers = ["pid", "mpc"]
samples = {samples}
duration_s = 1.0
[factors]
"plant.mass_scale" = {{ uniform = [0.9, 1.1] }}
"""
KILL_TIMEOUT_S = 120


def rows_by_flight(folder) -> dict:
    """(scenario, controller, sample) -> the row without the run-dependent columns."""
    table = read_table(folder).to_pylist()
    rows = {}
    for row in table:
        ident = (row["scenario"], row["controller"], row["sample"])
        assert ident not in rows, f"{ident} stored twice"
        rows[ident] = {
            k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in row.items()
            if k not in VARYING_COLUMNS
        }
    return rows


def write_campaign(tmp_path, samples: int):
    path = tmp_path / f"c{samples}.toml"
    path.write_text(BIG.format(samples=samples), encoding="utf-8")
    return path


def test_the_smoke_campaign_writes_its_table_stats_and_report(tmp_path, quadcosim_here) -> None:
    """In this process: the files and the summary line are the campaign's, not the process
    boundary's (the kill and Ctrl-C tests below start the real executable)."""
    out = tmp_path / "smoke"
    done = quadcosim_here("campaign", "run", "smoke", "--out", str(out), "--workers", "1")
    assert done.returncode == 0, done.stderr
    assert "12 flights flown (12 completed)" in done.stdout
    table = read_table(out)
    assert table.num_rows == 12
    assert set(table.column("controller").to_pylist()) == {"pid", "parallel"}
    document = json.loads((out / CAMPAIGN_FILE).read_text(encoding="utf-8"))
    assert document["campaign"]["samples"] == 3
    for name in ("stats.json", "report.md", "report.html"):
        assert (out / name).stat().st_size > 0, name


def test_a_campaign_killed_at_a_random_moment_then_resumed_has_every_flight_once(
    tmp_path, quadcosim_here
) -> None:
    samples = 20  # 80 flights of 1 s: 2-3 s on 2 workers, so the kill lands mid-campaign
    campaign = write_campaign(tmp_path, samples=samples)
    reference = tmp_path / "reference"
    run_campaign(CampaignRequest(campaign, reference, workers=1, report=False))
    out = tmp_path / "killed"
    moment_s = random.Random(os.getpid()).uniform(0.5, 3.0)
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadcosim.cli",
            "campaign",
            "run",
            str(campaign),
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-report",
        ],  # fmt: skip
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        process.wait(timeout=moment_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # the campaign and its workers, mid-write or not
        process.wait(timeout=KILL_TIMEOUT_S)
    kept = read_table(out).num_rows if (out / TABLE_FOLDER).exists() else 0
    resumed = quadcosim_here("campaign", "run", str(campaign), "--out", str(out), "--resume",
                        "--no-report")  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    flights = 4 * samples  # 2 scenarios x 2 controllers
    assert f"{flights - kept} flights flown" in resumed.stdout, (moment_s, kept, resumed.stdout)
    assert rows_by_flight(out) == rows_by_flight(reference), f"killed after {moment_s:.2f} s"


def test_a_folder_with_flights_needs_resume_and_the_same_campaign(tmp_path, quadcosim_here) -> None:
    out = tmp_path / "out"
    first = write_campaign(tmp_path, samples=1)
    run_campaign(CampaignRequest(first, out, workers=1, report=False))
    again = quadcosim_here("campaign", "run", str(first), "--out", str(out), "--workers", "1")
    assert again.returncode == 2
    assert "already holds 4 flights" in again.stderr and "--resume" in again.stderr
    other = write_campaign(tmp_path, samples=2)
    resumed = quadcosim_here("campaign", "run", str(other), "--out", str(out), "--resume")
    assert resumed.returncode == 2
    assert "another campaign" in resumed.stderr
    nothing = quadcosim_here("campaign", "run", str(first), "--out", str(out), "--resume")
    assert nothing.returncode == 0, nothing.stderr
    assert "0 flights flown (none), 0 not flown, 4 already stored" in nothing.stdout


def test_until_ci_flies_batches_until_the_cap_or_the_width(tmp_path) -> None:
    campaign = write_campaign(tmp_path, samples=2)
    wide = run_campaign(
        CampaignRequest(
            campaign, tmp_path / "wide", workers=1, until_ci=("rmse_m", 1e6), report=False
        )  # fmt: skip
    )
    assert (wide.samples, wide.flown) == (2, 8)
    narrow = CampaignRequest(
        campaign,
        tmp_path / "narrow",
        workers=1,
        until_ci=("rmse_m", 1e-12),
        max_samples=5,
        report=False,
    )
    capped = run_campaign(narrow)
    assert (capped.samples, capped.flown) == (5, 20)
    assert sorted(set(read_table(tmp_path / "narrow").column("sample").to_pylist())) == [
        0, 1, 2, 3, 4
    ]  # fmt: skip
    # Issue 24, 9: each batch counted the flights of the batches before it as "already stored"
    assert (wide.skipped, capped.skipped) == (0, 0)
    again = run_campaign(dataclasses.replace(narrow, resume=True))
    assert (again.samples, again.flown, again.skipped) == (5, 0, 20)


def test_until_ci_needs_random_sampling(tmp_path) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(BIG.format(samples=2).replace("duration_s", 'sampling = "lhs"\nduration_s'))
    with pytest.raises(InputError, match="until-ci"):
        run_campaign(CampaignRequest(path, tmp_path / "o", until_ci=("rmse_m", 0.1)))


def test_campaign_names_and_flags(quadcosim_here) -> None:
    args = cli.build_parser().parse_args(["campaign", "run", "smoke", "--out", "x"])
    assert args.max_samples == CampaignRequest("smoke", Path("x")).max_samples
    assert args.max_samples == CAMPAIGN_MAX_SAMPLES
    bad = quadcosim_here("campaign", "run", "smoke", "--out", "x", "--until-ci", "rmse=1")
    assert bad.returncode == 2 and "not a flight metric" in bad.stderr


@pytest.mark.parametrize(
    ("value", "words"),
    [("notaurl", "expected tcp://HOST:PORT"), ("tcp://host:99999", "port in 1..65535"),
     ("tcp://:8786", "expected tcp://HOST:PORT"), ("udp://host:8786", "expected tcp://HOST:PORT")],
)  # fmt: skip
def test_a_scheduler_that_is_not_an_address_is_one_line(tmp_path, capsys, value, words) -> None:
    """Issue 24, 4: `--scheduler notaurl` was a traceback."""
    with pytest.raises(SystemExit) as stopped:
        cli.main(["campaign", "run", "smoke", "--out", str(tmp_path), "--scheduler", value])
    assert stopped.value.code == 2
    error = capsys.readouterr().err
    assert "--scheduler" in error and repr(value) in error and words in error, error
    assert not (tmp_path / CAMPAIGN_FILE).exists()


def test_ctrl_c_keeps_every_finished_flight(tmp_path, interruptible) -> None:
    """Pure MPC flights, so the SIGINT often lands inside an OSQP solve, whose own handler turns
    it into a solver status: the campaign must stop all the same (exit 130), not abort one
    flight and fly on. The campaign is far longer than the interrupt's wait (4,000 flights, a
    minute or more on any machine): at 160 flights a fast machine finished it first. The
    interrupt comes once the first flight has landed (its progress line, written at the first
    row), so the rows stored are the ones the interrupted campaign itself writes out (before,
    the test waited for the journal's first timed flush, 2 s of flights)."""
    campaign = write_campaign(tmp_path, samples=CAMPAIGN_MAX_SAMPLES)
    campaign.write_text(
        campaign.read_text(encoding="utf-8").replace('["pid", "mpc"]', '["mpc", "mpc-of"]'),
        encoding="utf-8",
    )
    out = tmp_path / "stopped"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "quadcosim.cli",
            "campaign",
            "run",
            str(campaign),
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-report",
        ],  # fmt: skip
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **interruptible,
    )
    deadline, before = time.monotonic() + KILL_TIMEOUT_S, []
    while time.monotonic() < deadline:
        ready, _, _ = select.select([process.stderr], [], [], 1.0)
        line = process.stderr.readline() if ready else None
        if line is not None:
            before.append(line)
        if line == "" or (line and "flights" in line):
            break  # landed (or ended without a progress line: the asserts below say how)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=KILL_TIMEOUT_S)
    stderr = "".join(before) + stderr
    assert process.returncode == 130, stderr
    assert "--resume" in stderr
    stored = read_table(out)
    assert 0 < stored.num_rows < 4 * CAMPAIGN_MAX_SAMPLES
    assert not {"failed", "interrupted"} & set(stored.column("status").to_pylist())


def test_firmware_not_built_is_an_error_naming_the_command_before_any_flight(
    tmp_path, monkeypatch
) -> None:
    from quadcosim.link.firmware.sitl_build import FirmwareBuildError

    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path / "empty-cache"))
    campaign = tmp_path / "firmware.toml"
    text = BIG.format(samples=1).replace('["pid", "mpc"]', '["pid", "betaflight-pid"]')
    campaign.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    with pytest.raises(FirmwareBuildError, match="run `quadcosim firmware build betaflight"):
        run_campaign(CampaignRequest(campaign, out, workers=1, report=False))
    assert not out.exists()
