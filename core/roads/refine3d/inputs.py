"""Up-front checks of the HRA's inputs, from headers only: refuse bad inputs before any work is done.

The CLI and the service call :func:`check_inputs` before the road job runs,
so that a DEM without CRS, a DEM elsewhere, an unknown unit or a missing file
is reported in one line and no output is written.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import rasterio.warp
from pyproj import CRS

from delineate.core.errors import CRSError, InvalidInputError, InvalidParameterError, RasterIOError
from delineate.core.raster import RasterInfo, inspect_raster
from delineate.core.roads.refine3d.elevation import parse_units

__all__ = ["check_inputs"]

Bounds = tuple[float, float, float, float]


def _overlap(a: Bounds, a_crs: CRS, b: Bounds, b_crs: CRS) -> bool:
    if a_crs != b_crs:
        horizontal = b_crs.sub_crs_list[0] if b_crs.is_compound else b_crs
        a = tuple(rasterio.warp.transform_bounds(a_crs.to_wkt(), horizontal.to_wkt(), *a, densify_pts=21))
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _image(path: Any, assume_crs: Any) -> RasterInfo:
    info = inspect_raster(path, assume_crs=assume_crs)
    if info.grid.crs is None:
        raise CRSError(f"{os.fspath(path)} has no CRS; give one to assume")
    return info


def _model(path: Any, what: str, footprint: RasterInfo) -> None:
    info = inspect_raster(path)
    p = os.fspath(path)
    if info.grid.crs is None:
        raise CRSError(f"the {what} {p} has no coordinate reference system")
    if len(info.data_bands) != 1:
        raise InvalidInputError(
            f"the {what} {p} has {len(info.data_bands)} bands; an elevation model has one")
    assert footprint.grid.crs is not None
    if not _overlap(footprint.grid.bounds, footprint.grid.crs, info.grid.bounds, info.grid.crs):
        raise InvalidInputError(f"the {what} {p} does not cover the image {footprint.path}")


def _cloud(path: Any, assume_crs: Any, footprint: RasterInfo) -> None:
    from delineate.core.roads.refine3d.las import _laspy

    p = os.fspath(path)
    if not os.path.isfile(p):
        raise RasterIOError(f"no such point cloud file: {p}")
    laspy = _laspy()
    try:
        with laspy.open(p) as reader:
            header = reader.header
            crs = header.parse_crs()
            bounds = (float(header.mins[0]), float(header.mins[1]), float(header.maxs[0]),
                      float(header.maxs[1]))
    except Exception as err:  # laspy raises several kinds on a bad file
        raise RasterIOError(f"not a readable LAS/LAZ file: {p} ({err})") from err
    if crs is None and assume_crs is None:
        raise CRSError(f"the point cloud {p} declares no CRS; give one to assume")
    crs = crs or CRS.from_user_input(assume_crs)
    assert footprint.grid.crs is not None
    if not _overlap(footprint.grid.bounds, footprint.grid.crs, bounds, crs):
        raise InvalidInputError(f"the point cloud {p} does not cover the image {footprint.path}")


def check_inputs(images: Sequence[str | os.PathLike[str]], *, dem: Any = None, dsm: Any = None,
                 las: Any = None, dem_units: str | None = None, assume_crs: Any = None) -> None:
    """Check the HRA's inputs from their headers (nothing is decoded).

    Parameters
    ----------
    images : sequence of path-like
        ``images[0]`` is the orthophoto the road graph comes from.
    dem, dsm, las : path-like, optional
    dem_units : str, optional
    assume_crs : CRS-like, optional
        For images and point clouds without CRS.

    Raises
    ------
    InvalidParameterError
        No image, neither DEM nor LAS, an unknown unit.
    RasterIOError
        A missing or unreadable file.
    CRSError
        An image or elevation model without CRS.
    InvalidInputError
        An elevation model or cloud whose extent misses the first image, or with several bands.
    CoreError
        A LAS file without laspy installed.
    """
    if not images:
        raise InvalidParameterError("give at least one image")
    if dem is None and las is None:
        raise InvalidParameterError("the high-resolution analysis needs a DEM or a LAS point cloud")
    if dem_units is not None:
        parse_units(dem_units)
    first = _image(images[0], assume_crs)
    for path in images[1:]:
        _image(path, assume_crs)
    if dem is not None:
        _model(dem, "DEM", first)
    if dsm is not None:
        _model(dsm, "DSM", first)
    if las is not None:
        _cloud(las, assume_crs, first)
