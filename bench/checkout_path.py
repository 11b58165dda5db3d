"""Imported first by a benchmark: this checkout's quadcosim, in the benchmark and its children.

`python bench/NAME.py` puts bench/ on sys.path, not the checkout's root, so `import quadcosim`
found the venv's installed copy (`pip install ".[test]"` installs one), which may be older than
the code being measured. This puts the root first on sys.path and on PYTHONPATH (for the
processes a benchmark starts: controller processes, pool workers).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path[:1]:
    sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT), *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
)
