"""Inputs and outputs of the stereo matcher: the image pair, a fundamental matrix, the disparity file.

Images are read through :func:`delineate.core.raster.read_raster` (PNG, JPEG, TIFF,
grey or RGB, with or without a CRS), brought to grey levels 0–255 (8-bit
data as is, deeper data stretched between its 0.5 and 99.5 percentiles), and
the right image's grey levels are mapped linearly onto the left's mean and
spread — the paper's "of roughly the same brightness" (Appendix 3 §4).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from delineate.core.errors import EmptyInputError, InvalidInputError
from delineate.core.fileio import atomic_write_bytes, check_output
from delineate.core.raster import Grid, Raster, read_raster, stretch_to_unit, to_panchromatic, write_raster

if TYPE_CHECKING:
    from delineate.core.stereo.api import StereoResult

__all__ = ["StereoImage", "load_image", "load_pair", "read_fundamental", "write_disparity"]

#: Grey-level spread below which an image is blank.
BLANK_STD = 1.0

#: Scale of the 16-bit PNG disparity file (as Middlebury and KITTI write them).
PNG_SCALE = 16.0


@dataclass(frozen=True, eq=False)
class StereoImage:
    """One image of the pair, ready for matching.

    Attributes
    ----------
    path : str
    grey : (H, W) ndarray of float32
        Grey levels 0–255 (the right image brightness-matched to the left).
    colour : (H, W, 3) ndarray of float32 or None
        RGB 0–255 when the file has colour.
    valid : (H, W) ndarray of bool
        Pixels holding data.
    grid : Grid
        The file's grid (pixel coordinates when it has no CRS).
    """

    path: str
    grey: np.ndarray
    colour: np.ndarray | None
    valid: np.ndarray
    grid: Grid

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``."""
        return (int(self.grey.shape[0]), int(self.grey.shape[1]))

    @property
    def picture(self) -> np.ndarray:
        """(H, W) or (H, W, 3) array for the scene sketch and the support weights."""
        return self.colour if self.colour is not None else self.grey


def _rgb(raster: Raster) -> Raster:
    """The red, green and blue bands of a raster of 3 or more bands."""
    names = raster.colorinterp
    order = ([names.index(c) for c in ("red", "green", "blue")]
             if all(c in names for c in ("red", "green", "blue")) else [0, 1, 2])
    return Raster(data=raster.data[order], grid=raster.grid, valid=raster.valid,
                  colorinterp=("red", "green", "blue"))


def _grey_levels(raster: Raster, *, eight_bit: bool) -> np.ndarray:
    """(B, H, W) float32 grey levels 0–255: 8-bit data as is, others stretched."""
    if eight_bit:
        return raster.data.astype(np.float32)
    return np.asarray(stretch_to_unit(raster).data * 255.0, dtype=np.float32)


