"""The road network under construction: placement rules shared by the rural and mountain layouts.

A candidate road is accepted only if it keeps the scene readable in the
report's sense (Fischler & Heller, "Automated Techniques for Road Network
Modeling", SRI report, Appendix 2, §6 "Definitions"): roads that are not
meant to meet stay more than 50 m apart (closer parallel roads and points
are ambiguous and may be merged), a road meets another only at its designed
junction ends, junctions on one road are spaced apart, rivers are crossed
by bridges at a clear angle, and buildings and lots keep off the roads.
The deliberate exceptions (the frontage pair, switchback legs) are declared
by the caller.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.ops
from numpy.random import Generator
from shapely import LineString, Point
from shapely.geometry.base import BaseGeometry

from delineate.core.synth.layout import River, Road

__all__ = ["Buckets", "Net", "Rules", "chop"]


def chop(geom: BaseGeometry, max_len: float = 300.0) -> list[BaseGeometry]:
    """A LineString cut into consecutive pieces of about `max_len` (other geometries as they are).

    Distance queries against short pieces are much faster than against one
    long line with thousands of vertices.
    """
    if geom.geom_type != "LineString" or geom.length <= max_len:
        return [geom]
    coords = np.asarray(geom.coords)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(coords, axis=0).T))])
    bounds = np.searchsorted(cum, np.arange(max_len, cum[-1], max_len))
    cuts = sorted({0, *(int(b) for b in bounds), len(coords) - 1})
    return [LineString(coords[a:b + 1]) for a, b in itertools.pairwise(cuts) if b > a]


class Buckets:
    """A grid of cells holding geometries, for proximity queries while items are being added.

    Parameters
    ----------
    cell : float
        Cell side, metres.
    """

    def __init__(self, cell: float = 500.0) -> None:
        self.cell = cell
        self.items: list[tuple[object, BaseGeometry]] = []
        self._cells: dict[tuple[int, int], list[int]] = {}

    def _keys(self, bounds: Sequence[float], pad: float) -> Iterable[tuple[int, int]]:
        x0, y0, x1, y1 = bounds
        c = self.cell
        for i in range(math.floor((x0 - pad) / c), math.floor((x1 + pad) / c) + 1):
            for j in range(math.floor((y0 - pad) / c), math.floor((y1 + pad) / c) + 1):
                yield (i, j)

    def add(self, key: object, geom: BaseGeometry) -> None:
        """Index `geom` under `key` (any hashable label); long lines are indexed in pieces."""
        for piece in chop(geom):
            idx = len(self.items)
            self.items.append((key, piece))
            for k in self._keys(piece.bounds, 0.0):
                self._cells.setdefault(k, []).append(idx)

    def near(self, geom: BaseGeometry, pad: float) -> list[tuple[object, BaseGeometry]]:
        """Items whose cells are within `pad` of `geom`'s bounding box (a superset of the near ones)."""
        found: set[int] = set()
        for k in self._keys(geom.bounds, pad):
            found.update(self._cells.get(k, ()))
        return [self.items[i] for i in sorted(found)]


@dataclass(frozen=True)
class Rules:
    """Placement rules of a network.

    Attributes
    ----------
    separation_m : float
        Least distance between roads that do not meet (> 50 m, §6).
    junction_gap_m : float
        Least arc-length distance between two junctions on one road.
    end_radius_m : float
        Around a junction end the separation rule is relaxed within this radius.
    river_clearance_m : float
        Least distance from a river bank, away from bridges.
    bridge_angle_deg : float
        Least angle between a road and the river it crosses.
    """

    separation_m: float = 70.0
    junction_gap_m: float = 110.0
    end_radius_m: float = 50.0
    river_clearance_m: float = 30.0
    bridge_angle_deg: float = 50.0


