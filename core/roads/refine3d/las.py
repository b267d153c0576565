"""LAS/LAZ point clouds gridded into a DEM (ground points) and a DSM (all points), through laspy.

laspy is an optional dependency (``pip install delineate[las]``; ``lazrs``
decodes LAZ); it is imported when a point cloud is first read and its
absence is a :class:`delineate.core.errors.CoreError` that says how to install it.

Gridding (the report had its DEM and canopy model given; here users bring
point clouds): the DEM is the linear interpolant on the Delaunay
triangulation (TIN) of the ground-classified points (ASPRS class 2), which
suits sparse clouds where most cells hold no point; without ground classes
the lowest point of each coarse cell stands in for the ground. The DSM is
the TIN of the highest point of each cell — cells at least the mean
point spacing, so that a sparse cloud's canopy is not averaged with the
ground between single returns — never below the DEM. Cells outside
the ground points' convex hull are nodata (gaps).

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1 (bare-earth DTED2 and the
   EFSARE vegetation-top model of the Ft. Benning data).
.. [2] ASPRS, LAS Specification 1.4 R15 (2019), point classes.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from affine import Affine
from pyproj import CRS
from scipy.spatial import Delaunay, QhullError

from delineate.core.errors import CoreError, CRSError, EmptyInputError, InvalidInputError, RasterIOError
from delineate.core.raster import Grid, linear_unit_m
from delineate.core.roads.refine3d.elevation import ElevationGrid, vertical_unit

__all__ = ["GROUND_CLASS", "PointCloud", "grid_point_cloud", "read_las"]

#: ASPRS class code of ground points.
GROUND_CLASS = 2


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points of a LAS/LAZ file.

    Attributes
    ----------
    x, y : (N,) ndarray of float64
        In `crs` units.
    z : (N,) ndarray of float64
        Metres (converted).
    classification : (N,) ndarray of uint8
    crs : pyproj.CRS
    unit_source : str
        How the vertical unit was decided (see :func:`delineate.core.roads.refine3d.elevation.vertical_unit`).
    source : str
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    classification: np.ndarray
    crs: CRS
    unit_source: str
    source: str


def _laspy() -> Any:
    try:
        import laspy
    except ImportError as err:
        raise CoreError("reading LAS/LAZ point clouds needs laspy: pip install 'delineate[las]'") from err
    return laspy


def read_las(path: str | os.PathLike[str], *, assume_crs: Any = None, units: str | None = None) -> PointCloud:
    """Read a LAS or LAZ file (z converted to metres).

    Parameters
    ----------
    path : path-like
    assume_crs : CRS-like, optional
        CRS for a file whose header declares none.
    units : str, optional
        Vertical unit of z (default: the CRS's vertical axis, else its horizontal unit).

    Returns
    -------
    PointCloud

    Raises
    ------
    CoreError
        laspy is not installed.
    RasterIOError
        Missing or unreadable file.
    CRSError
        No CRS in the header and none assumed.
    EmptyInputError
        No points.
    """
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise RasterIOError(f"no such point cloud file: {p}")
    laspy = _laspy()
    try:
        las = laspy.read(p)
        crs = las.header.parse_crs()
    except Exception as err:  # laspy raises LaspyException, ValueError, OSError...
        raise RasterIOError(f"not a readable LAS/LAZ file: {p} ({err})") from err
    if crs is None:
        if assume_crs is None:
            raise CRSError(f"{p}: the point cloud declares no CRS; give one to assume")
        try:
            crs = CRS.from_user_input(assume_crs)
        except Exception as err:
            raise CRSError(f"unknown coordinate reference system: {assume_crs!r}") from err
    if len(las.points) == 0:
        raise EmptyInputError(f"{p}: the point cloud has no points")
    factor, source = vertical_unit(crs, units=units)
    return PointCloud(np.asarray(las.x, np.float64), np.asarray(las.y, np.float64),
                      np.asarray(las.z, np.float64) * factor, np.asarray(las.classification, np.uint8),
                      crs, source, p)


def _tin(x: np.ndarray, y: np.ndarray, z: np.ndarray, grid: Grid, *, batch: int = 1 << 21) -> np.ndarray:
    """The Delaunay TIN of the points rasterised on `grid` (linear in each triangle; NaN outside the hull).

    Each triangle fills the cells whose centres it holds, by barycentric weights computed for the
    cells of its bounding box in batches — an order of magnitude faster than locating every cell
    centre in the triangulation one by one.
    """
    if len(x) < 3:
        raise EmptyInputError("fewer than three points to grid")
    r, c = grid.rowcol(x, y)
    pts = np.column_stack([c, r])  # pixel space, centres at .5
    try:
        simplices = Delaunay(pts).simplices
    except QhullError as err:
        raise InvalidInputError("the points are degenerate (all on a line?)") from err
    out = np.full(grid.shape, np.nan)
    tri = pts[simplices]  # (T, 3, 2)
    lo = np.clip(np.floor(tri.min(axis=1) - 0.5), 0, [grid.width - 1, grid.height - 1]).astype(np.int64)
    hi = np.clip(np.ceil(tri.max(axis=1) - 0.5), 0, [grid.width - 1, grid.height - 1]).astype(np.int64)
    span = hi - lo + 1
    cells = span[:, 0] * span[:, 1]
    bounds = np.searchsorted(np.cumsum(cells), np.arange(batch, cells.sum() + batch, batch))
    start = 0
    for stop in np.unique(np.r_[bounds + 1, len(cells)].clip(0, len(cells))):
        _fill(out, tri[start:stop], z[simplices[start:stop]], lo[start:stop], span[start:stop])
        start = stop
    return out


def _fill(out: np.ndarray, tri: np.ndarray, zt: np.ndarray, lo: np.ndarray, span: np.ndarray) -> None:
    """Write the barycentric interpolant of triangles `tri` (T, 3, 2) into the cells they cover."""
    n = span[:, 0] * span[:, 1]
    if not n.sum():
        return
    t = np.repeat(np.arange(len(tri)), n)
    local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    col = lo[t, 0] + local % span[t, 0]
    row = lo[t, 1] + local // span[t, 0]
    px, py = col + 0.5, row + 0.5
    (x0, y0), (x1, y1), (x2, y2) = (tri[t, i].T for i in range(3))
    det = (y1 - y2) * (x0 - x2) + (x2 - x1) * (y0 - y2)
    ok = np.abs(det) > 1e-12
    det = np.where(ok, det, 1.0)
    a = ((y1 - y2) * (px - x2) + (x2 - x1) * (py - y2)) / det
    b = ((y2 - y0) * (px - x2) + (x0 - x2) * (py - y2)) / det
    g = 1.0 - a - b
    inside = ok & (a >= -1e-9) & (b >= -1e-9) & (g >= -1e-9)
    out[row[inside], col[inside]] = (a * zt[t, 0] + b * zt[t, 1] + g * zt[t, 2])[inside]


def _cell_extreme(x: np.ndarray, y: np.ndarray, z: np.ndarray, grid: Grid,
                  highest: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The highest (or lowest) point of every occupied cell: its centre and height."""
    r, c = grid.rowcol(x, y)
    r, c = np.floor(r).astype(np.int64), np.floor(c).astype(np.int64)
    keep = (r >= 0) & (r < grid.height) & (c >= 0) & (c < grid.width)
    cell = r[keep] * grid.width + c[keep]
    zz = z[keep]
    order = np.lexsort((-zz if highest else zz, cell))
    first = np.r_[True, np.diff(cell[order]) != 0]
    pick = order[first]
    cx, cy = grid.xy(cell[pick] // grid.width, cell[pick] % grid.width)
    return cx, cy, zz[pick]


def grid_point_cloud(cloud: PointCloud, *, cell_m: float = 2.0,
                     bounds: tuple[float, float, float, float] | None = None,
                     margin_m: float = 50.0) -> tuple[ElevationGrid, ElevationGrid]:
    """A DEM and a DSM gridded from a point cloud (see the module text).

    Parameters
    ----------
    cloud : PointCloud
    cell_m : float
        Cell size in metres.
    bounds : (left, bottom, right, top), optional
        Area to grid, in the cloud's CRS (default: the cloud's extent).
    margin_m : float
        Ground added around `bounds`.

    Returns
    -------
    dem, dsm : ElevationGrid
        In the cloud's CRS, metres.

    Raises
    ------
    EmptyInputError
        Fewer than three ground points in the area.
    """
    unit = linear_unit_m(cloud.crs) if cloud.crs.is_projected else 1.0 / 111_000.0
    step, pad = cell_m / unit, margin_m / unit
    left, bottom, right, top = bounds or (cloud.x.min(), cloud.y.min(), cloud.x.max(), cloud.y.max())
    left, bottom = max(left - pad, cloud.x.min()), max(bottom - pad, cloud.y.min())
    right, top = min(right + pad, cloud.x.max()), min(top + pad, cloud.y.max())
    if right <= left or top <= bottom:
        raise InvalidInputError(f"{cloud.source} does not cover the roads")
    width, height = max(1, math.ceil((right - left) / step)), max(1, math.ceil((top - bottom) / step))
    grid = Grid(cloud.crs, Affine(step, 0.0, left, 0.0, -step, top), width, height)
    ground = cloud.classification == GROUND_CLASS
    if ground.sum() >= 3:
        dem = _tin(cloud.x[ground], cloud.y[ground], cloud.z[ground], grid)
        source = "ground-class TIN"
    else:  # no classes: the lowest point of 5×5-cell blocks is taken for the ground
        coarse = Grid(cloud.crs, Affine(5 * step, 0.0, left, 0.0, -5 * step, top),
                      math.ceil(width / 5), math.ceil(height / 5))
        dem = _tin(*_cell_extreme(cloud.x, cloud.y, cloud.z, coarse, highest=False), grid)
        source = "lowest-point TIN"
    # the highest point per cell, with cells at least the mean point spacing: in a sparse
    # cloud most fine cells are empty and a TIN of single returns would average tops with ground
    spacing = math.sqrt((cloud.x.max() - cloud.x.min()) * (cloud.y.max() - cloud.y.min()) / len(cloud.x))
    top_step = max(step, spacing)
    tops = Grid(cloud.crs, Affine(top_step, 0.0, left, 0.0, -top_step, top),
                max(1, math.ceil((right - left) / top_step)), max(1, math.ceil((top - bottom) / top_step)))
    dsm = _tin(*_cell_extreme(cloud.x, cloud.y, cloud.z, tops, highest=True), grid)
    valid = np.isfinite(dem)
    dsm = np.where(np.isfinite(dsm), np.fmax(dsm, dem), dem)
    name = f"las:{cloud.source}"
    how = f"{cloud.unit_source}; {source}"
    return (ElevationGrid.from_array(dem, valid, grid, unit_m=1.0, unit_source=how, source=name),
            ElevationGrid.from_array(dsm, valid, grid, unit_m=1.0, unit_source=how, source=name))
