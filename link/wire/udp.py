"""A small bounded UDP socket: explicit open(), receive with timeout, a peer it answers to.

Memory stays bounded under a flood: the kernel queue is capped by SO_RCVBUF, each receive reads
one datagram of at most max_datagram_bytes (longer ones are dropped and counted), and drain()
reads at most max_count datagrams per call. Nothing is queued in Python.
"""

from __future__ import annotations

import math
import os
import select
import socket
import time
from dataclasses import dataclass

from quadcosim.errors import InputError, SetupError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_RCVBUF_BYTES = 256 * 1024
DEFAULT_MAX_DATAGRAM_BYTES = 4096
MAX_PORT = 65535
POLL_BATCH = 64
"""poll_from() reads at most this many datagrams looking for an acceptable one."""

Address = tuple[str, int]


def parse_address(text: str) -> Address:
    """'HOST:PORT' -> (host, port); ValueError naming the text when it is not one."""
    host, sep, port_text = str(text).rpartition(":")
    if not sep or not host or not port_text.isdigit() or not 0 <= int(port_text) <= MAX_PORT:
        raise InputError(f"address must be HOST:PORT with a port in 0..{MAX_PORT}, got {text!r}")
    return host.strip("[]"), int(port_text)


def format_address(address: Address) -> str:
    """(host, port) -> 'HOST:PORT'."""
    return f"{address[0]}:{address[1]}"


@dataclass
class UdpCounters:
    """Datagrams through one socket."""

    received: int = 0
    sent: int = 0
    oversized: int = 0
    foreign_address: int = 0
    """Datagrams from an address other than the fixed remote."""
    send_errors: int = 0
    receive_errors: int = 0
    """ICMP errors (e.g. port unreachable) reported by the kernel."""


