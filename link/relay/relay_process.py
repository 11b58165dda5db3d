"""The impairment relay in a process of its own, so its timing does not share a GIL with the
simulator (a relay thread would wait for the interpreter while the simulator steps the plant).

Child side: `python -m quadcosim.link.relay.relay_process --target HOST:PORT --impairment JSON
--seed N` prints READY_PREFIX + HOST:PORT once relaying, and COUNTERS_PREFIX + JSON at exit
(SIGTERM, or when its parent is gone). Parent side: RelayProcess.start() / close().
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import subprocess
import sys
import threading
from dataclasses import asdict

from quadcosim.errors import SetupError
from quadcosim.link.relay.impairment import Impairment
from quadcosim.link.relay.udp_relay import UdpRelay
from quadcosim.link.wire.udp import Address, format_address, parse_address

READY_PREFIX = "quadcosim relay: listening on "
COUNTERS_PREFIX = "quadcosim relay: counters "
START_TIMEOUT_S = 20.0
STOP_GRACE_S = 2.0
PARENT_POLL_S = 0.1


class RelayProcess:
    """A UdpRelay (udp_relay.py) between clients of `address` and `target`, in a child."""

    def __init__(self, target: Address, impairment: Impairment, seed: int = 0) -> None:
        self.target = target
        self.impairment = impairment
        self.seed = seed
        self.address: Address | None = None
        self.counters: dict | None = None
        """{"upstream": {...}, "downstream": {...}} (RelayCounters) after close()."""
        self._process: subprocess.Popen | None = None

    def start(self) -> Address:
        """Spawn the relay and return the address clients send to."""
        argv = [
            sys.executable,
            "-m",
            "quadcosim.link.relay.relay_process",
            "--target",
            format_address(self.target),
            "--impairment",
            json.dumps(asdict(self.impairment)),
            "--seed",
            str(self.seed),
        ]
        self._process = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        ready, _, _ = select.select([self._process.stdout], [], [], START_TIMEOUT_S)
        line = self._process.stdout.readline() if ready else ""
        if not line.startswith(READY_PREFIX):
            self.close()
            raise SetupError(f"the relay process did not start: {line.strip() or 'no output'}")
        self.address = parse_address(line[len(READY_PREFIX) :].strip())
        return self.address

    def close(self) -> None:
        """Stop the relay, read its counters; safe to call twice."""
        process, self._process = self._process, None
        if process is None:
            return
        if process.poll() is None:
            process.terminate()
        try:
            output, _ = process.communicate(timeout=STOP_GRACE_S)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
        for line in (output or "").splitlines():
            if line.startswith(COUNTERS_PREFIX):
                self.counters = json.loads(line[len(COUNTERS_PREFIX) :])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="quadcosim.link.relay.relay_process")
    parser.add_argument("--target", required=True, type=parse_address)
    parser.add_argument("--listen", default="127.0.0.1:0", type=parse_address)
    parser.add_argument("--impairment", required=True, help="Impairment fields as JSON")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    impairment = Impairment(**json.loads(args.impairment))
    relay = UdpRelay(
        args.target, args.listen, upstream=impairment, downstream=impairment, seed=args.seed
    )
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    parent = os.getppid()
    relay.start()
    try:
        print(READY_PREFIX + format_address(relay.address), flush=True)
        while not stop.wait(PARENT_POLL_S) and os.getppid() == parent:
            pass
    finally:
        relay.close()
        counters = dict(
            zip(("upstream", "downstream"), (c.as_dict() for c in relay.counters), strict=True)
        )
        print(COUNTERS_PREFIX + json.dumps(counters), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
