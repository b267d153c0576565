"""Rasters for a web map: warped to Web Mercator (EPSG:3857), with their lon/lat bounds.

A web map (Leaflet, OpenLayers) draws an image overlay by stretching it
linearly between two corners in the map's projection, Web Mercator. An
orthophoto in UTM drawn that way would be misplaced by up to a few pixels
and sheared; warped first onto an axis-aligned EPSG:3857 grid, it lies
exactly where the vector layers (lon/lat) are drawn.

* :func:`web_grid` — the EPSG:3857 grid over a raster's extent, longest side
  at most ``max_side`` pixels and never finer than the raster itself;
* :func:`image_picture` — an orthophoto on it, in colour when it has red,
  green and blue bands (or grey: the panchromatic band the road job works
  on), transparent outside its valid pixels;
* :func:`mask_picture` — a 0/1 raster (the MASK) on it, one colour where
  set, transparent elsewhere (thin lines survive the downsampling);
* :func:`picture_png` — the BGRA picture as PNG, and :func:`world_file` the
  world file (``.pgw``) that places it in EPSG:3857 for a GIS.

Rasters are read through :func:`delineate.core.raster.read_raster` (overviews, bounded
memory), so a 20,000² orthophoto costs a read of its coarsest fitting
overview.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
from affine import Affine
from pyproj import CRS, Transformer

from delineate.core.errors import CRSError, InvalidParameterError
from delineate.core.raster import (
    Grid,
    Raster,
    inspect_raster,
    read_raster,
    rgb_order,
    stretch_to_unit,
    to_panchromatic,
)
from delineate.core.render import png_bytes

__all__ = ["WEB_MERCATOR", "WebPicture", "image_picture", "mask_picture", "picture_png", "web_grid",
           "world_file"]

WEB_MERCATOR = CRS.from_epsg(3857)
_LONLAT = CRS.from_epsg(4326)


@dataclass(frozen=True, eq=False)
class WebPicture:
    """A picture on a Web Mercator grid.

    Attributes
    ----------
    pixels : (H, W, 4) ndarray of uint8
        BGRA (OpenCV order); alpha 0 where there is nothing to show.
    grid : Grid
        The EPSG:3857 grid of the pixels (north-up, square pixels).
    bounds_lonlat : (float, float, float, float)
        ``(west, south, east, north)`` in degrees: the outer corners of the
        grid, as ``L.imageOverlay`` takes them.
    """

    pixels: np.ndarray
    grid: Grid
    bounds_lonlat: tuple[float, float, float, float]


def web_grid(grid: Grid, *, max_side: int = 2048) -> Grid:
    """The EPSG:3857 grid over `grid`'s extent.

    Parameters
    ----------
    grid : Grid
        The source raster's grid (any CRS).
    max_side : int
        Longest side of the result in pixels; a smaller raster keeps about
        its own pixel count (it is not upsampled).

    Returns
    -------
    Grid
        North-up, square pixels, covering the source's bounds (densified).

    Raises
    ------
    CRSError
        The source has no CRS.
    InvalidParameterError
        `max_side` below 16.
    """
    if max_side < 16:
        raise InvalidParameterError(f"max_side must be >= 16 pixels, got {max_side}")
    if grid.crs is None:
        raise CRSError("the raster has no CRS, so it cannot be put on a map")
    to_web = Transformer.from_crs(grid.crs, WEB_MERCATOR, always_xy=True)
    left, bottom, right, top = to_web.transform_bounds(*grid.bounds, densify_pts=21)
    span_x, span_y = right - left, top - bottom
    native = min(span_x / grid.width, span_y / grid.height)  # the source's own pixel, in map units
    step = max(native, max(span_x, span_y) / max_side)
    width = max(1, min(max_side, math.ceil(span_x / step - 1e-9)))
    height = max(1, min(max_side, math.ceil(span_y / step - 1e-9)))
    return Grid(WEB_MERCATOR, Affine(step, 0.0, left, 0.0, -step, top), width, height)


def _bounds_lonlat(grid: Grid) -> tuple[float, float, float, float]:
    to_lonlat = Transformer.from_crs(WEB_MERCATOR, _LONLAT, always_xy=True)
    left, bottom, right, top = grid.bounds
    west, south = to_lonlat.transform(left, bottom)
    east, north = to_lonlat.transform(right, top)
    return (float(west), float(south), float(east), float(north))


def image_picture(path: str | os.PathLike[str], *, max_side: int = 2048, colour: bool = True) -> WebPicture:
    """An orthophoto on its Web Mercator grid, no-data transparent.

    With `colour`, an image of three or four bands (RGB, RGB+NIR) is shown
    in red, green and blue: 8-bit values as they are, deeper ones stretched
    by the three bands' joint 0.5–99.5 percentiles (so hues are kept).
    Otherwise, and for one band, it is the panchromatic band the road job
    works on, stretched.

    Raises
    ------
    RasterIOError, CRSError
        The image cannot be read or has no CRS.
    """
    info = inspect_raster(path)
    grid = web_grid(info.grid, max_side=max_side)
    raster = read_raster(path, grid=grid)
    alpha = np.where(raster.valid, 255, 0).astype(np.uint8)
    if colour and raster.count in (3, 4):
        order = list(rgb_order(raster.colorinterp or ("undefined",) * raster.count))
        rgb = Raster(data=raster.data[order].astype(np.float32), grid=grid, valid=raster.valid,
                     colorinterp=("red", "green", "blue"))
        unit = (np.nan_to_num(rgb.data) / 255.0 if info.dtype == "uint8"
                else np.nan_to_num(stretch_to_unit(rgb).data))
        r, g, b = (np.clip(band * 255.0 + 0.5, 0, 255).astype(np.uint8) for band in unit)
        return WebPicture(np.dstack([b, g, r, alpha]), grid, _bounds_lonlat(grid))
    pan = stretch_to_unit(to_panchromatic(raster))
    grey = np.clip(np.nan_to_num(pan.data[0]) * 255.0, 0, 255).astype(np.uint8)
    return WebPicture(np.dstack([grey, grey, grey, alpha]), grid, _bounds_lonlat(grid))


def mask_picture(path: str | os.PathLike[str], *, colour: tuple[int, int, int] = (0, 190, 230),
                 max_side: int = 2048) -> WebPicture:
    """A 0/1 raster on its Web Mercator grid: `colour` (BGR) where set, transparent elsewhere.

    When the picture is coarser than the raster, a target pixel is set when
    any source pixel averaged into it is, so one-pixel lines stay unbroken;
    otherwise when the resampled value is above 0.3 (a line that falls between
    two target pixels keeps both).

    Raises
    ------
    RasterIOError, CRSError
        The raster cannot be read or has no CRS.
    """
    src = inspect_raster(path).grid
    grid = web_grid(src, max_side=max_side)
    raster = read_raster(path, grid=grid)
    coarser = grid.width * grid.height < 0.98 * src.width * src.height
    values = np.nan_to_num(raster.data[0])
    on = raster.valid & ((values > 1e-6) if coarser else (values > 0.3))
    out = np.zeros((*on.shape, 4), np.uint8)
    out[on] = (*colour, 255)
    return WebPicture(out, grid, _bounds_lonlat(grid))


def picture_png(picture: WebPicture) -> bytes:
    """The picture as PNG with its alpha channel."""
    return png_bytes(picture.pixels)


def world_file(picture: WebPicture) -> str:
    """The ESRI world file of the picture, in EPSG:3857 metres.

    Six lines: the pixel size in x, the two rotation terms, the pixel size in
    y (negative: north-up), and the upper-left pixel's centre x and y. GDAL
    and QGIS read it beside a PNG of the same name with the extension ``.pgw``.
    """
    t = picture.grid.transform
    centre_x, centre_y = t * (0.5, 0.5)
    return "".join(f"{v:.10f}\n" for v in (t.a, t.d, t.b, t.e, centre_x, centre_y))
