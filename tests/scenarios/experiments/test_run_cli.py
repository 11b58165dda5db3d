"""`quadcosim run` on the real command line: the files it writes and its one-line errors."""

import hashlib
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadcosim import cli
from quadcosim.fmu.build import MODEL_IDENTIFIER, binary_folder, ensure_fmu
from quadcosim.scenarios.executor import flight_worker
from quadcosim.scenarios.experiments.run import RunRequest, prepare_scenario, write_unflown
from quadcosim.scenarios.flight.metrics import METRIC_NAMES
from quadcosim.scenarios.output import plots
from quadcosim.scenarios.output.outputs import read_trajectory_csv
from quadcosim.scenarios.output.result_folder import ResultFolder

RESULT_KEYS = (
    "scenario controller transport metrics version seed status message events duration_s steps "
    "plant timing"
).split()
TRAJECTORY_HEADER = (
    "time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,phi_rad,theta_rad,psi_rad,p_rad_s,q_rad_s,r_rad_s,"
    "x_ref_m,y_ref_m,z_ref_m,vx_ref_m_s,vy_ref_m_s,vz_ref_m_s,U1_n,U2_n_m,U3_n_m,U4_n_m,"
    "f1_n,f2_n,f3_n,f4_n,wind_x_n,wind_y_n,wind_z_n,alpha,mpc_triggered,mpc_solve_ms,"
    "controller_ms,response_ms,kp_1_s2,ki_1_s3,kd_1_s"
)
BASE_PLOTS = {"trajectory_3d.png", "position.png", "error.png", "inputs.png"}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def quadcosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "quadcosim.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_run_writes_result_trajectory_and_plots(tmp_path) -> None:
    out = tmp_path / "parallel"
    done = quadcosim(
        *"run --scenario continuous-wind --controller parallel --duration 1 --seed 5 --out".split(),
        str(out),
    )
    assert done.returncode == 0, done.stderr
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert list(result) == RESULT_KEYS
    assert list(result["metrics"]) == list(METRIC_NAMES)
    assert (result["scenario"], result["controller"], result["transport"]) == (
        "continuous-wind",
        "parallel",
        "inproc",
    )
    assert (result["status"], result["steps"], result["duration_s"], result["seed"]) == (
        "completed",
        100,
        1.0,
        5,
    )
    assert 0.0 < result["metrics"]["rmse_m"] <= result["metrics"]["max_error_m"]
    assert result["metrics"]["recovery_time_s"] is None  # no pulse in this scenario
    ours = ensure_fmu()  # the cache the subprocess used too (QUADCOSIM_CACHE_DIR)
    sha256 = hashlib.sha256(ours.read_bytes()).hexdigest()
    assert result["plant"] == {"fmu": str(ours.resolve()), "sha256": sha256, "ours": True}
    lines = (out / "trajectory.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0] == TRAJECTORY_HEADER
    assert len(lines) == 1 + 100
    record = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_allclose(record.time_s, np.arange(100) * 0.01, atol=1e-12)
    assert np.any(record.wind_force_n != 0.0)
    pngs = {p.name for p in out.glob("*.png")}
    assert pngs == BASE_PLOTS | {"mpc_triggers.png", "alpha.png"}
    assert all((out / name).read_bytes().startswith(PNG_SIGNATURE) for name in pngs)
    assert "rmse_m" in done.stdout and str(out) in done.stdout


def test_run_of_the_pid_has_no_mpc_or_alpha_plot(tmp_path, quadcosim_here) -> None:
    """In this process: the plots a run draws are its own choice, not the process boundary's
    (the test above starts the real executable)."""
    done = quadcosim_here(
        *"run --scenario figure8 --controller pid --duration 0.5 --out".split(),
        str(tmp_path),
    )
    assert done.returncode == 0, done.stderr
    assert {p.name for p in tmp_path.glob("*.png")} == BASE_PLOTS
    result = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    assert result["steps"] == 50
    assert result["metrics"]["mpc_trigger_rate"] == 0.0
    assert result["metrics"]["mpc_solve_ms_mean"] is None


SCENARIO_TAIL = 'control_period_s = 0.01\n[trajectory]\nkind = "hover"\n'


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("duration_s = 2.0\nwindspeed_m_s = 3.0\n" + SCENARIO_TAIL, "windspeed_m_s"),
        ("duration_s = -1.0\n" + SCENARIO_TAIL, "duration_s"),
        ('duration_s = "long"\n' + SCENARIO_TAIL, "duration_s"),
        (
            "duration_s = 2.0\n" + SCENARIO_TAIL + "position_m = [0.0, 1.0]\n",
            "trajectory.position_m",
        ),
    ],
)
def test_bad_scenario_file_is_one_error_line_naming_file_and_key(
    tmp_path, quadcosim_here, text: str, key: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    done = quadcosim_here(
        "run", "--scenario", str(path), "--controller", "pid", "--out", str(tmp_path / "out")
    )
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("quadcosim: error: ")
    assert str(path) in lines[0] and key in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--controller", "lqr"], ["invalid choice", "lqr", "pid"]),
        (["--controller", "pid", "--duration", "0.005"], ["duration_s", "0.005"]),
        (["--controller", "pid", "--signing-key", "key.bin"], ["--signing-key", "inproc"]),
        (["--controller", "pid", "--plant-fmu", ""], ["--plant-fmu", "expected a file path"]),
    ],
)
def test_bad_flags_are_one_error_line(
    tmp_path, quadcosim_here, flags: list[str], words: list[str]
) -> None:
    done = quadcosim_here("run", "--scenario", "figure8", *flags, "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadcosim: error: "), done.stderr
    assert all(word in lines[0] for word in words)


