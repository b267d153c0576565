"""Elevation models for the HRA: DEM and DSM in any CRS, resolution and vertical unit, sampled in metres.

An :class:`ElevationGrid` holds the part of a DEM (or DSM) that covers the
road graph, at the model's own resolution and in its own CRS, converted to
metres. Points are *not* warped onto another grid: the road graph's
coordinates are transformed into the model's CRS and sampled bilinearly
there ("reprojected on the fly"), which keeps the model's values exact at its
own posts and costs one coordinate transformation per sample.

Vertical units are decided, in order, by an explicit ``units`` argument (the
CLI's ``--dem-units``), the vertical axis of a compound or 3-D CRS, the band's
unit tag (GDAL ``units``: ``"metre"``, ``"ft"``, ``"US survey foot"``), and
last the horizontal unit of a projected CRS (state-plane LiDAR in feet has z
in feet). Which rule decided is kept in :attr:`ElevationGrid.unit_source`.

Nodata gaps are filled with the nearest valid post for sampling and flagged:
a sample is a *gap* when any of its four bilinear neighbours is nodata or it
falls outside the model.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1: the centre lines are
   "projected into object space, by monoplotting ... against a terrain
   elevation model"; the DSM plays the part of the report's EFSARE canopy model.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import rasterio
import rasterio.warp
from pyproj import CRS, Transformer
from rasterio.windows import Window, from_bounds
from scipy import ndimage

from delineate.core.errors import CRSError, EmptyInputError, InvalidInputError, InvalidParameterError
from delineate.core.raster import Grid, ground_resolution, inspect_raster, linear_unit_m, read_raster

__all__ = ["UNITS", "ElevationGrid", "parse_units", "read_elevation", "vertical_unit"]

#: Vertical unit names → metres per unit.
UNITS: dict[str, float] = {
    "m": 1.0, "metre": 1.0, "meter": 1.0, "metres": 1.0, "meters": 1.0,
    "ft": 0.3048, "foot": 0.3048, "feet": 0.3048, "international foot": 0.3048,
    "us-ft": 1200.0 / 3937.0, "ftus": 1200.0 / 3937.0, "us survey foot": 1200.0 / 3937.0,
    "us_survey_foot": 1200.0 / 3937.0, "foot_us": 1200.0 / 3937.0,
}


def parse_units(name: str) -> float:
    """Metres per unit of a vertical unit name (``"m"``, ``"ft"``, ``"us-ft"`` and their spellings).

    Raises
    ------
    InvalidParameterError
        An unknown name.
    """
    key = " ".join(str(name).strip().lower().split())
    if key not in UNITS:
        raise InvalidParameterError(f"unknown vertical unit {name!r} (use m, ft or us-ft)")
    return UNITS[key]


def _crs_vertical_factor(crs: CRS | None) -> float | None:
    """Metres per unit of a CRS's vertical axis, if it has one."""
    if crs is None:
        return None
    parts = crs.sub_crs_list if crs.is_compound else [crs]
    for part in parts:
        for axis in part.axis_info:
            if axis.direction in ("up", "down") and axis.unit_conversion_factor:
                return float(axis.unit_conversion_factor)
    return None


def _band_unit_factor(path: str | os.PathLike[str]) -> float | None:
    """Metres per unit from band 1's unit tag (GDAL ``units``), if it names a known unit."""
    try:
        with rasterio.open(os.fspath(path)) as ds:
            tag = (ds.units or (None,))[0]
    except rasterio.errors.RasterioError:
        return None
    if not tag:
        return None
    try:
        return parse_units(tag)
    except InvalidParameterError:
        return None


def vertical_unit(crs: CRS | None, *, units: str | None = None,
                  path: str | os.PathLike[str] | None = None) -> tuple[float, str]:
    """Metres per vertical unit of an elevation model, and which rule decided it.

    Parameters
    ----------
    crs : pyproj.CRS or None
        The model's CRS (compound or 3-D CRSs carry a vertical axis).
    units : str, optional
        An explicit unit (``"m"``, ``"ft"``, ``"us-ft"``); wins over everything.
    path : path-like, optional
        A raster whose band unit tag is consulted.

    Returns
    -------
    factor : float
        Metres per unit.
    source : str
        ``"given"``, ``"vertical CRS"``, ``"band unit"``, ``"horizontal CRS unit"`` or ``"default"``.
    """
    if units is not None:
        return parse_units(units), "given"
    factor = _crs_vertical_factor(crs)
    if factor is not None:
        return factor, "vertical CRS"
    if path is not None:
        factor = _band_unit_factor(path)
        if factor is not None:
            return factor, "band unit"
    if crs is not None and crs.is_projected:
        unit = crs.axis_info[0].unit_conversion_factor
        return (float(unit) if unit else 1.0), "horizontal CRS unit"
    return 1.0, "default"


