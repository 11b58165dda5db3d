"""`quadcosim compare` with firmware in the loop (opt-in): flown in lockstep beside ours, one
firmware flight at a time however many workers; a clear error before any flight when the
firmware is not built."""

from __future__ import annotations

import json

import pytest

from quadcosim.link.firmware.sitl_build import FirmwareBuildError
from quadcosim.registry import ALL_CONTROLLER_NAMES, FIRMWARE_CONTROLLER_NAMES, INPROC, LOCKSTEP
from quadcosim.scenarios.executor.flight_spec import transport_for
from quadcosim.scenarios.experiments.compare import run_compare
from quadcosim.scenarios.flight.flight_record import COMPLETED


def test_firmware_flies_in_lockstep_and_ours_in_process() -> None:
    assert {transport_for(name) for name in FIRMWARE_CONTROLLER_NAMES} == {LOCKSTEP}
    assert {transport_for(name) for name in ALL_CONTROLLER_NAMES} == {INPROC}


def test_the_default_set_holds_no_firmware() -> None:
    from quadcosim.cli import build_parser

    args = build_parser().parse_args(["compare", "--out", "x"])
    assert not set(args.controllers.split(",")) & set(FIRMWARE_CONTROLLER_NAMES)


def test_no_build_is_an_error_naming_the_command_before_any_flight(monkeypatch, tmp_path):
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path / "empty-cache"))
    out = tmp_path / "out"
    with pytest.raises(FirmwareBuildError, match="run `quadcosim firmware build betaflight"):
        run_compare(["hover"], ["pid", "betaflight-pid"], duration_s=0.1, out_dir=out)
    assert not out.exists()  # nothing flown, no folder claimed


def test_two_firmware_flights_and_ours_on_two_workers(firmware, tmp_path) -> None:
    """Both firmware controllers beside the in-process PID on two workers: the firmware
    flights take turns at the SITL's fixed ports (the second waits), and all complete."""
    comparison = run_compare(
        ["hover"],
        ["pid", "betaflight-pid", "betaflight-mpc"],
        duration_s=0.5,
        out_dir=tmp_path,
        plots=False,
        workers=2,
    )
    assert [run.status for run in comparison.runs] == [COMPLETED] * 3
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert [run["controller"] for run in summary["runs"]] == [
        "pid",
        "betaflight-pid",
        "betaflight-mpc",
    ]
