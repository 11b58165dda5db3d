"""The checkout resolves the same modules as the install, and nothing else joins the package."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from quadcosim.checkout import package_dirs

ROOT = Path(__file__).resolve().parents[2]
PROBE = """
import importlib, json, sys
import quadcosim
found = {}
for name in ("quadcosim.fmu", "quadcosim.controller", "quadcosim.link", "quadcosim.scenarios",
             "quadcosim.timing",
             "quadcosim.link.wire.codec", "quadcosim.tests", "quadcosim.tools", "quadcosim.bench"):
    try:
        found[name] = importlib.import_module(name).__file__
    except ImportError:
        found[name] = None
print(json.dumps(found))
"""


def _imported_from(cwd: Path) -> dict[str, str | None]:
    import json

    done = subprocess.run(
        [sys.executable, "-c", PROBE], cwd=cwd, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_the_checkout_maps_exactly_the_subpackages_of_pyproject() -> None:
    folders = package_dirs(ROOT)
    assert folders["quadcosim.fmu"] == ROOT / "fmu"
    assert set(folders) >= {"quadcosim.controller", "quadcosim.link", "quadcosim.scenarios"}
    found = _imported_from(ROOT)
    for name, folder in folders.items():
        if name != "quadcosim":
            assert found[name] == str(folder / "__init__.py"), name
    assert found["quadcosim.link.wire.codec"] == str(ROOT / "link" / "wire" / "codec.py")
    assert found["quadcosim.tests"] is found["quadcosim.tools"] is found["quadcosim.bench"] is None


def test_outside_a_checkout_nothing_is_mapped(tmp_path) -> None:
    assert package_dirs(tmp_path) == {}
    found = _imported_from(tmp_path)  # the installed package, whatever it is
    assert found["quadcosim.tests"] is None
    assert found["quadcosim.fmu"] is not None
