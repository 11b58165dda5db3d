"""UdpSocket over loopback: explicit open, timeouts, peers, size and flood bounds."""

import time

import pytest

from quadcosim.link.wire.udp import UdpSocket, format_address, parse_address

LOOPBACK = ("127.0.0.1", 0)
WAIT_S = 1.0


@pytest.fixture()
def pair():
    server = UdpSocket(LOOPBACK)
    server.open()
    client = UdpSocket(LOOPBACK, remote=server.address)
    client.open()
    yield server, client
    client.close()
    server.close()


def test_constructor_opens_nothing():
    sock = UdpSocket(LOOPBACK)
    assert not sock.is_open
    with pytest.raises(RuntimeError, match="not open"):
        sock.address  # noqa: B018
    with pytest.raises(RuntimeError, match="not open"):
        sock.recv(0.0)


def test_round_trip_and_server_learns_its_peer(pair):
    server, client = pair
    assert client.send(b"ping")
    assert server.recv(WAIT_S) == b"ping"
    assert server.peer == client.address
    assert server.send(b"pong")
    assert client.recv(WAIT_S) == b"pong"
    assert (server.counters.received, server.counters.sent) == (1, 1)


def test_peer_not_learned_when_told_not_to():
    server = UdpSocket(LOOPBACK, learn_peer=False)
    with server:
        with UdpSocket(LOOPBACK, remote=server.address) as client:
            client.send(b"hello")
            data, sender = server.recv_from(WAIT_S)
            assert data == b"hello" and sender == client.address
            assert server.peer is None
            assert not server.send(b"nobody to answer")
            assert server.counters.send_errors == 1


def test_recv_times_out_with_none(pair):
    server, _ = pair
    assert server.recv(0.0) is None
    assert server.recv(0.02) is None
    with pytest.raises(ValueError, match="timeout_s"):
        server.recv(-1.0)


def test_an_idle_wait_blocks_yet_returns_a_datagram_that_arrives_during_it(pair):
    server, client = pair
    start_cpu_s = time.thread_time()
    assert server.wait_from(0.1, spin_s=0.0, idle_s=0.1) is None
    assert time.thread_time() - start_cpu_s < 0.05  # blocked: a spin would take the 0.1 s
    client.send(b"early")
    assert server.wait_from(WAIT_S, spin_s=0.001, idle_s=WAIT_S)[0] == b"early"


def test_oversized_datagram_is_dropped_and_counted():
    with UdpSocket(LOOPBACK, max_datagram_bytes=100) as server:
        with UdpSocket(LOOPBACK, remote=server.address) as client:
            client.send(b"x" * 101)
            client.send(b"y" * 100)
            assert server.recv(WAIT_S) == b"y" * 100
            assert server.counters.oversized == 1


def test_fixed_remote_ignores_other_senders(pair):
    server, client = pair
    with UdpSocket(LOOPBACK, remote=server.address) as intruder:
        intruder.send_to(b"spoof", client.address)
        server.send_to(b"real", client.address)
        assert client.recv(WAIT_S) == b"real"
        assert client.counters.foreign_address == 1


def test_flood_is_bounded_by_the_kernel_buffer():
    requested = 4096
    with UdpSocket(LOOPBACK, rcvbuf_bytes=requested) as server:
        assert 0 < server.kernel_rcvbuf_bytes <= 2 * requested
        with UdpSocket(LOOPBACK, remote=server.address) as client:
            n_sent = 2000
            for i in range(n_sent):
                client.send(i.to_bytes(4, "little") * 50)
            received = server.drain(n_sent)
    assert 0 < len(received) < n_sent // 4  # the rest never reached user space


def test_drain_respects_max_count(pair):
    server, client = pair
    for i in range(10):
        client.send(bytes([i]))
    assert server.recv(WAIT_S) == b"\x00"
    first = server.drain(3)
    assert first == [b"\x01", b"\x02", b"\x03"]
    with pytest.raises(ValueError, match="max_count"):
        server.drain(0)


def test_send_to_closed_port_never_raises():
    with UdpSocket(LOOPBACK) as gone:
        dead = gone.address
    with UdpSocket(LOOPBACK, remote=dead) as client:
        for _ in range(3):
            client.send(b"anyone?")
            assert client.recv(0.01) is None


def test_open_twice_and_close_twice():
    sock = UdpSocket(LOOPBACK)
    sock.open()
    with pytest.raises(RuntimeError, match="already open"):
        sock.open()
    sock.close()
    sock.close()
    assert not sock.is_open


def test_bind_failure_names_the_address():
    with UdpSocket(LOOPBACK) as taken:
        with pytest.raises(OSError, match=format_address(taken.address)):
            UdpSocket(taken.address).open()


def test_parse_address():
    assert parse_address("127.0.0.1:14550") == ("127.0.0.1", 14550)
    assert parse_address("localhost:0") == ("localhost", 0)
    for bad in ("14550", "host:", ":14550", "host:port", "host:70000"):
        with pytest.raises(ValueError, match="HOST:PORT"):
            parse_address(bad)


@pytest.mark.parametrize("kwargs", [dict(rcvbuf_bytes=0), dict(max_datagram_bytes=-1)])
def test_bad_sizes(kwargs):
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        UdpSocket(LOOPBACK, **kwargs)
