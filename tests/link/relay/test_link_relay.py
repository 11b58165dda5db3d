"""UdpRelay: deterministic seeded decisions, their statistics, and the relay on real sockets."""

import time
from collections import Counter

import numpy as np
import pytest

from quadcosim.link.relay.impairment import DOWNSTREAM, UPSTREAM, Impairment, decide
from quadcosim.link.relay.udp_relay import UdpRelay
from quadcosim.link.wire.udp import UdpSocket
from quadcosim.units import MS_PER_S

LOOPBACK = ("127.0.0.1", 0)
N_STATS = 20_000
WAIT_S = 2.0


def _decisions(impairment, seed, n, direction=UPSTREAM):
    return [decide(impairment, seed, direction, i) for i in range(n)]


def _expected_copies(impairment, seed, n):
    """index -> copies the receiver must get, from the pure decisions."""
    return Counter(
        {i: d.copies for i, d in enumerate(_decisions(impairment, seed, n)) if not d.drop}
    )


def _collect(sock, n_expected, idle_s=WAIT_S):
    """Datagram payloads until n_expected arrived or nothing came for idle_s (generous: the
    wait ends at n_expected, so idle_s only bounds a failing test, however loaded the machine)."""
    got = []
    deadline = time.monotonic() + WAIT_S
    while len(got) < n_expected and time.monotonic() < deadline:
        data = sock.recv(idle_s)
        if data is None:
            break
        got.append(int.from_bytes(data[:4], "little"))
    return got


@pytest.fixture()
def target():
    sock = UdpSocket(LOOPBACK)
    sock.open()
    yield sock
    sock.close()


def _run_upstream(target, impairment, seed, n, spacing_s=0.0):
    with UdpRelay(target.address, upstream=impairment, seed=seed) as relay:
        with UdpSocket(LOOPBACK, remote=relay.address) as client:
            for i in range(n):
                client.send(i.to_bytes(4, "little") + b"payload")
                if spacing_s:
                    time.sleep(spacing_s)
            expected = sum(_expected_copies(impairment, seed, n).values())
            got = _collect(target, expected)
    return got, relay.counters[UPSTREAM]


def test_same_seed_same_decisions_other_seed_other_decisions():
    imp = Impairment(delay_ms=5, jitter_ms=2, loss=0.2, duplicate=0.1, reorder=0.1)
    assert _decisions(imp, 7, 500) == _decisions(imp, 7, 500)
    assert _decisions(imp, 7, 500) != _decisions(imp, 8, 500)
    assert _decisions(imp, 7, 500, UPSTREAM) != _decisions(imp, 7, 500, DOWNSTREAM)


def test_decision_statistics():
    imp = Impairment(
        delay_ms=20, jitter_ms=5, loss=0.1, duplicate=0.05, reorder=0.02, reorder_ms=30
    )
    d = _decisions(imp, 3, N_STATS)
    kept = [x for x in d if not x.drop]
    assert np.mean([x.drop for x in d]) == pytest.approx(0.1, abs=0.01)
    assert np.mean([x.copies == 2 for x in kept]) == pytest.approx(0.05, abs=0.01)
    assert np.mean([x.held for x in kept]) == pytest.approx(0.02, abs=0.005)
    plain = np.array([x.delay_s for x in kept if not x.held]) * MS_PER_S
    assert plain.min() >= 15.0 and plain.max() <= 25.0
    assert plain.mean() == pytest.approx(20.0, abs=0.2)
    held = np.array([x.delay_s for x in kept if x.held]) * MS_PER_S
    assert held.min() >= 45.0 and held.max() <= 55.0


def test_no_impairment_is_a_transparent_ordered_relay(target):
    got, counters = _run_upstream(target, Impairment(), seed=0, n=200)
    assert got == list(range(200))
    assert (counters.received, counters.forwarded, counters.dropped) == (200, 200, 0)


def test_loss_and_duplication_match_the_seeded_decisions(target):
    imp, seed, n = Impairment(loss=0.2, duplicate=0.15), 42, 300
    got, counters = _run_upstream(target, imp, seed, n)
    expected = _expected_copies(imp, seed, n)
    assert Counter(got) == expected
    assert counters.dropped == n - len(expected)
    assert counters.duplicated == sum(expected.values()) - len(expected)
    assert counters.forwarded == len(got)
    assert 0 < counters.dropped < n and counters.duplicated > 0


def test_same_seed_gives_the_same_delivery_twice(target):
    imp = Impairment(loss=0.3, duplicate=0.1)
    first, _ = _run_upstream(target, imp, 5, 150)
    second, _ = _run_upstream(target, imp, 5, 150)
    assert Counter(first) == Counter(second)


def test_reordering_lets_later_packets_overtake(target):
    imp, n = Impairment(reorder=0.2, reorder_ms=40), 100
    got, counters = _run_upstream(target, imp, seed=1, n=n)
    held = {i for i, d in enumerate(_decisions(imp, 1, n)) if d.held}
    assert held
    assert sorted(got) == list(range(n))
    assert got != list(range(n))
    assert counters.reordered > 0
    overtaken = {i for pos, i in enumerate(got) if any(j > i for j in got[:pos])}
    assert overtaken <= held  # only held packets arrive after a later one


@pytest.mark.realtime
def test_delay_holds_packets_at_least_the_delay(target):
    with UdpRelay(target.address, upstream=Impairment(delay_ms=40)) as relay:
        with UdpSocket(LOOPBACK, remote=relay.address) as client:
            start = time.monotonic()
            client.send(b"\x00\x00\x00\x00late")
            assert target.recv(WAIT_S) is not None
            assert time.monotonic() - start >= 0.039


def test_downstream_replies_reach_the_client(target):
    imp_down = Impairment(loss=1.0)
    with UdpRelay(target.address, upstream=Impairment(), downstream=Impairment()) as relay:
        with UdpSocket(LOOPBACK, remote=relay.address) as client:
            client.send(b"\x01\x00\x00\x00ask")
            assert target.recv(WAIT_S) is not None
            target.send(b"\x02\x00\x00\x00answer")
            assert client.recv(WAIT_S) == b"\x02\x00\x00\x00answer"
    with UdpRelay(target.address, downstream=imp_down) as relay:
        with UdpSocket(LOOPBACK, remote=relay.address) as client:
            client.send(b"\x01\x00\x00\x00ask")
            assert target.recv(WAIT_S) is not None
            target.send(b"\x02\x00\x00\x00answer")
            assert client.recv(0.1) is None
    assert relay.counters[DOWNSTREAM].dropped == 1


def test_in_flight_queue_is_bounded(target):
    imp, n = Impairment(delay_ms=200), 50
    with UdpRelay(target.address, upstream=imp, max_in_flight=10) as relay:
        with UdpSocket(LOOPBACK, remote=relay.address) as client:
            for i in range(n):
                client.send(i.to_bytes(4, "little"))
            got = _collect(target, 10, idle_s=0.5)
    assert len(got) == 10
    assert relay.counters[UPSTREAM].overflow == n - 10


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(loss=1.5), "loss"),
        (dict(duplicate=-0.1), "duplicate"),
        (dict(delay_ms=-1.0), "delay_ms"),
        (dict(jitter_ms=float("nan")), "jitter_ms"),
    ],
)
def test_impairment_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Impairment(**kwargs)
