"""The source checkout's layout, resolved as the install resolves it.

In a checkout, fmu/, controller/, link/, scenarios/ and timing/ sit beside quadcosim/; an
install maps them into the package (pyproject.toml's [tool.setuptools.package-dir], read here, so
the mapping is written once). When Python runs with the checkout's root on sys.path (`python -m
quadcosim.cli` there), the checkout's quadcosim/ shadows the installed package; a finder then
resolves exactly the mapped subpackages to the checkout's folders, so the checkout and the
install import the same modules, and nothing else of the checkout (tests/, tools/, bench/)
becomes part of the package.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from importlib.machinery import ModuleSpec

CHECKOUT_ROOT = Path(__file__).resolve().parent.parent


def package_dirs(root: Path = CHECKOUT_ROOT) -> dict[str, Path]:
    """Subpackage name -> its folder in the checkout (empty outside a checkout)."""
    pyproject = root / "pyproject.toml"
    if not pyproject.is_file():
        return {}
    import tomllib  # only in a checkout: an installed package has no pyproject beside it

    with open(pyproject, "rb") as stream:
        mapping = tomllib.load(stream).get("tool", {}).get("setuptools", {}).get("package-dir", {})
    return {name: root / folder for name, folder in mapping.items() if (root / folder).is_dir()}


class _CheckoutFinder:
    """Finds the mapped subpackages (e.g. quadcosim.fmu) in their checkout folders (a
    sys.meta_path finder: find_spec is all the import system asks of one)."""

    def __init__(self, folders: dict[str, Path]) -> None:
        self.folders = folders

    def find_spec(self, fullname: str, path=None, target=None) -> ModuleSpec | None:
        folder = self.folders.get(fullname)
        if folder is None:
            return None
        import importlib.util

        return importlib.util.spec_from_file_location(
            fullname, folder / "__init__.py", submodule_search_locations=[str(folder)]
        )


def map_checkout_subpackages(package: str) -> None:
    """When `package` was imported from a checkout, resolve its mapped subpackages there (an
    install has no pyproject.toml beside the package: nothing to do)."""
    folders = {name: path for name, path in package_dirs().items() if name != package}
    if folders and not any(isinstance(f, _CheckoutFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _CheckoutFinder(folders))
