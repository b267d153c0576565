"""The error hierarchy of Delineate's core.

Every error that core raises on purpose derives from :class:`CoreError`. The
leaves also derive from the matching built-in exception (``ValueError``,
``OSError``, ...) so that callers who do not know Delineate can still catch
them, as rasterio's ``RasterioIOError(RasterioError, OSError)`` does.

Messages name the bad value (the path, the band count, the CRS string) and
are a single line: the CLI prints ``str(err)`` as is and the HTTP layer puts
it in the ``detail`` of an ``application/problem+json`` response, so a
message must make sense to a user without a traceback.
"""

from __future__ import annotations

__all__ = [
    "CRSError",
    "CancelledError",
    "CoreError",
    "EmptyInputError",
    "InvalidInputError",
    "InvalidParameterError",
    "OutputExistsError",
    "OutputNotWritableError",
    "RasterIOError",
    "ResourceLimitError",
    "VectorIOError",
]


class CoreError(Exception):
    """Root of every error that Delineate's core raises deliberately."""


class InvalidInputError(CoreError, ValueError):
    """An input (file, array, geometry) is unusable as given."""


class InvalidParameterError(InvalidInputError):
    """A parameter is out of its documented range or of the wrong kind."""


class CRSError(InvalidInputError):
    """A coordinate reference system is missing, unknown or unsuitable."""


class EmptyInputError(InvalidInputError):
    """An input holds nothing to work on (no valid pixels, no line features)."""


class RasterIOError(CoreError, OSError):
    """A raster cannot be opened, read or written."""


class VectorIOError(CoreError, OSError):
    """A vector file (GeoJSON, GeoPackage) cannot be opened, read or written."""


class OutputExistsError(CoreError, FileExistsError):
    """An output path exists and overwriting was not asked for."""


class OutputNotWritableError(CoreError, PermissionError):
    """An output path's folder cannot take a new file (read-only, not a folder)."""


class ResourceLimitError(InvalidInputError):
    """An input exceeds a configured limit (pixels, bytes, features)."""


class CancelledError(CoreError):
    """Work was stopped on request before it finished."""
