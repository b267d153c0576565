"""The road probability along a graph's edges: each edge's weakest stretch, read from the probability raster.

An edge's mean probability hides a stretch where the detector saw no road (a
driveway running on into a yard, a track fading into a field): the mean of a
long edge stays high. :func:`probability_percentiles` samples the probability
every ``step_m`` metres along each edge, takes the largest value within
``lateral_m`` across it (the centre line is found on the LD grid, the ridge of
the probability may lie a metre or two aside), and returns the given
percentile of those samples per edge: with the 10th percentile, the level the
edge's probability stays above for nine tenths of its length; the last metres
of a dead end may be left out. The raster is
read in strips of rows, so memory holds one strip, not the whole image.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import rasterio
from pyproj import CRS, Transformer
from rasterio.windows import Window

from delineate.core.raster import linear_unit_m

__all__ = ["probability_percentiles"]

#: Rows of the probability raster read at once.
_STRIP_ROWS = 1024


def _samples(line: np.ndarray, step: float, lateral: float) -> tuple[np.ndarray, int]:
    """Points every `step` along the polyline (x, y), each with its offsets ±k·step up to `lateral`.

    Returns the (n·m, 2) points, offsets varying fastest, and m, the points per station.
    """
    seg = np.hypot(*np.diff(line, axis=0).T)
    arc = np.r_[0.0, np.cumsum(seg)]
    n = max(2, int(np.ceil(arc[-1] / step)) + 1)
    s = np.linspace(0.0, arc[-1], n)
    xy = np.column_stack([np.interp(s, arc, line[:, 0]), np.interp(s, arc, line[:, 1])])
    d = np.gradient(xy, axis=0) if n > 1 else np.zeros_like(xy)
    d /= np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-d[:, 1], d[:, 0]])
    k = int(lateral // step)
    offsets = np.arange(-k, k + 1) * step
    pts = xy[:, None, :] + offsets[None, :, None] * normal[:, None, :]
    return pts.reshape(-1, 2), len(offsets)


def probability_percentiles(path: str | os.PathLike[str], lines: Sequence[np.ndarray], crs: CRS, *,
                            percentile: float = 10.0, lateral_m: float = 2.0, step_m: float = 1.0,
                            tips: Sequence[tuple[bool, bool]] | None = None,
                            tip_m: float = 0.0) -> np.ndarray:
    """Per line, the `percentile` of the road probability along it (see the module text).

    Parameters
    ----------
    path : path-like
        The probability raster (uint8 0–255 or float in [0, 1]; masked or
        outside pixels count as 0).
    lines : sequence of (n, 2) ndarray
        Polylines in map coordinates (x, y) of `crs`.
    crs : pyproj.CRS
        Their CRS; reprojected to the raster's when it differs.
    percentile : float
        0–100.
    lateral_m, step_m : float
        Metres across the line within which the largest value is taken, and
        the spacing of the samples along and across it (a projected `crs`,
        in metres or feet).
    tips, tip_m : optional
        Per line, whether its first and its last point is a dead end's tip;
        the samples within `tip_m` metres of a tip are left out (a road's
        probability fades over its last metres, and where a dead end stops is
        known to a few metres), as long as three remain.

    Returns
    -------
    (len(lines),) ndarray of float
        In [0, 1]; 0 for a line of no length.
    """
    out = np.zeros(len(lines))
    if not len(lines):
        return out
    unit = linear_unit_m(CRS.from_user_input(crs))
    parts = [_samples(np.asarray(line, float)[:, :2], step_m / unit, lateral_m / unit) for line in lines]
    per_station = parts[0][1]
    counts = np.array([len(p) for p, _ in parts])
    xy = np.vstack([p for p, _ in parts])
    with rasterio.open(path) as ds:
        if ds.crs is not None and CRS.from_user_input(ds.crs) != CRS.from_user_input(crs):
            to = Transformer.from_crs(crs, ds.crs, always_xy=True)
            x, y = to.transform(xy[:, 0], xy[:, 1])
            xy = np.column_stack([x, y])
        cols, rows = ~ds.transform * (xy[:, 0], xy[:, 1])
        rows = np.floor(rows).astype(np.int64)
        cols = np.floor(cols).astype(np.int64)
        value = np.zeros(len(xy), np.float32)
        inside = (rows >= 0) & (rows < ds.height) & (cols >= 0) & (cols < ds.width)
        scale = 1.0 / 255.0 if ds.dtypes[0] == "uint8" else 1.0
        for top in range(0, ds.height, _STRIP_ROWS):
            here = inside & (rows >= top) & (rows < top + _STRIP_ROWS)
            if not here.any():
                continue
            h = min(_STRIP_ROWS, ds.height - top)
            strip = ds.read(1, window=Window(0, top, ds.width, h), masked=True)
            data = strip.filled(0)  # in the file's type: no float copy of the strip
            value[here] = data[rows[here] - top, cols[here]].astype(np.float32) * scale
    best = value.reshape(-1, per_station).max(axis=1)
    stations = counts // per_station
    start = np.r_[0, np.cumsum(stations)[:-1]]
    cut = round(tip_m / step_m)
    for i, (a, n) in enumerate(zip(start, stations, strict=True)):
        lo, hi = a, a + n
        if tips is not None and cut > 0:
            first, last = tips[i]
            lo2, hi2 = lo + (cut if first else 0), hi - (cut if last else 0)
            if hi2 - lo2 >= 3:
                lo, hi = lo2, hi2
        out[i] = float(np.percentile(best[lo:hi], percentile)) if hi > lo else 0.0
    return np.clip(out, 0.0, 1.0)