@dataclass
class Net:
    """Roads placed so far, with their junctions, and the checks for new ones.

    Attributes
    ----------
    bounds : (float, float, float, float)
        Scene extent.
    rules : Rules
    rivers : list of River
    roads : list of Road
    junctions : dict of int to list of float
        Arc positions of the junctions on each road.
    obstacles : list of (shapely geometry, float)
        Buildings and lots with the clearance roads must keep.
    no_attach : set of int
        Roads nothing may join (driveways, so that spurs keep their length).
    index : Buckets
        The roads, for proximity queries.
    inside : dict of int to float
        Length of each road inside the extent.
    """

    bounds: tuple[float, float, float, float]
    rules: Rules = field(default_factory=Rules)
    rivers: list[River] = field(default_factory=list)
    roads: list[Road] = field(default_factory=list)
    junctions: dict[int, list[float]] = field(default_factory=dict)
    obstacles: list[tuple[BaseGeometry, float]] = field(default_factory=list)
    no_attach: set[int] = field(default_factory=set)
    index: Buckets = field(default_factory=Buckets)
    inside: dict[int, float] = field(default_factory=dict)
    river_index: Buckets = field(default_factory=Buckets)
    _hosts: list[int] = field(default_factory=list)
    _host_cum: list[float] = field(default_factory=list)
    _host_set: set[int] = field(default_factory=set)

    def add_river(self, river: River) -> None:
        """Add a river (indexed in pieces for the proximity checks)."""
        self.river_index.add(len(self.rivers), river.geometry)
        self.rivers.append(river)

    def near_rivers(self, geom: BaseGeometry, pad: float) -> list[tuple[River, BaseGeometry]]:
        """Pieces of river centreline near `geom`, with their river."""
        return [(self.rivers[int(k)], g) for k, g in self.river_index.near(geom, pad)]  # type: ignore[call-overload]

    def river_gap(self, geom: BaseGeometry, pad: float = 100.0) -> float:
        """Least distance from `geom` to a river bank (``inf`` if none within `pad` or so)."""
        return min((geom.distance(g) - r.width_m / 2 for r, g in self.near_rivers(geom, pad)),
                   default=math.inf)

    @property
    def box(self) -> shapely.Polygon:
        """The scene extent."""
        return shapely.box(*self.bounds)

    def line(self, road_id: int) -> LineString:
        """Centreline of a placed road."""
        return self.roads[road_id].geometry

    def add(self, line: LineString, *, road_class: str, width_m: float, surface: str,
            material: str, ends: Sequence[tuple[int, float]] = (), fade_m: float = 0.0,
            attachable: bool = True) -> int:
        """Place a road (after :meth:`fits`) and record its junctions.

        Parameters
        ----------
        line : shapely.LineString
        road_class, width_m, surface, material, fade_m
            As in :class:`delineate.core.synth.layout.Road`.
        ends : sequence of (int, float)
            ``(road_id, arc position)`` of the roads it joins.
        attachable : bool
            False to forbid later junctions on it.

        Returns
        -------
        int
            The new road's id.
        """
        rid = len(self.roads)
        self.roads.append(Road(rid, line, road_class, float(width_m), surface, material,
                               float(fade_m)))
        self.junctions[rid] = []
        for other, s in ends:
            self.junctions.setdefault(other, []).append(float(s))
            self.junctions[rid].append(float(line.project(self.line(other).interpolate(s))))
        if not attachable:
            self.no_attach.add(rid)
        self.index.add(("road", rid), line)
        self.inside[rid] = float(line.intersection(self.box).length)
        if attachable and road_class in ("main", "secondary") and fade_m == 0:
            self._hosts.append(rid)
            self._host_set.add(rid)
            self._host_cum.append((self._host_cum[-1] if self._host_cum else 0.0)
                                  + self.inside[rid])
        return rid

    def is_host(self, road_id: int) -> bool:
        """Whether other roads may branch off this one (a main or secondary road)."""
        return road_id in self._host_set

    def pick_host(self, gen: Generator) -> int | None:
        """A main or secondary road that others may join, drawn by its length inside the extent."""
        cum = self._host_cum
        if not cum or cum[-1] <= 0:
            return None
        i = bisect.bisect_right(cum, float(gen.uniform(0.0, cum[-1])))
        return self._hosts[min(i, len(self._hosts) - 1)]

    def junction_free(self, road_id: int, s: float, gap: float | None = None) -> bool:
        """Whether a new junction at arc position `s` keeps `gap` from the others and the ends."""
        if road_id in self.no_attach:
            return False
        g = self.rules.junction_gap_m if gap is None else gap
        line = self.line(road_id)
        if not 0.3 * g <= s <= line.length - 0.3 * g:
            return False
        return all(abs(s - t) >= g for t in self.junctions.get(road_id, []))

    def fits(self, line: LineString, *, width_m: float, ends: Sequence[tuple[int, float]] = (),
             parallel_ok: Iterable[int] = (), crossings: Iterable[int] = (),
             river_crossings: int = 1, separation_m: float | None = None) -> bool:
        """Whether a candidate road keeps the placement rules.

        Parameters
        ----------
        line : shapely.LineString
        width_m : float
        ends : sequence of (int, float)
            Roads it joins, at these arc positions (start and/or end).
        parallel_ok : iterable of int
            Roads exempt from the separation rule (a designed parallel pair).
        crossings : iterable of int
            Roads it may cross (designed X-junctions).
        river_crossings : int
            Bridges allowed.
        separation_m : float, optional
            Overrides the rule's separation.

        Returns
        -------
        bool
        """
        sep = self.rules.separation_m if separation_m is None else separation_m
        if any(not self.junction_free(rid, s) for rid, s in ends):
            return False
        end_pts = [line.interpolate(0.0), line.interpolate(line.length)]
        joined = {rid for rid, _ in ends}
        free = set(parallel_ok) | set(crossings)
        core = line.difference(shapely.union_all(
            [p.buffer(self.rules.end_radius_m + width_m) for p in end_pts]))
        far = line.difference(shapely.union_all(
            [p.buffer(3.0 * self.rules.end_radius_m) for p in end_pts]))
        for key, geom in self.index.near(line, sep + 50.0):
            rid = int(key[1])  # type: ignore[index]
            if rid in free:
                continue
            if rid in joined:
                if not _touches_only_at(line, geom, end_pts):
                    return False
                if not far.is_empty and far.distance(geom) < sep:
                    return False
                if not core.is_empty and core.distance(geom) < 0.6 * self.rules.end_radius_m:
                    return False
            elif (not core.is_empty and core.distance(geom) < sep) or line.distance(geom) < 1.0:
                return False
        return (self._river_ok(line, width_m, river_crossings)
                and all(line.distance(g) >= width_m / 2 + c for g, c in self.obstacles))

    def _river_ok(self, line: LineString, width_m: float, allowed: int) -> bool:
        near = self.near_rivers(line, 100.0)
        pts: list[tuple[River, BaseGeometry, Point]] = []
        for river, piece in near:
            for x, y in shapely.get_coordinates(line.intersection(piece)):
                if all(Point(x, y).distance(q) > 1e-6 for _, _, q in pts):
                    pts.append((river, piece, Point(x, y)))
        if len(pts) > allowed:
            return False
        rest = line
        for river, piece, p in pts:
            if _crossing_angle(line, piece, p) < self.rules.bridge_angle_deg:
                return False
            keep_out = river.width_m / 2 + self.rules.river_clearance_m
            rest = rest.difference(p.buffer(keep_out / math.sin(math.radians(
                self.rules.bridge_angle_deg)) + width_m))
        return rest.is_empty or all(
            rest.distance(piece) >= river.width_m / 2 + self.rules.river_clearance_m
            for river, piece in near)

    def free_stretch(self, gen: Generator, road_id: int, length: float, *,
                     margin: float = 40.0, taken: Buckets | None = None,
                     inside: float = 30.0) -> float | None:
        """Start of a stretch of `length` on a road, clear of junctions, bridges and `taken`.

        Parameters
        ----------
        gen : numpy.random.Generator
        road_id : int
        length : float
        margin : float
            Clearance from junctions and from river banks.
        taken : Buckets, optional
            Areas the stretch must not come within `margin` of (other stretches, canopy).
        inside : float
            The stretch stays this far inside the extent.

        Returns
        -------
        float or None
            Arc position of the stretch start, or None if none was found.
        """
        line = self.line(road_id)
        inner = self.box.buffer(-inside)
        if line.length < length + 2 * margin:
            return None
        for _ in range(12):
            s0 = float(gen.uniform(margin, line.length - length - margin))
            if any(s0 - margin < t < s0 + length + margin for t in self.junctions[road_id]):
                continue
            piece = shapely.ops.substring(line, s0, s0 + length)
            if not inner.contains(piece):
                continue
            if self.river_gap(piece) < margin:
                continue
            if taken is not None and any(piece.distance(g) < margin
                                         for _, g in taken.near(piece, margin)):
                continue
            return s0
        return None


def _touches_only_at(line: LineString, other: BaseGeometry, ends: Sequence[Point]) -> bool:
    """Whether `line` meets `other` only at (within 1 m of) its end points."""
    hits = line.intersection(other)
    if hits.is_empty:
        return True
    return all(min(math.hypot(x - e.x, y - e.y) for e in ends) <= 1.0
               for x, y in shapely.get_coordinates(hits))


def _crossing_angle(a: LineString, b: LineString, at: BaseGeometry) -> float:
    """Angle in degrees (0–90) between two lines where they cross."""
    p = at.representative_point()
    ta = _dir(a, a.project(p))
    tb = _dir(b, b.project(p))
    cos = abs(float(np.dot(ta, tb)))
    return math.degrees(math.acos(min(cos, 1.0)))


def _dir(line: LineString, s: float) -> np.ndarray:
    a = np.asarray(line.interpolate(max(s - 2.0, 0.0)).coords[0])
    b = np.asarray(line.interpolate(min(s + 2.0, line.length)).coords[0])
    d = b - a
    return d / max(float(np.hypot(*d)), 1e-12)
