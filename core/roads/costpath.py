"""Least-cost paths on a cost raster: the report's F* (Fischler, Tenenbaum & Wolf 1981).

F* finds the cheapest 8-connected path between two pixels of a cost array
by dynamic programming. We solve the same problem with Dijkstra's algorithm
(:func:`scipy.sparse.csgraph.dijkstra`) on the grid graph of a window around
the two pixels, with an edge cost of the mean of the two pixel costs times
the step length — which is what F*'s recurrence minimises.

Used by the network linker to ask whether "an acceptably dense path actually
exists" in the MASK between two segment ends (Appendix 2 §3), and by the
editing tools to trace a road between points a user clicks (Appendix 1 §7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from delineate.core.errors import InvalidInputError

__all__ = ["CostPath", "least_cost_path", "mask_cost"]

_STEPS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


@dataclass(frozen=True)
class CostPath:
    """A least-cost path.

    Attributes
    ----------
    rc : (n, 2) ndarray of int
        Pixels (row, col) from start to goal.
    cost : float
        Accumulated cost.
    length : float
        Path length in pixels.
    """

    rc: np.ndarray
    cost: float
    length: float


def mask_cost(mask: np.ndarray, *, off_mask: float = 8.0, near_mask: float = 2.5) -> np.ndarray:
    """A cost raster from a MASK: 1 on it, `near_mask` next to it, `off_mask` elsewhere."""
    from scipy import ndimage

    m = np.asarray(mask, bool)
    near = ndimage.binary_dilation(m, structure=np.ones((3, 3), bool))
    return np.where(m, 1.0, np.where(near, near_mask, off_mask)).astype(np.float64)


def least_cost_path(cost: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> CostPath | None:
    """The cheapest 8-connected path from `start` to `goal` through a cost array.

    Parameters
    ----------
    cost : (H, W) ndarray of float
        Positive cost per pixel (``inf`` or NaN: impassable).
    start, goal : (int, int)
        (row, col) inside the array.

    Returns
    -------
    CostPath or None
        None when the goal cannot be reached.

    Raises
    ------
    InvalidInputError
        Not a 2-D array, non-positive costs, or an end outside the array.
    """
    c = np.asarray(cost, dtype=np.float64)
    if c.ndim != 2:
        raise InvalidInputError(f"cost must be 2-D, got {c.shape}")
    h, w = c.shape
    for name, (r, col) in (("start", start), ("goal", goal)):
        if not (0 <= r < h and 0 <= col < w):
            raise InvalidInputError(f"{name} {(r, col)} is outside the {h}×{w} cost array")
    finite = np.isfinite(c)
    if np.any(c[finite] <= 0):
        raise InvalidInputError("costs must be positive")
    index = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc, step in _STEPS:
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = index[r0:r1, c0:c1]
        b = index[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        wgt = 0.5 * (c[r0:r1, c0:c1] + c[r0 + dr:r1 + dr, c0 + dc:c1 + dc]) * step
        ok = np.isfinite(wgt)
        rows.append(a[ok])
        cols.append(b[ok])
        weights.append(wgt[ok])
    graph = sparse.coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(h * w, h * w)).tocsr()
    s, g = int(index[start]), int(index[goal])
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    path = [g]
    while path[-1] != s:
        path.append(int(pred[path[-1]]))
    rc = np.column_stack(np.unravel_index(np.array(path[::-1]), (h, w)))
    length = float(np.hypot(*np.diff(rc, axis=0).T).sum()) if len(rc) > 1 else 0.0
    return CostPath(rc=rc, cost=float(dist[g]), length=length)
