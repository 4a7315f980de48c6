"""Redline companion: the vision-based line follower that runs beside the autopilot."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("redline")  # pyproject.toml's, as installed
except PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
