"""A UDP relay that impairs a link (impairment.py decides each datagram's fate), in a thread.

    client --> [listen] relay [back] --> target        (direction UPSTREAM)
    client <-- [listen] relay [back] <-- target        (direction DOWNSTREAM)

The relay runs in a thread started by start(); counters say what it did. The bench runs it in
a process of its own (relay_process.py).
"""

from __future__ import annotations

import heapq
import selectors
import threading
import time
from dataclasses import dataclass, field, fields

from quadcosim.link.relay.impairment import DOWNSTREAM, UPSTREAM, Impairment, decide
from quadcosim.link.wire.udp import DEFAULT_HOST, Address, UdpSocket

POLL_S = 0.005
"""Longest the relay thread sleeps before it looks at its stop flag again."""
DEFAULT_MAX_IN_FLIGHT = 4096
READ_BATCH = 64


@dataclass
class RelayCounters:
    """Datagrams through one direction of the relay."""

    received: int = 0
    forwarded: int = 0
    """Datagrams sent on, duplicate copies included."""
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    """Datagrams sent after one that arrived later than them."""
    overflow: int = 0
    """Dropped because max_in_flight datagrams were already waiting."""
    send_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(order=True)
class _Pending:
    due_s: float
    order: int
    direction: int = field(compare=False)
    index: int = field(compare=False)
    data: bytes = field(compare=False)


class UdpRelay:
    """Relays between clients of `listen` and `target`, impairing each direction."""

    def __init__(
        self,
        target: Address,
        listen: Address = (DEFAULT_HOST, 0),
        *,
        upstream: Impairment | None = None,
        downstream: Impairment | None = None,
        seed: int = 0,
        max_in_flight: int = DEFAULT_MAX_IN_FLIGHT,
    ) -> None:
        if max_in_flight <= 0:
            raise ValueError(f"max_in_flight must be > 0, got {max_in_flight}")
        self.impairments = (upstream or Impairment(), downstream or Impairment())
        self.seed = seed
        self.max_in_flight = max_in_flight
        self.counters = (RelayCounters(), RelayCounters())
        self._front = UdpSocket(listen)
        self._back = UdpSocket((DEFAULT_HOST, 0), remote=target)
        self._pending: list[_Pending] = []
        self._next_index = [0, 0]
        self._highest_sent = [-1, -1]
        self._order = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    @property
    def address(self) -> Address:
        """Where clients send to (the listen socket's bound address)."""
        return self._front.address

    def start(self) -> None:
        """Open both sockets and start relaying in a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("UdpRelay is already started")
        self._front.open()
        try:
            self._back.open()
        except OSError:
            self._front.close()
            raise
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="quadcosim-relay", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread, close the sockets (queued datagrams are discarded); safe twice."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            self._thread = None
        self._front.close()
        self._back.close()
        if self._error is not None:
            error, self._error = self._error, None
            raise RuntimeError(f"UdpRelay thread failed: {error!r}") from error

    def __enter__(self) -> UdpRelay:
        self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _run(self) -> None:
        try:
            with selectors.DefaultSelector() as selector:
                selector.register(self._front, selectors.EVENT_READ, UPSTREAM)
                selector.register(self._back, selectors.EVENT_READ, DOWNSTREAM)
                while not self._stop.is_set():
                    for key, _ in selector.select(self._wait_s()):
                        self._receive(key.data)
                    self._send_due()
        except BaseException as err:  # surfaced by close()
            self._error = err

    def _wait_s(self) -> float:
        if not self._pending:
            return POLL_S
        return min(max(self._pending[0].due_s - time.monotonic(), 0.0), POLL_S)

    def _receive(self, direction: int) -> None:
        source = self._front if direction == UPSTREAM else self._back
        for data in source.drain(READ_BATCH):
            counters = self.counters[direction]
            counters.received += 1
            index = self._next_index[direction]
            self._next_index[direction] += 1
            decision = decide(self.impairments[direction], self.seed, direction, index)
            if decision.drop:
                counters.dropped += 1
                continue
            if len(self._pending) + decision.copies > self.max_in_flight:
                counters.overflow += 1
                continue
            counters.duplicated += decision.copies - 1
            due_s = time.monotonic() + decision.delay_s
            for _ in range(decision.copies):
                self._order += 1
                heapq.heappush(self._pending, _Pending(due_s, self._order, direction, index, data))

    def _send_due(self) -> None:
        now = time.monotonic()
        while self._pending and self._pending[0].due_s <= now:
            item = heapq.heappop(self._pending)
            counters = self.counters[item.direction]
            sink = self._back if item.direction == UPSTREAM else self._front
            if not sink.send(item.data):
                counters.send_errors += 1
                continue
            counters.forwarded += 1
            if item.index < self._highest_sent[item.direction]:
                counters.reordered += 1
            self._highest_sent[item.direction] = max(self._highest_sent[item.direction], item.index)
