"""APLS, the Average Path Length Similarity of SpaceNet 3 (Van Etten et al. 2018).

The buffer method counts length; APLS asks whether the network *routes*
like the reference. Both networks become graphs
(:func:`delineate.core.linework.build_line_graph`, then
:func:`delineate.core.evaluation.topology.contract_degree_two`, so that the result does
not depend on how the lines were split into features), and:

1. control points are placed on each graph: its vertices, plus points
   injected along every edge at most ``linestring_delta`` apart — none on an
   edge shorter than 0.75 δ, its midpoint on an edge up to δ, else
   ``ceil(L / δ) − 1`` points splitting it evenly (as the reference code's
   ``create_graph_midpoints``);
2. the ground truth's control points are snapped onto the proposal: each
   goes to the nearest point of the nearest edge when that is within
   ``max_snap_dist`` (a node is inserted there, or the existing vertex is
   used when the point falls on one); farther ones are *missing*;
3. for every pair (a, b) of ground-truth control points whose shortest path
   in the ground truth is at least ``min_path_length`` long, the penalty is
   ``min(1, |L_gt(a, b) − L_prop(a', b')| / L_gt(a, b))``, and 1 when a or b
   is missing or no path joins a' and b' in the proposal;
   ``C_gt→prop = 1 − mean(penalty)``;
4. the same with the roles exchanged gives ``C_prop→gt``, and
   ``APLS = 2 C₁ C₂ / (C₁ + C₂)`` (0 when either is 0).

Shortest paths are found with :func:`scipy.sparse.csgraph.dijkstra` from the
control points only. On large networks the control points of each side are
capped at ``max_control_nodes`` by a uniform random subsample with a fixed
seed (the reference code samples likewise, ``max_nodes=500``); the sample
depends on that side alone, so APLS stays symmetric in its arguments. A side
without a single evaluable pair scores 0 when the other side has pairs (the
reference code's convention), and APLS is undefined when neither has.

References
----------
.. [1] A. Van Etten, D. Lindenbaum, T. M. Bacastow, "SpaceNet: A Remote
   Sensing Dataset and Challenge Series", arXiv:1807.01232, 2018, §5 (APLS).
.. [2] CosmiQ Works, ``apls`` (``apls.py``: ``create_graph_midpoints``,
   ``insert_control_points``, ``path_sim_metric``, ``compute_apls_metric``),
   https://github.com/CosmiQ/apls — the reference implementation, which no
   longer installs on current Python; this is an independent implementation.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import shapely
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.lines import as_lines
from delineate.core.evaluation.topology import contract_degree_two
from delineate.core.linework import LineGraph, build_line_graph

__all__ = ["APLSDirection", "APLSParams", "APLSResult", "apls", "apls_from_graphs"]

#: A snapped point this close to an edge's end (metres) is that end's vertex.
_AT_VERTEX = 1e-9

#: Relative path-length differences below this are the round-off of snapping, not error.
_ROUND_OFF = 1e-9

#: Distance-matrix cells per Dijkstra batch (bounds memory: 8 bytes each).
_BATCH_CELLS = 10_000_000


@dataclass(frozen=True)
class APLSParams:
    """Parameters of APLS, with the SpaceNet 3 defaults.

    Attributes
    ----------
    max_snap_dist_m : float
        Largest distance at which a control point finds the other graph (4 m).
    linestring_delta_m : float
        Spacing of the control points injected along edges (50 m).
    min_path_length_m : float
        Shorter ground-truth paths are not evaluated (10 m).
    max_control_nodes : int
        Cap on the control points used per side (random subsample beyond).
    seed : int
        Seed of that subsample.
    graph_snap_m : float
        Snap tolerance of :func:`delineate.core.linework.build_line_graph` when the
        graphs are built from lines.
    """

    max_snap_dist_m: float = 4.0
    linestring_delta_m: float = 50.0
    min_path_length_m: float = 10.0
    max_control_nodes: int = 1500
    seed: int = 0
    graph_snap_m: float = 0.5

    def __post_init__(self) -> None:
        for name in ("max_snap_dist_m", "linestring_delta_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"{name} must be a positive number, got {value!r}")
        for name in ("min_path_length_m", "graph_snap_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"{name} must be >= 0, got {value!r}")
        if not (isinstance(self.max_control_nodes, int) and self.max_control_nodes >= 2):
            raise InvalidParameterError(
                f"max_control_nodes must be an integer >= 2, got {self.max_control_nodes!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters."""
        return asdict(self)


