"""The campaign report from a synthetic campaign folder (scenarios/campaign/report.py), and the
HTML in a real headless Chromium."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from quadcosim.scenarios.campaign import report
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.timing.task_stats import DEPLOYMENT_METRICS

SCENARIOS = ("figure8", "pulse-wind")
CONTROLLERS = ("mpc", "parallel", "cascade")
DELAYS = (0.0, 2.0, 4.0)
SAMPLES = 12
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_TIMEOUT_S = 120
MIN_INK_FRACTION = 0.02
"""Share of the screenshot's pixels that must differ from the page background."""


def _key(name: str) -> str:
    """A flight key as a campaign's are: a hex SHA-256 (here of a name)."""
    return hashlib.sha256(name.encode()).hexdigest()


def _rows() -> list[dict]:
    """parallel = mpc − 4 mm exactly; cascade = mpc ± 0.1 mm (no difference) except that it
    diverges at delay 4 on samples 0-2; one mpc flight failed."""
    mass = np.random.default_rng(5).uniform(0.8, 1.2, SAMPLES)
    noise = np.random.default_rng(6).normal(0.0, 0.001, SAMPLES)
    wiggle = 1e-4 * np.array([1, -1, 2, -2, 3, -3, 1, -1, 2, -2, 3, -3])
    rows = []
    for scenario in SCENARIOS:
        for delay in DELAYS:
            for controller in CONTROLLERS:
                for sample in range(SAMPLES):
                    mpc = 0.02 + 0.01 * (mass[sample] - 1.0) + 0.002 * delay + noise[sample]
                    value = {"mpc": mpc, "parallel": mpc - 0.004, "cascade": mpc + wiggle[sample]}
                    rmse = value[controller]
                    status, message = "completed", ""
                    if controller == "cascade" and delay == 4.0 and sample < 3:
                        status, message, rmse = "diverged", "position error 5.2 m > 5.0 m", 0.9
                    metrics = {m: rmse * 1.1 for m in (*METRIC_NAMES, *DEPLOYMENT_METRICS)}
                    metrics |= {"rmse_m": rmse, "max_error_m": 3 * rmse, "wall_s": 0.1}
                    if scenario != "pulse-wind":
                        metrics |= {"peak_deviation_m": math.nan, "recovery_time_s": math.nan}
                    if (scenario, delay, controller, sample) == ("figure8", 2.0, "mpc", 11):
                        status, message = "failed", "worker died 3 times"
                        metrics = dict.fromkeys((*METRIC_NAMES, *DEPLOYMENT_METRICS), math.nan)
                    rows.append(
                        {
                            "key": _key(f"{scenario}-{delay}-{controller}-{sample}"),
                            "scenario": scenario,
                            "controller": controller,
                            "sample": sample,
                            "seed": sample,
                            "plant.mass_scale": float(mass[sample]),
                            "link.delay_steps": delay,
                            "status": status,
                            "message": message,
                            **metrics,
                            "worker": "w1",
                        }
                    )
    return rows


CAMPAIGN = {
    "campaign": {
        "description": "synthetic: mass ±20 %, delay 0-4 steps",
        "scenarios": list(SCENARIOS),
        "controllers": list(CONTROLLERS),
        "samples": SAMPLES,
        "sampling": "random",
        "duration_s": 20.0,
        "factors": [
            {"key": "plant.mass_scale", "kind": "uniform", "params": [0.8, 1.2], "relative": True},
            {"key": "link.delay_steps", "kind": "values", "params": [0, 2, 4], "relative": False},
        ],
    },
    "salib_problem": None,
    "version": "0.3.0",
    "source_hash": "0" * 64,
    "started": "2024-06-01T12:00:00+00:00",
}


def make_campaign_folder(folder: Path) -> Path:
    table = pa.Table.from_pylist(_rows())
    (folder / "flights.parquet").mkdir(parents=True)
    half = table.num_rows // 2
    pq.write_table(table.slice(0, half), folder / "flights.parquet" / "part-0000.parquet")
    pq.write_table(table.slice(half), folder / "flights.parquet" / "part-0001.parquet")
    (folder / "campaign.json").write_text(json.dumps(CAMPAIGN), "utf-8")
    return folder


STALE_STATS = {"flights": {"total": -1}}
"""A hand-edited stats.json, newer than the table: issue 24, 9 found it read back unchecked."""


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> tuple[Path, Path, Path]:
    folder = make_campaign_folder(tmp_path_factory.mktemp("campaign"))
    (folder / "stats.json").write_text(json.dumps(STALE_STATS))
    markdown, page = report.write_report(folder)
    return folder, markdown, page


