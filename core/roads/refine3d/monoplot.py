"""Monoplotting: the road graph's centre lines as resampled, smoothed 3-D curves on the DEM.

The report's pixel chains are "projected into object space, by monoplotting
the pixel coordinates against a terrain elevation model ... resampled,
snaked, and generalized" [1]_. Here the graph already holds map coordinates
(the LD grid is an orthophoto grid), so monoplotting is the height lookup:
every edge is resampled at a fixed ground spacing, smoothed by a discrete
snake — the quadratic energy ``Σ|p − q|² + λ Σ|Δ²p|²`` solved exactly as one
sparse linear system per edge, with the end vertices held fixed so that the
junctions never move — and given its z by bilinear sampling of the DEM in
the DEM's own CRS. Samples on DEM nodata are flagged and their z is
interpolated along the edge from the nearest good samples. Generalisation
(:func:`generalize`) is a Douglas–Peucker in 3-D with a metric tolerance,
applied after the ribbon fit to the final centre lines.

Departure from the report: the snake is solved in closed form (a smoothing
spline) instead of by iterative gradient descent, so it has no step size to
tune and converges exactly.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import shapely
from scipy.sparse.linalg import spsolve
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import linear_unit_m
from delineate.core.roads.refine3d.elevation import ElevationGrid

__all__ = ["Centerlines", "edge_keys", "generalize", "monoplot", "smooth_1d"]

EdgeKey = tuple[int, int, int]


def edge_keys(graph: RoadGraph) -> list[EdgeKey]:
    """The edges ``(u, v, key)`` in the order of their GeoJSON ``edge_id`` (sorted)."""
    return sorted((u, v, k) for u, v, k, _ in graph.edges())


@dataclass(frozen=True, eq=False)
class Centerlines:
    """Every edge's resampled centre line, concatenated (edge after edge).

    Attributes
    ----------
    xy : (N, 2) ndarray of float
        Map coordinates in the graph's CRS units.
    z : (N,) ndarray of float
        Metres (gaps interpolated along the edge).
    gap : (N,) ndarray of bool
        The DEM had no data under the sample.
    normal : (N, 2) ndarray of float
        Unit left normals (CRS axes).
    s_m : (N,) ndarray of float
        Ground arc length from the edge's start, metres.
    offsets : (E + 1,) ndarray of int
        Edge ``e`` is ``[offsets[e], offsets[e + 1])``.
    keys : list of (u, v, key)
        The edges, in order.
    unit_m : float
        Metres per CRS unit.
    """

    xy: np.ndarray
    z: np.ndarray
    gap: np.ndarray
    normal: np.ndarray
    s_m: np.ndarray
    offsets: np.ndarray
    keys: list[EdgeKey]
    unit_m: float

    @property
    def edge(self) -> np.ndarray:
        """(N,) edge index of every sample."""
        return np.repeat(np.arange(len(self.keys)), np.diff(self.offsets))

    def part(self, e: int) -> slice:
        """The samples of edge `e`."""
        return slice(int(self.offsets[e]), int(self.offsets[e + 1]))

    @property
    def ends(self) -> np.ndarray:
        """(N,) bool: the first and the last sample of every edge (they sit on vertices)."""
        out = np.zeros(len(self.z), bool)
        out[self.offsets[:-1]] = True
        out[self.offsets[1:] - 1] = True
        return out


def smooth_1d(target: np.ndarray, weight: np.ndarray, lam: float, *, order: int,
              fixed: np.ndarray | None = None) -> np.ndarray:
    """Weighted smoothing: minimise ``Σ w (x − t)² + λ Σ |Δᵒx|²`` with some samples held fixed.

    Parameters
    ----------
    target : (n,) or (n, k) ndarray of float
        The data ``t``.
    weight : (n,) ndarray of float
        Data weights ``w ≥ 0`` (0: no data; the curve is interpolated there).
    lam : float
        Stiffness λ (see :func:`stiffness`).
    order : {1, 2}
        Differences penalised: 1 (a membrane, for widths), 2 (a thin plate, for positions).
    fixed : (n,) ndarray of bool, optional
        Samples whose value stays the target's.

    Returns
    -------
    ndarray
        Same shape as `target`.
    """
    t = np.asarray(target, float)
    n = len(t)
    if n <= order or lam <= 0:
        return t.copy()
    d = sp.diags([1.0, -1.0], [0, 1], shape=(n - 1, n)) if order == 1 else \
        sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n))
    w = np.asarray(weight, float) + 1e-9
    a = (sp.diags(w) + lam * (d.T @ d)).tolil()
    rhs = (w[:, None] if t.ndim == 2 else w) * t
    if fixed is not None and fixed.any():
        for i in np.flatnonzero(fixed):
            a.rows[i], a.data[i] = [int(i)], [1.0]
        rhs = rhs.copy()
        rhs[fixed] = t[fixed]
    return np.asarray(spsolve(a.tocsc(), rhs)).reshape(t.shape)


def stiffness(length_m: float, spacing_m: float, order: int) -> float:
    """λ of :func:`smooth_1d` for a smoothing length scale: ``(ℓ / h)^(2·order)``."""
    return float((length_m / spacing_m) ** (2 * order)) if length_m > 0 else 0.0


def _resample(line: LineString, step: float) -> np.ndarray:
    """Points at equal arc-length steps (the ends included)."""
    n = max(2, math.ceil(line.length / step) + 1)
    pts = shapely.line_interpolate_point(line, np.linspace(0.0, line.length, n))
    return np.asarray(shapely.get_coordinates(pts))


def normals(xy: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Unit left normals of concatenated polylines (central differences inside each one)."""
    out = np.zeros_like(xy)
    for a, b in itertools.pairwise(offsets):
        t = np.gradient(xy[a:b], axis=0) if b - a > 1 else np.array([[1.0, 0.0]])
        t /= np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-12)[:, None]
        out[a:b] = np.column_stack([-t[:, 1], t[:, 0]])
    return out


