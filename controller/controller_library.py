"""The compiled controllers' library for a process that flies only the controllers (the
controller process): c/compiled_controllers.c alone, compiled at first use with the system C
compiler into quadcosim's cache (quadcosim/c_library.py) and loaded with ctypes. The in-process
compiled step compiles the same source into its own library (scenarios/flight/
compiled_library.py), so both fly the same C. A machine where it cannot be built or loaded
flies the Python controllers instead, after a one-line notice (load_library returns None)."""

from __future__ import annotations

import ctypes
import sys
from functools import lru_cache
from importlib import resources
from pathlib import Path

from quadcosim.c_library import LIBRARY_FLAGS, CLibraryUnavailable, build_library

SOURCE_NAME = "compiled_controllers.c"
HEADER_NAME = "compiled_controllers.h"
LIBRARY_PREFIX = "compiled_controllers-"
COMPILE_FLAGS = (*LIBRARY_FLAGS, "-ffp-contract=off")
"""As the compiled step's (scenarios/flight/compiled_library.py): no fused multiply-add where
the Python reference rounds twice, so both compute the same numbers."""
NOTICE = "quadcosim: the compiled controllers are not available ({why}); flying the Python step"


def source_path(name: str) -> Path:
    """One C file of the compiled controllers (shipped with the package)."""
    return Path(str(resources.files("quadcosim.controller").joinpath("c", name)))


def built_library() -> Path:
    """The cached library, compiled first if missing or corrupt; CLibraryUnavailable naming the
    compiler command and its output when it cannot be."""
    return build_library(
        LIBRARY_PREFIX, [source_path(SOURCE_NAME)], [source_path(HEADER_NAME)], COMPILE_FLAGS
    )


@lru_cache(maxsize=1)
def load_library() -> ctypes.CDLL | None:
    """The compiled controllers' library, built and loaded once per process; None after
    printing NOTICE on stderr when it cannot be (no C compiler, a failed build, a library that
    will not load)."""
    try:
        library = ctypes.CDLL(str(built_library()))
    except (CLibraryUnavailable, OSError) as error:
        print(NOTICE.format(why=error), file=sys.stderr)
        return None
    library.controller_update.restype = ctypes.c_int
    return library
