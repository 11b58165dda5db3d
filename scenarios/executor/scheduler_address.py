"""The address of a Dask scheduler (`campaign run --scheduler`), checked before anything
connects: tcp://HOST:PORT, or HOST:PORT (Dask's default scheme is tcp). Dask itself is not
imported here, so the command line checks the flag without it."""

from __future__ import annotations

from quadcosim.errors import InputError

SCHEDULER_TIMEOUT_S = 30.0
"""How long a client waits for a scheduler to accept the connection and answer as one [s]."""
SCHEME = "tcp://"
MAX_PORT = 65535
FORM = "tcp://HOST:PORT of a Dask scheduler"


def scheduler_address(text: str) -> str:
    """`text` as tcp://HOST:PORT (HOST a name, an IPv4 address or a bracketed IPv6 one);
    InputError naming the text when it is not one."""
    host, colon, port = str(text).removeprefix(SCHEME).rpartition(":")
    bracketed = host.startswith("[") and host.endswith("]") and len(host) > 2
    if not colon or not host or any(c.isspace() or c in "/@" for c in host):
        raise InputError(f"expected {FORM}, got {text!r}")
    if (":" in host or host.startswith("[")) and not bracketed:
        raise InputError(f"expected {FORM} (an IPv6 HOST in brackets), got {text!r}")
    if not port.isdigit() or not 1 <= int(port) <= MAX_PORT:
        raise InputError(f"expected {FORM} with a port in 1..{MAX_PORT}, got {text!r}")
    return f"{SCHEME}{host}:{int(port)}"
