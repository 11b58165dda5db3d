"""The step codec in C (c/step_codec.c): the four messages of every step built from their
values, framed and read back in one ctypes call each.

ODOMETRY and SET_POSITION_TARGET_LOCAL_NED (simulator -> controller), HIL_ACTUATOR_CONTROLS and
DEBUG_FLOAT_ARRAY (controller -> simulator). The Python of codec.py, setpoints.py and
step_packets.py stays the reference: each function here returns None where the C declines
(a value that does not fit, a packet that is not plainly one of the four), and the caller then
takes the Python path, which raises, counts and says why exactly as without the C. Signed
packets are signed in Python (hashlib) and read by pymavlink. The library is compiled at first
use into quadcosim's cache (c_library.py); with no C compiler, or with
QUADCOSIM_LINK_CODEC=python, the link runs the Python codec after a one-line notice (none for
the variable). The tests hold both to pymavlink's bytes and to each other's values.
"""

from __future__ import annotations

import ctypes
import os
import struct
import sys
from collections.abc import Sequence
from functools import lru_cache
from importlib import resources
from pathlib import Path

from quadcosim.c_library import LIBRARY_FLAGS, CLibraryUnavailable, build_library

SOURCE_NAME = "step_codec.c"
LIBRARY_PREFIX = "step_codec-"
COMPILE_FLAGS = (*LIBRARY_FLAGS, "-ffp-contract=off", "-fno-builtin")
"""No fused multiply-add and no sin/cos pair fused into sincos: the C rounds where Python does."""
CODEC_ENV_VAR = "QUADCOSIM_LINK_CODEC"
PYTHON_CODEC = "python"
"""QUADCOSIM_LINK_CODEC=python: the link's Python codec, the C library not even built."""
NOTICE = "quadcosim: the compiled link codec is not available ({why}); the link packs in Python"
PACKET_BYTES = 280
"""The longest MAVLink 2 packet (signed, 255 bytes of payload)."""
UINT64_LIMIT = 2**64
VALUES = 12
"""The most values one step message carries in either direction."""

_Bytes = ctypes.c_char * PACKET_BYTES
_ODOMETRY_IN = struct.Struct("<Q12d")
_SETPOINT_IN = struct.Struct("<II12d")
_ACTUATOR_IN = struct.Struct("<QII4d")
_INTERNALS_IN = struct.Struct("<Q11d")
_READ_OUT = struct.Struct(f"<IIQ{VALUES}d")
_BYTES, _INT = ctypes.c_char_p, ctypes.c_int
_SIGNATURES = {
    "qc_crc": (ctypes.c_uint16, (_BYTES, _INT, _INT)),
    "qc_odometry_payload": (_INT, (_BYTES, _Bytes)),
    "qc_setpoint_payload": (_INT, (_BYTES, _Bytes)),
    "qc_actuator_payload": (_INT, (_BYTES, _Bytes)),
    "qc_internals_payload": (_INT, (_BYTES, _Bytes)),
    "qc_read": (_INT, (_BYTES, _INT, _Bytes)),
}


def source_path() -> Path:
    """The C file of the step codec (shipped with the package)."""
    return Path(str(resources.files("quadcosim.link.wire").joinpath("c", SOURCE_NAME)))


@lru_cache(maxsize=1)
def load_library() -> ctypes.CDLL | None:
    """The step codec's library, built and loaded once per process; None after printing
    NOTICE on stderr when it cannot be (no C compiler, a failed build, a library that will
    not load), and None without a notice under QUADCOSIM_LINK_CODEC=python."""
    if os.environ.get(CODEC_ENV_VAR, "") == PYTHON_CODEC:
        return None
    try:
        library = ctypes.CDLL(
            str(build_library(LIBRARY_PREFIX, [source_path()], [], COMPILE_FLAGS))
        )
    except (CLibraryUnavailable, OSError) as error:
        print(NOTICE.format(why=error), file=sys.stderr)
        return None
    for name, (restype, argtypes) in _SIGNATURES.items():
        function = getattr(library, name)
        function.restype, function.argtypes = restype, argtypes
    return library


def _payload(length: int, out: ctypes.Array) -> bytes | None:
    return None if length < 0 else out.raw[:length]


def _time_fits(time_us: object) -> bool:
    """An int a uint64 field holds (anything else: the Python path raises, naming it)."""
    return type(time_us) is int and 0 <= time_us < UINT64_LIMIT


def odometry_payload(time_us: int, state: Sequence) -> bytes | None:
    """ODOMETRY's payload (full length) for the state (VehicleState) of time_us [µs], as
    codec.odometry_wire packs it; None when the C declines or is not loaded."""
    library = load_library()
    if library is None or not _time_fits(time_us):
        return None
    position, velocity, euler, rates = state
    values = _ODOMETRY_IN.pack(
        time_us, *position.tolist(), *velocity.tolist(), *euler.tolist(), *rates.tolist()
    )
    out = _Bytes()
    return _payload(library.qc_odometry_payload(values, out), out)


def setpoint_payload(row: Sequence[float], system_id: int, component_id: int) -> bytes | None:
    """SET_POSITION_TARGET_LOCAL_NED's payload for row = (time [s], position (3), velocity (3),
    acceleration (3), yaw, yaw rate; world ENU) to the target ids; None when declined."""
    library = load_library()
    if library is None or len(row) != VALUES or not 0 <= min(system_id, component_id):
        return None
    if max(system_id, component_id) > 255:
        return None
    out = _Bytes()
    values = _SETPOINT_IN.pack(system_id, component_id, *row)
    return _payload(library.qc_setpoint_payload(values, out), out)


def actuator_payload(
    time_us: int, fractions: Sequence[float], lockstep: bool, armed: bool
) -> bytes | None:
    """HIL_ACTUATOR_CONTROLS' payload for 4 rotor fractions f_i / f_max; None when declined."""
    library = load_library()
    if library is None or not _time_fits(time_us) or len(fractions) != 4:
        return None
    out = _Bytes()
    values = _ACTUATOR_IN.pack(time_us, bool(lockstep), bool(armed), *fractions)
    return _payload(library.qc_actuator_payload(values, out), out)


def internals_payload(time_us: int, values: Sequence[float]) -> bytes | None:
    """DEBUG_FLOAT_ARRAY QCS_CTRL's payload for codec.INTERNALS_LAYOUT's 11 values; None when
    declined."""
    library = load_library()
    if library is None or not _time_fits(time_us) or len(values) != 11:
        return None
    out = _Bytes()
    return _payload(library.qc_internals_payload(_INTERNALS_IN.pack(time_us, *values), out), out)


def read(packet: bytes) -> tuple | None:
    """(message id, source system, target system (0: none), time_usec (time_boot_ms for a
    setpoint), values...) of an unsigned, well-formed step message with a good CRC whose
    content reads plainly (what the C's qc_read says of each type); None for anything else."""
    library = load_library()
    if library is None:
        return None
    if type(packet) is not bytes:
        packet = bytes(packet)
    out = _Bytes()
    msg_id = library.qc_read(packet, len(packet), out)
    if msg_id == 0:
        return None
    return (msg_id, *_READ_OUT.unpack_from(out))


def crc(data: bytes, crc_extra: int) -> int | None:
    """CRC-16/MCRF4XX of data, then of crc_extra (MAVLink's x25crc); None when not loaded."""
    library = load_library()
    return None if library is None else library.qc_crc(data, len(data), crc_extra)
