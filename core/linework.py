"""Linework to topology: node a set of lines into a planar graph of edges and vertices.

Real line data rarely shares vertices exactly: a T-junction's end stops a
centimetre short of the road it meets, two digitised roads cross without a
vertex, a junction is three endpoints a few decimetres apart. This module
turns any such set of LineStrings into a graph whose vertices are the
junctions and the dead ends:

1. GEOS noding splits every line at every proper crossing (with snap-rounding
   where floating-point noding fails to converge);
2. an endpoint within ``snap_tolerance`` of another line's interior splits
   that line there (the T that stops short, or overshoots by a little);
3. endpoints within ``snap_tolerance`` of each other are merged into one
   vertex (single-linkage clusters), and every edge's end coordinates are
   moved onto its vertex so geometry and topology agree exactly.

The result is used by the evaluation (APLS, junctions, topology counts) and
by the road graph.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely import LineString, MultiLineString

from delineate.core.errors import InvalidParameterError

__all__ = ["Edge", "LineGraph", "acute_angle_deg", "arc_lengths", "build_line_graph", "chord_at",
           "chords_at", "split_line"]


@dataclass(frozen=True)
class Edge:
    """One edge between two vertices.

    Attributes
    ----------
    u, v : int
        Vertex indexes (``u == v`` for a loop).
    geometry : shapely.LineString
        Runs from vertex `u` to vertex `v`, its end coordinates equal to theirs.
    """

    u: int
    v: int
    geometry: LineString

    @property
    def length(self) -> float:
        """Planar length in CRS units."""
        return float(self.geometry.length)


@dataclass(frozen=True, eq=False)
class LineGraph:
    """A planar graph built from linework.

    Attributes
    ----------
    nodes : (N, 2) ndarray of float
        Vertex coordinates.
    edges : tuple of Edge
    """

    nodes: np.ndarray
    edges: tuple[Edge, ...]

    @property
    def degree(self) -> np.ndarray:
        """(N,) ndarray of int: edge ends at each vertex (a loop counts twice)."""
        deg = np.zeros(len(self.nodes), dtype=int)
        for e in self.edges:
            deg[e.u] += 1
            deg[e.v] += 1
        return deg

    @property
    def total_length(self) -> float:
        """Sum of edge lengths."""
        return float(sum(e.length for e in self.edges))

    def to_networkx(self) -> nx.MultiGraph:
        """A networkx MultiGraph: node attribute ``xy``, edge attributes ``geometry``, ``length``."""
        g = nx.MultiGraph()
        for i, (x, y) in enumerate(self.nodes):
            g.add_node(i, xy=(float(x), float(y)))
        for e in self.edges:
            g.add_edge(e.u, e.v, geometry=e.geometry, length=e.length)
        return g


def arc_lengths(coords: np.ndarray) -> np.ndarray:
    """Arc length from the first point at every point of a polyline ((N, 2+) array; 0 for one point)."""
    coords = np.asarray(coords, float)
    out = np.zeros(len(coords))
    if len(coords) > 1:
        np.cumsum(np.hypot(coords[1:, 0] - coords[:-1, 0], coords[1:, 1] - coords[:-1, 1]), out=out[1:])
    return out


def chords_at(line: LineString, at: np.ndarray, reach: float = 2.0) -> np.ndarray:
    """The chords of `line` from `reach` before each arc position in `at` to `reach` after it.

    That is the line's local direction (x, y) there, not normalised, one row
    per position; zero on a line of no length.
    """
    at = np.asarray(at, float)
    a = shapely.get_coordinates(shapely.line_interpolate_point(line, np.clip(at - reach, 0.0, line.length)))
    b = shapely.get_coordinates(shapely.line_interpolate_point(line, np.clip(at + reach, 0.0, line.length)))
    return b - a


def chord_at(line: LineString, at: float, reach: float = 2.0) -> np.ndarray:
    """:func:`chords_at` at one arc position: the chord (x, y)."""
    return chords_at(line, np.array([at]), reach)[0]


def acute_angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """The acute angle between two directions, in degrees (90 when either is zero)."""
    n = float(np.hypot(*u) * np.hypot(*v))
    if n == 0:
        return 90.0
    return float(np.degrees(np.arccos(min(1.0, abs(float(np.dot(u, v))) / n))))


def split_line(line: LineString, distances: Sequence[float]) -> list[LineString]:
    """Cut a line at distances along it.

    Parameters
    ----------
    line : shapely.LineString
    distances : sequence of float
        Distances from the start; values at or beyond the ends, and
        repeats, are ignored.

    Returns
    -------
    list of shapely.LineString
        The pieces in order; ``[line]`` when nothing is cut.
    """
    coords = np.asarray(line.coords)[:, :2]
    seg = np.hypot(*np.diff(coords, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    eps = max(total * 1e-12, 1e-12)
    cuts = sorted({float(d) for d in distances if eps < d < total - eps})
    if not cuts:
        return [line]
    pieces: list[LineString] = []
    start_pt = coords[0]
    start_idx = 1
    for d in cuts:
        i = int(np.searchsorted(cum, d, side="right"))  # d lies on segment (i-1, i)
        i = min(max(i, 1), len(coords) - 1)
        t = (d - cum[i - 1]) / seg[i - 1] if seg[i - 1] > 0 else 0.0
        cut_pt = coords[i - 1] + t * (coords[i] - coords[i - 1])
        inner = coords[start_idx:i]
        piece = np.vstack([start_pt, inner, cut_pt]) if len(inner) else np.vstack([start_pt, cut_pt])
        if len(piece) >= 2:
            pieces.append(LineString(piece))
        start_pt, start_idx = cut_pt, i
    rest = np.vstack([start_pt, coords[start_idx:]])
    pieces.append(LineString(rest))
    return [p for p in pieces if p.length > 0]


def _snap_ends_onto_interiors(pieces: list[LineString], tol: float) -> list[LineString]:
    """Split lines where another line's endpoint comes within `tol` of their interior."""
    arr = np.asarray(pieces, dtype=object)
    tree = shapely.STRtree(arr)
    starts, ends = shapely.get_point(arr, 0), shapely.get_point(arr, -1)
    points = np.empty(2 * len(arr), dtype=object)
    points[0::2], points[1::2] = starts, ends
    owner = np.repeat(np.arange(len(arr)), 2)
    end_i, line_i = tree.query(points, predicate="dwithin", distance=tol)
    other = owner[end_i] != line_i
    end_i, line_i = end_i[other], line_i[other]
    if not len(end_i):
        return pieces
    d = shapely.line_locate_point(arr[line_i], points[end_i])
    length = shapely.length(arr[line_i])
    interior = np.minimum(d, length - d) > tol  # near the other line's own end: merged later instead
    cuts: dict[int, list[float]] = {}
    for li, di in zip(line_i[interior].tolist(), d[interior].tolist(), strict=True):
        cuts.setdefault(li, []).append(di)
    if not cuts:
        return pieces
    out: list[LineString] = []
    for i, p in enumerate(pieces):
        out.extend(split_line(p, cuts[i]) if i in cuts else [p])
    return out


