"""The compiled step's library (c/compiled_step.c, the flight loop, with the controllers of
controller/c/compiled_controllers.c, and c/compiled_step.h; on a flight computer c/timed_step.c, the
core and the grid, with c/timed_tasks.c, the task programs, and c/timed_step.h): compiled at
first use with the system C compiler into quadcosim's cache, as the plant FMU is (fmu/build.py:
$CC, the cache, a checksum beside the entry), and loaded with ctypes. A machine where it cannot
be built or loaded flies the Python reference instead, after a one-line notice (load_library
returns None)."""

from __future__ import annotations

import ctypes
import sys
from functools import lru_cache
from importlib import resources
from pathlib import Path

from quadcosim.c_library import CLibraryUnavailable
from quadcosim.c_library import build_library as build_c_library
from quadcosim.c_library import library_path as c_library_path
from quadcosim.controller import controller_library as controllers
from quadcosim.controller.controller_library import COMPILE_FLAGS, HEADER_NAME, SOURCE_NAME

SOURCE_NAMES = ("compiled_step.c", "timed_step.c", "timed_tasks.c")
HEADER_NAMES = ("compiled_step.h", "timed_step.h")
"""Of this package's c/; the controllers' source and header are controller/c/'s (one source
for both libraries, controller/controller_library.py)."""
LIBRARY_PREFIX = "compiled_step-"
NOTICE = "quadcosim: the compiled step is not available ({why}); flying the Python step"
CompiledStepUnavailable = CLibraryUnavailable
"""The compiled step's library could not be built; the message says why."""


def source_path(name: str) -> Path:
    """One C file of the compiled step (shipped with the package)."""
    return Path(str(resources.files("quadcosim.scenarios.flight").joinpath("c", name)))


def _sources() -> list[Path]:
    return [*(source_path(name) for name in SOURCE_NAMES), controllers.source_path(SOURCE_NAME)]


def _headers() -> list[Path]:
    return [*(source_path(name) for name in HEADER_NAMES), controllers.source_path(HEADER_NAME)]


def library_path() -> Path:
    """The cache entry of the library for these sources, compiler command and machine."""
    return c_library_path(LIBRARY_PREFIX, [*_sources(), *_headers()], COMPILE_FLAGS)


def build_library() -> Path:
    """The cached library, compiled first if missing or corrupt; CompiledStepUnavailable naming
    the compiler command and its output when it cannot be."""
    return build_c_library(LIBRARY_PREFIX, _sources(), _headers(), COMPILE_FLAGS)


@lru_cache(maxsize=1)
def load_library() -> ctypes.CDLL | None:
    """The compiled step's library, built and loaded once per process; None after printing
    NOTICE on stderr when it cannot be (no C compiler, a failed build, a library that will not
    load). Loaded as a PyDLL: a chunk runs holding the GIL, so no other thread of this process
    (a Dask worker's teardown, say) can close the plant while the chunk steps it; a chunk is at
    most CHUNK_STEPS steps, and stops at every MPC solve."""
    try:
        library = ctypes.PyDLL(str(build_library()))
    except (CompiledStepUnavailable, OSError) as error:
        print(NOTICE.format(why=error), file=sys.stderr)
        return None
    library.fly_chunk.restype = None
    library.controller_update.restype = ctypes.c_int
    library.fly_timed.restype = None
    library.timed_size.restype = ctypes.c_size_t
    return library
