"""Fields, forests and scattered trees of the synthetic scenes.

Fields are the cells of a jittered Voronoi partition, each with a cover
(green or ripe crop, bare soil, stubble, meadow), a brightness and, for
tilled covers, furrows: periodic stripes 4–12 m apart along the field's
long axis — dense, parallel, line-like clutter. Forests are groups of cells
with corridors cleared along the roads and the river; hedgerows of trees run
along some field boundaries and single trees stand in fields and gardens.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
import shapely.ops
from numpy.random import Generator
from shapely import Polygon
from shapely.geometry.base import BaseGeometry

from delineate.core.synth.layout import Building, Field, Forest, Lot
from delineate.core.synth.net import Net, chop

__all__ = ["COVERS", "fields_and_forests", "scatter_trees"]

#: Field covers with their probability and furrow amplitude (fraction of the tone).
COVERS: dict[str, tuple[float, float]] = {
    "crop": (0.28, 0.10),
    "ripe": (0.14, 0.07),
    "soil": (0.16, 0.15),
    "stubble": (0.12, 0.08),
    "meadow": (0.30, 0.0),
}

_MARGIN = 60.0


def _split(poly: Polygon, gen: Generator, area: float, depth: int = 0) -> list[Polygon]:
    """Cut a parcel across (or, sometimes, along) its long axis until fields reach `area`."""
    if poly.area < area * float(gen.uniform(0.7, 1.5)) or depth > 10:
        return [poly]
    axis = _long_axis(poly)
    cut = axis + math.pi / 2 + float(gen.normal(0.0, 0.12))
    if gen.random() < 0.25:
        cut = axis + float(gen.normal(0.0, 0.05))
    c = np.asarray(poly.centroid.coords[0])
    span = math.sqrt(poly.area) * 4.0 + 10.0
    shift = float(gen.uniform(-0.2, 0.2)) * math.sqrt(poly.area)
    mid = c + shift * np.array([math.cos(axis), math.sin(axis)])
    d = np.array([math.cos(cut), math.sin(cut)])
    parts = shapely.ops.split(poly, shapely.LineString([mid - span * d, mid + span * d]))
    pieces = [g for g in parts.geoms if g.geom_type == "Polygon" and g.area > 1.0]
    if len(pieces) < 2:
        return [poly]
    return [f for g in pieces for f in _split(g, gen, area, depth + 1)]


def _cells(gen: Generator, bounds: tuple[float, float, float, float],
           spacing: float) -> list[Polygon]:
    """Fields: large Voronoi parcels cut into roughly rectangular fields of about `spacing`²."""
    x0, y0, x1, y1 = bounds
    frame = shapely.box(x0 - _MARGIN, y0 - _MARGIN, x1 + _MARGIN, y1 + _MARGIN)
    big = spacing * 2.6
    xs = np.arange(x0 - _MARGIN - big / 2, x1 + _MARGIN + big, big)
    ys = np.arange(y0 - _MARGIN - big / 2, y1 + _MARGIN + big, big)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts += gen.uniform(-0.38, 0.38, pts.shape) * big
    cells = shapely.voronoi_polygons(shapely.multipoints(pts), extend_to=frame, ordered=True)
    clipped = shapely.intersection(np.asarray(cells.geoms), frame)
    parcels = [g for g in clipped if g.geom_type == "Polygon" and g.area > 1.0]
    return [f for p in parcels for f in _split(p, gen, spacing * spacing)]


def _long_axis(poly: Polygon) -> float:
    rect = np.asarray(poly.minimum_rotated_rectangle.exterior.coords)[:3]
    a, b = rect[1] - rect[0], rect[2] - rect[1]
    v = a if np.hypot(*a) >= np.hypot(*b) else b
    return math.atan2(float(v[1]), float(v[0]))


def _field(gen: Generator, poly: Polygon, cover: str | None = None) -> Field:
    names = list(COVERS)
    if cover is None:
        cover = names[int(gen.choice(len(names), p=[COVERS[n][0] for n in names]))]
    amp = COVERS[cover][1]
    period = float(gen.uniform(4.0, 12.0)) if amp > 0 else 0.0
    angle = _long_axis(poly) + float(gen.normal(0.0, 0.04))
    return Field(poly, cover, float(np.clip(gen.normal(1.0, 0.06), 0.85, 1.15)), period, angle,
                 amp * float(gen.uniform(0.7, 1.3)))


class _Clearings:
    """Areas kept free of forest: road corridors, river banks, yards; buffered lazily."""

    def __init__(self, net: Net, buildings: list[Building], lots: list[Lot],
                 verge_m: float) -> None:
        self.net, self.verge = net, verge_m
        fixed = [g.buffer(r.width_m / 2 + 8.0) for r in net.rivers for g in chop(r.geometry)]
        fixed += [b.footprint.buffer(12.0) for b in buildings]
        fixed += [lt.geometry.buffer(10.0) for lt in lots]
        self.fixed = fixed
        self.tree = shapely.STRtree(fixed) if fixed else None
        self.roads: dict[int, BaseGeometry] = {}

    def around(self, area: BaseGeometry) -> BaseGeometry:
        """Union of the clearings that touch `area`."""
        parts = []
        for k, line in self.net.index.near(area, 40.0):
            rid = int(k[1])  # type: ignore[index]
            if line.distance(area) < 40.0:
                if id(line) not in self.roads:
                    self.roads[id(line)] = line.buffer(self.net.roads[rid].width_m / 2 + self.verge)
                parts.append(self.roads[id(line)])
        if self.tree is not None:
            parts += [self.fixed[int(i)] for i in self.tree.query(area, predicate="intersects")]
        return shapely.union_all(parts) if parts else shapely.Polygon()


def fields_and_forests(net: Net, gen: Generator, buildings: list[Building], lots: list[Lot], *,
                       fraction: float, spacing: tuple[float, float], verge_m: float,
                       zone: BaseGeometry | None = None,
                       zone_cover: str | None = None) -> tuple[list[Field], list[Forest]]:
    """Partition the scene into fields and turn groups of cells into forest.

    Parameters
    ----------
    net : Net
        Roads and rivers (forest is cleared along them).
    gen : numpy.random.Generator
    buildings, lots : list
        Cleared too.
    fraction : float
        Share of the cells (inside `zone`) that become forest.
    spacing : (float, float)
        Range of the cell size, metres.
    verge_m : float
        Cleared width beyond a road's edge.
    zone : shapely geometry, optional
        Where forest may grow.
    zone_cover : str, optional
        Cover of the cells in `zone` that are not forest (e.g. mountain meadows).

    Returns
    -------
    fields : list of Field
    forests : list of Forest
    """
    cells = _cells(gen, net.bounds, float(gen.uniform(*spacing)))
    tree = shapely.STRtree(cells)
    eligible = [i for i, c in enumerate(cells) if zone is None or zone.contains(c.centroid)]
    wooded: set[int] = set()
    groups: list[list[int]] = []
    allowed = set(eligible)
    n_groups = round(fraction * len(eligible) / 3.0)
    for i in gen.permutation(eligible)[:n_groups] if eligible else []:
        if int(i) in wooded:
            continue
        near = [int(j) for j in tree.query(cells[int(i)], predicate="intersects")
                if int(j) not in wooded and int(j) in allowed]
        group = [int(i), *[j for j in near if j != int(i) and gen.random() < 0.6][:4]]
        wooded.update(group)
        groups.append(group)
    forests = []
    clear = _Clearings(net, buildings, lots, verge_m)
    for group in groups:
        union = shapely.union_all([cells[j] for j in group])
        if zone is not None:
            union = union.intersection(zone)
        stand = union.difference(clear.around(union))
        if stand.area > 200.0:
            forests.append(Forest(stand, float(gen.uniform(14.0, 24.0))))
    in_zone = allowed if zone_cover is not None else set()
    fields = [_field(gen, c, "meadow" if i in wooded else (zone_cover if i in in_zone else None))
              for i, c in enumerate(cells)]
    return fields, forests


def _hedgerows(gen: Generator, fields: list[Field]) -> list[np.ndarray]:
    rows = []
    for f in fields:
        if gen.random() > 0.3:
            continue
        ring = np.asarray(f.geometry.exterior.coords)
        seg = np.diff(ring, axis=0)
        k = int(np.argmax(np.hypot(*seg.T)))
        length = float(np.hypot(*seg[k]))
        if length < 40.0:
            continue
        n = int(length / float(gen.uniform(5.0, 9.0)))
        t = np.sort(gen.uniform(0.0, 1.0, n))
        pts = ring[k] + t[:, None] * seg[k] + gen.normal(0.0, 1.0, (n, 2))
        rows.append(np.column_stack([pts, gen.uniform(2.5, 4.5, n), gen.uniform(8.0, 16.0, n)]))
    return rows


def _loners(gen: Generator, fields: list[Field], buildings: list[Building]) -> list[np.ndarray]:
    rows = []
    for f in fields:
        n = int(gen.poisson(0.8))
        if n == 0:
            continue
        x0, y0, x1, y1 = f.geometry.bounds
        pts = np.column_stack([gen.uniform(x0, x1, 4 * n), gen.uniform(y0, y1, 4 * n)])
        inside = shapely.contains_xy(f.geometry, pts[:, 0], pts[:, 1])
        pts = pts[inside][:n]
        rows.append(np.column_stack([pts, gen.uniform(3.0, 6.0, len(pts)),
                                     gen.uniform(8.0, 20.0, len(pts))]))
    for b in buildings:
        n = int(gen.integers(0, 4))
        c = np.asarray(b.footprint.centroid.coords[0])
        ang = gen.uniform(0.0, 2 * math.pi, n)
        dist = gen.uniform(12.0, 24.0, n)
        pts = c + np.column_stack([np.cos(ang), np.sin(ang)]) * dist[:, None]
        rows.append(np.column_stack([pts, gen.uniform(2.5, 5.0, n), gen.uniform(6.0, 14.0, n)]))
    return rows


def scatter_trees(net: Net, gen: Generator, fields: list[Field], forests: list[Forest],
                  buildings: list[Building], lots: list[Lot]) -> np.ndarray:
    """Hedgerows, single trees in fields and garden trees, kept off roads, water and roofs.

    Parameters
    ----------
    net : Net
    gen : numpy.random.Generator
    fields, forests, buildings, lots : list

    Returns
    -------
    (T, 4) ndarray of float
        ``x, y, crown radius, height``.
    """
    parts = _hedgerows(gen, fields) + _loners(gen, fields, buildings)
    trees = np.vstack(parts) if parts else np.zeros((0, 4))
    if not len(trees):
        return trees
    pts = shapely.points(trees[:, :2])
    keep = np.ones(len(trees), bool)
    obstacles: list[tuple[list[BaseGeometry], float]] = [
        ([g for r in net.roads for g in chop(r.geometry)],
         max([r.width_m for r in net.roads] + [0.0]) / 2 + 10.5),
        ([g for r in net.rivers for g in chop(r.geometry)],
         max([r.width_m for r in net.rivers] + [0.0]) / 2 + 10.0),
        ([b.footprint for b in buildings], 8.0),
        ([lt.geometry for lt in lots], 8.0),
        ([f.geometry for f in forests], 0.0),
    ]
    for geoms, dist in obstacles:
        if geoms:
            hit = shapely.STRtree(geoms).query(pts, predicate="dwithin", distance=dist)[0]
            keep[hit] = False
    x0, y0, x1, y1 = net.bounds
    keep &= (trees[:, 0] > x0 - _MARGIN) & (trees[:, 0] < x1 + _MARGIN)
    keep &= (trees[:, 1] > y0 - _MARGIN) & (trees[:, 1] < y1 + _MARGIN)
    return trees[keep]