def _cluster(points: np.ndarray, tol: float) -> np.ndarray:
    """Single-linkage cluster labels of points closer than `tol`."""
    n = len(points)
    parent = np.arange(n)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if tol > 0 and n > 1:
        for a, b in cKDTree(points).query_pairs(tol):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(n)])
    _, labels = np.unique(roots, return_inverse=True)
    return labels


#: Grid of the snap-rounding fallback of :func:`_node` (CRS units: a millimetre, or 1/1000 px).
NODING_GRID = 1e-3


_NEAR = re.compile(r"near (-?[0-9.eE+-]+) (-?[0-9.eE+-]+)")


def _node(lines: list[LineString], *, local_tries: int = 20, radius: float = 5.0) -> shapely.Geometry:
    """The lines split at every crossing.

    GEOS's floating-point noder can fail to converge where several lines
    meet at grazing angles a fraction of a unit apart (as the linker's links
    can at one vertex). GEOS says where;
    the lines within `radius` of that place are then noded with snap-rounding
    on a `NODING_GRID` grid (which always converges, and merges overlapping
    stretches there) and the whole set is noded again. After `local_tries`
    such repairs, or when GEOS does not say where, everything is snap-rounded.
    """
    work = list(lines)
    for _ in range(local_tries):
        try:
            return shapely.node(MultiLineString(work))
        except shapely.errors.GEOSException as err:
            where = _NEAR.search(str(err))
            if where is None:
                break
            spot = shapely.Point(float(where.group(1)), float(where.group(2))).buffer(radius)
            hit = shapely.intersects(np.array(work, dtype=object), spot)
            if not hit.any():
                break
            fixed = shapely.get_parts(shapely.union_all([g for g, h in zip(work, hit, strict=True) if h],
                                                        grid_size=NODING_GRID))
            work = [g for g, h in zip(work, hit, strict=True) if not h] + [g for g in fixed if g.length > 0]
    return shapely.union_all(work, grid_size=NODING_GRID)


