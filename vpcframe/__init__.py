"""vpcframe: unsupervised place discovery for visual place classification."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("vpcframe")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