@dataclass(frozen=True)
class APLSDirection:
    """One direction of APLS: control points of a source graph snapped onto a target.

    Attributes
    ----------
    score : float or None
        ``1 − mean(penalty)``; None when no pair was evaluable.
    pairs : int
        Pairs of control points evaluated.
    control_points : int
        Control points of the source graph.
    used : int
        Of those, used (after the cap).
    snapped : int
        Of the used ones, those found within the snap distance on the target.
    """

    score: float | None
    pairs: int
    control_points: int
    used: int
    snapped: int


@dataclass(frozen=True)
class APLSResult:
    """APLS and its two directions.

    Attributes
    ----------
    apls : float or None
        Harmonic mean of the two directions; None when undefined.
    gt_onto_proposal, proposal_onto_gt : APLSDirection
    params : APLSParams
    notes : tuple of str
    """

    apls: float | None
    gt_onto_proposal: APLSDirection
    proposal_onto_gt: APLSDirection
    params: APLSParams
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The report's ``apls`` block."""
        g, p = self.gt_onto_proposal, self.proposal_onto_gt
        return {
            "apls": self.apls, "gt_onto_proposal": g.score, "proposal_onto_gt": p.score,
            "pairs": {"gt_onto_proposal": g.pairs, "proposal_onto_gt": p.pairs},
            "control_points": {
                "reference": {"total": g.control_points, "used": g.used, "snapped": g.snapped},
                "derived": {"total": p.control_points, "used": p.used, "snapped": p.snapped}},
            "parameters": self.params.to_dict(),
        }


@dataclass(frozen=True, eq=False)
class _Net:
    """A contracted graph as arrays."""

    nodes: np.ndarray
    u: np.ndarray
    v: np.ndarray
    length: np.ndarray
    geoms: np.ndarray

    @classmethod
    def from_graph(cls, graph: LineGraph) -> _Net:
        g = contract_degree_two(graph)
        geoms = np.asarray([e.geometry for e in g.edges], dtype=object)
        return cls(np.asarray(g.nodes, dtype=float).reshape(-1, 2),
                   np.array([e.u for e in g.edges], dtype=int),
                   np.array([e.v for e in g.edges], dtype=int),
                   shapely.length(geoms) if len(geoms) else np.zeros(0), geoms)