def arc_length(xy: np.ndarray, offsets: np.ndarray, unit_m: float) -> np.ndarray:
    """Ground arc length from each polyline's start, metres."""
    step = np.r_[0.0, np.hypot(*np.diff(xy, axis=0).T)] * unit_m
    step[offsets[:-1]] = 0.0
    cum = np.cumsum(step)
    return cum - np.repeat(cum[offsets[:-1]], np.diff(offsets))


def heights(xy: np.ndarray, offsets: np.ndarray, dem: ElevationGrid, graph: RoadGraph,
            s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DEM heights of the samples (gaps interpolated along each edge) and the gap flags."""
    z, gap = dem.sample(xy[:, 0], xy[:, 1], graph.crs)
    z = z.copy()
    for a, b in itertools.pairwise(offsets):
        g = gap[a:b]
        if g.any() and not g.all():
            z[a:b][g] = np.interp(s_m[a:b][g], s_m[a:b][~g], z[a:b][~g])
    return z, gap


def monoplot(graph: RoadGraph, dem: ElevationGrid, *, spacing_m: float, smoothing_m: float) -> Centerlines:
    """Resample, smooth and lift every edge of `graph` onto the DEM.

    Parameters
    ----------
    graph : RoadGraph
        2-D or 3-D edges in a projected CRS; not modified.
    dem : ElevationGrid
    spacing_m : float
        Sample spacing on the ground.
    smoothing_m : float
        Snake length scale (0: no smoothing); the end samples stay on their vertices.

    Returns
    -------
    Centerlines

    References
    ----------
    .. [1] SRI road-network report, Appendix 1 §5.1 (monoplotting; "resampled, snaked, and generalized").
    """
    unit = linear_unit_m(graph.crs)
    keys = edge_keys(graph)
    parts = []
    for u, v, k in keys:
        coords = np.asarray(graph.graph.edges[u, v, k]["geometry"].coords)[:, :2]
        pu, pv = np.asarray(graph.xy(u)[:2]), np.asarray(graph.xy(v)[:2])
        if (np.hypot(*(coords[0] - pu)) + np.hypot(*(coords[-1] - pv))
                > np.hypot(*(coords[-1] - pu)) + np.hypot(*(coords[0] - pv))):
            coords = coords[::-1]  # networkx may list the edge from its other end: run u → v
        line = LineString(coords)
        pts = _resample(line, spacing_m / unit)
        if len(pts) > 3 and smoothing_m > 0:
            fixed = np.zeros(len(pts), bool)
            fixed[[0, -1]] = True
            pts = smooth_1d(pts, np.ones(len(pts)), stiffness(smoothing_m, spacing_m, 2), order=2,
                            fixed=fixed)
        parts.append(pts)
    offsets = np.r_[0, np.cumsum([len(p) for p in parts])].astype(np.int64)
    xy = np.vstack(parts) if parts else np.zeros((0, 2))
    s_m = arc_length(xy, offsets, unit)
    z, gap = heights(xy, offsets, dem, graph, s_m)
    return Centerlines(xy, z, gap, normals(xy, offsets), s_m, offsets, keys, unit)


def _dp_keep(pts: np.ndarray, tol: float) -> np.ndarray:
    """Douglas–Peucker in any dimension: which points to keep (the ends always)."""
    n = len(pts)
    keep = np.zeros(n, bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = pts[b] - pts[a]
        rel = pts[a + 1:b] - pts[a]
        den = float(seg @ seg)
        if den > 0:
            t = np.clip(rel @ seg / den, 0.0, 1.0)
            dist = np.linalg.norm(rel - t[:, None] * seg, axis=1)
        else:
            dist = np.linalg.norm(rel, axis=1)
        i = int(np.argmax(dist))
        if dist[i] > tol:
            keep[a + 1 + i] = True
            stack += [(a, a + 1 + i), (a + 1 + i, b)]
    return keep


def generalize(xy: np.ndarray, z: np.ndarray, *, unit_m: float, tolerance_m: float) -> LineString:
    """A 3-D LineString simplified by Douglas–Peucker in metres (x, y scaled by `unit_m`, z in metres).

    Parameters
    ----------
    xy : (n, 2) ndarray
        CRS units.
    z : (n,) ndarray
        Metres.
    unit_m : float
        Metres per CRS unit.
    tolerance_m : float
        Largest 3-D distance of a dropped sample from the simplified line.

    Returns
    -------
    shapely.LineString
        With z; x, y in CRS units.
    """
    pts = np.column_stack([xy * unit_m, z])
    keep = _dp_keep(pts, tolerance_m) if tolerance_m > 0 and len(pts) > 2 else np.ones(len(pts), bool)
    return LineString(np.column_stack([xy[keep], z[keep]]))