def load_image(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> StereoImage:
    """Read one image for matching.

    Raises
    ------
    RasterIOError
        Missing or unreadable file.
    InvalidInputError
        An unsupported band layout.
    ResourceLimitError
        Larger than `max_pixels`.
    EmptyInputError
        A blank image (grey-level spread below 1).
    """
    p = os.fspath(path)
    raster = read_raster(p, require_crs=False, max_pixels=max_pixels)
    eight_bit = raster.data.dtype == np.uint8
    grey = _grey_levels(to_panchromatic(raster), eight_bit=eight_bit)[0]
    colour = None
    if raster.count >= 3:
        colour = np.ascontiguousarray(np.moveaxis(_grey_levels(_rgb(raster), eight_bit=eight_bit), 0, -1))
    valid = raster.valid
    if not valid.any() or float(np.std(grey[valid])) < BLANK_STD:
        raise EmptyInputError(f"{p}: the image is blank (no texture to match)")
    return StereoImage(p, np.ascontiguousarray(grey, np.float32), colour, valid, raster.grid)


def load_pair(left: str | os.PathLike[str], right: str | os.PathLike[str], *,
              max_pixels: int | None = None) -> tuple[StereoImage, StereoImage]:
    """Read both images, check they fit, and match the right one's brightness to the left's.

    Raises
    ------
    InvalidInputError
        The images differ in size.
    RasterIOError, EmptyInputError, ResourceLimitError
        As :func:`load_image`.
    """
    a = load_image(left, max_pixels=max_pixels)
    b = load_image(right, max_pixels=max_pixels)
    if a.shape != b.shape:
        raise InvalidInputError(f"the images differ in size: {a.path} is {a.shape[1]}×{a.shape[0]}, "
                                f"{b.path} is {b.shape[1]}×{b.shape[0]}")
    va, vb = a.grey[a.valid], b.grey[b.valid]
    gain = float(va.std() / max(vb.std(), 1e-6))
    grey = (b.grey - float(vb.mean())) * gain + float(va.mean())
    return a, StereoImage(b.path, grey.astype(np.float32), b.colour, b.valid, b.grid)


def read_fundamental(source: str | os.PathLike[str] | np.ndarray) -> np.ndarray:
    """A 3 × 3 fundamental matrix from a text file (3 rows of 3 numbers) or an array.

    The matrix maps left points to right epipolar lines (``x_rightᵀ F x_left = 0``).

    Raises
    ------
    InvalidInputError
        Missing file, not 3 × 3, not finite, or zero.
    """
    if isinstance(source, np.ndarray):
        F, where = np.asarray(source, float), "the fundamental matrix"
    else:
        where = os.fspath(source)
        if not os.path.isfile(where):
            raise InvalidInputError(f"no such fundamental-matrix file: {where}")
        try:
            F = np.loadtxt(where, dtype=float, comments="#", delimiter=None, ndmin=2)
        except ValueError as err:
            raise InvalidInputError(f"{where}: not a matrix of numbers ({err})") from err
    if F.shape != (3, 3):
        raise InvalidInputError(f"{where}: a fundamental matrix is 3×3, got {F.shape[0]}×{F.shape[1]}"
                                if F.ndim == 2 else f"{where}: a fundamental matrix is 3×3")
    if not np.all(np.isfinite(F)) or not np.any(F):
        raise InvalidInputError(f"{where}: the fundamental matrix is zero or not finite")
    return F


def write_disparity(path: str | os.PathLike[str], result: StereoResult, *, overwrite: bool = False) -> Path:
    """Write the dense disparity map.

    A path ending in ``.png`` gets a 16-bit PNG holding ``round(16 × d)``
    with 0 for unknown (disparities at or below 0 and above 4095 px cannot be
    stored and are written as 0); any other path a float32 GeoTIFF on the
    left image's grid with NaN as nodata (a left image without georeferencing
    gives one without a geotransform: pixel space). The disparity ``d`` of a left
    pixel (x, y) puts its conjugate at ``x − d`` on the epipolar line (the
    same row for a rectified pair).

    Raises
    ------
    InvalidInputError
        The result has no disparity (``dense=False``).
    OutputExistsError
        The file exists and `overwrite` is False.
    """
    if result.disparity is None:
        raise InvalidInputError("the result has no disparity map (it was run with dense=False)")
    out = check_output(path, overwrite=overwrite)
    disp = result.disparity
    if out.suffix.lower() == ".png":
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(disp) & (disp > 0) & (disp < 65535 / PNG_SCALE)
        scaled = np.where(ok, np.rint(np.nan_to_num(disp) * PNG_SCALE), 0).astype(np.uint16)
        good, buf = cv2.imencode(".png", scaled)
        if not good:
            raise InvalidInputError("OpenCV could not encode the disparity as PNG")
        return atomic_write_bytes(out, buf.tobytes(), overwrite=overwrite)
    return write_raster(out, disp.astype(np.float32), result.grid, nodata=float("nan"), overwrite=overwrite)
