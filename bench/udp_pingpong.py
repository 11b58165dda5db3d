"""The lockstep floor's wire part: a UDP ping-pong between two Python processes on loopback.

round_trip_us(count) spawns this file as an echo process (`--echo`), then sends `count`
datagrams of ODOMETRY's size one at a time, each answered with one of HIL_ACTUATOR_CONTROLS +
DEBUG_FLOAT_ARRAY's size, and returns the median round trip [µs]. Both sides wait as the link
does: spin = non-blocking reads with sched_yield between them (the link's busy-poll), block = a
blocking recvfrom (the kernel wakes the process). No MAVLink, no Python work besides the loop:
what two Python processes need at least to hand a step over and back.
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time

REQUEST_BYTES = 245
"""An ODOMETRY packet (its covariances cut to one NaN each)."""
ANSWER_BYTES = 104
"""HIL_ACTUATOR_CONTROLS + DEBUG_FLOAT_ARRAY in one datagram (QCS_CTRL's 11 floats)."""
WARM_UP = 200
STOP = b"stop"
WAITS = ("spin", "block")


def _socket(wait: str) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(wait == "block")
    return sock


def _receive(sock: socket.socket, spin: bool) -> tuple[bytes, tuple]:
    while True:
        try:
            return sock.recvfrom(4096)
        except BlockingIOError:
            if spin:
                os.sched_yield()


def echo(wait: str) -> None:
    """Answer every datagram with ANSWER_BYTES until STOP comes (the child's loop)."""
    sock = _socket(wait)
    print(sock.getsockname()[1], flush=True)
    answer = bytes(ANSWER_BYTES)
    while True:
        data, sender = _receive(sock, wait == "spin")
        if data == STOP:
            return
        sock.sendto(answer, sender)


def round_trip_us(count: int, wait: str = "spin") -> float:
    """Median round trip [µs] of `count` request/answer pairs with an echo process."""
    child = subprocess.Popen(
        [sys.executable, __file__, "--echo", wait], stdout=subprocess.PIPE, text=True
    )
    try:
        port = int(child.stdout.readline())
        sock = _socket(wait)
        request, target, spin = bytes(REQUEST_BYTES), ("127.0.0.1", port), wait == "spin"
        times = []
        for index in range(WARM_UP + count):
            start = time.perf_counter_ns()
            sock.sendto(request, target)
            _receive(sock, spin)
            if index >= WARM_UP:
                times.append(time.perf_counter_ns() - start)
        sock.sendto(STOP, target)
        child.wait(timeout=10)
        sock.close()
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    return statistics.median(times) / 1000.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--echo", choices=WAITS, help="run as the echo process")
    parser.add_argument("--count", type=int, default=2000)
    args = parser.parse_args()
    if args.echo:
        echo(args.echo)
        return
    for wait in WAITS:
        print(f"{wait}: {round_trip_us(args.count, wait):.1f} µs per round trip")


if __name__ == "__main__":
    main()
