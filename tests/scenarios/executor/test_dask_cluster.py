"""A real Dask cluster on loopback: the local rows bit for bit, a killed worker survived."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

distributed = pytest.importorskip("distributed")

from quadcosim.errors import SetupError  # noqa: E402
from quadcosim.scenarios.campaign.rows import finish_row, same_outcome  # noqa: E402
from quadcosim.scenarios.executor.dask_cluster import DaskCluster  # noqa: E402

CAMPAIGN = """
[campaign]
scenarios = ["figure8", "continuous-wind"]
controllers = ["pid", "mpc", "parallel"]
samples = 4
duration_s = 1.0
[factors]
"plant.mass_scale" = { uniform = [0.9, 1.1], relative = true }
"link.delay_steps" = { values = [0, 2] }
"""
START_TIMEOUT_S = 90.0
STOP_TIMEOUT_S = 10.0


class LoopbackCluster:
    """`dask scheduler` and `dask worker` processes of this Python, on 127.0.0.1."""

    def __init__(self, folder) -> None:
        self.folder = folder
        self.scheduler_file = folder / "scheduler.json"
        self.processes: list[subprocess.Popen] = []

    def start(self, workers: int) -> str:
        self._spawn("scheduler", "--host", "127.0.0.1", "--port", "0",
                    "--dashboard-address", "127.0.0.1:0")  # fmt: skip
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.scheduler_file.exists():
            if time.monotonic() > deadline:
                raise TimeoutError("no Dask scheduler within the start-up timeout")
            time.sleep(0.1)
        address = json.loads(self.scheduler_file.read_text(encoding="utf-8"))["address"]
        for index in range(workers):
            self._spawn("worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                        "--memory-limit", "0", "--name", f"w{index}")  # fmt: skip
        with distributed.Client(address, timeout=START_TIMEOUT_S) as client:
            client.wait_for_workers(workers, timeout=START_TIMEOUT_S)
        return address

    def worker_pids(self) -> list[int]:
        return [p.pid for p in self.processes[1:] if p.poll() is None]

    def stop(self) -> None:
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        for process in self.processes:
            try:
                process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()

    def _spawn(self, *args: str) -> None:
        command = [sys.executable, "-m", "dask", *args]
        if args[0] == "scheduler":
            command += ["--scheduler-file", str(self.scheduler_file)]
        else:
            command += ["--local-directory", str(self.folder)]
        environment = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        with (self.folder / f"{args[0]}-{len(self.processes)}.log").open("w") as log:
            self.processes.append(
                subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=environment)
            )


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    loopback = LoopbackCluster(tmp_path_factory.mktemp("dask"))
    try:
        address = loopback.start(workers=2)
        yield loopback, address
    finally:
        loopback.stop()


def test_the_cluster_gives_the_serial_rows_bit_for_bit(cluster, kit, flights, serial_rows):
    _, address = cluster
    rows = []
    dask = DaskCluster(address, kit)
    dask.run(flights, finish_row, lambda landed: rows.append(landed.value))
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)
    assert len({r["worker"].rsplit("/", 1)[0] for r in rows}) == 2  # both workers flew
    assert dask.dashboard is not None and dask.dashboard.startswith("http://127.0.0.1:")


def test_a_worker_killed_mid_campaign_is_survived(cluster, kit, flights, serial_rows):
    loopback, address = cluster
    rows: list = []

    def on_row(landed) -> None:
        rows.append(landed.value)
        if len(rows) == 3:
            os.kill(loopback.worker_pids()[0], signal.SIGKILL)

    DaskCluster(address, kit).run(flights, finish_row, on_row)
    assert sorted(r["key"] for r in rows) == sorted(serial_rows)
    assert all(r["status"] == "completed" for r in rows)
    assert all(same_outcome(r, serial_rows[r["key"]]) for r in rows)


def test_no_scheduler_is_a_setup_error(kit, flights) -> None:
    with pytest.raises(SetupError, match="no Dask scheduler at tcp://127.0.0.1:9"):
        DaskCluster("tcp://127.0.0.1:9", kit, connect_timeout_s=1.0).run(
            flights[:1], finish_row, print
        )
