"""MAVLink 2 message signing: the shared key file and the signing settings of one endpoint."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from quadcosim.errors import InputError
from quadcosim.small_file import read_small_file

SIGNING_KEY_BYTES = 32
MAX_KEY_FILE_BYTES = 4096
"""Read at most this much of a key file: enough to say what a wrong one holds."""
_TEXT_BYTES = frozenset(b"\t\n\r" + bytes(range(0x20, 0x7F)))
"""Printable ASCII and whitespace: 32 random bytes are all of it with odds below 1e-13."""
SIGNING_EPOCH_UNIX_S = 1_420_070_400
"""MAVLink signing timestamps count 10 µs units since 2015-01-01T00:00:00Z."""
SIGNING_TICKS_PER_S = 100_000
MAX_LINK_ID = 255
SIGNATURE_BYTES = 13
"""A MAVLink 2 signature block: link id (1 byte), timestamp (6), signature (6)."""
_MAVLINK2_MAGIC = 0xFD
_IFLAG_SIGNED = 0x01
_TIMESTAMP_BYTES = 6


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte secret key stored raw in `path` (e.g. `head -c 32 /dev/urandom > key`).

    InputError naming the file when it is not one (docs/mavlink.md §7): missing, not a regular
    file, not 32 bytes, one byte repeated (no secret: `/dev/zero`, a preallocated file), or
    text (a passphrase, hex or base64 where the raw bytes belong)."""
    path = Path(path)
    key = read_small_file(path, MAX_KEY_FILE_BYTES, "signing key", "a file of 32 bytes")
    problem = key_problem(key)
    if problem:
        raise InputError(f"signing key file {str(path)!r} {problem}")
    return key


def key_problem(key: bytes) -> str:
    """Why `key` (a key file's bytes) is no MAVLink 2 signing key, or '' when it is one."""
    text = all(byte in _TEXT_BYTES for byte in key)
    if len(key) != SIGNING_KEY_BYTES:
        hint = (
            " (it is text: the file holds the raw bytes, e.g. from head -c 32 /dev/urandom)"
            if text and key
            else ""
        )
        return (
            f"holds {len(key)} bytes; a MAVLink 2 key is exactly {SIGNING_KEY_BYTES} bytes" + hint
        )
    if len(set(key)) == 1:
        return (
            f"holds one byte (0x{key[0]:02x}) 32 times: no secret; make a key with "
            "head -c 32 /dev/urandom"
        )
    if text:
        return (
            "holds 32 bytes of text (a passphrase, hex or base64?); a key is 32 raw random "
            "bytes, e.g. from head -c 32 /dev/urandom"
        )
    return ""


def signing_timestamp_now(unix_time_s: float | None = None) -> int:
    """Current MAVLink signing timestamp (10 µs units since 2015-01-01)."""
    now = time.time() if unix_time_s is None else unix_time_s
    return int(max(now - SIGNING_EPOCH_UNIX_S, 0.0) * SIGNING_TICKS_PER_S)


def packet_signature(packet: bytes | bytearray) -> tuple[int, int] | None:
    """(link id, timestamp) of a signed MAVLink 2 packet, None for an unsigned one."""
    if len(packet) < SIGNATURE_BYTES + 3 or packet[0] != _MAVLINK2_MAGIC:
        return None
    if not packet[2] & _IFLAG_SIGNED:
        return None
    block = bytes(packet[-SIGNATURE_BYTES:])
    return block[0], int.from_bytes(block[1 : 1 + _TIMESTAMP_BYTES], "little")


@dataclass(frozen=True, slots=True)
class SigningConfig:
    """How an endpoint signs: secret key (32 bytes), its outgoing link_id, and the start timestamp.

    With signing on, every outgoing packet is signed and every incoming packet must carry a valid
    signature with a timestamp newer than the last one seen on its (link, system, component)
    stream; unsigned packets are rejected (no allow-unsigned exceptions).
    """

    secret_key: bytes
    link_id: int = 0
    initial_timestamp: int | None = None
    """10 µs units since 2015-01-01; None = now."""

    def __post_init__(self) -> None:
        if not isinstance(self.secret_key, bytes) or len(self.secret_key) != SIGNING_KEY_BYTES:
            size = len(self.secret_key) if isinstance(self.secret_key, bytes) else "non-bytes"
            raise InputError(
                f"SigningConfig.secret_key must be {SIGNING_KEY_BYTES} bytes, got {size}"
            )
        if not 0 <= self.link_id <= MAX_LINK_ID:
            raise InputError(
                f"SigningConfig.link_id must be in [0, {MAX_LINK_ID}], got {self.link_id}"
            )

    @classmethod
    def from_key_file(cls, path: str | Path, link_id: int = 0) -> SigningConfig:
        """Signing with the key stored in `path` (see load_signing_key)."""
        return cls(load_signing_key(path), link_id)
