"""Topology of a road network: degree-2 contraction, counts, and junction matching.

A road network's topology is what survives re-digitising it: the junctions
(vertices of degree 3 or more), the dead ends (degree 1), the road segments
between them and how they connect. :func:`contract_degree_two` removes the
degree-2 vertices where one line merely continues into the next, so that the
counts here and the APLS of :mod:`delineate.core.evaluation.apls` do not depend on how
the lines were split into features.

Junctions of the derived network are matched one-to-one with those of the
reference within the tolerance: candidate pairs come from a KD-tree, each
connected group of candidates is solved by the Hungarian method
(:func:`scipy.optimize.linear_sum_assignment`) for the largest number of
matches and, among those, the smallest total distance.

References
----------
.. [1] SRI International, road-extraction report, Appendix 1 §6 (the
   reference model's nodes "at which the RRS intersect" describe the
   reference road graph's topology).
.. [2] C. Wiedemann et al., "Empirical evaluation of automatically extracted
   road axes", 1998 (topological evaluation of road networks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from shapely import MultiLineString

from delineate.core.evaluation.buffer import check_tolerance
from delineate.core.linework import Edge, LineGraph

__all__ = [
    "JunctionMatch",
    "TopologyCounts",
    "contract_degree_two",
    "junction_points",
    "match_junctions",
    "topology_counts",
]


def contract_degree_two(graph: LineGraph) -> LineGraph:
    """Merge the edges that meet at degree-2 vertices.

    Parameters
    ----------
    graph : LineGraph
        As from :func:`delineate.core.linework.build_line_graph` (edge ends equal their
        vertices' coordinates exactly).

    Returns
    -------
    LineGraph
        Vertices of degree 1 and of degree 3 or more only, plus one vertex on
        each closed ring that has no junction (at its lowest vertex, so that
        it does not depend on how the ring was split); edges are the merged
        lines. The input is not modified.

    Notes
    -----
    The merge is GEOS's line merger (:func:`shapely.line_merge`), which joins
    lines at endpoints shared by exactly two of them.
    """
    deg = graph.degree
    loops = {e.u for e in graph.edges if e.u == e.v}
    through = any(d == 2 and i not in loops for i, d in enumerate(deg))
    if not through and not any(deg[i] == 2 for i in loops):
        return graph  # nothing to merge, no ring to anchor
    edges = _merged_edges(graph) if through else list(graph.edges)
    nodes = np.array(graph.nodes, dtype=float, copy=True)
    edges = [_anchor_ring(e, nodes) if e.u == e.v and deg[e.u] == 2 else e for e in edges]
    used = sorted({e.u for e in edges} | {e.v for e in edges})
    remap = {old: new for new, old in enumerate(used)}
    return LineGraph(nodes[used], tuple(Edge(remap[e.u], remap[e.v], e.geometry) for e in edges))


def _merged_edges(graph: LineGraph) -> list[Edge]:
    """The edges joined through degree-2 vertices, each between its two end vertices."""
    merged = shapely.get_parts(shapely.line_merge(
        MultiLineString([e.geometry for e in graph.edges])))
    index = {(x, y): i for i, (x, y) in enumerate(graph.nodes.tolist())}
    ends = np.concatenate([shapely.get_coordinates(shapely.get_point(merged, 0)),
                           shapely.get_coordinates(shapely.get_point(merged, -1))], axis=1)
    return [Edge(index[(a, b)], index[(c, d)], line)
            for (a, b, c, d), line in zip(ends.tolist(), merged, strict=True)]


def _anchor_ring(edge: Edge, nodes: np.ndarray) -> Edge:
    """Start a junction-free ring at its lowest (x, then y) vertex, whatever it was split into.

    A split point lies inside a segment, so it is never the lowest vertex: the
    anchor, and the APLS control points measured from it, are the same however
    the ring was cut into lines. The ring's vertex moves there (`nodes` is updated).
    """
    coords = shapely.get_coordinates(edge.geometry)[:-1]
    start = int(np.lexsort((coords[:, 1], coords[:, 0]))[0])
    ring = np.vstack([np.roll(coords, -start, axis=0), coords[start]])
    nodes[edge.u] = ring[0]
    return Edge(edge.u, edge.u, shapely.LineString(ring))


def _components(n_nodes: int, u: np.ndarray, v: np.ndarray) -> int:
    if n_nodes == 0:
        return 0
    adj = coo_matrix((np.ones(len(u)), (u, v)), shape=(n_nodes, n_nodes))
    return int(connected_components(adj, directed=False)[0])


@dataclass(frozen=True)
class TopologyCounts:
    """Counts of one network's graph (after degree-2 contraction).

    Attributes
    ----------
    edges, vertices, components : int
        Road segments between junctions or dead ends, their end vertices,
        and connected components.
    dead_ends : int
        Vertices of degree 1.
    junctions_3, junctions_4, junctions_5_plus : int
        Vertices of degree 3, 4, and 5 or more.
    length_m : float
        Total length.
    """

    edges: int
    vertices: int
    components: int
    dead_ends: int
    junctions_3: int
    junctions_4: int
    junctions_5_plus: int
    length_m: float

    @property
    def junctions(self) -> int:
        """Vertices of degree 3 or more."""
        return self.junctions_3 + self.junctions_4 + self.junctions_5_plus

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready counts."""
        return {"edges": self.edges, "vertices": self.vertices, "components": self.components,
                "dead_ends": self.dead_ends,
                "junctions": {"total": self.junctions, "degree_3": self.junctions_3,
                              "degree_4": self.junctions_4, "degree_5_plus": self.junctions_5_plus},
                "length_m": self.length_m}


def topology_counts(graph: LineGraph) -> TopologyCounts:
    """Edges, vertices, components, dead ends and junctions of a contracted graph.

    Parameters
    ----------
    graph : LineGraph
        Preferably from :func:`contract_degree_two`; degree-2 vertices count
        as vertices but as neither dead ends nor junctions.

    Returns
    -------
    TopologyCounts
    """
    deg = graph.degree
    u = np.array([e.u for e in graph.edges], dtype=int)
    v = np.array([e.v for e in graph.edges], dtype=int)
    return TopologyCounts(
        edges=len(graph.edges), vertices=len(graph.nodes),
        components=_components(len(graph.nodes), u, v),
        dead_ends=int((deg == 1).sum()), junctions_3=int((deg == 3).sum()),
        junctions_4=int((deg == 4).sum()), junctions_5_plus=int((deg >= 5).sum()),
        length_m=graph.total_length)


def junction_points(graph: LineGraph) -> np.ndarray:
    """(J, 2) ndarray of float: vertices of degree 3 or more."""
    return graph.nodes[graph.degree >= 3] if len(graph.nodes) else np.zeros((0, 2))


@dataclass(frozen=True)
class JunctionMatch:
    """One-to-one matching of derived junctions with reference junctions.

    Attributes
    ----------
    reference, derived : int
        Junction counts.
    matched : int
        Pairs closer than the tolerance.
    mean_distance_m : float or None
        Mean distance of the matched pairs.
    tolerance_m : float
    pairs : tuple of (int, int)
        Indexes (reference, derived) into the junction arrays, sorted.
    """

    reference: int
    derived: int
    matched: int
    mean_distance_m: float | None
    tolerance_m: float
    pairs: tuple[tuple[int, int], ...] = ()

    @property
    def recall(self) -> float | None:
        """Matched over reference junctions; None without reference junctions."""
        return self.matched / self.reference if self.reference else None

    @property
    def precision(self) -> float | None:
        """Matched over derived junctions; None without derived junctions."""
        return self.matched / self.derived if self.derived else None

    def to_dict(self) -> dict[str, Any]:
        """The report's ``junctions`` block."""
        return {"reference": self.reference, "derived": self.derived, "matched": self.matched,
                "recall": self.recall, "precision": self.precision,
                "mean_distance_m": self.mean_distance_m, "tolerance_m": self.tolerance_m}


def _assign(dist: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Most pairs within `tol`, then least total distance, of a dense candidate block."""
    big = (dist.shape[0] + dist.shape[1] + 1) * tol + 1.0  # one more match beats any distance
    cost = np.where(dist <= tol, dist, big)
    rows, cols = linear_sum_assignment(cost)
    ok = dist[rows, cols] <= tol
    return rows[ok], cols[ok]


def match_junctions(derived: np.ndarray, reference: np.ndarray, *,
                    tolerance_m: float = 8.0) -> JunctionMatch:
    """Match junction points one-to-one within a tolerance.

    Parameters
    ----------
    derived, reference : (M, 2) and (N, 2) ndarray of float
        Junction coordinates (:func:`junction_points`) in one metric CRS.
    tolerance_m : float
        Largest distance of a matched pair.

    Returns
    -------
    JunctionMatch

    Raises
    ------
    InvalidParameterError
        `tolerance_m` not positive and finite.
    """
    tol = check_tolerance(tolerance_m)
    derived = np.asarray(derived, dtype=float).reshape(-1, 2)
    reference = np.asarray(reference, dtype=float).reshape(-1, 2)
    n_r, n_d = len(reference), len(derived)
    pairs = np.zeros((0, 2), dtype=int)
    if n_r and n_d:
        cand = cKDTree(reference).sparse_distance_matrix(cKDTree(derived), tol, output_type="ndarray")
        if len(cand):  # (zero distances included, unlike a sparse matrix)
            pairs = _match_candidates(cand["i"], cand["j"], reference, derived, tol)
    dist = np.hypot(*(reference[pairs[:, 0]] - derived[pairs[:, 1]]).T) if len(pairs) else None
    return JunctionMatch(reference=n_r, derived=n_d, matched=len(pairs),
                         mean_distance_m=float(dist.mean()) if dist is not None else None,
                         tolerance_m=tol, pairs=tuple(sorted(map(tuple, pairs.tolist()))))


def _match_candidates(rows: np.ndarray, cols: np.ndarray, reference: np.ndarray,
                      derived: np.ndarray, tol: float) -> np.ndarray:
    """Solve each connected group of candidate pairs (reference `rows`, derived `cols`) alone."""
    n_r = len(reference)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols + n_r)), shape=(n_r + len(derived),) * 2)
    _, label = connected_components(graph, directed=False)
    lab = label[rows]
    order = np.argsort(lab, kind="stable")
    rows, cols = rows[order], cols[order]
    cuts = np.flatnonzero(np.diff(lab[order])) + 1
    out: list[np.ndarray] = []
    for r_grp, c_grp in zip(np.split(rows, cuts), np.split(cols, cuts), strict=True):
        if len(r_grp) == 1:  # the common case: one candidate, one match
            out.append(np.array([[r_grp[0], c_grp[0]]]))
            continue
        r_idx, d_idx = np.unique(r_grp), np.unique(c_grp)
        dist = np.hypot(reference[r_idx, None, 0] - derived[None, d_idx, 0],
                        reference[r_idx, None, 1] - derived[None, d_idx, 1])
        ri, di = _assign(dist, tol)
        out.append(np.column_stack([r_idx[ri], d_idx[di]]))
    return np.concatenate([o.astype(int).reshape(-1, 2) for o in out])
