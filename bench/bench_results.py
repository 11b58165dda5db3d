"""Where a benchmark's numbers go: bench/results/<name>.json, with the command and the machine."""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def machine() -> dict[str, Any]:
    """The machine a benchmark ran on, and how loaded it was at the end."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
    }


def write_results(name: str, document: dict[str, Any]) -> Path:
    """Write bench/results/<name>.json: the command that ran, the machine, then `document`."""
    path = RESULTS_DIR / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    command = " ".join(["python", f"bench/{Path(sys.argv[0]).name}", *sys.argv[1:]])
    full = {"command": command, "machine": machine(), **document}
    path.write_text(json.dumps(full, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")
    return path
