"""What the scenario-file tests write: a small valid scenario's text and the file it goes in."""

from pathlib import Path

import numpy as np

ORIGIN = np.zeros(3)
BASE = """
duration_s = 20.0
control_period_s = 0.01

[trajectory]
kind = "lissajous"
"""
"""A valid scenario: the defaults, a Lissajous reference."""


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path
