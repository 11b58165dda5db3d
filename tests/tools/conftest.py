"""The tools under tools/ import their shared module (marked_blocks.py) as a script's sibling:
the tests load them by path, so tools/ goes on sys.path as `python tools/NAME.py` puts it."""

import sys
from pathlib import Path

TOOLS = str(Path(__file__).resolve().parents[2] / "tools")
if TOOLS not in sys.path:
    sys.path.insert(0, TOOLS)
