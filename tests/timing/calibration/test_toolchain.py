"""Without the cross compiler or QEMU the calibration stops at once, saying what to install."""

from __future__ import annotations

import pytest

from quadcosim import cli
from quadcosim.errors import BAD_INPUT_EXIT_CODE, SetupError
from quadcosim.timing.calibration.toolchain import APT_PACKAGES, find_toolchain


def test_missing_tools_are_named_with_what_to_install(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(SetupError) as caught:
        find_toolchain()
    message = str(caught.value)
    assert "arm-none-eabi-gcc" in message and "qemu-system-arm" in message
    assert f"apt-get install {APT_PACKAGES}" in message


def test_the_command_ends_with_the_bad_input_code(monkeypatch, tmp_path, capsys) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    code = cli.main(["timing", "calibrate", "--out", str(tmp_path / "out")])
    assert code == BAD_INPUT_EXIT_CODE
    assert "timing calibrate needs" in capsys.readouterr().err
    assert not (tmp_path / "out" / "timing_calibration.json").exists()
