"""The lockstep clock's library: compiled once into the cache, its compiler's errors named."""

from __future__ import annotations

import shutil

import pytest

from quadcosim.link.firmware import lockstep_clock
from quadcosim.link.firmware.lockstep_clock import clock_library
from quadcosim.link.firmware.sitl_build import FirmwareBuildError

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc on PATH")


def test_it_compiles_into_the_cache_once(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path))
    library = clock_library()
    assert library.is_file() and library.parent == tmp_path / "firmware"
    made_ns = library.stat().st_mtime_ns
    assert clock_library() == library
    assert library.stat().st_mtime_ns == made_ns  # the cached one, not compiled again


def test_a_source_that_does_not_compile_names_gcc_and_its_error(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path))
    broken = tmp_path / "lockstep_clock.c"
    broken.write_text("int clock_gettime(void) { return undeclared; }\n", encoding="utf-8")
    monkeypatch.setattr(lockstep_clock, "clock_source", lambda: broken)
    with pytest.raises(FirmwareBuildError, match=r"did not compile \(`gcc (.|\n)*undeclared"):
        clock_library()
    assert not list((tmp_path / "firmware").glob("lockstep_clock-*.so"))


def test_a_cache_path_ld_preload_would_split_is_refused_naming_the_setting(
    monkeypatch, tmp_path
) -> None:
    monkeypatch.setenv("QUADCOSIM_CACHE_DIR", str(tmp_path / "my cache"))
    with pytest.raises(FirmwareBuildError, match="spaces and colons; point QUADCOSIM_CACHE_DIR"):
        clock_library()
