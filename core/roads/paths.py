"""RPATHS: parse each spanning tree into disjoint smooth paths.

The report's parsing process (Appendix 1 §4.2) "involves (1) finding a
primary path through the tree (typically a diameter path), (2) trimming back
branches with ragged ends, (3) pruning short branches, (4) partitioning the
remaining collection of branches into disjoint paths which are pair-wise
linked at the MST nodes according to geometric and (original-image)
intensity smoothness criterion". On their example 55,480 MASK points gave
340 RPATHS holding 21,255 points.

How we do it
------------
1. **Decompose** every tree into *branches*: maximal chains between
   terminal points (leaves and forks).
2. **Prune** leaf branches shorter than ``prune_px`` (``prune_rounds``
   times, decomposing again after each round, so a fringe of tiny twigs
   goes; a tree that is one simple path is never pruned away).
3. **Pair** branches at every fork by smoothness: for each two branch ends
   meeting there, the turn between their end tangents (measured over
   ``tangent_px`` of arc) and the difference of their image intensity; the
   smoothest pairs are joined first (greedy), and only if they turn less
   than ``max_turn_deg``. At a fork the through road pairs and the side road
   ends — which is also what makes the diameter path come out whole where
   it is smooth, so we do not extract it separately: the paper's primary
   path is the special case of a fork where one pair is clearly smoothest.
4. **Chain** the paired branches into paths, and **trim** ragged ends: a
   last stretch of ``trim_px`` that turns by more than ``trim_turn_deg``
   from the path's course is cut off.

All steps are whole-array operations (O(n) in the points): branches come
out of one depth-first traversal of the whole forest (a chain of degree-2
points is visited contiguously in preorder), pairs by mutual-best rounds
(the same matching as greedy-by-cost), paths out of a second traversal of
the branch-pairing graph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.roads.mst import SpanningForest
from delineate.core.roads.ragged import Polylines

__all__ = ["PathParams", "RPath", "parse_paths"]


@dataclass(frozen=True)
class PathParams:
    """Parameters of the tree parser (lengths in pixels of the LD resolution).

    Attributes
    ----------
    prune_px : float
        Leaf branches shorter than this are pruned (step 3 of the paper).
    prune_rounds : int
        How many times pruning is repeated.
    tangent_px : float
        Arc length over which a branch's direction at a fork is measured.
    max_turn_deg : float
        Two branches are joined through a fork only if they turn less.
    intensity_scale : float
        An intensity difference of this much costs as much as turning by
        `max_turn_deg` when pairing branches.
    trim_px, trim_turn_deg : float
        A path end of `trim_px` that turns by more than `trim_turn_deg`
        from the course before it is ragged and is cut off.
    min_length_px : float
        Shorter paths are dropped.
    """

    prune_px: float = 5.0
    prune_rounds: int = 2
    tangent_px: float = 6.0
    max_turn_deg: float = 50.0
    intensity_scale: float = 0.15
    trim_px: float = 4.0
    trim_turn_deg: float = 50.0
    min_length_px: float = 6.0

    def __post_init__(self) -> None:
        for name in ("prune_px", "tangent_px", "trim_px", "min_length_px", "intensity_scale"):
            if getattr(self, name) <= 0:
                raise InvalidParameterError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.max_turn_deg < 180 or not 0 < self.trim_turn_deg < 180:
            raise InvalidParameterError("turn limits must be in (0, 180) degrees")
        if self.prune_rounds < 0:
            raise InvalidParameterError(f"prune_rounds must be >= 0, got {self.prune_rounds}")


@dataclass(frozen=True, eq=False)
class RPath:
    """One path: an ordered run of MASK points.

    Attributes
    ----------
    nodes : (n,) ndarray of int
        Indexes into the forest's points, in path order.
    rc : (n, 2) ndarray of float
        Sub-pixel (row, col) of those points.
    """

    nodes: np.ndarray
    rc: np.ndarray

    @property
    def length_px(self) -> float:
        """Arc length in pixels."""
        return float(np.hypot(*np.diff(self.rc, axis=0).T).sum()) if len(self.rc) > 1 else 0.0


def _preorder(n: int, i: np.ndarray, j: np.ndarray, roots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Depth-first preorder of a forest (edges i–j over n nodes) from one root per tree.

    The roots hang off a spine of virtual nodes n, n+1, ... (virtual node k
    joined to root k and to virtual node k+1), which makes one traversal of
    the whole forest with every degree small (SciPy rescans a node's
    neighbours on each return to it, so one super-root holding every tree
    would cost O(trees²)). A chain of degree-2 nodes is visited
    contiguously. Returns the preorder of the real nodes and every real
    node's parent (≥ n for the roots).
    """
    t = len(roots)
    spine = n + np.arange(t)
    rows = np.r_[i, j, spine, roots, spine[:-1], spine[1:]]
    cols = np.r_[j, i, roots, spine, spine[1:], spine[:-1]]
    size = n + max(t, 1)
    adj = sparse.coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(size, size)).tocsr()
    if t == 0:
        return np.zeros(0, np.int64), np.full(n, -9999)
    order, pred = csgraph.depth_first_order(adj, n, directed=False, return_predecessors=True)
    return order[order < n], pred[:n]


