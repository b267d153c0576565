"""What a road model is fed: which bands, and how pixel values map to its [0, 1] brightness."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from rasterio.windows import Window

from delineate.core.errors import EmptyInputError, InvalidInputError
from delineate.core.raster import Grid, RasterInfo, inspect_raster, read_raster

__all__ = ["STRETCH_PERCENTILES", "Brightness", "measure_brightness", "rgb_bands"]

#: Percentiles of the valid pixels mapped to 0 and 1 for images that are not 8-bit.
STRETCH_PERCENTILES = (0.5, 99.5)


@dataclass(frozen=True)
class Brightness:
    """How pixel values become the model's [0, 1]: ``(value − low) / (high − low)``, clipped.

    Attributes
    ----------
    low, high : float
        Source values mapped to 0 and 1 (0 and 255 for 8-bit images).
    fill : tuple of float
        Per channel, the mean of the valid pixels on the [0, 1] scale: what
        nodata pixels are fed as.
    """

    low: float
    high: float
    fill: tuple[float, ...]

    def apply(self, data: np.ndarray) -> np.ndarray:
        """`data` (any dtype) on the [0, 1] scale, as a new float32 array."""
        out = np.asarray(data, dtype=np.float32).copy()
        np.subtract(out, np.float32(self.low), out=out)
        np.multiply(out, np.float32(1.0 / (self.high - self.low) if self.high > self.low else 0.0), out=out)
        return np.clip(out, 0.0, 1.0, out=out)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON: low, high, fill."""
        return {"low": self.low, "high": self.high, "fill": list(self.fill)}


def rgb_bands(info: RasterInfo) -> tuple[int, ...]:
    """1-based bands to feed a model: red, green, blue, or the one grey band.

    Red, green and blue are found by colour interpretation, else they are
    the first three data bands (alpha is never a data band).

    Raises
    ------
    InvalidInputError
        Two data bands, or none.
    """
    data = info.data_bands
    if len(data) == 1:
        return data
    if len(data) < 3:
        raise InvalidInputError(f"{info.path}: {len(data)} data bands; a road model takes 1 (grey) "
                                "or 3–4 (RGB, RGB+NIR)")
    names = info.colorinterp
    try:
        return tuple(names.index(c) + 1 for c in ("red", "green", "blue"))
    except ValueError:
        return data[:3]


def _sample_windows(grid: Grid, max_pixels: int, size: int = 512) -> list[Window]:
    if grid.width * grid.height <= max_pixels:
        return [Window(0, 0, grid.width, grid.height)]
    n = max(2, int(np.sqrt(max_pixels / size**2)))
    rows = np.linspace(0, max(grid.height - size, 0), n).astype(int)
    cols = np.linspace(0, max(grid.width - size, 0), n).astype(int)
    return [Window(int(c), int(r), min(size, grid.width), min(size, grid.height)) for r in rows for c in cols]


def measure_brightness(path: str | os.PathLike[str], grid: Grid, *, bands: tuple[int, ...],
                       assume_crs: Any = None, max_pixels: int = 4_000_000) -> Brightness:
    """The image's brightness scale, from the whole image or spread-out windows of it.

    8-bit images keep 0–255; others (11/16-bit, float) are stretched
    between the percentiles :data:`STRETCH_PERCENTILES` of their valid
    pixels, all channels together so that colours keep their balance.
    Measured once per image, so every tile sees the same scale.

    Parameters
    ----------
    path : path-like
        The image.
    grid : Grid
        The grid it is read on (the model's working grid).
    bands : tuple of int
        1-based bands (:func:`rgb_bands`).
    assume_crs : CRS-like, optional
        CRS for an image that declares none.
    max_pixels : int
        Pixels of `grid` read at most (in 512² windows on a lattice when the
        grid is larger).

    Raises
    ------
    EmptyInputError
        The image has no valid pixel.
    """
    samples = []
    for win in _sample_windows(grid, max_pixels):
        r = read_raster(path, grid=grid, window=win, bands=bands, assume_crs=assume_crs)
        samples.append(r.data[:, r.valid].astype(np.float32))
    values = np.concatenate(samples, axis=1)
    if values.shape[1] == 0:
        raise EmptyInputError(f"{path}: no valid pixels (everything is nodata)")
    if inspect_raster(path, assume_crs=assume_crs).dtype == "uint8":
        low, high = 0.0, 255.0
    else:
        low, high = (float(v) for v in np.percentile(values, STRETCH_PERCENTILES))
    scale = Brightness(low, high, ())
    return Brightness(low, high, tuple(float(np.mean(scale.apply(ch))) for ch in values))
