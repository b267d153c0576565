"""Raster input and output: the one module of Delineate that reads and writes rasters.

Any GDAL-readable raster (GeoTIFF, COG, PNG/JPEG with a world file) with 1–4
bands, 8/16-bit or floating point, with or without nodata, an internal mask
or an alpha band, becomes a :class:`Raster`: the pixel array, the
:class:`Grid` it lives on (CRS, affine transform, size) and a boolean mask of
valid pixels. Georeferencing always travels with the pixels, as rasterio's
``mask()`` returns ``(array, transform)``.

Reading at a *ground resolution* (metres per pixel) never reads the image
whole at its native resolution: the finest overview that is still at least as
fine as the target is opened, and a GDAL warped VRT averages it onto the
target grid, chunk by chunk, under a bounded block cache. A 20,000² image at
0.5 m becomes a 2,500² product at 4 m with memory for the product only.
Geographic rasters (EPSG:4326) are put on the local UTM zone when a ground
resolution is asked for, so that every later stage works in metres.

Writes are atomic: a temporary file beside the target is renamed over it only
when complete, so a failure never leaves a partial file that looks finished.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
import rasterio.crs
import rasterio.shutil
import rasterio.warp
from affine import Affine
from pyproj import CRS
from rasterio.enums import ColorInterp, Resampling
from rasterio.errors import (
    NodataShadowWarning,
    NotGeoreferencedWarning,
    RasterioError,
    RasterioIOError,
)
from rasterio.vrt import WarpedVRT
from rasterio.windows import Window

from delineate.core.errors import (
    CRSError,
    InvalidInputError,
    InvalidParameterError,
    OutputExistsError,
    RasterIOError,
    ResourceLimitError,
)
from delineate.core.fileio import part_file

__all__ = [
    "Grid",
    "Raster",
    "RasterInfo",
    "RasterWriter",
    "ground_resolution",
    "inspect_raster",
    "local_utm_crs",
    "read_raster",
    "rgb_order",
    "stretch_to_unit",
    "target_grid",
    "to_panchromatic",
    "write_raster",
]

#: GDAL block cache for every read and write, in MB. GDAL's default (5 % of
#: RAM) would let the cache alone outgrow a job's memory budget on a large
#: machine.
GDAL_CACHE_MB = 256

#: Largest upsampling factor :func:`read_raster` accepts (8 m DEM → 1 m is fine,
#: 300 m Landsat → 4 m is a mistake).
MAX_UPSAMPLING = 8.0

#: Default limit on the pixels of a resampled product (a 45,000² grid).
MAX_OUTPUT_PIXELS = 2_000_000_000

#: Rec. 601 luma weights for RGB → panchromatic.
_LUMA = (0.299, 0.587, 0.114)


@contextmanager
def _gdal_env() -> Iterator[None]:
    with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB):
        yield


def _to_pyproj(crs: Any) -> CRS | None:
    if crs is None:
        return None
    if isinstance(crs, CRS):
        return crs
    try:
        return CRS.from_user_input(crs.to_wkt() if hasattr(crs, "to_wkt") else crs)
    except Exception as err:  # pyproj raises CRSError, rasterio its own
        raise CRSError(f"unknown coordinate reference system: {crs!r}") from err


def _to_rasterio_crs(crs: CRS | None) -> rasterio.crs.CRS | None:
    if crs is None:
        return None
    epsg = crs.to_epsg()
    return rasterio.crs.CRS.from_epsg(epsg) if epsg else rasterio.crs.CRS.from_wkt(crs.to_wkt())


def linear_unit_m(crs: CRS) -> float:
    """Metres per unit of a projected CRS's first axis (1.0 for metres, 0.3048 for feet).

    Raises
    ------
    CRSError
        If `crs` is not projected.
    """
    if not crs.is_projected:
        raise CRSError(f"{crs.name} is not a projected CRS")
    factor = crs.axis_info[0].unit_conversion_factor
    return float(factor) if factor else 1.0


def local_utm_crs(lon: float, lat: float) -> CRS:
    """The WGS 84 / UTM zone CRS that holds a lon/lat point.

    Parameters
    ----------
    lon, lat : float
        Degrees.

    Returns
    -------
    pyproj.CRS
        EPSG:326zz north of the equator, EPSG:327zz south of it.
    """
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise CRSError(f"not a lon/lat position: ({lon}, {lat})")
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    return CRS.from_epsg((32600 if lat >= 0 else 32700) + zone)


@dataclass(frozen=True)
class Grid:
    """A georeferenced pixel grid: CRS, affine transform and size.

    Attributes
    ----------
    crs : pyproj.CRS or None
        None for a raster without georeferencing (pixel coordinates).
    transform : affine.Affine
        Pixel (col, row) of the upper-left corner → CRS coordinates.
    width, height : int
        Columns and rows.
    """

    crs: CRS | None
    transform: Affine
    width: int
    height: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``."""
        return (self.height, self.width)

    @property
    def resolution(self) -> tuple[float, float]:
        """Pixel size ``(x, y)`` in CRS units, both positive."""
        return (math.hypot(self.transform.a, self.transform.d),
                math.hypot(self.transform.b, self.transform.e))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(left, bottom, right, top)`` in CRS units."""
        xs, ys = zip(*(self.transform @ (c, r) for c in (0, self.width) for r in (0, self.height)),
                     strict=True)
        return (min(xs), min(ys), max(xs), max(ys))

    def window(self, window: Window) -> Grid:
        """The sub-grid of a window (pixel offsets and size in this grid)."""
        col, row = int(window.col_off), int(window.row_off)
        return Grid(self.crs, self.transform @ Affine.translation(col, row),
                    int(window.width), int(window.height))

    def xy(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CRS coordinates of pixel centres.

        Parameters
        ----------
        rows, cols : ndarray
            Pixel indices (floats allowed), any matching shape.
        """
        t = self.transform
        c = np.asarray(cols, dtype=float) + 0.5
        r = np.asarray(rows, dtype=float) + 0.5
        return (t.a * c + t.b * r + t.c, t.d * c + t.e * r + t.f)

    def rowcol(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional pixel ``(row, col)`` of CRS coordinates (pixel centres at .5)."""
        inv = ~self.transform
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return (inv.d * x + inv.e * y + inv.f, inv.a * x + inv.b * y + inv.c)


@dataclass(frozen=True)
class RasterInfo:
    """What a raster file declares, read without touching its pixels.

    Attributes
    ----------
    path : str
    grid : Grid
        The native grid.
    count : int
        Number of bands, alpha included.
    dtype : str
        Data type of band 1 (``"uint8"``, ``"uint16"``, ``"float32"``, ...).
    nodata : float or None
    colorinterp : tuple of str
        Colour interpretation per band (``"red"``, ``"gray"``, ``"alpha"``, ...).
    overviews : tuple of int
        Decimation factors of the internal or external overviews.
    ground_resolution_m : float or None
        Mean pixel size on the ground in metres; None without a CRS.
    """

    path: str
    grid: Grid
    count: int
    dtype: str
    nodata: float | None
    colorinterp: tuple[str, ...]
    overviews: tuple[int, ...]
    ground_resolution_m: float | None

    @property
    def alpha_band(self) -> int | None:
        """1-based index of the alpha band, if any."""
        for i, name in enumerate(self.colorinterp):
            if name == "alpha":
                return i + 1
        return None

    @property
    def data_bands(self) -> tuple[int, ...]:
        """1-based indexes of the bands that carry data (alpha excluded)."""
        return tuple(i + 1 for i, n in enumerate(self.colorinterp) if n != "alpha")


@dataclass(frozen=True, eq=False)
class Raster:
    """Pixels with their georeferencing and validity mask.

    Attributes
    ----------
    data : (B, H, W) ndarray
        Band-first pixel values; native dtype for native-resolution reads,
        float32 for resampled ones.
    grid : Grid
        Where the pixels are.
    valid : (H, W) ndarray of bool
        True where the pixel holds data (not nodata, not masked, not alpha 0,
        not outside the source).
    nodata : float or None
        The source's nodata value, for information; use `valid`.
    colorinterp : tuple of str
        Colour interpretation per band of `data`.
    overview_level : int or None
        Index of the source overview that was read (None: full resolution).
    """

    data: np.ndarray
    grid: Grid
    valid: np.ndarray
    nodata: float | None = None
    colorinterp: tuple[str, ...] = ()
    overview_level: int | None = None
    source: str | None = field(default=None)

    def __post_init__(self) -> None:
        if self.data.ndim != 3:
            raise InvalidInputError(f"raster data must be (bands, rows, cols), got {self.data.shape}")
        if self.valid.shape != self.data.shape[1:]:
            raise InvalidInputError(
                f"valid mask {self.valid.shape} does not match data {self.data.shape[1:]}")
        if self.grid.shape != self.data.shape[1:]:
            raise InvalidInputError(f"grid {self.grid.shape} does not match data {self.data.shape[1:]}")

    @property
    def transform(self) -> Affine:
        """The grid's affine transform."""
        return self.grid.transform

    @property
    def crs(self) -> CRS | None:
        """The grid's CRS."""
        return self.grid.crs

    @property
    def count(self) -> int:
        """Number of bands."""
        return int(self.data.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``."""
        return self.grid.shape


def ground_resolution(grid: Grid) -> float | None:
    """Mean pixel size on the ground, in metres.

    Projected CRSs are converted by their linear unit (feet included);
    geographic ones are measured on the WGS 84 ellipsoid at the grid centre.

    Returns
    -------
    float or None
        None when the grid has no CRS.
    """
    if grid.crs is None:
        return None
    xres, yres = grid.resolution
    if grid.crs.is_projected:
        return 0.5 * (xres + yres) * linear_unit_m(grid.crs)
    if grid.crs.is_geographic:
        _, bottom, _, top = grid.bounds
        lat = math.radians(0.5 * (bottom + top))
        # metres per degree on the ellipsoid at this latitude (WGS 84 series).
        m_lat = 111132.954 - 559.822 * math.cos(2 * lat) + 1.175 * math.cos(4 * lat)
        m_lon = 111412.84 * math.cos(lat) - 93.5 * math.cos(3 * lat)
        return 0.5 * (xres * m_lon + yres * m_lat)
    raise CRSError(f"{grid.crs.name} is neither projected nor geographic")


def _open(path: str | os.PathLike[str], **kwargs: Any) -> Any:
    p = os.fspath(path)
    if not os.path.exists(p) and "://" not in p and not p.startswith("/vsi"):
        raise RasterIOError(f"no such raster file: {p}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            return rasterio.open(p, **kwargs)
    except RasterioIOError as err:
        raise RasterIOError(f"not a readable raster: {p} ({_first_line(err)})") from err
    except RasterioError as err:
        raise RasterIOError(f"cannot open raster {p}: {_first_line(err)}") from err


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0] if text else type(err).__name__


def _dataset_grid(ds: Any) -> Grid:
    crs = _to_pyproj(ds.crs) if ds.crs else None
    return Grid(crs, ds.transform, ds.width, ds.height)


def inspect_raster(path: str | os.PathLike[str], *, max_pixels: int | None = None,
                   assume_crs: Any = None) -> RasterInfo:
    """Describe a raster from its header only.

    Parameters
    ----------
    path : path-like
        Any GDAL-readable raster.
    max_pixels : int, optional
        Refuse rasters whose declared width × height is larger (a guard
        against decompression bombs; nothing is decoded to check it).
    assume_crs : CRS-like, optional
        The CRS to use when the file declares none.

    Raises
    ------
    RasterIOError
        The file is missing or not a raster.
    ResourceLimitError
        The declared size is above `max_pixels`.
    InvalidInputError
        No bands, an empty grid, or more than 4 data bands... (see text).
    """
    with _gdal_env(), _open(path) as ds:
        grid = _dataset_grid(ds)
        if grid.crs is None and assume_crs is not None:
            grid = Grid(_to_pyproj(assume_crs), grid.transform, grid.width, grid.height)
        if ds.width <= 0 or ds.height <= 0 or ds.count <= 0:
            raise InvalidInputError(f"{path}: empty raster ({ds.width}×{ds.height}, {ds.count} bands)")
        if max_pixels is not None and ds.width * ds.height > max_pixels:
            raise ResourceLimitError(
                f"{path}: {ds.width}×{ds.height} pixels is above the limit of {max_pixels:,}")
        colorinterp = tuple(ci.name for ci in ds.colorinterp)
        overviews = tuple(ds.overviews(1))
        return RasterInfo(
            path=os.fspath(path), grid=grid, count=ds.count, dtype=ds.dtypes[0],
            nodata=None if ds.nodata is None else float(ds.nodata),
            colorinterp=colorinterp, overviews=overviews,
            ground_resolution_m=ground_resolution(grid) if grid.crs is not None else None)


def target_grid(info: RasterInfo | Grid, resolution_m: float, *, crs: Any = None) -> Grid:
    """The grid at a ground resolution that covers a raster's extent.

    Parameters
    ----------
    info : RasterInfo or Grid
        The source raster (or its grid).
    resolution_m : float
        Target pixel size on the ground in metres.
    crs : CRS-like, optional
        Target CRS. Default: the source's own if projected, else its local
        UTM zone (a geographic source is put in metres).

    Returns
    -------
    Grid
        North-up, square pixels of `resolution_m` metres (in CRS units: feet
        for a CRS in feet), anchored at the source's upper-left corner.

    Raises
    ------
    CRSError
        The source has no CRS.
    InvalidParameterError
        `resolution_m` is not a positive finite number.
    """
    src = info.grid if isinstance(info, RasterInfo) else info
    if not (isinstance(resolution_m, int | float) and math.isfinite(resolution_m) and resolution_m > 0):
        raise InvalidParameterError(f"resolution must be a positive number of metres, got {resolution_m!r}")
    if src.crs is None:
        raise CRSError("the raster has no CRS, so it has no ground resolution")
    dst_crs = _to_pyproj(crs) if crs is not None else None
    if dst_crs is None:
        if src.crs.is_projected:
            dst_crs = src.crs
        else:
            west, south, east, north = _bounds_lonlat(src)
            dst_crs = local_utm_crs(0.5 * (west + east), 0.5 * (south + north))
    if dst_crs == src.crs and _north_up(src.transform):
        left, bottom, right, top = src.bounds
    else:
        left, bottom, right, top = rasterio.warp.transform_bounds(
            _to_rasterio_crs(src.crs), _to_rasterio_crs(dst_crs), *src.bounds, densify_pts=21)
    step = resolution_m / linear_unit_m(dst_crs)
    width = max(1, round((right - left) / step))
    height = max(1, round((top - bottom) / step))
    return Grid(dst_crs, Affine(step, 0.0, left, 0.0, -step, top), width, height)


def _north_up(t: Affine) -> bool:
    return t.b == 0 and t.d == 0 and t.a > 0 and t.e < 0


def _bounds_lonlat(grid: Grid) -> tuple[float, float, float, float]:
    assert grid.crs is not None
    if grid.crs.is_geographic and grid.crs.to_epsg() in (4326, None):
        return grid.bounds
    return tuple(rasterio.warp.transform_bounds(
        _to_rasterio_crs(grid.crs), "EPSG:4326", *grid.bounds, densify_pts=21))


def _pick_overview(info: RasterInfo, dst: Grid) -> int | None:
    """Index of the coarsest overview still at least as fine as `dst` (None: full res)."""
    if not info.overviews or info.grid.crs is None or dst.crs is None:
        return None
    src_m = ground_resolution(info.grid)
    dst_m = ground_resolution(dst)
    if src_m is None or dst_m is None:
        return None
    best = None
    for i, factor in enumerate(info.overviews):
        if src_m * factor <= dst_m * (1 + 1e-6):
            best = i
    return best


def read_raster(
    path: str | os.PathLike[str],
    *,
    resolution: float | None = None,
    grid: Grid | None = None,
    window: Window | None = None,
    bands: Sequence[int] | None = None,
    assume_crs: Any = None,
    require_crs: bool = True,
    max_pixels: int | None = None,
) -> Raster:
    """Read a raster, at its native resolution or resampled onto a target grid.

    Parameters
    ----------
    path : path-like
        Any GDAL-readable raster with 1–4 bands.
    resolution : float, optional
        Target ground resolution in metres per pixel (see :func:`target_grid`).
    grid : Grid, optional
        An explicit target grid (e.g. from :func:`target_grid`); exclusive
        with `resolution`.
    window : rasterio.windows.Window, optional
        Read only this window of the target grid (or of the native grid).
        Tiled processing reads each tile with the same `grid` and its own
        window, so tiles line up exactly.
    bands : sequence of int, optional
        1-based band indexes; default every band but alpha.
    assume_crs : CRS-like, optional
        CRS for a file that declares none (e.g. a JPEG with a world file).
    require_crs : bool
        Refuse a raster without a CRS (default). With False it is read in
        pixel coordinates (``grid.crs`` is None); resampling then needs none.
    max_pixels : int, optional
        Refuse sources whose declared size is above this many pixels.

    Returns
    -------
    Raster
        Native dtype at native resolution; float32 when resampled (averaged
        when coarser, bilinear when finer), with `valid` from nodata, the
        internal mask or alpha, and the source's footprint.

    Raises
    ------
    RasterIOError, CRSError, ResourceLimitError, InvalidParameterError
    """
    if resolution is not None and grid is not None:
        raise InvalidParameterError("give either resolution or grid, not both")
    info = inspect_raster(path, max_pixels=max_pixels, assume_crs=assume_crs)
    if info.grid.crs is None and (require_crs or resolution is not None or grid is not None):
        raise CRSError(f"{path}: the raster has no coordinate reference system")
    band_idx = tuple(bands) if bands is not None else info.data_bands
    for b in band_idx:
        if not 1 <= b <= info.count:
            raise InvalidParameterError(f"{path}: band {b} does not exist (the raster has {info.count})")
    if len(band_idx) > 4:
        raise InvalidInputError(f"{path}: {len(band_idx)} data bands; 1 to 4 are supported")
    dst = target_grid(info, resolution) if resolution is not None else grid
    if dst is not None:
        _check_target(info, dst, window)
    with _gdal_env():
        if dst is None or (dst == info.grid):
            return _read_native(info, band_idx, window)
        return _read_warped(info, dst, band_idx, window)


def _check_target(info: RasterInfo, dst: Grid, window: Window | None) -> None:
    src_m, dst_m = ground_resolution(info.grid), ground_resolution(dst)
    if src_m and dst_m and dst_m * MAX_UPSAMPLING < src_m:
        raise InvalidParameterError(
            f"{info.path}: {dst_m:g} m is more than {MAX_UPSAMPLING:g}× finer than the raster's "
            f"{src_m:g} m pixels")
    n = (int(window.width) * int(window.height)) if window is not None else dst.width * dst.height
    if n > MAX_OUTPUT_PIXELS:
        raise ResourceLimitError(f"{info.path}: the product would have {n:,} pixels "
                                 f"(limit {MAX_OUTPUT_PIXELS:,}); read it in windows")


def _read_native(info: RasterInfo, bands: tuple[int, ...], window: Window | None) -> Raster:
    with _open(info.path) as ds:
        win = window or Window(0, 0, ds.width, ds.height)
        try:
            data = ds.read(list(bands), window=win, boundless=window is not None)
            valid = ds.dataset_mask(window=win, boundless=window is not None) > 0
        except RasterioError as err:
            raise RasterIOError(f"{info.path}: read failed: {_first_line(err)}") from err
    if np.issubdtype(data.dtype, np.floating):
        valid &= np.all(np.isfinite(data), axis=0)
    return Raster(data=data, grid=info.grid.window(win), valid=valid, nodata=info.nodata,
                  colorinterp=tuple(info.colorinterp[b - 1] for b in bands), source=info.path)


def _read_warped(info: RasterInfo, dst: Grid, bands: tuple[int, ...], window: Window | None) -> Raster:
    level = _pick_overview(info, dst)
    src_res = ground_resolution(info.grid) or 1.0
    dst_res = ground_resolution(dst) or 1.0
    if dst_res > src_res * 1.01:
        resampling = Resampling.average
    elif dst_res < src_res * 0.99:
        resampling = Resampling.bilinear
    else:
        resampling = Resampling.nearest if _same_lattice(info.grid, dst) else Resampling.bilinear
    open_kwargs = {"overview_level": level} if level is not None else {}
    # A window gets a warped VRT of its own grid: the warper touches only the
    # source pixels under the tile, and the tile's pixels are exactly those of
    # the same window in a whole-grid read (same lattice, same kernel).
    tile = dst.window(window) if window is not None else dst
    with _open(info.path, **open_kwargs) as ds:
        vrt_kwargs: dict[str, Any] = {
            "crs": _to_rasterio_crs(tile.crs), "transform": tile.transform,
            "width": tile.width, "height": tile.height, "resampling": resampling,
            "dtype": "float32", "nodata": float("nan"), "warp_mem_limit": 64,
        }
        if ds.crs is None:
            vrt_kwargs["src_crs"] = _to_rasterio_crs(info.grid.crs)
        if info.alpha_band is not None:
            vrt_kwargs["src_alpha"] = info.alpha_band
        try:
            with warnings.catch_warnings(), WarpedVRT(ds, **vrt_kwargs) as vrt:
                warnings.simplefilter("ignore", NodataShadowWarning)
                data = vrt.read(list(bands))
        except RasterioError as err:
            raise RasterIOError(f"{info.path}: resampled read failed: {_first_line(err)}") from err
    # GDAL's averaging kernel reaches one source pixel past the edge; a target
    # pixel is valid only if its centre lies on the source.
    valid = np.all(np.isfinite(data), axis=0)
    valid &= _inside_source(info.grid, tile)
    np.copyto(data, np.float32(np.nan), where=~valid[np.newaxis])
    return Raster(data=data, grid=tile, valid=valid, nodata=info.nodata,
                  colorinterp=tuple(info.colorinterp[b - 1] for b in bands),
                  overview_level=level, source=info.path)


def _inside_source(src: Grid, dst: Grid, *, step: int = 8) -> np.ndarray:
    """(H, W) bool: which pixel centres of `dst` fall inside the `src` grid."""
    h, w = dst.shape
    same_crs = src.crs == dst.crs or src.crs is None or dst.crs is None
    if same_crs and _north_up(src.transform) and _north_up(dst.transform):
        # Separable: a column's x and a row's y decide alone (no (H, W) temporaries).
        x, _ = dst.xy(np.zeros(w), np.arange(w))
        _, y = dst.xy(np.arange(h), np.zeros(h))
        _, c = src.rowcol(x, np.full(w, src.transform.f))
        r, _ = src.rowcol(np.full(h, src.transform.c), y)
        return ((r >= 0) & (r < src.height))[:, None] & ((c >= 0) & (c < src.width))[None, :]
    # Transform a coarse lattice of centres and interpolate: exact enough for a
    # footprint test, and 64× fewer coordinate transformations.
    lr = np.unique(np.r_[np.arange(0, h, step), h - 1])
    lc = np.unique(np.r_[np.arange(0, w, step), w - 1])
    rr, cc = np.meshgrid(lr, lc, indexing="ij")
    lx, ly = dst.xy(rr, cc)
    if same_crs:
        tx, ty = lx, ly
    else:
        tx, ty = rasterio.warp.transform(_to_rasterio_crs(dst.crs), _to_rasterio_crs(src.crs),
                                         lx.ravel(), ly.ravel())
    lrow, lcol = src.rowcol(np.reshape(tx, rr.shape), np.reshape(ty, rr.shape))
    rows = _interp2(lr, lc, lrow, np.arange(h), np.arange(w)).astype(np.float32)
    inside = (rows >= 0) & (rows < src.height)
    del rows
    cols = _interp2(lr, lc, lcol, np.arange(h), np.arange(w)).astype(np.float32)
    inside &= (cols >= 0) & (cols < src.width)
    return inside


def _interp2(lr: np.ndarray, lc: np.ndarray, values: np.ndarray, rows: np.ndarray,
             cols: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of a lattice (rows `lr`, cols `lc`) at every (row, col)."""
    def _weights(knots: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i1 = np.clip(np.searchsorted(knots, at, side="right"), 1, max(len(knots) - 1, 1))
        i0 = i1 - 1
        span = np.where(knots[i1] > knots[i0], knots[i1] - knots[i0], 1)
        return i0, np.minimum(i1, len(knots) - 1), np.clip((at - knots[i0]) / span, 0, 1)

    r0, r1, wr = _weights(lr, rows)
    c0, c1, wc = _weights(lc, cols)
    top = values[r0][:, c0] * (1 - wc) + values[r0][:, c1] * wc
    bottom = values[r1][:, c0] * (1 - wc) + values[r1][:, c1] * wc
    return np.asarray(top * (1 - wr)[:, None] + bottom * wr[:, None])


def _same_lattice(a: Grid, b: Grid) -> bool:
    return a.crs == b.crs and np.allclose(a.transform[:6], b.transform[:6], rtol=0, atol=1e-9)


def to_panchromatic(raster: Raster) -> Raster:
    """One band of brightness from a grey, grey+alpha, RGB or RGB+NIR raster.

    RGB (and the first three colour bands of a 4-band image that is not
    RGBA) are combined with the Rec. 601 luma weights; a single band is
    returned as float32. The input is not modified.

    Parameters
    ----------
    raster : Raster
        1–4 bands.

    Returns
    -------
    Raster
        One float32 band on the same grid and mask.

    Raises
    ------
    InvalidInputError
        Two or more than four bands that are not grey+alpha.
    """
    data = raster.data.astype(np.float32, copy=False)
    names = raster.colorinterp or ("undefined",) * raster.count
    if raster.count == 1:
        pan = data[0].copy()
    elif raster.count in (3, 4):
        order = rgb_order(names)
        r, g, b = (data[i] for i in order)
        pan = (_LUMA[0] * r + _LUMA[1] * g + _LUMA[2] * b).astype(np.float32)
    else:
        raise InvalidInputError(
            f"cannot make a panchromatic band from {raster.count} bands ({', '.join(names)}); "
            "give 1 (grey) or 3–4 (RGB, RGB+NIR) bands")
    return Raster(data=pan[np.newaxis], grid=raster.grid, valid=raster.valid.copy(),
                  nodata=raster.nodata, colorinterp=("gray",),
                  overview_level=raster.overview_level, source=raster.source)


def rgb_order(names: Sequence[str]) -> tuple[int, int, int]:
    """0-based indexes of the red, green and blue bands by their colour interpretation, else 0, 1, 2."""
    try:
        return (names.index("red"), names.index("green"), names.index("blue"))
    except ValueError:
        return (0, 1, 2)


def stretch_to_unit(raster: Raster, *, percentiles: tuple[float, float] = (0.5, 99.5)) -> Raster:
    """Linearly map the valid pixels' robust range to [0, 1] (float32), clipping outliers.

    The same code path serves 8-bit, 11/16-bit and floating-point images, so
    later stages see one brightness scale whatever the sensor delivered.

    Parameters
    ----------
    raster : Raster
        Any band count; every band is stretched by the joint percentiles.
    percentiles : (float, float)
        Lower and upper percentile of the valid pixels mapped to 0 and 1.

    Returns
    -------
    Raster
        float32 in [0, 1]; invalid pixels are 0.
    """
    lo_p, hi_p = percentiles
    if not 0 <= lo_p < hi_p <= 100:
        raise InvalidParameterError(f"percentiles must satisfy 0 <= low < high <= 100, got {percentiles}")
    data = raster.data.astype(np.float32)
    out = np.zeros_like(data)
    if raster.valid.any():
        values = data[:, raster.valid]
        lo, hi = np.percentile(values, [lo_p, hi_p])
        scale = 1.0 / (hi - lo) if hi > lo else 0.0
        np.clip((data - lo) * scale, 0.0, 1.0, out=out)
        out[:, ~raster.valid] = 0.0
    return Raster(data=out, grid=raster.grid, valid=raster.valid.copy(), nodata=None,
                  colorinterp=raster.colorinterp, overview_level=raster.overview_level,
                  source=raster.source)


class RasterWriter:
    """Write a GeoTIFF window by window, atomically; for products too large for memory.

    Use as a context manager: the file appears at `path` only when the block
    exits without an exception (overviews built, COG layout applied); on an
    exception nothing is left behind.

    Parameters
    ----------
    path : path-like
        Output file.
    grid : Grid
        The whole product's grid.
    count : int
        Bands.
    dtype : str or numpy dtype
        Pixel type (``bool`` is written as uint8).
    nodata : float, optional
        Nodata value for the header.
    colorinterp : sequence of str, optional
        Per-band colour interpretation.
    overwrite : bool
        Replace an existing file; otherwise :class:`OutputExistsError`.
    overviews : bool
        Build internal overviews by averaging when closing.
    cog : bool
        Rewrite as a Cloud-Optimized GeoTIFF when closing (implies overviews).
    compress : str
        GDAL compression.
    mask : bool
        Keep an internal validity mask (see :meth:`write`).

    Examples
    --------
    >>> with RasterWriter("big.tif", grid, count=1, dtype="uint8") as w:  # doctest: +SKIP
    ...     for window, block in strips:
    ...         w.write(block, window)
    """

    def __init__(self, path: str | os.PathLike[str], grid: Grid, *, count: int, dtype: Any,
                 nodata: float | None = None, colorinterp: Sequence[str] | None = None,
                 overwrite: bool = False, overviews: bool = False, cog: bool = False,
                 compress: str = "deflate", mask: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and not overwrite:
            raise OutputExistsError(f"{self.path} exists (use --overwrite to replace it)")
        self.grid = grid
        self.count = count
        self.dtype = np.dtype(np.uint8 if np.dtype(dtype) == bool else dtype)
        self.nodata = nodata
        self.colorinterp = colorinterp
        self.overviews = overviews or cog
        self.cog = cog
        self.compress = compress
        self.mask = mask
        self._tmp: Path | None = None
        self._ds: Any = None
        self._env: Any = None

    def __enter__(self) -> RasterWriter:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = part_file(self.path)
        profile: dict[str, Any] = {
            "driver": "GTiff", "width": self.grid.width, "height": self.grid.height,
            "count": self.count, "dtype": self.dtype.name, "BIGTIFF": "IF_SAFER",
        }
        # a grid in pixel space (no CRS, identity transform) gets no geotransform: GDAL's identity
        # one has a positive y pixel size, which a GIS draws upside down
        if self.grid.crs is not None or self.grid.transform != Affine.identity():
            profile["transform"] = self.grid.transform
        if self.grid.crs is not None:
            profile["crs"] = _to_rasterio_crs(self.grid.crs)
        if self.compress.lower() != "none":
            profile["compress"] = self.compress
            profile["predictor"] = 3 if np.issubdtype(self.dtype, np.floating) else 2
        if self.grid.width >= 256 and self.grid.height >= 256:
            profile.update(tiled=True, blockxsize=256, blockysize=256)
        if self.nodata is not None:
            profile["nodata"] = self.nodata
        if self.colorinterp is None or "alpha" not in self.colorinterp:
            # GDAL would take a 4th byte band for alpha; only an explicit alpha is one.
            profile["photometric"] = ("RGB" if self.colorinterp is not None
                                      and tuple(self.colorinterp[:3]) == ("red", "green", "blue")
                                      and self.dtype == np.uint8 else "MINISBLACK")
        self._env = rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB, GDAL_TIFF_INTERNAL_MASK=True)
        self._env.__enter__()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NotGeoreferencedWarning)
                self._ds = rasterio.open(self._tmp, "w", **profile)
            if self.colorinterp is not None:
                self._ds.colorinterp = [ColorInterp[name] for name in self.colorinterp]
        except BaseException as err:
            self._abort()
            if isinstance(err, RasterioError | KeyError):
                raise RasterIOError(f"cannot write {self.path}: {_first_line(err)}") from err
            raise
        return self

    def write(self, data: np.ndarray, window: Window | None = None,
              valid: np.ndarray | None = None) -> None:
        """Write a block of pixels.

        Parameters
        ----------
        data : (H, W) or (B, H, W) ndarray
            The block; cast to the writer's dtype.
        window : Window, optional
            Where the block goes (default: the whole grid).
        valid : (H, W) ndarray of bool, optional
            Validity of the block's pixels, written to the internal mask
            (the writer must have been opened with ``mask=True``).
        """
        if self._ds is None:
            raise RasterIOError(f"{self.path}: the writer is not open")
        arr = np.asarray(data)
        if arr.ndim == 2:
            arr = arr[np.newaxis]
        win = window or Window(0, 0, self.grid.width, self.grid.height)
        if arr.shape != (self.count, int(win.height), int(win.width)):
            raise InvalidInputError(f"block {arr.shape} does not fit window {win} "
                                    f"with {self.count} bands")
        self._ds.write(arr.astype(self.dtype, copy=False), window=win)
        if valid is not None:
            if not self.mask:
                raise InvalidParameterError("open the writer with mask=True to write a mask")
            self._ds.write_mask(np.where(valid, 255, 0).astype(np.uint8), window=win)

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is not None:
            self._abort()
            return
        assert self._tmp is not None and self._ds is not None
        try:
            if self.overviews:
                w, h = self.grid.width, self.grid.height
                factors = [f for f in (2, 4, 8, 16, 32, 64, 128) if min(w, h) // f >= 64]
                if factors:
                    self._ds.build_overviews(factors, Resampling.average)
            self._ds.close()
            self._ds = None
            if self.cog:
                tmp_cog = self._tmp.with_suffix(".cog.part")
                try:
                    rasterio.shutil.copy(self._tmp, tmp_cog, driver="COG",
                                         compress=self.compress.upper(), BIGTIFF="IF_SAFER")
                    os.replace(tmp_cog, self._tmp)
                finally:
                    tmp_cog.unlink(missing_ok=True)
            os.chmod(self._tmp, 0o644)  # mkstemp makes 0600; a product is for everyone to read
            os.replace(self._tmp, self.path)
        except BaseException as err:  # Ctrl-C and SIGTERM too: no temporary file is left
            self._abort()
            if isinstance(err, RasterioError):
                raise RasterIOError(f"cannot write {self.path}: {_first_line(err)}") from err
            raise
        finally:
            self._close_env()

    def _abort(self) -> None:
        if self._ds is not None:
            with suppress(RasterioError):
                self._ds.close()
            self._ds = None
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
        self._close_env()

    def _close_env(self) -> None:
        if self._env is not None:
            self._env.__exit__(None, None, None)
            self._env = None


def write_raster(
    path: str | os.PathLike[str],
    data: np.ndarray,
    grid: Grid,
    *,
    nodata: float | None = None,
    valid: np.ndarray | None = None,
    colorinterp: Sequence[str] | None = None,
    overwrite: bool = False,
    overviews: bool = False,
    cog: bool = False,
    compress: str = "deflate",
) -> Path:
    """Write an array as a tiled GeoTIFF (or COG), atomically.

    Parameters
    ----------
    path : path-like
        Output file; the extension is not checked.
    data : (H, W) or (B, H, W) ndarray
        Pixels; bool is written as uint8 0/1.
    grid : Grid
        Georeferencing; `grid.crs` None writes a raster without CRS.
    nodata : float, optional
        Nodata value written into the header.
    valid : (H, W) ndarray of bool, optional
        Written as an internal mask when `nodata` is None.
    colorinterp : sequence of str, optional
        Per-band colour interpretation (``"red"``, ``"gray"``, ...).
    overwrite : bool
        Replace an existing file; otherwise :class:`OutputExistsError`.
    overviews : bool
        Build internal overviews by averaging (factors 2, 4, 8, ...).
    cog : bool
        Write a Cloud-Optimized GeoTIFF (implies overviews).
    compress : str
        GDAL compression (``"deflate"``, ``"lzw"``, ``"none"``).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    arr = np.asarray(data)
    if arr.ndim == 2:
        arr = arr[np.newaxis]
    if arr.ndim != 3 or arr.shape[1:] != grid.shape:
        raise InvalidInputError(f"data of shape {np.shape(data)} does not fit grid {grid.shape}")
    if valid is not None and valid.shape != grid.shape:
        raise InvalidInputError(f"valid mask {valid.shape} does not fit grid {grid.shape}")
    use_mask = valid is not None and nodata is None
    with RasterWriter(path, grid, count=arr.shape[0], dtype=arr.dtype, nodata=nodata,
                      colorinterp=colorinterp, overwrite=overwrite, overviews=overviews, cog=cog,
                      compress=compress, mask=use_mask) as writer:
        writer.write(arr, valid=valid if use_mask else None)
    return Path(path)
