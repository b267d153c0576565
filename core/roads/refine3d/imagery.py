"""The HRA's images: each orthophoto read onto a north-up grid in the road graph's CRS, with gradients.

Each input image (any CRS, resolution, band count and data type) is read,
through :func:`delineate.core.raster.read_raster`'s warped reads, onto a grid in the
road graph's CRS that covers the roads, at the image's own ground resolution
(or :attr:`Refine3DParams.min_pixel_m` when finer, and coarser again if the
product would pass a pixel budget), on the image's own lattice when it is in
the graph's CRS at that pixel size (then nothing is resampled). The panchromatic brightness is stretched
to [0, 1]; its gradient is a derivative of Gaussian (σ = 0.8 pixel) expressed
in units of the gradient's own noise, estimated with Immerkær's operator on
the image's native pixels (resampling would hide the noise from it), so
that line integrals over images of different sensors and resolutions add up
as evidence rather than as raw grey values. Pixels within three pixels of
nodata or of the footprint's edge are not valid (their gradients would see
the edge of the data).

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1 ("the 3-D road model is projected into each image,
   the line integral of the gradients ... is computed").
.. [2] J. Immerkær, "Fast noise variance estimation", CVIU 64(2), 1996.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from affine import Affine
from pyproj import CRS
from rasterio.windows import Window
from scipy import ndimage

from delineate.core.raster import (
    Grid,
    RasterInfo,
    inspect_raster,
    linear_unit_m,
    read_raster,
    to_panchromatic,
)

__all__ = ["MAX_LAYER_PIXELS", "ImageLayer", "load_image"]

#: Pixel budget of one image layer (about 0.5 GB of float32 planes).
MAX_LAYER_PIXELS = 40_000_000

#: σ of the derivative-of-Gaussian, pixels.
GRADIENT_SIGMA_PX = 0.8

#: σ assumed for an image's own point-spread function, pixels (a sharp orthophoto).
PSF_SIGMA_PX = 0.5

_IMMERKAER = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)


@dataclass(frozen=True, eq=False)
class ImageLayer:
    """One image on a grid in the road graph's CRS.

    Attributes
    ----------
    index : int
        Position among the inputs (0: the orthophoto the graph came from).
    path : str
    grid : Grid
        North-up, graph CRS.
    pan : (H, W) ndarray of float32
        Brightness in [0, 1].
    valid : (H, W) ndarray of bool
        Footprint and data, eroded by 3 pixels.
    gx, gy : (H, W) ndarray of float32
        Brightness gradient along map x (east) and y (north), in noise units, as cubic B-spline
        coefficients (sampled by :meth:`sample_gradient`).
    noise : float
        Brightness noise σ (stretched units).
    gsd_m : float
        The image's native ground resolution.
    pixel_m : float
        Pixel size of the layer.
    """

    index: int
    path: str
    grid: Grid
    pan: np.ndarray
    valid: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    noise: float
    gsd_m: float
    pixel_m: float

    @property
    def blur_m(self) -> float:
        """σ of the total blur the gradients see (PSF, pixel, derivative filter), metres."""
        return self.pixel_m * math.sqrt(GRADIENT_SIGMA_PX**2 + PSF_SIGMA_PX**2 + 1.0 / 12.0)

    def _coords(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r, c = self.grid.rowcol(x, y)
        return np.vstack([np.ravel(r) - 0.5, np.ravel(c) - 0.5])

    def sample_gradient(self, x: np.ndarray, y: np.ndarray, nx: np.ndarray,
                        ny: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gradient along directions ``(nx, ny)`` at points, and whether each is valid.

        Parameters
        ----------
        x, y : ndarray
            Graph-CRS coordinates, any shape.
        nx, ny : ndarray
            Unit directions, broadcastable to `x`.

        Returns
        -------
        g : ndarray of float32
            ``∇I · n`` in noise units, shape of `x`.
        ok : ndarray of bool
        """
        shape = np.shape(x)
        coords = self._coords(x, y)
        # cubic B-spline (coefficients prefiltered once): a linear interpolant would put every
        # gradient peak on a pixel centre and quantise the edges to the pixel grid
        gx = ndimage.map_coordinates(self.gx, coords, order=3, mode="mirror", prefilter=False)
        gy = ndimage.map_coordinates(self.gy, coords, order=3, mode="mirror", prefilter=False)
        ok = ndimage.map_coordinates(self.valid, coords, order=0, mode="constant", cval=False)
        g = gx.reshape(shape) * nx + gy.reshape(shape) * ny
        return g.astype(np.float32), ok.reshape(shape)

    def sample_pan(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Brightness (bilinear) and validity at points (any shape)."""
        coords = self._coords(x, y)
        v = ndimage.map_coordinates(self.pan, coords, order=1, mode="constant", cval=0.0)
        ok = ndimage.map_coordinates(self.valid, coords, order=0, mode="constant", cval=False)
        return v.reshape(np.shape(x)), ok.reshape(np.shape(x))


def _gradient_gain() -> float:
    """Noise σ of the derivative filter's output per unit σ of white input noise."""
    delta = np.zeros((21, 21), np.float32)
    delta[10, 10] = 1.0
    out = cv2.Sobel(cv2.GaussianBlur(delta, (0, 0), GRADIENT_SIGMA_PX), cv2.CV_32F, 1, 0, ksize=3) / 8.0
    return float(np.sqrt(np.sum(out.astype(np.float64) ** 2)))


def _noise_sigma(pan: np.ndarray, valid: np.ndarray) -> float:
    """Immerkær's estimate of the brightness noise σ over the valid pixels (floor 1e-3)."""
    lap = np.abs(cv2.filter2D(pan, cv2.CV_32F, _IMMERKAER, borderType=cv2.BORDER_REFLECT))
    inner = ndimage.binary_erosion(valid, iterations=2)
    if inner.sum() < 16:
        return 1e-2
    return max(float(math.sqrt(math.pi / 2.0) / 6.0 * np.mean(lap[inner])), 1e-3)


def _layer_grid(bounds: tuple[float, float, float, float], crs: CRS, pixel_m: float, native: Grid) -> Grid:
    """A north-up grid over `bounds`; on the image's own lattice when it is in `crs` at this pixel size."""
    unit = linear_unit_m(crs)
    step = pixel_m / unit
    left, bottom, right, top = bounds
    t = native.transform
    if (native.crs == crs and t.b == 0 and t.d == 0 and t.e < 0
            and math.isclose(t.a, step, rel_tol=1e-6) and math.isclose(-t.e, step, rel_tol=1e-6)):
        left = t.c + math.floor((left - t.c) / step) * step  # no resampling: a window of the image
        top = t.f - math.floor((t.f - top) / step) * step
    width = max(8, math.ceil((right - left) / step))
    height = max(8, math.ceil((top - bottom) / step))
    return Grid(crs, Affine(step, 0.0, left, 0.0, -step, top), width, height)


def _native_noise(path: str, info: RasterInfo, lo: float, hi: float, assume_crs: Any) -> float | None:
    """Immerkær's noise σ on native pixels (a central window of up to 512²), in the layer's stretch."""
    w, h = min(info.grid.width, 512), min(info.grid.height, 512)
    win = Window((info.grid.width - w) // 2, (info.grid.height - h) // 2, w, h)
    native = to_panchromatic(read_raster(path, window=win, assume_crs=assume_crs))
    if native.valid.sum() < 64 or hi <= lo:
        return None
    pan = np.clip((native.data[0].astype(np.float32) - lo) / (hi - lo), 0.0, 1.0)
    return _noise_sigma(pan, native.valid)


def load_image(path: str | os.PathLike[str], *, index: int, bounds: tuple[float, float, float, float],
               crs: CRS, min_pixel_m: float, assume_crs: Any = None) -> ImageLayer:
    """Read an image onto a grid in `crs` over `bounds` and compute its gradients.

    Parameters
    ----------
    path : path-like
        Any raster :func:`delineate.core.raster.read_raster` reads (1–4 bands).
    index : int
        Its position among the inputs.
    bounds : (left, bottom, right, top)
        Area in `crs` (the roads with a margin).
    crs : pyproj.CRS
        The road graph's (projected) CRS.
    min_pixel_m : float
        Finest pixel read.
    assume_crs : CRS-like, optional
        CRS for an image that declares none.

    Returns
    -------
    ImageLayer

    Raises
    ------
    RasterIOError, CRSError, InvalidInputError
        Unreadable image, no CRS, unusable bands.
    """
    p = os.fspath(path)
    info = inspect_raster(p, assume_crs=assume_crs)
    gsd = float(info.ground_resolution_m or min_pixel_m)
    pixel = max(gsd, min_pixel_m)
    unit = linear_unit_m(crs)
    area = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1]) * unit * unit
    pixel = max(pixel, math.sqrt(area / MAX_LAYER_PIXELS))
    grid = _layer_grid(bounds, crs, pixel, info.grid)
    raster = to_panchromatic(read_raster(p, grid=grid, assume_crs=assume_crs))
    pan = raster.data[0].astype(np.float32)
    lo, hi = (np.percentile(pan[raster.valid], [0.5, 99.5]) if raster.valid.any() else (0.0, 1.0))
    pan = np.clip((pan - lo) / max(hi - lo, 1e-6), 0.0, 1.0).astype(np.float32)
    valid = ndimage.binary_erosion(raster.valid, iterations=3, border_value=0)
    fill = float(pan[raster.valid].mean()) if raster.valid.any() else 0.0
    pan = np.where(raster.valid, pan, fill).astype(np.float32)
    noise = _native_noise(p, info, float(lo), float(hi), assume_crs) or _noise_sigma(pan, raster.valid)
    smooth = cv2.GaussianBlur(pan, (0, 0), GRADIENT_SIGMA_PX)
    scale = 1.0 / (8.0 * noise * _gradient_gain())
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3) * scale
    gy = -cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3) * scale  # rows run south; y runs north
    gx = ndimage.spline_filter(gx, order=3, output=np.float32, mode="mirror")
    gy = ndimage.spline_filter(gy, order=3, output=np.float32, mode="mirror")
    return ImageLayer(index, p, grid, pan, valid, gx, gy, noise, gsd, pixel)
