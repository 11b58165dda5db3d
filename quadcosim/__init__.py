"""quadcosim: co-simulation test bench for quadrotor flight controllers."""

from quadcosim.checkout import map_checkout_subpackages

map_checkout_subpackages(__name__)


def __getattr__(name: str) -> str:
    """`quadcosim.__version__`, looked up when first asked for (importlib.metadata costs every
    process that imports quadcosim about 50 ms: the controller process starts without it)."""
    if name != "__version__":
        raise AttributeError(f"module 'quadcosim' has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("quadcosim")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0.0.0+unknown"
