"""quadcosim: co-simulation test bench for quadrotor flight controllers."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("quadcosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