class FailingTransport:
    """Wraps a real transport and fails at one step, like a lost link."""

    def __init__(self, inner, fail_at_step: int) -> None:
        self.inner, self.fail_at_step = inner, fail_at_step
        self.name, self.preview_steps = inner.name, inner.preview_steps

    def start(self) -> None:
        self.inner.start()

    def exchange(self, step, t_s, state, preview):
        if step == self.fail_at_step:
            raise TimeoutError(f"no actuator answer for step {step}")
        return self.inner.exchange(step, t_s, state, preview)

    def close(self) -> None:
        self.inner.close()


def test_an_aborted_flight_keeps_its_files_and_exits_with_one_line(
    tmp_path, monkeypatch, capsys
) -> None:
    real = flight_worker.InProcessTransport
    monkeypatch.setattr(
        flight_worker,
        "InProcessTransport",
        lambda *a, **k: FailingTransport(real(*a, **k), fail_at_step=30),
    )
    code = cli.main(
        [
            *"run --scenario figure8 --controller pid --duration 1 --out".split(),
            str(tmp_path),
        ]
    )
    assert code == 3
    errors = capsys.readouterr().err.splitlines()
    assert len(errors) == 1 and errors[0].startswith("quadcosim: error: flight aborted at step 30")
    assert str(tmp_path) in errors[0]
    result = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    assert result["status"] == "aborted"
    assert result["message"] == "at step 30 (t = 0.30 s): no actuator answer for step 30"
    assert (result["steps"], result["duration_s"]) == (30, pytest.approx(0.3))
    assert result["metrics"]["rmse_m"] > 0.0
    assert read_trajectory_csv(Path(tmp_path) / "trajectory.csv").completed_steps == 30


def test_no_plots_writes_the_results_without_figures(tmp_path, quadcosim_here) -> None:
    run_out, compare_out = tmp_path / "run", tmp_path / "compare"
    done = quadcosim_here(*"run --scenario figure8 --controller parallel --duration 0.5".split(),
                     "--no-plots", "--out", str(run_out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert {p.name for p in run_out.iterdir() if not p.name.startswith(".")} == {
        "result.json",
        "trajectory.csv",
    }
    done = quadcosim_here(*"compare --duration 0.5 --controllers pid --scenarios hover".split(),
                     "--no-plots", "--out", str(compare_out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert not list(compare_out.glob("*.png")) and (compare_out / "summary.md").exists()


def test_a_plant_fmu_that_will_not_load_is_exit_2_and_a_failed_result(
    tmp_path, monkeypatch, capsys
) -> None:
    """`--plant-fmu` whose binary is not a library, `--out` relative to where the user is: one
    line naming the FMU, its binary and the loader's words, exit 2; result.json in that folder
    says `failed` with the same line (it said `running` before the flight, and was left so)."""
    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(ensure_fmu()) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            binary = item.filename.startswith("binaries/")
            target.writestr(item, b"not a library\n" if binary else source.read(item))
    monkeypatch.chdir(tmp_path)
    code = cli.main(
        [*"run --scenario hover --controller pid --duration 0.1 --out run --plant-fmu".split(),
         str(broken)]
    )  # fmt: skip
    assert code == 2
    (error,) = capsys.readouterr().err.splitlines()
    folder, suffix = binary_folder(2)
    binary = f"binaries/{folder}/{MODEL_IDENTIFIER}{suffix}"
    assert error.startswith(f"quadcosim: error: {broken}: {binary}: cannot be loaded: ")
    result = json.loads((tmp_path / "run" / "result.json").read_text(encoding="utf-8"))
    assert list(result) == RESULT_KEYS
    assert (result["status"], result["steps"]) == ("failed", 0)
    assert result["message"] == error.removeprefix("quadcosim: error: ")
    assert [event["kind"] for event in result["events"]] == ["failed"]
    assert Path.cwd() == tmp_path


@pytest.mark.parametrize(
    ("error", "status", "message"),
    [
        (KeyboardInterrupt(), "interrupted", "before the first step: by the user"),
        (
            KeyboardInterrupt("signal SIGTERM"),
            "interrupted",
            "before the first step: signal SIGTERM",
        ),
        (ValueError("a bug\nits second line"), "failed", "ValueError: a bug"),
        (AttributeError(), "failed", "AttributeError"),
    ],
)
def test_a_run_that_raises_before_its_flight_ends_its_result(tmp_path, error, status, message):
    """What ends a run before its flight gives a result leaves result.json in a final status,
    one line: an interrupt `interrupted`, anything else `failed`."""
    request = RunRequest("hover", "pid", tmp_path)
    with ResultFolder(tmp_path) as folder:
        write_unflown(request, prepare_scenario("hover"), folder, error)
    result = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    assert (result["status"], result["message"], result["steps"]) == (status, message, 0)
    assert result["events"] == [{"kind": status, "step": 0, "t_s": 0.0, "message": message}]


def test_a_run_whose_plots_fail_keeps_the_flight_in_result_json(tmp_path, monkeypatch) -> None:
    """A failure after the flight (here a plot that raises) is a bug, and result.json still
    holds the flight's own end and metrics, not `running`."""

    def failing_plot(*_args: object) -> list[Path]:
        raise RuntimeError("the plot failed")

    monkeypatch.setattr(plots, "run_figures", failing_plot)
    with pytest.raises(RuntimeError, match="the plot failed"):
        cli.main([*"run --scenario hover --controller pid --duration 0.1 --out".split(),
                  str(tmp_path)])  # fmt: skip
    result = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    assert (result["status"], result["steps"]) == ("completed", 10)
    assert result["metrics"]["rmse_m"] >= 0.0
