"""Everything around the roads: buildings, lots, canopy over roads, faint stretches, fields, trees.

:func:`dress` turns a finished road network into a :class:`Layout`. The
clutter is what makes road extraction hard: field furrows and boundaries
(line-like structure that is not road), hedgerows, buildings with shadows,
parking lots (road-coloured blobs), tree crowns that hide stretches of road,
and stretches whose brightness is close to the background's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from numpy.random import Generator
from shapely import Point, Polygon
from shapely.geometry.base import BaseGeometry

from delineate.core.synth.curves import tangent_at, unit
from delineate.core.synth.layout import (
    Ambiguity,
    Building,
    CanopyPatch,
    Layout,
    Lot,
    ParallelPair,
    Road,
    Stretch,
)
from delineate.core.synth.net import Buckets, Net
from delineate.core.synth.noise import rng
from delineate.core.synth.vegetation import fields_and_forests, scatter_trees

__all__ = ["DressParams", "dress", "rectangle"]


@dataclass(frozen=True)
class DressParams:
    """How much clutter to add (per metre of road inside the extent).

    Attributes
    ----------
    canopy_every_m : float
        One canopy patch per this much road.
    low_contrast_every_m : float
        One low-contrast stretch per this much road.
    house_every_m : float
        One roadside house per this much main or secondary road.
    parking_lot : bool
        Add one parking lot (an ambiguous paved blob).
    forest_fraction : float
        Share of the field cells (inside `forest_zone`) that become forest.
    field_spacing_m : (float, float)
        Range of the field cell size.
    verge_m : float
        Forest is cleared this far beyond a road's edge.
    zone_cover : str or None
        Cover of the non-forest cells inside the forest zone.
    """

    canopy_every_m: float = 1500.0
    low_contrast_every_m: float = 3000.0
    house_every_m: float = 600.0
    parking_lot: bool = True
    forest_fraction: float = 0.12
    field_spacing_m: tuple[float, float] = (180.0, 320.0)
    verge_m: float = 6.0
    zone_cover: str | None = None


def rectangle(centre: np.ndarray, heading: float, length: float, depth: float) -> Polygon:
    """A rectangle whose first edge (the ridge direction) runs along `heading`.

    Parameters
    ----------
    centre : (2,) ndarray
    heading : float
        Radians from east.
    length, depth : float
        Sides along and across `heading`.

    Returns
    -------
    shapely.Polygon
    """
    u, v = unit(heading) * length / 2, unit(heading + math.pi / 2) * depth / 2
    c = np.asarray(centre, float)
    return Polygon([c - u - v, c + u - v, c + u + v, c - u + v])


def dress(net: Net, *, seed: int, kind: str, dead_ends: list[tuple[Point, float, int]],
          pairs: list[ParallelPair], fade_road: int | None, relief_m: float,
          params: DressParams | None = None, forest_zone: BaseGeometry | None = None,
          switchbacks: tuple[Point, ...] = ()) -> Layout:
    """The finished layout: the network plus buildings, canopy, stretches and land cover.

    Parameters
    ----------
    net : Net
        The placed roads and rivers.
    seed : int
    kind : str
    dead_ends : list of (shapely.Point, float, int)
        Road ends that lead to a building: position, heading, road id.
    pairs : list of ParallelPair
    fade_road : int or None
        The road whose end fades out.
    relief_m : float
        Nominal relief for the terrain model.
    params : DressParams, optional
    forest_zone : shapely geometry, optional
        Where forest may grow (default: anywhere).
    switchbacks : tuple of shapely.Point
        Hairpin centres.

    Returns
    -------
    Layout
    """
    p = params or DressParams()
    total = sum(net.inside.values())
    placed = _Placed()
    for end in dead_ends:
        _farm(net, rng(seed, kind, "farm", end[2]), end, placed)
    lots: list[Lot] = []
    ambiguities: list[Ambiguity] = []
    if p.parking_lot:
        _parking(net, rng(seed, kind, "lot"), placed, lots, ambiguities)
    _houses(net, rng(seed, kind, "houses"), placed, p.house_every_m)
    buildings = placed.items
    if fade_road is not None:
        ambiguities.append(_fading(net.roads[fade_road]))
    canopy = _canopy(net, rng(seed, kind, "canopy"), max(1, round(total / p.canopy_every_m)),
                     buildings)
    taken = Buckets(300.0)
    for g in [c.geometry for c in canopy] + [lt.geometry for lt in lots]:
        taken.add("taken", g)
    low = _low_contrast(net, rng(seed, kind, "low"), max(1, round(total / p.low_contrast_every_m)),
                        taken)
    fields, forests = fields_and_forests(net, rng(seed, kind, "fields"), buildings, lots,
                                         fraction=p.forest_fraction, spacing=p.field_spacing_m,
                                         verge_m=p.verge_m, zone=forest_zone,
                                         zone_cover=p.zone_cover)
    trees = scatter_trees(net, rng(seed, kind, "trees"), fields, forests, buildings, lots)
    return Layout(kind=kind, seed=seed, bounds=net.bounds, roads=tuple(net.roads),
                  rivers=tuple(net.rivers), canopy=tuple(canopy), low_contrast=tuple(low),
                  buildings=tuple(buildings), fields=tuple(fields), forests=tuple(forests),
                  trees=trees, lots=tuple(lots), ambiguities=tuple(ambiguities),
                  parallel_pairs=tuple(pairs), switchbacks=switchbacks, relief_m=relief_m)


def _fading(r: Road) -> Ambiguity:
    """The region around a road end that fades out (excluded from evaluation)."""
    tail = shapely.ops.substring(r.geometry, max(r.length_m - r.fade_m - 15.0, 0.0), r.length_m)
    return Ambiguity(tail.buffer(25.0), "road fades out")


class _Placed:
    """Buildings placed so far, indexed for the clearance checks."""

    def __init__(self) -> None:
        self.items: list[Building] = []
        self.index = Buckets(200.0)

    def add(self, b: Building) -> None:
        self.items.append(b)
        self.index.add("building", b.footprint)


def _clear(net: Net, geom: BaseGeometry, placed: Buckets, *, road_gap: float,
           own: int | None = None) -> bool:
    """Whether a building or lot stands clear of roads, rivers, other buildings and the border."""
    if not net.box.buffer(-8.0).contains(geom):
        return False
    for key, line in net.index.near(geom, road_gap + 20.0):
        rid = int(key[1])  # type: ignore[index]
        gap = 2.0 if rid == own else road_gap + net.roads[rid].width_m / 2
        if geom.distance(line) < gap:
            return False
    if net.river_gap(geom) < 10.0:
        return False
    return all(geom.distance(g) >= 5.0 for _, g in placed.near(geom, 5.0))


def _roof(gen: Generator) -> str:
    return str(gen.choice(["light", "dark", "red", "grey"], p=[0.25, 0.25, 0.3, 0.2]))


def _farm(net: Net, gen: Generator, end: tuple[Point, float, int], placed: _Placed) -> None:
    """A house facing the road end and, beside it, a barn."""
    pt, heading, rid = end
    depth = float(gen.uniform(8.0, 12.0))
    centre = np.array([pt.x, pt.y]) + unit(heading) * (depth / 2 + float(gen.uniform(3.0, 6.0)))
    house = rectangle(centre, heading + math.pi / 2, float(gen.uniform(10.0, 16.0)), depth)
    if _clear(net, house, placed.index, road_gap=8.0, own=rid):
        placed.add(Building(house, float(gen.uniform(5.0, 9.0)), _roof(gen)))
    side = 1.0 if gen.random() < 0.5 else -1.0
    barn_c = centre + unit(heading + side * math.pi / 2) * float(gen.uniform(24.0, 34.0))
    barn = rectangle(barn_c, heading, float(gen.uniform(18.0, 32.0)), float(gen.uniform(10.0, 16.0)))
    if _clear(net, barn, placed.index, road_gap=10.0, own=rid):
        placed.add(Building(barn, float(gen.uniform(7.0, 12.0)), _roof(gen)))


def _houses(net: Net, gen: Generator, placed: _Placed, every_m: float) -> None:
    hosts = [r for r in net.roads if r.road_class in ("main", "secondary") and r.fade_m == 0]
    total = sum(net.inside[r.road_id] for r in hosts)
    for _ in range(int(total / every_m) * 2):
        r = hosts[int(gen.integers(len(hosts)))]
        s = float(gen.uniform(0.0, r.length_m))
        if any(abs(s - t) < 40.0 for t in net.junctions.get(r.road_id, [])):
            continue
        t = tangent_at(r.geometry, s)
        side = 1.0 if gen.random() < 0.5 else -1.0
        depth = float(gen.uniform(8.0, 12.0))
        setback = r.width_m / 2 + float(gen.uniform(14.0, 30.0)) + depth / 2
        centre = np.asarray(r.geometry.interpolate(s).coords[0]) + side * setback * np.array(
            [-t[1], t[0]])
        house = rectangle(centre, math.atan2(t[1], t[0]), float(gen.uniform(10.0, 18.0)), depth)
        if _clear(net, house, placed.index, road_gap=12.0):
            placed.add(Building(house, float(gen.uniform(4.0, 9.0)), _roof(gen)))


def _parking(net: Net, gen: Generator, placed: _Placed, lots: list[Lot],
             ambiguities: list[Ambiguity]) -> None:
    hosts = [r for r in net.roads if r.road_class in ("main", "secondary") and r.fade_m == 0]
    for _ in range(30 if hosts else 0):
        r = hosts[int(gen.integers(len(hosts)))]
        length, depth = float(gen.uniform(35.0, 65.0)), float(gen.uniform(25.0, 40.0))
        s0 = net.free_stretch(gen, r.road_id, length + 30.0, margin=50.0, inside=60.0)
        if s0 is None:
            continue
        s = s0 + length / 2 + 15.0
        t = tangent_at(r.geometry, s)
        n = np.array([-t[1], t[0]]) * (1.0 if gen.random() < 0.5 else -1.0)
        base = np.asarray(r.geometry.interpolate(s).coords[0])
        lot = rectangle(base + n * (r.width_m / 2 + 3.0 + depth / 2), math.atan2(t[1], t[0]),
                        length, depth)
        bdepth = float(gen.uniform(12.0, 20.0))
        shop = rectangle(base + n * (r.width_m / 2 + 9.0 + depth + bdepth / 2),
                         math.atan2(t[1], t[0]), length * 0.8, bdepth)
        if (lot.distance(r.geometry) < r.width_m / 2 + 1.5
                or not _clear(net, lot, placed.index, road_gap=20.0, own=r.road_id)
                or not _clear(net, shop, placed.index, road_gap=20.0)):
            continue
        lots.append(Lot(lot, "asphalt" if r.surface == "dark" else "concrete"))
        placed.add(Building(shop, float(gen.uniform(5.0, 8.0)), _roof(gen)))
        region = shapely.union_all([lot.buffer(12.0, join_style="mitre"), shop.buffer(6.0)])
        ambiguities.append(Ambiguity(region.convex_hull, "parking lot"))
        return


class _Picker:
    """Draws roads of some classes with probability proportional to their length in the extent."""

    def __init__(self, net: Net, classes: tuple[str, ...]) -> None:
        self.roads = [r for r in net.roads if r.road_class in classes and r.fade_m == 0]
        self.cum = np.cumsum([net.inside[r.road_id] for r in self.roads])

    def __call__(self, gen: Generator) -> Road | None:
        if not len(self.cum) or self.cum[-1] <= 0:
            return None
        i = int(np.searchsorted(self.cum, gen.uniform(0.0, self.cum[-1]), side="right"))
        return self.roads[min(i, len(self.roads) - 1)]


def _canopy(net: Net, gen: Generator, count: int, buildings: list[Building]) -> list[CanopyPatch]:
    """Tree crowns over stretches of road: hidden road with visible gaps (DSM canopy 10–22 m)."""
    out: list[CanopyPatch] = []
    taken = Buckets(300.0)
    pick = _Picker(net, ("main", "secondary", "driveway", "switchback"))
    roofs = shapely.STRtree([b.footprint for b in buildings]) if buildings else None
    for _ in range(count * 4):
        if len(out) >= count:
            break
        r = pick(gen)
        length = float(gen.uniform(30.0, 90.0))
        s0 = None if r is None else net.free_stretch(
            gen, r.road_id, length, margin=35.0, taken=taken)
        if r is None or s0 is None:
            continue
        crowns = _crowns(gen, r, s0, length)
        union = shapely.union_all([Point(x, y).buffer(rad, quad_segs=8) for x, y, rad, _ in crowns])
        near = [g for k, g in net.index.near(union, 10.0) if int(k[1]) != r.road_id]  # type: ignore[index]
        if any(union.distance(g) < 8.0 for g in near) or (roofs is not None and len(
                roofs.query(union, predicate="dwithin", distance=4.0))):
            continue
        occluded = r.geometry.intersection(union).length
        out.append(CanopyPatch(crowns, union, (r.road_id,), float(occluded)))
        taken.add("canopy", union)
    return out


def _crowns(gen: Generator, r: Road, s0: float, length: float) -> np.ndarray:
    rows = []
    s = s0
    while s < s0 + length:
        rad = float(gen.uniform(4.0, 8.5))
        t = tangent_at(r.geometry, s)
        lat = float(gen.uniform(-(r.width_m / 2), r.width_m / 2))
        pos = np.asarray(r.geometry.interpolate(s).coords[0]) + lat * np.array([-t[1], t[0]])
        rows.append((pos[0], pos[1], rad, float(gen.uniform(10.0, 22.0))))
        s += rad * float(gen.uniform(0.9, 1.8))
    return np.array(rows, dtype=float)


def _low_contrast(net: Net, gen: Generator, count: int, taken: Buckets) -> list[Stretch]:
    """Stretches of 100–300 m whose brightness is close to the background's."""
    out: list[Stretch] = []
    pick = _Picker(net, ("main", "secondary", "switchback"))
    for k in range(count * 30):
        if len(out) >= count:
            break
        r = pick(gen)
        length = float(gen.uniform(100.0, 300.0 if k < count * 10 else 140.0))
        s0 = None if r is None else net.free_stretch(
            gen, r.road_id, length, margin=50.0, taken=taken)
        if r is None or s0 is None:
            continue
        geom = shapely.ops.substring(r.geometry, s0, s0 + length)
        out.append(Stretch(r.road_id, s0, s0 + length, geom))
        taken.add("low", geom)
    return out
