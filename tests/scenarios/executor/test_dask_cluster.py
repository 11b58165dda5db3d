"""A real Dask cluster on loopback: the local rows bit for bit, a killed worker survived, a
killed scheduler's flights left to --resume, and what is not a scheduler refused in time."""

import http.server
import importlib.util
import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

if importlib.util.find_spec("distributed") is None:  # found, not imported: see DaskCluster
    pytest.skip("could not import 'distributed': not installed", allow_module_level=True)

from quadcosim import cli  # noqa: E402
from quadcosim.errors import SetupError  # noqa: E402
from quadcosim.scenarios.campaign.journal import read_table  # noqa: E402
from quadcosim.scenarios.campaign.rows import finish_row, same_outcome  # noqa: E402


def DaskCluster(*args, **kwargs):  # noqa: N802 (the class it stands for)
    """scenarios/executor/dask_cluster.py's DaskCluster, imported when a test first builds one:
    distributed costs every test collection about 0.25 s of CPU, on workers that never run these."""
    from quadcosim.scenarios.executor.dask_cluster import DaskCluster as cluster_class

    return cluster_class(*args, **kwargs)


def _client(address: str, timeout_s: float):
    """A distributed.Client of the scheduler at `address` (imported here, as DaskCluster)."""
    import distributed

    return distributed.Client(address, timeout=timeout_s)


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
        with _client(address, START_TIMEOUT_S) as client:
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
def clusters(tmp_path_factory):
    """current() -> (LoopbackCluster, address): the module's cluster of two workers, started
    again only when a test has killed its scheduler. The test that kills it comes last in the
    file, so the module starts one cluster (a scheduler and two workers: 3 Dask processes)."""
    started: list[tuple[LoopbackCluster, str]] = []

    def current() -> tuple[LoopbackCluster, str]:
        if not started or started[-1][0].processes[0].poll() is not None:
            loopback = LoopbackCluster(tmp_path_factory.mktemp("dask"))
            started.append((loopback, ""))
            started[-1] = (loopback, loopback.start(workers=2))
        return started[-1]

    try:
        yield current
    finally:
        for loopback, _ in started:
            loopback.stop()


@pytest.fixture
def cluster(clusters):
    """The module's live cluster: (LoopbackCluster, address)."""
    return clusters()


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


HANDSHAKE_TIMEOUT_S = 0.5
"""The handshake timeout of the tests against listeners that are not Dask. They never answer,
so the wait always runs out and its length changes nothing the tests assert: the one deadline
covers the TCP connect too, and Dask's inner connect timeout starts after it, so the message is
"did not answer" however long either step takes. (A real scheduler on loopback answers the same
check in 7.6 ms median and 23 ms at worst over 30 checks with both cores loaded, load average 7;
the cluster tests pass it with the default 30 s.) 0.5 s, not 2: each such test waits it out."""
NOT_FLOWN_EXIT_CODE = 4  # README, "Exit codes"


class SchedulerKiller(io.StringIO):
    """A campaign's stderr that SIGKILLs the scheduler at the first progress line (written
    when the first flight lands), so the kill comes mid-campaign on any machine."""

    def __init__(self, scheduler: subprocess.Popen) -> None:
        super().__init__()
        self.scheduler = scheduler

    def write(self, text: str) -> int:
        if "flights" in text and self.scheduler.poll() is None:
            self.scheduler.kill()
            self.scheduler.wait()
        return super().write(text)


ONE_SCENARIO = CAMPAIGN.replace('"figure8", "continuous-wind"', '"figure8"').replace(
    "samples = 4", "samples = 2"
)
"""12 of CAMPAIGN's flights: a flight's key is its own (scenario, sample, seed, factors, link,
controller), so these have the keys, and the serial rows, of the module's flights."""


def test_an_http_server_is_not_a_scheduler(kit, flights) -> None:
    """Issue 24, 4: Dask's own connect timeout covers only the TCP connect, and the handshake
    then waited for ever; the handshake has a timeout of its own."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    address = f"tcp://127.0.0.1:{server.server_address[1]}"
    try:
        with pytest.raises(SetupError, match=f"{address} did not answer as a Dask scheduler"):
            DaskCluster(address, kit, connect_timeout_s=HANDSHAKE_TIMEOUT_S).run(
                flights[:1], finish_row, print
            )
    finally:
        server.shutdown()
        server.server_close()


def test_a_silent_listener_is_not_a_scheduler(tmp_path, capsys) -> None:
    """The same through the command line, with the timeout of --scheduler-timeout."""
    with socket.create_server(("127.0.0.1", 0)) as listener:
        address = f"tcp://127.0.0.1:{listener.getsockname()[1]}"
        flags = ["--scheduler", address, "--scheduler-timeout", str(HANDSHAKE_TIMEOUT_S)]
        code = cli.main(["campaign", "run", "smoke", "--out", str(tmp_path / "out"), *flags])
    assert code == 2
    error = capsys.readouterr().err
    expected = f"{address} did not answer as a Dask scheduler within {HANDSHAKE_TIMEOUT_S:g} s"
    assert expected in error, error


def test_a_dask_worker_is_not_a_scheduler(cluster, kit, flights) -> None:
    _, address = cluster
    with _client(address, START_TIMEOUT_S) as client:
        worker = next(iter(client.scheduler_info()["workers"]))
    with pytest.raises(SetupError, match=f"{worker} is a Dask Worker, not a scheduler"):
        DaskCluster(worker, kit).run(flights[:1], finish_row, print)


def test_a_scheduler_killed_mid_campaign_leaves_its_flights_to_resume(
    tmp_path, monkeypatch, capsys, serial_rows, cluster
) -> None:
    """Issue 24, 2: the flights the lost scheduler never flew are not stored as `failed` rows;
    the campaign ends with exit code 4, and --resume flies exactly them, each stored once.
    On the module's cluster, whose scheduler it kills: last in the file (after it, a test of
    the cluster would start another)."""
    campaign = tmp_path / "c.toml"
    campaign.write_text(ONE_SCENARIO, encoding="utf-8")
    planned = 12
    out = tmp_path / "out"
    loopback, address = cluster
    try:
        monkeypatch.setattr(sys, "stderr", SchedulerKiller(loopback.processes[0]))
        run = ["campaign", "run", str(campaign), "--out", str(out), "--no-report"]
        assert cli.main([*run, "--scheduler", address]) == NOT_FLOWN_EXIT_CODE
        monkeypatch.undo()
    finally:
        loopback.stop()
    summary = capsys.readouterr().out
    stored = read_table(out).to_pylist()
    assert 0 < len(stored) < planned, summary
    assert {row["status"] for row in stored} == {"completed"}
    assert f"{planned - len(stored)} not flown" in summary
    assert cli.main([*run, "--resume", "--workers", "1"]) == 0
    resumed = capsys.readouterr().out
    assert f"{planned - len(stored)} flights flown" in resumed
    assert f"{len(stored)} already stored" in resumed
    rows = read_table(out).to_pylist()
    assert len({row["key"] for row in rows}) == len(rows) == planned  # each exactly once
    assert all(same_outcome(row, serial_rows[row["key"]]) for row in rows)
