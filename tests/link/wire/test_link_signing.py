"""Signing key files (docs/mavlink.md §7): what a valid one is, and the one-line error naming the
file for every other, by example and by fuzzing the file's contents."""

import base64
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadcosim.errors import InputError
from quadcosim.link.wire.signing import (
    MAX_KEY_FILE_BYTES,
    SIGNING_KEY_BYTES,
    SigningConfig,
    load_signing_key,
)

KEY = bytes(range(32))


def test_a_key_file_of_32_raw_bytes_is_loaded(tmp_path):
    good = tmp_path / "good.key"
    good.write_bytes(KEY)
    assert load_signing_key(good) == KEY
    assert SigningConfig.from_key_file(good, link_id=3).link_id == 3
    random_key = tmp_path / "random.key"
    random_key.write_bytes(os.urandom(32))
    assert load_signing_key(random_key) == random_key.read_bytes()


@pytest.mark.parametrize(
    ("contents", "says"),
    [
        (KEY[:31], "holds 31 bytes; a MAVLink 2 key is exactly 32 bytes"),
        (b"", "holds 0 bytes"),
        (KEY + b"\n", "holds 33 bytes"),
        (bytes(32), "one byte (0x00) 32 times: no secret"),  # head -c 32 /dev/zero
        (b" " * 32, "one byte (0x20) 32 times"),
        (b"correct horse battery staple 42\n", "32 bytes of text"),  # a passphrase
        (bytes(range(16, 32)).hex().encode(), "32 bytes of text"),  # openssl rand -hex 16
        (
            KEY.hex().encode() + b"\n",
            "holds 65 bytes; a MAVLink 2 key is exactly 32 bytes (it is text",
        ),
        (
            base64.b64encode(KEY) + b"\n",
            "holds 45 bytes; a MAVLink 2 key is exactly 32 bytes (it is text",
        ),
        (bytes(MAX_KEY_FILE_BYTES + 1), "more than a signing key file may have"),
    ],
    ids=[
        "31-bytes",
        "empty",
        "newline-added",
        "zeros",
        "spaces",
        "passphrase",
        "hex-16",
        "hex-32",
        "base64",
        "huge",
    ],
)
def test_a_wrong_key_file_is_one_line_naming_the_file_and_what_it_holds(tmp_path, contents, says):
    path = tmp_path / "wrong.key"
    path.write_bytes(contents)
    with pytest.raises(InputError) as error:
        load_signing_key(path)
    message = str(error.value)
    assert str(path) in message and says in message and "\n" not in message, message


def test_a_missing_file_a_device_and_a_folder_are_refused_before_a_byte_is_read(tmp_path):
    with pytest.raises(InputError, match=r"missing\.key: no such signing key file"):
        load_signing_key(tmp_path / "missing.key")
    with pytest.raises(InputError, match=r"/dev/zero: not a regular file"):
        load_signing_key("/dev/zero")  # a device never ends
    with pytest.raises(InputError, match=r"not a regular file"):
        load_signing_key(tmp_path)
    fifo = tmp_path / "key.fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"key\.fifo: not a regular file"):
        load_signing_key(fifo)  # opening it would block until a writer comes


TEXT_BYTES = sorted(set(b"\t\n\r") | set(range(0x20, 0x7F)))
"""Text as docs/mavlink.md §7 means it: printable ASCII, tab, newline, carriage return."""


def _contents():
    """Key-file contents: anything, 32 bytes of anything, one byte repeated, text, and sizes
    around the limits."""
    text_byte = st.sampled_from(TEXT_BYTES)
    return st.one_of(
        st.binary(max_size=3 * SIGNING_KEY_BYTES),
        st.binary(min_size=SIGNING_KEY_BYTES, max_size=SIGNING_KEY_BYTES),
        st.integers(0, 255).map(lambda byte: bytes([byte]) * SIGNING_KEY_BYTES),
        st.lists(text_byte, min_size=1, max_size=2 * SIGNING_KEY_BYTES).map(bytes),
        st.sampled_from([MAX_KEY_FILE_BYTES, MAX_KEY_FILE_BYTES + 1]).map(bytes),
    )


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(contents=_contents())
def test_fuzzed_key_files_are_a_loaded_key_or_one_line_naming_the_file(tmp_path_factory, contents):
    path = tmp_path_factory.getbasetemp() / "fuzzed.key"
    path.write_bytes(contents)
    try:
        key = load_signing_key(path)
    except InputError as error:
        message = str(error)
        assert str(path) in message and "\n" not in message, message
        loaded = False
    else:
        assert key == contents
        loaded = True
    is_key = (
        len(contents) == SIGNING_KEY_BYTES
        and len(set(contents)) > 1
        and not set(contents) <= set(TEXT_BYTES)
    )
    assert loaded == is_key, contents