def _roots(n: int, i: np.ndarray, j: np.ndarray, deg: np.ndarray) -> np.ndarray:
    """One node of degree ≤ 1 per tree (the lowest-numbered)."""
    adj = sparse.coo_matrix((np.ones(2 * len(i), np.int8), (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    ncomp, labels = csgraph.connected_components(adj.tocsr(), directed=False)
    roots = np.full(ncomp, -1)
    cand = np.flatnonzero(deg == 1)[::-1]
    roots[labels[cand]] = cand
    return roots[roots >= 0]


def _branches(edges: np.ndarray, n: int, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximal chains between terminals (degree ≠ 2) of the live forest, as ragged node arrays.

    Returns
    -------
    nodes : (M,) ndarray of int
    offsets : (B + 1,) ndarray of int
        Branch k is ``nodes[offsets[k]:offsets[k + 1]]``, from one terminal to the other.
    """
    e = edges[alive[edges[:, 0]] & alive[edges[:, 1]]]
    if not len(e):
        return np.zeros(0, np.int64), np.zeros(1, np.int64)
    i, j = e[:, 0], e[:, 1]
    deg = np.bincount(e.ravel(), minlength=n)
    roots = _roots(n, i, j, deg)
    order, pred = _preorder(n, i, j, roots)
    is_root = np.zeros(n, bool)
    is_root[roots] = True
    order = order[(deg[order] > 0) & ~is_root[order]]
    parent = pred[order]
    start = np.flatnonzero(deg[parent] != 2)  # a branch begins wherever the parent is a terminal
    nodes = np.insert(order, start, parent[start])
    offsets = np.r_[start + np.arange(len(start)), len(nodes)]
    return nodes, offsets


def _prune(edges: np.ndarray, n: int, rc: np.ndarray, p: PathParams) -> np.ndarray:
    """Alive mask after removing short leaf branches, round after round."""
    alive = np.ones(n, bool)
    for _ in range(p.prune_rounds):
        nodes, offsets = _branches(edges, n, alive)
        if len(offsets) < 2:
            break
        keep = alive[edges[:, 0]] & alive[edges[:, 1]]
        deg = np.bincount(edges[keep].ravel(), minlength=n)
        lines = Polylines(rc[nodes], offsets)
        d0, d1 = deg[nodes[offsets[:-1]]], deg[nodes[offsets[1:] - 1]]
        short = lines.lengths() < p.prune_px
        cut_start_side = short & (d0 == 1) & (d1 >= 3)  # leaf at the start: drop all but the last
        cut_end_side = short & (d1 == 1) & (d0 >= 3)
        if not (cut_start_side.any() or cut_end_side.any()):
            break
        lid = lines.line_of_point
        pos = np.arange(len(nodes)) - offsets[lid]
        size = lines.sizes[lid]
        doomed = (cut_start_side[lid] & (pos < size - 1)) | (cut_end_side[lid] & (pos > 0))
        alive[nodes[doomed]] = False
    return alive


def _end_vectors(lines: Polylines, values: np.ndarray | None, tangent_px: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction leaving each line's start and end (S, 2, 2) and mean intensity there (S, 2)."""
    s, starts = lines.global_arc()
    length = lines.lengths()
    first, last = lines.offsets[:-1], lines.offsets[1:] - 1
    far0 = np.clip(np.searchsorted(s, starts + np.minimum(tangent_px, length), side="left"), first, last)
    far1 = np.clip(np.searchsorted(s, starts + length - np.minimum(tangent_px, length), side="right") - 1,
                   first, last)
    pts = lines.points
    vec = np.stack([pts[far0] - pts[first], pts[far1] - pts[last]], axis=1)
    vec /= np.maximum(np.linalg.norm(vec, axis=2, keepdims=True), 1e-9)
    if values is None:
        return vec, np.zeros((len(lines), 2))
    lid = lines.line_of_point
    local = s - starts[lid]
    k = len(lines)
    out = []
    for near in (local <= 2 * tangent_px, local >= length[lid] - 2 * tangent_px):
        sums = np.bincount(lid, weights=np.where(near, values, 0.0), minlength=k)
        out.append(sums / np.maximum(np.bincount(lid, weights=near.astype(float), minlength=k), 1))
    return vec, np.stack(out, axis=1)


def _pairs(ends: np.ndarray, vec: np.ndarray, inten: np.ndarray, p: PathParams) -> np.ndarray:
    """Partner of every branch end (end e = 2k + side; −1 for none), smoothest pairs first.

    Parameters
    ----------
    ends : (2B,) ndarray of int
        The forest node at every branch end.
    """
    partner = np.full(len(ends), -1)
    order = np.argsort(ends, kind="stable")
    _, start = np.unique(ends[order], return_index=True)
    count = np.diff(np.r_[start, len(order)])
    # every pair of ends at the same fork, by a ragged arange
    pos = np.arange(len(order)) - np.repeat(start, count)
    after = np.repeat(count, count) - 1 - pos
    a_sorted = np.repeat(np.arange(len(order)), after)
    b_sorted = a_sorted + 1 + (np.arange(after.sum()) - np.repeat(np.r_[0, np.cumsum(after)][:-1], after))
    a, b = order[a_sorted], order[b_sorted]
    distinct = (a // 2) != (b // 2)
    a, b = a[distinct], b[distinct]
    if not len(a):
        return partner
    va, vb = vec[a // 2, a % 2], vec[b // 2, b % 2]
    turn = np.pi - np.arccos(np.clip((va * vb).sum(axis=1), -1, 1))
    max_turn = np.radians(p.max_turn_deg)
    cost = turn / max_turn + np.abs(inten[a // 2, a % 2] - inten[b // 2, b % 2]) / p.intensity_scale
    ok = turn < max_turn
    a, b, cost = a[ok], b[ok], cost[ok] + 1e-12 * np.arange(ok.sum())  # break ties by order
    # mutual-best rounds: the same matching as taking pairs in order of cost
    while len(a):
        best = np.full(len(ends), np.inf)
        np.minimum.at(best, a, cost)
        np.minimum.at(best, b, cost)
        take = (cost == best[a]) & (cost == best[b])
        if not take.any():
            break
        partner[a[take]], partner[b[take]] = b[take], a[take]
        free = (partner[a] < 0) & (partner[b] < 0)
        a, b, cost = a[free], b[free], cost[free]
    return partner


def _chains(n_branches: int, partner: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Branches in path order: (branch order, reversed flag, path start flag) arrays."""
    e = np.flatnonzero(partner >= 0)
    e = e[e < partner[e]]
    bi, bj = e // 2, partner[e] // 2
    deg = np.bincount(np.r_[bi, bj], minlength=n_branches)
    roots = _roots(n_branches, bi, bj, deg)
    isolated = np.flatnonzero(deg == 0)
    order, pred = _preorder(n_branches, bi, bj, np.r_[roots, isolated])
    parent = pred[order]
    is_start = parent >= n_branches
    # a branch is entered through the end joined to its parent; the first one leaves
    # through its joined end
    enter_end1 = (partner[2 * order + 1] >= 0) & (partner[2 * order + 1] // 2 == parent)
    start_rev = (partner[2 * order + 1] < 0) & (partner[2 * order] >= 0)
    reverse = np.where(is_start, start_rev, enter_end1)
    return order, reverse, is_start


def _assemble(nodes: np.ndarray, offsets: np.ndarray, order: np.ndarray, reverse: np.ndarray,
              is_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Node sequences of the paths (ragged), joined branches sharing their fork node once."""
    size = np.diff(offsets)[order]
    k = np.repeat(np.arange(len(order)), size)
    i = np.arange(size.sum()) - np.repeat(np.r_[0, np.cumsum(size)][:-1], size)
    local = np.where(reverse[k], size[k] - 1 - i, i)
    seq = nodes[offsets[order][k] + local]
    keep = (i > 0) | is_start[k]
    seq, k = seq[keep], k[keep]
    path_id = np.cumsum(is_start) - 1
    counts = np.bincount(path_id[k], minlength=int(is_start.sum()))
    return seq, np.r_[0, np.cumsum(counts)]


def _ragged_ends(lines: Polylines, p: PathParams) -> tuple[np.ndarray, np.ndarray]:
    """Points to cut from each line's start and end where the last `trim_px` turns away."""
    s, starts = lines.global_arc()
    length = lines.lengths()
    first, last = lines.offsets[:-1], lines.offsets[1:] - 1
    pts = lines.points
    cuts = []
    for side in (0, 1):
        if side == 0:
            cut = np.searchsorted(s, starts + p.trim_px, side="left")
            back = np.searchsorted(s, starts + 4 * p.trim_px, side="left")
            tip = first
        else:
            cut = np.searchsorted(s, starts + length - p.trim_px, side="right") - 1
            back = np.searchsorted(s, starts + length - 4 * p.trim_px, side="right") - 1
            tip = last
        cut, back = np.clip(cut, first, last), np.clip(back, first, last)
        v_end, v_run = pts[tip] - pts[cut], pts[cut] - pts[back]
        denom = np.linalg.norm(v_end, axis=1) * np.linalg.norm(v_run, axis=1)
        # both vectors point outwards, towards the tip
        cos = np.where(denom > 0, (v_end * v_run).sum(axis=1) / np.maximum(denom, 1e-12), 1.0)
        turn = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        ragged = (turn > p.trim_turn_deg) & (length >= 4 * p.trim_px) & (denom > 0)
        cuts.append(np.where(ragged, np.abs(cut - tip), 0))
    return cuts[0], cuts[1]


def parse_paths(forest: SpanningForest, *, rc: np.ndarray | None = None,
                intensity: np.ndarray | None = None,
                params: PathParams | None = None) -> list[RPath]:
    """Parse a spanning forest into RPATHS.

    Parameters
    ----------
    forest : SpanningForest
        From :func:`delineate.core.roads.mst.spanning_forest`.
    rc : (N, 2) ndarray of float, optional
        Sub-pixel (row, col) of the forest's points (default: the integer
        points themselves).
    intensity : (N,) ndarray of float, optional
        Image brightness at each point (for the intensity-smoothness part
        of pairing; same scale as ``params.intensity_scale``).
    params : PathParams, optional

    Returns
    -------
    list of RPath
        Disjoint paths (they may share a fork point), longest first.

    Raises
    ------
    InvalidInputError
        `rc` or `intensity` do not have one row per forest point.

    References
    ----------
    SRI report Appendix 1 §4.2, parsing steps (1)–(4).
    """
    p = params or PathParams()
    n = len(forest.points)
    pos = forest.points.astype(float) if rc is None else np.asarray(rc, float)
    if pos.shape != (n, 2):
        raise InvalidInputError(f"rc must be ({n}, 2), got {pos.shape}")
    if intensity is not None and np.shape(intensity) != (n,):
        raise InvalidInputError(f"intensity must be ({n},), got {np.shape(intensity)}")
    if n == 0 or not len(forest.edges):
        return []
    edges = forest.edges
    alive = _prune(edges, n, pos, p)
    nodes, offsets = _branches(edges, n, alive)
    if len(offsets) < 2:
        return []
    blines = Polylines(pos[nodes], offsets)
    values = None if intensity is None else np.asarray(intensity, float)[nodes]
    vec, inten = _end_vectors(blines, values, p.tangent_px)
    ends = np.stack([nodes[offsets[:-1]], nodes[offsets[1:] - 1]], axis=1).ravel()
    partner = _pairs(ends, vec, inten, p)
    seq, path_offsets = _assemble(nodes, offsets, *_chains(len(blines), partner))
    plines = Polylines(pos[seq], path_offsets)
    cut0, cut1 = _ragged_ends(plines, p)
    trimmed_lengths = plines.lengths()  # trimming only shortens; recomputed below for the survivors
    out = []
    for k in np.argsort(-trimmed_lengths, kind="stable"):
        a, b = path_offsets[k] + cut0[k], path_offsets[k + 1] - cut1[k]
        if b - a < 2:
            continue
        path = RPath(nodes=seq[a:b], rc=pos[seq[a:b]])
        if (cut0[k] or cut1[k]) and path.length_px < p.min_length_px:
            continue
        if trimmed_lengths[k] >= p.min_length_px:
            out.append(path)
    return out