def test_the_report_files_exist_and_stats_were_computed(rendered):
    folder, markdown, page = rendered
    assert markdown == folder / "report.md" and page == folder / "report.html"
    assert (folder / "stats.json").exists()
    figures = sorted(p.name for p in (folder / "report_figures").glob("*.png"))
    assert "box_rmse_m.png" in figures and "box_peak_deviation_m.png" in figures
    assert "factor_link.delay_steps_rmse_m.png" in figures
    assert "factor_plant.mass_scale_max_error_m.png" in figures


def test_the_html_is_self_contained(rendered):
    _, markdown, page = rendered
    text = page.read_text("utf-8")
    assert "http://" not in text and "https://" not in text
    assert "<script" not in text and "<link" not in text
    images = re.findall(r'<img [^>]*src="([^"]*)"', text)
    assert images and all(src.startswith("data:image/png;base64,") for src in images)
    assert len(images) == markdown.read_text("utf-8").count("](report_figures/")


def test_the_report_says_what_was_flown(rendered):
    _, markdown, page = rendered
    for text in (markdown.read_text("utf-8"), page.read_text("utf-8")):
        assert "synthetic: mass ±20 %, delay 0-4 steps" in text
        assert "flights: 216 (209 completed, 0 aborted, 6 diverged, 1 failed)" in text
        assert "worker died 3 times" in text
        assert "position error 5.2 m &gt; 5.0 m" in text or "position error 5.2 m > 5.0 m" in text
        assert "uniform [0.8, 1.2], relative" in text


def test_the_paired_tests_are_in_words(rendered):
    _, markdown, page = rendered
    beats = (
        "parallel beats mpc on figure8 (link.delay_steps = 0) rmse_m: "
        "median \N{MINUS SIGN}4.0 mm [\N{MINUS SIGN}4.0, \N{MINUS SIGN}4.0], p_holm "
    )
    same = "no significant difference between mpc and cascade on figure8 (link.delay_steps = 0)"
    for text in (markdown.read_text("utf-8"), page.read_text("utf-8")):
        assert beats in text
        assert same in text
        assert "n = 12" in text and "n = 11" in text


def test_grid_factors_say_where_each_controller_diverges(rendered):
    _, markdown, _ = rendered
    text = markdown.read_text("utf-8")
    assert "| figure8 | cascade | diverges at 4 (3 diverged) |" in text
    assert "| figure8 | mpc | none up to 4 |" in text


def test_a_hand_edited_stats_json_is_never_read_back(rendered):
    """The statistics come from the checked table every time (the report says 216 flights
    above), and stats.json is written again with them."""
    folder, _, _ = rendered
    assert json.loads((folder / "stats.json").read_text())["flights"]["total"] == 216


def _chromium() -> str:
    path = shutil.which("chromium") or (CHROMIUM if os.path.exists(CHROMIUM) else None)
    if path is None:
        reason = "Chromium is not installed (Debian: apt-get install -y chromium)"
        if os.environ.get("CI"):
            pytest.fail(f"{reason}, and under CI this test must run")
        pytest.skip(reason)
    return path


def test_the_html_renders_in_headless_chromium(rendered, tmp_path):
    import matplotlib.image

    _, _, page = rendered
    screenshot = tmp_path / "report.png"
    command = [
        _chromium(),
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={screenshot}",
        "--window-size=1200,1600",
        page.as_uri(),
    ]
    browser = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=os.environ | {"HOME": str(tmp_path)},
        start_new_session=True,
    )
    try:
        output, _ = browser.communicate(timeout=CHROMIUM_TIMEOUT_S)
    finally:
        if browser.poll() is None:
            os.killpg(browser.pid, signal.SIGKILL)
            browser.wait()
    log = output.decode(errors="replace")[-2000:]
    assert screenshot.exists(), f"Chromium wrote no screenshot (exit {browser.returncode}): {log}"
    pixels = matplotlib.image.imread(screenshot)[..., :3]
    assert pixels.shape[:2] == (1600, 1200)
    background = pixels[5, 5]
    ink = np.any(np.abs(pixels - background) > 0.1, axis=-1)
    assert ink.mean() > MIN_INK_FRACTION, f"screenshot nearly blank: {ink.mean():.4f} drawn"