def _control_points(net: _Net, delta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertices and injected points: (node or −1, edge or −1, distance along edge, xy)."""
    length = net.length
    count = np.where(length < 0.75 * delta, 0,
                     np.where(length <= delta, 1, np.ceil(length / delta).astype(int) - 1))
    parts = np.where(length <= delta, 2, count + 1)  # a midpoint splits the edge in 2
    edge = np.repeat(np.arange(len(length)), count)
    rank = np.arange(len(edge)) - np.repeat(np.cumsum(count) - count, count) + 1
    dist = length[edge] * rank / parts[edge]
    xy = shapely.get_coordinates(shapely.line_interpolate_point(net.geoms[edge], dist)) \
        if len(edge) else np.zeros((0, 2))
    n = len(net.nodes)
    return (np.concatenate([np.arange(n), np.full(len(edge), -1)]),
            np.concatenate([np.full(n, -1), edge]),
            np.concatenate([np.zeros(n), dist]),
            np.vstack([net.nodes, xy]))


def _with_points(net: _Net, node: np.ndarray, edge: np.ndarray,
                 dist: np.ndarray) -> tuple[csr_matrix, np.ndarray]:
    """The graph with nodes inserted at (edge, distance); returns it and each point's node id."""
    n = len(net.nodes)
    ids = node.copy()
    on = ids < 0
    d = dist[on]
    at_u = d <= _AT_VERTEX
    at_v = d >= net.length[edge[on]] - _AT_VERTEX
    mid = ~at_u & ~at_v
    sub = np.where(at_u, net.u[edge[on]], np.where(at_v, net.v[edge[on]], -1))
    keys, inverse = np.unique(np.column_stack([edge[on][mid], d[mid]]), axis=0, return_inverse=True)
    sub[mid] = n + inverse.ravel()
    ids[on] = sub
    # chain every edge through its inserted points: u → p1 → ... → pk → v
    k_edge, k_dist = keys[:, 0].astype(int), keys[:, 1]
    new = n + np.arange(len(keys))
    first = np.r_[True, k_edge[1:] != k_edge[:-1]] if len(keys) else np.zeros(0, bool)
    last = np.r_[k_edge[1:] != k_edge[:-1], True] if len(keys) else np.zeros(0, bool)
    prev_node = np.where(first, net.u[k_edge], np.r_[-1, new[:-1]])
    prev_dist = np.where(first, 0.0, np.r_[0.0, k_dist[:-1]])
    plain = np.ones(len(net.u), dtype=bool)
    plain[k_edge] = False
    a = np.concatenate([net.u[plain], prev_node, new[last]])
    b = np.concatenate([net.v[plain], new, net.v[k_edge[last]]])
    w = np.concatenate([net.length[plain], k_dist - prev_dist,
                        net.length[k_edge[last]] - k_dist[last]])
    return _csr(a, b, np.maximum(w, 1e-12), n + len(keys)), ids


def _csr(a: np.ndarray, b: np.ndarray, w: np.ndarray, n: int) -> csr_matrix:
    """Symmetric adjacency, the shortest of parallel edges kept, loops dropped."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keep = lo != hi
    lo, hi, w = lo[keep], hi[keep], w[keep]
    order = np.lexsort((w, hi, lo))
    lo, hi, w = lo[order], hi[order], w[order]
    first = np.r_[True, (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])] if len(lo) else np.zeros(0, bool)
    lo, hi, w = lo[first], hi[first], w[first]
    return coo_matrix((np.r_[w, w], (np.r_[lo, hi], np.r_[hi, lo])), shape=(n, n)).tocsr()


def _path_lengths(graph: csr_matrix, ids: np.ndarray) -> np.ndarray:
    """(k, k) shortest-path lengths between the nodes `ids` (inf: no path)."""
    uniq, inverse = np.unique(ids, return_inverse=True)
    out = np.empty((len(uniq), len(uniq)))
    batch = max(1, _BATCH_CELLS // max(graph.shape[0], 1))
    for lo in range(0, len(uniq), batch):
        rows = dijkstra(graph, directed=True, indices=uniq[lo:lo + batch])
        out[lo:lo + batch] = rows[:, uniq]
    inverse = inverse.ravel()
    return out[np.ix_(inverse, inverse)]


def _snap(net: _Net, xy: np.ndarray, max_dist: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest edge within `max_dist` of each point: (found, edge, distance along it)."""
    found = np.zeros(len(xy), dtype=bool)
    edge = np.full(len(xy), -1)
    dist = np.zeros(len(xy))
    if not len(net.geoms) or not len(xy):
        return found, edge, dist
    points = shapely.points(xy)
    (src, tgt), _ = shapely.STRtree(net.geoms).query_nearest(
        points, max_distance=max_dist, return_distance=True, all_matches=False)
    found[src], edge[src] = True, tgt
    dist[src] = shapely.line_locate_point(net.geoms[tgt], points[src])
    return found, edge, dist


def _direction(source: _Net, target: _Net, params: APLSParams) -> APLSDirection:
    """Snap `source`'s control points onto `target` and score their path lengths."""
    node, edge, dist, xy = _control_points(source, params.linestring_delta_m)
    total = len(xy)
    if total > params.max_control_nodes:
        rng = np.random.default_rng(params.seed)
        pick = np.sort(rng.choice(total, size=params.max_control_nodes, replace=False))
        node, edge, dist, xy = node[pick], edge[pick], dist[pick], xy[pick]
    k = len(xy)
    if k < 2:
        return APLSDirection(None, 0, total, k, 0)
    graph, ids = _with_points(source, node, edge, dist)
    l_src = _path_lengths(graph, ids)
    found, t_edge, t_dist = _snap(target, xy, params.max_snap_dist_m)
    l_tgt = np.full((k, k), np.inf)
    if found.any():
        t_graph, t_ids = _with_points(target, np.full(int(found.sum()), -1), t_edge[found],
                                      t_dist[found])
        l_tgt[np.ix_(found, found)] = _path_lengths(t_graph, t_ids)
    i, j = np.triu_indices(k, 1)
    l_gt = l_src[i, j]
    ok = np.isfinite(l_gt) & (l_gt >= params.min_path_length_m)
    i, j, l_gt = i[ok], j[ok], l_gt[ok]
    l_prop = l_tgt[i, j]
    missing = ~found[i] | ~found[j] | ~np.isfinite(l_prop)
    with np.errstate(invalid="ignore"):
        rel = np.abs(l_gt - l_prop) / l_gt
    rel[rel < _ROUND_OFF] = 0.0  # snapping a point onto an identical line is exact but for this
    penalty = np.where(missing, 1.0, np.minimum(1.0, rel))
    score = float(1.0 - penalty.mean()) if len(penalty) else None
    return APLSDirection(score, len(penalty), total, k, int(found.sum()))


def _combine(gt: APLSDirection, prop: APLSDirection, params: APLSParams) -> APLSResult:
    notes = []
    for side, d in (("reference", gt), ("derived", prop)):
        if d.used < d.control_points:
            notes.append(f"APLS: {d.used} of the {d.control_points} control points of the {side} "
                         f"network were used (uniform random subsample, seed {params.seed})")
    if gt.score is None and prop.score is None:
        notes.append("APLS is undefined: neither network has two control points joined by a path of "
                     f"at least {params.min_path_length_m:g} m")
        return APLSResult(None, gt, prop, params, tuple(notes))
    if gt.score is None or prop.score is None:
        side = "reference" if gt.score is None else "derived"
        notes.append(f"APLS is 0: the {side} network has no two control points joined by a path of "
                     f"at least {params.min_path_length_m:g} m")
        return APLSResult(0.0, gt, prop, params, tuple(notes))
    c1, c2 = gt.score, prop.score
    value = 0.0 if c1 <= 0 or c2 <= 0 else 2.0 * c1 * c2 / (c1 + c2)
    return APLSResult(value, gt, prop, params, tuple(notes))


def apls_from_graphs(proposal: LineGraph, ground_truth: LineGraph, *,
                     params: APLSParams | None = None) -> APLSResult:
    """APLS of a proposal graph against a ground-truth graph.

    Parameters
    ----------
    proposal, ground_truth : LineGraph
        Graphs in one metric CRS (as from :func:`delineate.core.linework.build_line_graph`;
        degree-2 vertices are contracted here).
    params : APLSParams, optional
        Defaults: SpaceNet 3 (4 m snap, 50 m control-point spacing, 10 m
        shortest path, at most 1500 control points per side).

    Returns
    -------
    APLSResult

    References
    ----------
    .. [1] Van Etten, Lindenbaum, Bacastow 2018, §5; CosmiQ ``apls``.
    """
    params = params or APLSParams()
    gt, prop = _Net.from_graph(ground_truth), _Net.from_graph(proposal)
    return _combine(_direction(gt, prop, params), _direction(prop, gt, params), params)


def apls(proposal: Iterable[BaseGeometry], ground_truth: Iterable[BaseGeometry], *,
         params: APLSParams | None = None) -> APLSResult:
    """APLS of proposal lines against ground-truth lines.

    Parameters
    ----------
    proposal, ground_truth : iterable of shapely geometry
        Lines in one metric CRS; each set is noded into a graph with
        :func:`delineate.core.linework.build_line_graph` (``params.graph_snap_m``).
    params : APLSParams, optional
        See :func:`apls_from_graphs`.

    Returns
    -------
    APLSResult

    Raises
    ------
    InvalidParameterError
        Invalid `params`.
    """
    params = params or APLSParams()
    snap = params.graph_snap_m
    return apls_from_graphs(build_line_graph(list(as_lines(proposal)), snap_tolerance=snap),
                            build_line_graph(list(as_lines(ground_truth)), snap_tolerance=snap),
                            params=params)
