"""A real-time flight watched by a ground-station client process (a MAVSDK or pymavlink script):
the client started, the flight run by the CLI towards the port the client listens on, what the
client printed and the flight's trajectory.csv and events read back."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from quadcosim.cli import main

LISTENING = "listening on "
"""The line a client prints first: `listening on HOST:PORT`."""


def fly_with_client(client: list[str], run: list[str], out: Path, wait_s: float):
    """(the client's last JSON line, trajectory.csv by column, result.json's events) of
    `quadcosim run` with `run`'s flags, streaming to the client (`python client...`), which
    the flight waits for (--gcs-wait-s wait_s)."""
    process = subprocess.Popen(
        [sys.executable, *client], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    try:
        line = process.stdout.readline()
        assert line.startswith(LISTENING), line
        address = line[len(LISTENING) :].strip()
        code = main([*run, "--gcs", address, "--gcs-wait-s", str(wait_s), "--out", str(out)])
        output, _ = process.communicate(timeout=wait_s + 30)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert code == 0
    seen = json.loads(output.strip().splitlines()[-1])
    with (out / "trajectory.csv").open() as file:
        rows = list(csv.DictReader(file))
    columns = {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}
    events = json.loads((out / "result.json").read_text())["events"]
    return seen, columns, events
