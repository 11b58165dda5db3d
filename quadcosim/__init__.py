"""quadcosim: co-simulation test bench for quadrotor flight controllers."""

from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

try:
    __version__ = version("quadcosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

# In a source checkout, fmu/, controller/, link/ and scenarios/ sit beside this folder; an install
# maps them into the package (pyproject.toml). When Python runs with the checkout's root on
# sys.path (`python -m quadcosim.cli` there), this folder shadows the installed package, so the
# checkout's root joins the package path and the subpackages resolve to the same sources.
_CHECKOUT = Path(__file__).resolve().parent.parent
if (_CHECKOUT / "pyproject.toml").is_file() and (_CHECKOUT / "controller").is_dir():
    __path__.append(str(_CHECKOUT))