@dataclass(frozen=True, eq=False)
class ElevationGrid:
    """Heights in metres on a grid, with their gaps, sampled from any CRS.

    Attributes
    ----------
    values : (H, W) ndarray of float64
        Metres; nodata posts hold their nearest valid post's value.
    gap : (H, W) ndarray of bool
        True where the source had no data.
    grid : Grid
        Where the posts are (the model's own CRS and resolution).
    unit_m : float
        Metres per source unit (already applied to `values`).
    unit_source : str
        Which rule set `unit_m` (see :func:`vertical_unit`).
    source : str
        The file (or ``"las:<file>"``) it came from.
    """

    values: np.ndarray
    gap: np.ndarray
    grid: Grid
    unit_m: float
    unit_source: str
    source: str

    @classmethod
    def from_array(cls, values: np.ndarray, valid: np.ndarray, grid: Grid, *, unit_m: float,
                   unit_source: str, source: str) -> ElevationGrid:
        """An elevation grid from source-unit values and their validity.

        Raises
        ------
        EmptyInputError
            No valid post.
        """
        valid = np.asarray(valid, bool) & np.isfinite(values)
        if not valid.any():
            raise EmptyInputError(f"{source}: the elevation model has no valid posts over the roads")
        filled = np.asarray(values, np.float64) * unit_m
        if not valid.all():
            idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
            filled = filled[idx[0], idx[1]]
        return cls(filled, ~valid, grid, unit_m, unit_source, source)

    @property
    def resolution_m(self) -> float:
        """Post spacing on the ground, metres."""
        return float(ground_resolution(self.grid) or 1.0)

    def sample(self, x: np.ndarray, y: np.ndarray, crs: CRS) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear heights at points given in another CRS.

        Parameters
        ----------
        x, y : (N,) ndarray of float
            Coordinates in `crs`.
        crs : pyproj.CRS

        Returns
        -------
        z : (N,) ndarray of float64
            Metres.
        gap : (N,) ndarray of bool
            True where a bilinear neighbour is nodata or the point is more than half a post off the model.
        """
        x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
        if self.grid.crs is not None and not _same_crs(crs, self.grid.crs):
            x, y = _transformer(crs, self.grid.crs).transform(x, y)
        r, c = self.grid.rowcol(np.asarray(x), np.asarray(y))
        coords = np.vstack([r - 0.5, c - 0.5])
        z = ndimage.map_coordinates(self.values, coords, order=1, mode="nearest")
        ok = ndimage.map_coordinates((~self.gap).astype(np.float32), coords, order=1, mode="nearest")
        inside = (r >= -0.5) & (r <= self.grid.height + 0.5) & (c >= -0.5) & (c <= self.grid.width + 0.5)
        return z, ~((ok > 1.0 - 1e-4) & inside & np.isfinite(z))


def _same_crs(a: CRS, b: CRS) -> bool:
    return a == b or a.to_wkt() == b.to_wkt()


def _transformer(src: CRS, dst: CRS) -> Transformer:
    horizontal = dst.sub_crs_list[0] if dst.is_compound else dst
    source = src.sub_crs_list[0] if src.is_compound else src
    return Transformer.from_crs(source, horizontal, always_xy=True)


def _window(grid: Grid, bounds: tuple[float, float, float, float], bounds_crs: CRS,
            margin_m: float, path: str) -> Window:
    """The model's pixel window that covers `bounds` (in `bounds_crs`) with a margin."""
    assert grid.crs is not None
    pad = margin_m / linear_unit_m(bounds_crs) if bounds_crs.is_projected else margin_m / 111_000.0
    left, bottom, right, top = bounds
    box = (left - pad, bottom - pad, right + pad, top + pad)
    horizontal = grid.crs.sub_crs_list[0] if grid.crs.is_compound else grid.crs
    if not _same_crs(bounds_crs, horizontal):
        box = rasterio.warp.transform_bounds(bounds_crs.to_wkt(), horizontal.to_wkt(), *box,
                                             densify_pts=21)
    gl, gb, gr, gt = grid.bounds
    if box[0] >= gr or box[2] <= gl or box[1] >= gt or box[3] <= gb:
        raise InvalidInputError(f"{path} does not cover the roads (its extent {grid.bounds} misses "
                                f"{tuple(round(v, 1) for v in box)} in its CRS)")
    win = from_bounds(*box, transform=grid.transform)
    col0, row0 = math.floor(win.col_off) - 2, math.floor(win.row_off) - 2
    col1 = math.ceil(win.col_off + win.width) + 2
    row1 = math.ceil(win.row_off + win.height) + 2
    col0, row0 = max(col0, 0), max(row0, 0)
    col1, row1 = min(col1, grid.width), min(row1, grid.height)
    return Window(col0, row0, max(col1 - col0, 1), max(row1 - row0, 1))


def read_elevation(path: str | os.PathLike[str], *, bounds: tuple[float, float, float, float],
                   bounds_crs: CRS, units: str | None = None, margin_m: float = 50.0,
                   assume_crs: Any = None) -> ElevationGrid:
    """Read the part of a DEM or DSM that covers `bounds`, in metres, at its own resolution.

    Parameters
    ----------
    path : path-like
        Any single-band GDAL raster with a CRS.
    bounds : (left, bottom, right, top)
        The area needed, in `bounds_crs`.
    bounds_crs : pyproj.CRS
    units : str, optional
        Vertical unit (see :func:`vertical_unit`).
    margin_m : float
        Extra ground around `bounds`.
    assume_crs : CRS-like, optional
        CRS for a model that declares none (default: refuse it).

    Returns
    -------
    ElevationGrid

    Raises
    ------
    RasterIOError
        Missing or unreadable file.
    CRSError
        The model has no CRS.
    InvalidInputError
        More than one band, or the model does not cover `bounds`.
    EmptyInputError
        Only nodata over `bounds`.
    """
    p = os.fspath(path)
    info = inspect_raster(p, assume_crs=assume_crs)
    if info.grid.crs is None:
        raise CRSError(f"{p}: the elevation model has no coordinate reference system")
    if len(info.data_bands) != 1:
        raise InvalidInputError(f"{p}: an elevation model has one band, this one has {len(info.data_bands)}")
    win = _window(info.grid, bounds, bounds_crs, margin_m, p)
    raster = read_raster(p, window=win, assume_crs=assume_crs)
    factor, source = vertical_unit(info.grid.crs, units=units, path=p)
    return ElevationGrid.from_array(raster.data[0].astype(np.float64), raster.valid, raster.grid,
                                    unit_m=factor, unit_source=source, source=p)