def build_line_graph(lines: Sequence[LineString], *, snap_tolerance: float = 0.5) -> LineGraph:
    """Node lines into a planar graph (see the module text for the steps).

    Parameters
    ----------
    lines : sequence of shapely.LineString
        In a metric CRS; z is dropped.
    snap_tolerance : float
        Endpoints closer than this to each other, or to another line's
        interior, meet there (CRS units; metres for a metric CRS).

    Returns
    -------
    LineGraph
        Vertices at crossings, junctions and dead ends; degree-2 vertices
        where a line simply continues into another are kept.

    Raises
    ------
    InvalidParameterError
        A negative `snap_tolerance`.
    """
    if snap_tolerance < 0:
        raise InvalidParameterError(f"snap_tolerance must be >= 0, got {snap_tolerance}")
    flat = [shapely.force_2d(g) for g in lines if g is not None and not g.is_empty and g.length > 0]
    if not flat:
        return LineGraph(np.zeros((0, 2)), ())
    pieces = [p for p in shapely.get_parts(_node(flat)) if p.length > 0]
    if snap_tolerance > 0:
        pieces = _snap_ends_onto_interiors(pieces, snap_tolerance)
    ends = np.array([[p.coords[0][:2], p.coords[-1][:2]] for p in pieces]).reshape(-1, 2)
    labels = _cluster(ends, snap_tolerance)
    n_nodes = int(labels.max()) + 1
    nodes = np.zeros((n_nodes, 2))
    np.add.at(nodes, labels, ends)
    nodes /= np.bincount(labels, minlength=n_nodes)[:, None]
    edges = []
    for i, p in enumerate(pieces):
        u, v = int(labels[2 * i]), int(labels[2 * i + 1])
        coords = np.asarray(p.coords)[:, :2].copy()
        coords[0], coords[-1] = nodes[u], nodes[v]
        geom = LineString(coords)
        if u == v and geom.length <= 2 * snap_tolerance:
            continue  # a sliver collapsed into one vertex
        edges.append(Edge(u, v, geom))
    return _drop_unused(nodes, edges)


def _drop_unused(nodes: np.ndarray, edges: list[Edge]) -> LineGraph:
    used = sorted({e.u for e in edges} | {e.v for e in edges})
    remap = {old: new for new, old in enumerate(used)}
    return LineGraph(nodes[used] if used else np.zeros((0, 2)),
                     tuple(Edge(remap[e.u], remap[e.v], e.geometry) for e in edges))
