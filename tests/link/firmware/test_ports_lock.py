"""The SITL's ports lock: one firmware flight at a time, a bounded wait, the holder named."""

import os
import subprocess
import sys
import threading

import pytest

from quadcosim.link.firmware.ports_lock import PortsBusy, ports_lock_path, take_ports

PORTS = (9002, 9003)
HOLDER = (
    "import sys, time\n"
    "from pathlib import Path\n"
    "from quadcosim.link.firmware.ports_lock import take_ports\n"
    "take_ports(Path(sys.argv[1]), (9002, 9003))\n"
    "print('held', flush=True)\n"
    "time.sleep(600)\n"
)


@pytest.fixture()
def holder(tmp_path):
    """Another process that holds the lock at tmp_path/ports.lock until killed."""
    path = tmp_path / "ports.lock"
    process = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(path)], stdout=subprocess.PIPE, text=True
    )
    assert process.stdout.readline().strip() == "held"
    yield path, process
    process.kill()
    process.wait()
    process.stdout.close()


def test_a_held_lock_is_waited_for_then_refused_naming_the_holder(holder):
    path, process = holder
    with pytest.raises(PortsBusy, match=f"pid {process.pid} held the SITL's ports 9002, 9003"):
        take_ports(path, PORTS, wait_s=0.3)


def test_the_lock_is_taken_once_its_holder_ends(holder):
    path, process = holder
    taken = []
    waiter = threading.Thread(target=lambda: taken.append(take_ports(path, PORTS, wait_s=60)))
    waiter.start()
    process.kill()  # the flight ends while the next one waits
    waiter.join(timeout=60)
    assert len(taken) == 1
    assert path.read_text() == str(os.getpid())
    os.close(taken[0])


def test_a_process_that_left_its_own_flight_open_is_told_so(tmp_path):
    path = tmp_path / "ports.lock"
    first = take_ports(path, PORTS)
    try:
        with pytest.raises(PortsBusy, match=r"\(this process itself\)"):
            take_ports(path, PORTS, wait_s=0.2)
    finally:
        os.close(first)
    os.close(take_ports(path, PORTS, wait_s=0.2))  # freed: taken at once


def test_every_cache_of_the_machine_takes_the_same_lock(monkeypatch, tmp_path):
    """The ports are the machine's: a flight with another QUADCOSIM_CACHE_DIR (a CI run's
    beside a user's) must wait for the same lock, or its SITL fails to bind them."""
    paths = set()
    for cache in ("a", "b"):
        monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path / cache))
        paths.add(ports_lock_path())
    assert len(paths) == 1
    assert not ports_lock_path().is_relative_to(tmp_path)
