"""Hostile input: every probe that once gave a traceback, a hang or a silent success is a case
here, and now gives one error line (exit 2) or a named flight status (exit 3). The FMU's own
probes (doStep with inf, 1e300, NaN; h_internal 1e-300; calls in the wrong state) are in
tests/fmu/test_fmu_guards.py and test_fmu_fuzz.py.

The command's main() runs in-process; a subprocess only where a lock must be held by another
process or a hang must be caught.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from quadcosim import cli
from quadcosim.cache import CACHE_ENV_VAR, checksum_path, is_intact
from quadcosim.errors import BAD_INPUT_EXIT_CODE, FLIGHT_FAILED_EXIT_CODE
from quadcosim.scenarios.output.result_folder import MANIFEST_FILE, ResultFolder

TAIL = '[trajectory]\nkind = "hover"\n'
HOVER = "duration_s = 0.5\ncontrol_period_s = 0.01\n" + TAIL
DRYDEN = '[[disturbance]]\nkind = "dryden"\n'


def _run(tmp_path: Path, scenario: str, *flags: str, controller: str = "pid") -> list[str]:
    return ["run", "--scenario", scenario, "--controller", controller, *flags]


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("quadcosim: error: "), err
    return err[0]


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("duration_s = 1e300\ncontrol_period_s = 1e300\n" + TAIL, ["duration_s", "<= 86400 s"]),
        ("duration_s = 1e9\ncontrol_period_s = 0.01\n" + TAIL, ["duration_s", "<= 86400 s"]),
        ("duration_s = 1.0\ncontrol_period_s = 1e-9\n" + TAIL, ["control_period_s", "multiple"]),
        (
            HOVER + '[[disturbance]]\nkind = "constant"\nforce_n = [1e30, 0, 0]\n',
            ["disturbance[0].force_n", "<= 1000 N"],
        ),
        (HOVER + "[plant]\ngravity_m_s2 = 1e300\n", ["plant.gravity_m_s2", "<= 100"]),
        (HOVER + "[plant]\narm_length_m = 1e300\n", ["plant.arm_length_m", "<= 10 m"]),
        (
            "duration_s = 0.5\ncontrol_period_s = 0.01\n"
            '[trajectory]\nkind = "lissajous"\namplitude_m = [1e300, 0, 0]\n',
            ["trajectory.amplitude_m", "<= 1000 m"],
        ),
        (HOVER + DRYDEN + "airspeed_m_s = 1e-300\n", ["airspeed_m_s", ">= 0.1 m/s"]),
        ("a = " + "[" * 5000 + "]" * 5000 + "\n", ["nested too deeply"]),
    ],
)
def test_a_hostile_scenario_file_is_one_line_naming_file_and_key(
    tmp_path, capsys, text, words
) -> None:
    path = tmp_path / "hostile.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main([*_run(tmp_path, str(path)), "--out", str(out)]) == BAD_INPUT_EXIT_CODE
    line = _one_error_line(capsys)
    assert str(path) in line and all(word in line for word in words), line
    assert not out.exists()


def test_a_scenario_that_is_not_a_regular_file_is_refused_without_reading_it(
    tmp_path, capsys
) -> None:
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it would block until a writer comes
    for path in (Path("/dev/zero"), fifo):  # /dev/zero would fill the memory
        assert cli.main([*_run(tmp_path, str(path)), "--out", str(tmp_path / "o")]) == 2
        assert "not a regular file" in _one_error_line(capsys)


def test_a_huge_scenario_file_is_refused(tmp_path, capsys) -> None:
    path = tmp_path / "huge.toml"
    path.write_text(HOVER + "#" * (2 << 20) + "\n", encoding="utf-8")
    assert cli.main([*_run(tmp_path, str(path)), "--out", str(tmp_path / "o")]) == 2
    assert "bytes, more than a scenario file may have" in _one_error_line(capsys)


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--duration", "1e9"], ["duration_s", "<= 86400 s"]),
        (["--duration", "nan"], ["duration_s", "finite"]),
    ],
)
def test_a_hostile_flag_is_one_line(tmp_path, capsys, flags, words) -> None:
    argv = [*_run(tmp_path, "hover"), "--out", str(tmp_path / "out"), *flags]
    assert cli.main(argv) == BAD_INPUT_EXIT_CODE
    line = _one_error_line(capsys)
    assert all(word in line for word in words), line


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_empty_out_is_a_usage_error_not_the_current_folder(tmp_path, capsys, command) -> None:
    argv = _run(tmp_path, "hover") if command == "run" else ["compare"]
    with pytest.raises(SystemExit) as stopped:
        cli.main([*argv, "--out", ""])
    assert stopped.value.code == BAD_INPUT_EXIT_CODE
    line = _one_error_line(capsys)
    assert "--out: must name a folder" in line


def test_a_flight_too_large_for_the_memory_is_refused_before_it_starts(tmp_path, capsys) -> None:
    path = tmp_path / "fine.toml"
    path.write_text("duration_s = 1.0\ncontrol_period_s = 0.001\n" + TAIL, encoding="utf-8")
    argv = [*_run(tmp_path, str(path)), "--duration", "86400", "--out", str(tmp_path / "out")]
    assert cli.main(argv) == BAD_INPUT_EXIT_CODE  # 86.4 million steps
    assert "GiB, more than the limit" in _one_error_line(capsys)
    assert not (tmp_path / "out").exists()


def test_a_bad_signing_key_creates_no_folder(tmp_path, capsys) -> None:
    key = tmp_path / "key.bin"
    key.write_bytes(b"short")
    out = tmp_path / "out"
    argv = [*_run(tmp_path, "hover"), "--transport", "lockstep", "--signing-key", str(key)]
    assert cli.main([*argv, "--out", str(out)]) == BAD_INPUT_EXIT_CODE
    assert str(key) in _one_error_line(capsys)
    assert not out.exists()


def test_an_out_folder_that_cannot_be_written_fails_before_flying(tmp_path, capsys) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder", encoding="utf-8")
    code = cli.main([*_run(tmp_path, "figure8"), "--out", str(blocker)])
    assert code == BAD_INPUT_EXIT_CODE
    assert f"cannot write into {blocker}" in _one_error_line(capsys)


def test_a_second_run_into_a_folder_in_use_fails_at_once(tmp_path) -> None:
    out = tmp_path / "out"
    with ResultFolder(out):  # held by this process: the run below is another one
        done = subprocess.run(
            [sys.executable, "-m", "quadcosim.cli", *_run(tmp_path, "hover"), "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert done.returncode == BAD_INPUT_EXIT_CODE, done.stderr
    assert f"{out} is in use by another quadcosim run" in done.stderr
    assert not (out / "result.json").exists()


def test_a_rerun_removes_what_the_last_run_wrote_and_nothing_else(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert cli.main([*_run(tmp_path, "figure8", controller="parallel"), "--out", str(out)]) == 0
    assert (out / "alpha.png").exists() and (out / "mpc_triggers.png").exists()
    (out / "notes.txt").write_text("the user's own file", encoding="utf-8")
    assert cli.main([*_run(tmp_path, "hover", "--duration", "0.5"), "--out", str(out)]) == 0
    assert not (out / "alpha.png").exists() and not (out / "mpc_triggers.png").exists()
    assert (out / "notes.txt").read_text(encoding="utf-8") == "the user's own file"
    manifest = json.loads((out / MANIFEST_FILE).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == {
        p.name for p in out.iterdir() if not p.name.startswith(".") and p.name != "notes.txt"
    }
    assert not list(out.glob(".*.tmp"))


def test_a_diverging_flight_is_named_in_lockstep_too(tmp_path, capsys) -> None:
    path = tmp_path / "gust.toml"
    path.write_text(
        "duration_s = 2.0\ncontrol_period_s = 0.01\n"
        + TAIL
        + '[[disturbance]]\nkind = "constant"\nforce_n = [1000, 0, 0]\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    argv = [*_run(tmp_path, str(path), "--transport", "lockstep", "--no-plots"), "--out", str(out)]
    assert cli.main(argv) == FLIGHT_FAILED_EXIT_CODE
    line = capsys.readouterr().err.strip().splitlines()[-1]
    assert "flight diverged at step" in line and "position error" in line
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["status"] == "diverged" and 0 < result["steps"] < 200
    assert (out / "run.tlog").stat().st_size > 0


def test_an_interrupted_compare_keeps_every_finished_flight(tmp_path, interruptible) -> None:
    """A real SIGINT at the 3rd of 4 flights flown one after another: two finished, one
    interrupted, one missing (tests/scenarios/experiments/test_compare.py interrupts the pool).
    2.5 s flights: the compiled step reports progress at its chunks' ends (every 200 steps), so
    the interrupt comes at step 200 of 250, within the flight (at the end of a shorter one, the
    flight would be complete)."""
    out = tmp_path / "out"
    argv = ["compare", "--workers", "1", "--duration", "2.5", "--controllers", "pid,mpc"]
    argv += ["--scenarios", "figure8,hover", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, "-c", _interrupt_at_flight(3, argv)],
        capture_output=True,
        text=True,
        timeout=180,
        **interruptible,
    )
    assert done.returncode == 130, done.stderr
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    statuses = [(r["scenario"], r["controller"], r["status"]) for r in summary["runs"]]
    assert statuses == [
        ("figure8", "pid", "completed"),
        ("figure8", "mpc", "completed"),
        ("hover", "pid", "interrupted"),
    ]
    assert summary["missing"] == [{"scenario": "hover", "controller": "mpc"}]
    assert "Not flown (the comparison was interrupted): hover/mpc" in (
        out / "summary.md"
    ).read_text(encoding="utf-8")
    assert (out / "runs" / "figure8" / "mpc" / "result.json").exists()


def _interrupt_at_flight(flight: int, argv: list[str]) -> str:
    return textwrap.dedent(
        f"""
        import os, signal, sys
        from quadcosim.scenarios.output import progress_bar

        plain, started = progress_bar.ProgressBar.flight, []

        def flight(self, label):
            report = plain(self, label)
            started.append(label)

            def interrupting(step, steps):
                if len(started) == {flight} and step >= 10:  # compiled: at its chunk's end
                    os.kill(os.getpid(), signal.SIGINT)
                report(step, steps)

            return interrupting

        progress_bar.ProgressBar.flight = flight
        from quadcosim import cli

        sys.exit(cli.main({argv!r}))
        """
    )


def test_a_corrupt_fmu_in_the_cache_is_rebuilt(tmp_path, monkeypatch) -> None:
    """A cache of its own holding an intact copy of the suite's FMU (copied, not built: the one
    build this test needs is the rebuild), then truncated."""
    from quadcosim.fmu.build import ensure_fmu

    built = ensure_fmu()  # the suite's cache
    for entry in (built, checksum_path(built)):
        shutil.copy2(entry, tmp_path / entry.name)
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path))
    fmu = ensure_fmu()
    assert fmu == tmp_path / built.name and is_intact(fmu)  # the copy, taken as it is
    fmu.write_bytes(fmu.read_bytes()[:1000])  # truncated: a broken zip under the right name
    assert not is_intact(fmu)
    assert ensure_fmu() == fmu and is_intact(fmu)
    assert cli.main(["run", "--scenario", "hover", "--controller", "pid", "--duration", "0.2",
                     "--no-plots", "--out", str(tmp_path / "out")]) == 0  # fmt: skip


def test_fmu_build_into_a_folder_leaves_nothing_behind(tmp_path, capsys) -> None:
    assert cli.main(["fmu", "build", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["Quadrotor.fmu"]