class UdpSocket:
    """One UDP socket bound to `local`, sending to `remote` or to a peer it learns.

    remote given: only datagrams from that address are accepted. remote None (a server
    waiting for its first client): with learn_peer the socket answers whoever sent the latest
    datagram; without it the caller sets `peer` itself, e.g. once a packet has proven valid.
    """

    def __init__(
        self,
        local: Address = (DEFAULT_HOST, 0),
        remote: Address | None = None,
        *,
        learn_peer: bool = True,
        rcvbuf_bytes: int = DEFAULT_RCVBUF_BYTES,
        max_datagram_bytes: int = DEFAULT_MAX_DATAGRAM_BYTES,
    ) -> None:
        if rcvbuf_bytes <= 0:
            raise ValueError(f"rcvbuf_bytes must be > 0, got {rcvbuf_bytes}")
        if max_datagram_bytes <= 0:
            raise ValueError(f"max_datagram_bytes must be > 0, got {max_datagram_bytes}")
        self.local = local
        self.remote = remote
        self.rcvbuf_bytes = rcvbuf_bytes
        self.max_datagram_bytes = max_datagram_bytes
        self.learn_peer = learn_peer
        self.counters = UdpCounters()
        self.peer: Address | None = None
        self._sock: socket.socket | None = None

    @property
    def is_open(self) -> bool:
        return self._sock is not None

    def open(self) -> None:
        """Create and bind the socket and cap its kernel receive buffer."""
        if self._sock is not None:
            raise RuntimeError(f"UDP socket on {format_address(self.local)} is already open")
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.rcvbuf_bytes)
            sock.bind(self.local)
            if self.remote is not None:
                self.peer = (socket.gethostbyname(self.remote[0]), self.remote[1])
        except OSError as err:
            sock.close()
            raise SetupError(
                f"cannot open UDP {format_address(self.local)} -> "
                f"{self.remote and format_address(self.remote)}: {err}"
            ) from err
        sock.setblocking(False)
        self._sock = sock

    def close(self) -> None:
        """Close the socket; safe to call twice."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> UdpSocket:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def address(self) -> Address:
        """The bound (host, port), with the port the kernel chose when 0 was asked."""
        return self._open_socket().getsockname()[:2]

    @property
    def kernel_rcvbuf_bytes(self) -> int:
        """SO_RCVBUF as the kernel set it (Linux doubles the requested value)."""
        return self._open_socket().getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)

    def fileno(self) -> int:
        return self._open_socket().fileno()

    def send(self, data: bytes) -> bool:
        """Send to the remote / latest peer; False (counted) when there is none or it fails."""
        if self.peer is None:
            self.counters.send_errors += 1
            return False
        return self.send_to(data, self.peer)

    def send_to(self, data: bytes, address: Address) -> bool:
        """Send one datagram to `address`; False (counted) when the kernel refuses it."""
        try:
            self._open_socket().sendto(data, address)
        except OSError:  # would block, ICMP unreachable, no route
            self.counters.send_errors += 1
            return False
        self.counters.sent += 1
        return True

    def recv_from(self, timeout_s: float) -> tuple[bytes, Address] | None:
        """The next acceptable datagram and its sender, waiting at most timeout_s (0: poll)."""
        return self.wait_from(timeout_s)

    def poll_from(self) -> tuple[bytes, Address] | None:
        """The next acceptable datagram already waiting and its sender, or None; never blocks.

        The hot-path receive: no timeout bookkeeping, at most POLL_BATCH reads per call.
        """
        sock = self._open_socket()
        for _ in range(POLL_BATCH):
            try:
                data, sender = sock.recvfrom(self.max_datagram_bytes + 1)
            except BlockingIOError:
                return None
            except ConnectionError:  # ICMP error from an earlier send
                self.counters.receive_errors += 1
                continue
            if self._accept(data, sender[:2]):
                return data, sender[:2]
        return None

    def wait_from(
        self, timeout_s: float, spin_s: float = 0.0, idle_s: float = 0.0
    ) -> tuple[bytes, Address] | None:
        """The next acceptable datagram within timeout_s: block for up to idle_s, then
        busy-poll for up to spin_s (a wake-up from a blocking wait costs tens of µs), then
        block for the rest.

        The busy-poll yields the CPU between polls (sched_yield), so on a loaded machine it
        does not take the core from the process it is waiting for.
        """
        if not (math.isfinite(timeout_s) and timeout_s >= 0.0):
            raise ValueError(f"timeout_s must be finite and >= 0, got {timeout_s!r}")
        now = time.perf_counter()
        deadline = now + timeout_s
        spin_start = now + min(max(idle_s, 0.0), timeout_s)
        spin_end = spin_start + max(spin_s, 0.0)
        while True:
            received = self.poll_from()
            if received is not None:
                return received
            now = time.perf_counter()
            if now >= deadline:
                return None
            if spin_start <= now < spin_end:
                os.sched_yield()
            else:
                wake = spin_start if now < spin_start else deadline
                select.select([self._open_socket()], [], [], wake - now)

    def recv(self, timeout_s: float) -> bytes | None:
        """The next acceptable datagram, waiting at most timeout_s; None on timeout."""
        received = self.recv_from(timeout_s)
        return None if received is None else received[0]

    def drain(self, max_count: int) -> list[bytes]:
        """Up to max_count datagrams already waiting, without blocking."""
        if max_count <= 0:
            raise ValueError(f"max_count must be > 0, got {max_count}")
        out: list[bytes] = []
        while len(out) < max_count and (received := self.poll_from()) is not None:
            out.append(received[0])
        return out

    def _accept(self, data: bytes, sender: Address) -> bool:
        if len(data) > self.max_datagram_bytes:
            self.counters.oversized += 1
            return False
        if self.remote is not None and sender != self.peer:
            self.counters.foreign_address += 1
            return False
        self.counters.received += 1
        if self.remote is None and self.learn_peer:
            self.peer = sender
        return True

    def _open_socket(self) -> socket.socket:
        if self._sock is None:
            raise RuntimeError(
                f"UDP socket on {format_address(self.local)} is not open; call open() first"
            )
        return self._sock
