"""quadcosim: co-simulation test bench for quadrotor flight controllers."""

from importlib.metadata import PackageNotFoundError, version

from quadcosim.checkout import map_checkout_subpackages

try:
    __version__ = version("quadcosim")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

map_checkout_subpackages(__name__)
