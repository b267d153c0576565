"""Delineate's core: road extraction, stereo matching and evaluation, free of the service."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("delineate")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
