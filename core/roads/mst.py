"""A bounded-distance Euclidean minimum spanning forest over the MASK points.

The SRI linear delineation assembles MASK points into dense segments with "a
modified MST algorithm with a bound on interpoint distance" that "can be made
to run in time proportional to the number of points being processed (because
the points are represented by bounded integer coordinates, their density is
not arbitrary)" (report Appendix 1 §4.2; §4.1.3 step 2).

We do exactly that with modern parts: candidate edges join each point to the
points within ``max_gap_px`` found by looking up a fixed set of grid offsets
in an index image (O(n · offsets), never a distance matrix), and
:func:`scipy.sparse.csgraph.minimum_spanning_tree` takes the forest of that
sparse graph (O(E log E)).

Where we go beyond the paper: the MASK carries each point's line direction
and polarity, so an edge between two points whose line directions both run
across the edge (two parallel lines a few pixels apart, a ladder of furrows)
is made dearer than one running along them (weight × (1 + ``direction_weight``
· (1 − |cos|))), and points of opposite polarity (a light line beside a dark
one, the two sides of an edge) are never joined. The forest then follows the
lines instead of bridging between them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from delineate.core.errors import InvalidInputError, InvalidParameterError

__all__ = ["MSTParams", "SpanningForest", "grid_offsets", "spanning_forest"]


@dataclass(frozen=True)
class MSTParams:
    """Parameters of the bounded spanning forest.

    Attributes
    ----------
    max_gap_px : float
        Points farther apart than this are never joined directly (the
        paper's bound on interpoint distance).
    direction_weight : float
        How much dearer an edge across the local line direction is than one
        along it (0 gives the plain Euclidean MST).
    """

    max_gap_px: float = 3.0
    direction_weight: float = 1.0

    def __post_init__(self) -> None:
        if not 1.0 <= self.max_gap_px <= 20.0:
            raise InvalidParameterError(f"max_gap_px must be in [1, 20], got {self.max_gap_px}")
        if self.direction_weight < 0:
            raise InvalidParameterError(f"direction_weight must be >= 0, got {self.direction_weight}")


@dataclass(frozen=True, eq=False)
class SpanningForest:
    """The minimum spanning forest of the MASK points.

    Attributes
    ----------
    points : (N, 2) ndarray of int
        (row, col) of every MASK point, in row-major order.
    edges : (E, 2) ndarray of int
        Point indexes joined by a forest edge (i < j).
    weights : (E,) ndarray of float
        The (direction-weighted) length of each edge.
    labels : (N,) ndarray of int
        Tree id of every point.
    n_trees : int
    """

    points: np.ndarray
    edges: np.ndarray
    weights: np.ndarray
    labels: np.ndarray
    n_trees: int

    def adjacency(self) -> sparse.csr_matrix:
        """(N, N) symmetric CSR matrix of the forest's edge weights."""
        n = len(self.points)
        i, j = self.edges.T if len(self.edges) else (np.zeros(0, int), np.zeros(0, int))
        m = sparse.coo_matrix((np.r_[self.weights, self.weights], (np.r_[i, j], np.r_[j, i])),
                              shape=(n, n))
        return m.tocsr()


def grid_offsets(max_gap_px: float) -> np.ndarray:
    """(K, 2) integer (drow, dcol) offsets within `max_gap_px`, one of each ± pair."""
    r = int(np.floor(max_gap_px))
    dr, dc = np.mgrid[0:r + 1, -r:r + 1]
    dr, dc = dr.ravel(), dc.ravel()
    half = (dr > 0) | ((dr == 0) & (dc > 0))
    near = dr**2 + dc**2 <= max_gap_px**2 + 1e-9
    return np.stack([dr[half & near], dc[half & near]], axis=1)


def spanning_forest(mask: np.ndarray, *, tangent: np.ndarray | None = None,
                    polarity: np.ndarray | None = None,
                    params: MSTParams | None = None) -> SpanningForest:
    """The bounded-distance minimum spanning forest of a binary mask's points.

    Parameters
    ----------
    mask : (H, W) ndarray of bool
        The MASK.
    tangent : (H, W) ndarray of float, optional
        Line direction per point in radians (from
        :class:`delineate.core.roads.line_mask.LineMask`); enables direction weighting.
    polarity : (H, W) ndarray of int, optional
        +1 / −1 per point; points of different polarity are not joined.
    params : MSTParams, optional

    Returns
    -------
    SpanningForest
        Trees over the points; a point with no neighbour within the bound
        is a tree of its own. The inputs are not modified.

    Raises
    ------
    InvalidInputError
        `mask` is not 2-D, or `tangent` / `polarity` have another shape.

    References
    ----------
    SRI report Appendix 1 §4.2 (bounded MST over integer coordinates).
    """
    p = params or MSTParams()
    m = np.asarray(mask, bool)
    if m.ndim != 2:
        raise InvalidInputError(f"mask must be 2-D, got shape {m.shape}")
    for name, arr in (("tangent", tangent), ("polarity", polarity)):
        if arr is not None and np.shape(arr) != m.shape:
            raise InvalidInputError(f"{name} {np.shape(arr)} does not match mask {m.shape}")
    rows, cols = np.nonzero(m)
    n = len(rows)
    points = np.stack([rows, cols], axis=1)
    if n == 0:
        return SpanningForest(points, np.zeros((0, 2), int), np.zeros(0), np.zeros(0, int), 0)
    i_all, j_all, w_all = _candidate_edges(m, rows, cols, tangent, polarity, p)
    graph = sparse.coo_matrix((w_all, (i_all, j_all)), shape=(n, n)).tocsr()
    tree = csgraph.minimum_spanning_tree(graph).tocoo()
    edges = np.stack([np.minimum(tree.row, tree.col), np.maximum(tree.row, tree.col)], axis=1)
    n_trees, labels = csgraph.connected_components(tree, directed=False)
    return SpanningForest(points, edges.astype(np.int64), tree.data.astype(float), labels, int(n_trees))


def _candidate_edges(m: np.ndarray, rows: np.ndarray, cols: np.ndarray, tangent: np.ndarray | None,
                     polarity: np.ndarray | None, p: MSTParams) -> tuple[np.ndarray, ...]:
    """All point pairs within the bound, with their weights, by grid-offset lookup."""
    h, w = m.shape
    index = np.full(m.shape, -1, dtype=np.int64)
    index[rows, cols] = np.arange(len(rows))
    theta = tangent[rows, cols] if tangent is not None else None
    pol = polarity[rows, cols] if polarity is not None else None
    out_i, out_j, out_w = [], [], []
    for dr, dc in grid_offsets(p.max_gap_px):
        r2, c2 = rows + dr, cols + dc
        inside = (r2 < h) & (c2 >= 0) & (c2 < w)
        src = np.flatnonzero(inside)
        dst = index[r2[inside], c2[inside]]
        hit = dst >= 0
        src, dst = src[hit], dst[hit]
        if pol is not None:
            same = pol[src] == pol[dst]
            src, dst = src[same], dst[same]
        length = float(np.hypot(dr, dc))
        weight = np.full(len(src), length)
        if theta is not None and p.direction_weight > 0:
            edge_dir = np.arctan2(dr, dc)
            along = np.abs(np.cos(theta[src] - edge_dir)) * np.abs(np.cos(theta[dst] - edge_dir))
            weight *= 1.0 + p.direction_weight * (1.0 - along)
        out_i.append(src)
        out_j.append(dst)
        out_w.append(weight)
    return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_w)
