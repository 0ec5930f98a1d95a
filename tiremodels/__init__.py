"""tiremodels: one tire at several fidelities through one interface."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("tiremodels")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
