"""The house rules on module names and sizes hold over the whole package source tree.

No two modules share a file name (`__init__.py` aside), so a name alone says which module is
meant; every module is at most MAX_MODULE_LINES lines, unless its docstring has a line that
starts with REASON_PREFIX and says why. The source folders are the ones pyproject.toml's
[tool.setuptools.package-dir] maps (quadcosim/, fmu/, controller/, link/, scenarios/).
"""

from __future__ import annotations

import ast
import tomllib
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MAX_MODULE_LINES = 400
REASON_PREFIX = "Longer than 400 lines because"


def source_roots(root: Path = ROOT) -> list[Path]:
    """The package's source folders, as pyproject.toml maps them."""
    pyproject = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))
    folders = pyproject["tool"]["setuptools"]["package-dir"].values()
    return sorted({root / folder for folder in folders})


def modules(roots: list[Path]) -> list[Path]:
    """Every Python module below the roots, sorted."""
    return sorted(path for folder in roots for path in folder.rglob("*.py"))


def shared_names(paths: list[Path], root: Path = ROOT) -> dict[str, list[str]]:
    """File name -> the modules (relative to root) that have it, for names held by more than
    one module; __init__.py does not count."""
    holders: dict[str, list[str]] = defaultdict(list)
    for path in paths:
        if path.name != "__init__.py":
            holders[path.name].append(path.relative_to(root).as_posix())
    return {name: where for name, where in sorted(holders.items()) if len(where) > 1}


def states_a_reason(source: str) -> bool:
    """The module docstring has a line starting with REASON_PREFIX."""
    docstring = ast.get_docstring(ast.parse(source)) or ""
    return any(line.strip().startswith(REASON_PREFIX) for line in docstring.splitlines())


def oversized(paths: list[Path], root: Path = ROOT) -> dict[str, int]:
    """Module (relative to root) -> its line count, for modules over MAX_MODULE_LINES lines
    whose docstring states no reason."""
    found = {}
    for path in paths:
        source = path.read_text(encoding="utf-8")
        lines = len(source.splitlines())
        if lines > MAX_MODULE_LINES and not states_a_reason(source):
            found[path.relative_to(root).as_posix()] = lines
    return found


def test_the_source_roots_are_the_six_package_folders():
    names = [folder.name for folder in source_roots()]
    assert names == ["controller", "fmu", "link", "quadcosim", "scenarios", "timing"]
    assert all(folder.is_dir() for folder in source_roots())


def test_no_two_modules_share_a_file_name():
    shared = shared_names(modules(source_roots()))
    listing = "\n".join(f"  {name}: {', '.join(where)}" for name, where in shared.items())
    assert not shared, f"{len(shared)} file names held by more than one module:\n{listing}"


def test_every_module_is_at_most_400_lines_or_says_why():
    found = oversized(modules(source_roots()))
    listing = "\n".join(f"  {path}: {lines} lines" for path, lines in found.items())
    assert not found, (
        f"{len(found)} modules over {MAX_MODULE_LINES} lines whose docstring has no line "
        f"starting {REASON_PREFIX!r}:\n{listing}"
    )


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_a_shared_name_is_found_and_init_is_not(tmp_path):
    paths = [
        _write(tmp_path / "a" / "__init__.py", ""),
        _write(tmp_path / "b" / "__init__.py", ""),
        _write(tmp_path / "a" / "config.py", '"""A."""\n'),
        _write(tmp_path / "b" / "config.py", '"""B."""\n'),
        _write(tmp_path / "b" / "other.py", '"""Other."""\n'),
    ]
    assert shared_names(paths, tmp_path) == {"config.py": ["a/config.py", "b/config.py"]}


def test_a_long_module_is_found_unless_its_docstring_says_why(tmp_path):
    body = "x = 1\n" * MAX_MODULE_LINES
    at_limit = _write(tmp_path / "at_limit.py", "x = 1\n" * MAX_MODULE_LINES)
    silent = _write(tmp_path / "silent.py", '"""What it is."""\n' + body)
    reasoned = _write(
        tmp_path / "reasoned.py",
        f'"""What it is.\n\n{REASON_PREFIX} it is one table.\n"""\n' + body,
    )
    buried = _write(tmp_path / "buried.py", f"# {REASON_PREFIX} a comment is no docstring\n" + body)
    found = oversized([at_limit, silent, reasoned, buried], tmp_path)
    assert found == {"silent.py": MAX_MODULE_LINES + 1, "buried.py": MAX_MODULE_LINES + 1}
