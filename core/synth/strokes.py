"""Antialiased drawing of wide lines (roads, rivers) at any resolution, by exact distance.

For every pixel in a band around a line, the exact distance ``d`` from the
pixel centre to the polyline is computed (nearest vertices from a k-d tree,
then the exact distance to the segments next to them), and the pixel is
covered by the share of its footprint that falls within the line's width
``w``: the 1-D overlap of the band ``[−w/2, w/2]`` with the pixel's
projection across the line (a box of the pixel size for an axis-aligned
line, a trapezoid for an oblique one — which makes the coverage the exact
area share of a square pixel, so that coverages add up to the road's area
at any angle), widened by the stroke's softness. Roads narrower than a
pixel (a 4 m road at 8 m/px) get a partial coverage, and the drawn line's
profile is centred on the polyline, so the reference centreline is exactly
where the road is drawn.

Width, opacity and a tone factor vary along a stroke (vertex attributes,
interpolated along each segment): roads fade out, stretches lose contrast,
brightness drifts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

__all__ = ["StripWindow", "Stroke", "paint_strokes"]


@dataclass(frozen=True)
class StripWindow:
    """Where a strip of pixels lies in the world.

    Attributes
    ----------
    left : float
        Easting of the strip's left edge.
    top : float
        Northing of the strip's top edge.
    res : float
        Pixel size, metres.
    rows, cols : int
    """

    left: float
    top: float
    res: float
    rows: int
    cols: int

    def pixel(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Column and row of world points, OpenCV style (pixel centres at integers)."""
        return (np.asarray(x) - self.left) / self.res - 0.5, (self.top - np.asarray(y)) / self.res - 0.5

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Easting of the column centres and northing of the row centres."""
        xs = self.left + (np.arange(self.cols) + 0.5) * self.res
        ys = self.top - (np.arange(self.rows) + 0.5) * self.res
        return xs, ys


@dataclass(frozen=True, eq=False)
class Stroke:
    """A polyline drawn with a width, an opacity and colours.

    Attributes
    ----------
    xy : (N, 2) ndarray of float
        Vertices (world metres).
    width : (N,) ndarray of float
        Width at each vertex.
    alpha : (N,) ndarray of float
        Opacity at each vertex (0..1).
    shade : (N,) ndarray of float
        Tone factor at each vertex.
    edge, centre : (C,) ndarray of float
        Colour at the edges and on the centreline (a crowned profile in between).
    soft : float
        Extra footprint width, metres (soft edges).
    grain : float
        Amplitude of the per-pixel texture, as a fraction of the tone.
    butt : bool
        Square ends (cut exactly at the end vertices) instead of round ones.
    multiply : bool
        Darken what is below by the colour (as a factor) instead of covering it.
    """

    xy: np.ndarray
    width: np.ndarray
    alpha: np.ndarray
    shade: np.ndarray
    edge: np.ndarray
    centre: np.ndarray
    soft: float = 0.0
    grain: float = 0.0
    butt: bool = False
    multiply: bool = False
    tree: cKDTree = field(init=False, repr=False)
    reach: float = field(init=False, repr=False)
    ylim: tuple[float, float] = field(init=False, repr=False)
    seg_max: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "tree", cKDTree(self.xy))
        object.__setattr__(self, "reach", float(self.width.max()) / 2 + self.soft)
        object.__setattr__(self, "ylim", (float(self.xy[:, 1].min()), float(self.xy[:, 1].max())))
        seg = np.hypot(*np.diff(self.xy, axis=0).T) if len(self.xy) > 1 else np.zeros(1)
        object.__setattr__(self, "seg_max", float(seg.max()))


def _band(stroke: Stroke, win: StripWindow, half_px: float) -> np.ndarray:
    """Flat indexes of the strip's pixels within `half_px` of the stroke (a superset)."""
    top, bottom = win.top, win.top - win.rows * win.res
    margin = stroke.reach + 2 * win.res + stroke.seg_max
    sel = (stroke.xy[:, 1] >= bottom - margin) & (stroke.xy[:, 1] <= top + margin)
    sel[1:] |= sel[:-1].copy()
    sel[:-1] |= sel[1:].copy()
    if not sel.any():
        return np.zeros(0, np.int64)
    idx = np.flatnonzero(sel)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks + 1, [len(idx)]])
    thick = 2 * math.ceil(half_px) + 1
    pad = thick // 2 + 2
    found = []
    for a, b in zip(starts, stops, strict=True):
        run = stroke.xy[idx[a]:idx[b - 1] + 1]
        px, py = win.pixel(run[:, 0], run[:, 1])
        c0 = max(math.floor(px.min()) - pad, 0)
        c1 = min(math.ceil(px.max()) + pad, win.cols)
        r0 = max(math.floor(py.min()) - pad, 0)
        r1 = min(math.ceil(py.max()) + pad, win.rows)
        if c0 >= c1 or r0 >= r1:
            continue
        mask = np.zeros((r1 - r0, c1 - c0), np.uint8)
        pts = np.round(np.column_stack([px - c0, py - r0]) * 16.0).astype(np.int32)
        cv2.polylines(mask, [pts], False, 255, thick, cv2.LINE_8, 4)
        rr, cc = np.nonzero(mask)
        found.append((rr + r0) * win.cols + (cc + c0))
    if not found:
        return np.zeros(0, np.int64)
    return np.unique(np.concatenate(found))


def _nearest(stroke: Stroke, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                       np.ndarray, np.ndarray]:
    """Exact distance to the polyline.

    Returns the segment index, the parameter t in [0, 1] of the foot point on it,
    the distance, (butt strokes) the signed overshoot past the nearer end
    (−inf otherwise), and the segment's direction vector.
    """
    n = len(stroke.xy)
    k = min(3, n)
    _, near = stroke.tree.query(pts, k=k)
    near = near.reshape(len(pts), k)
    seg = np.clip(np.concatenate([near - 1, near], axis=1), 0, max(n - 2, 0))
    p0 = stroke.xy[seg]
    p1 = stroke.xy[np.minimum(seg + 1, n - 1)]
    d = p1 - p0
    dd = np.maximum(np.einsum("ijk,ijk->ij", d, d), 1e-18)
    rel = pts[:, None, :] - p0
    t_raw = np.einsum("ijk,ijk->ij", rel, d) / dd
    t = np.clip(t_raw, 0.0, 1.0)
    foot = p0 + t[..., None] * d
    dist2 = np.einsum("ijk,ijk->ij", pts[:, None, :] - foot, pts[:, None, :] - foot)
    best = np.argmin(dist2, axis=1)
    rows = np.arange(len(pts))
    s_best, t_best = seg[rows, best], t[rows, best]
    dist = np.sqrt(dist2[rows, best])
    over = np.full(len(pts), -np.inf)
    if stroke.butt:
        tr = t_raw[rows, best]
        seglen = np.sqrt(dd[rows, best])
        over = np.where(s_best == 0, -tr * seglen, over)
        over = np.where(s_best == n - 2, np.maximum(over, (tr - 1) * seglen), over)
        perp = np.abs(d[rows, best, 0] * rel[rows, best, 1] - d[rows, best, 1] * rel[rows, best, 0])
        dist = np.where(over > 0, perp / seglen, dist)
    return s_best, t_best, dist, over, d[rows, best]


def _cdf(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CDF of ``U(-a, a) + U(-b, b)`` (a trapezoid; needs ``a >= b > 0``)."""
    lo, mid = -(a + b), -(a - b)
    rise = (x - lo) ** 2 / (8.0 * a * b)
    flat = (x + a) / (2.0 * a)
    fall = 1.0 - (a + b - x) ** 2 / (8.0 * a * b)
    out = np.where(x <= mid, rise, np.where(x <= a - b, flat, fall))
    return np.clip(np.where(x <= lo, 0.0, np.where(x >= a + b, 1.0, out)), 0.0, 1.0)


def _footprint(direction: np.ndarray, res: float, soft: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-widths of a square pixel's projection across a line of this direction (+ softness)."""
    norm = np.maximum(np.hypot(direction[:, 0], direction[:, 1]), 1e-12)
    c, s = np.abs(direction[:, 0]) / norm, np.abs(direction[:, 1]) / norm
    big, small = np.maximum(c, s) * res / 2 + soft / 2, np.minimum(c, s) * res / 2
    return big, np.maximum(small, 1e-6 * res)


def _coverage(dist: np.ndarray, width: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Area of the pixel inside the band ``|d| <= w/2``, for the pixel's projected footprint."""
    return _cdf(width / 2 - dist, a, b) - _cdf(-width / 2 - dist, a, b)


def paint_strokes(img: np.ndarray, strokes: list[Stroke], win: StripWindow,
                  grain: np.ndarray) -> None:
    """Draw strokes, in order, over a strip of pixels (in place).

    Parameters
    ----------
    img : (C, H, W) ndarray of float32
        The strip; modified.
    strokes : list of Stroke
    win : StripWindow
        Where the strip lies.
    grain : (H, W) ndarray of float32
        Unit per-pixel texture, scaled by each stroke's ``grain``.
    """
    flat = img.reshape(img.shape[0], -1)
    gflat = grain.reshape(-1)
    top, bottom = win.top, win.top - win.rows * win.res
    for st in strokes:
        margin = st.reach + 2 * win.res
        if st.ylim[0] > top + margin or st.ylim[1] < bottom - margin:
            continue
        foot = win.res + st.soft
        idx = _band(st, win, (st.reach + foot) / win.res + 1.0)
        if not idx.size:
            continue
        r, c = np.divmod(idx, win.cols)
        pts = np.column_stack([win.left + (c + 0.5) * win.res, win.top - (r + 0.5) * win.res])
        seg, t, dist, over, direction = _nearest(st, pts)
        nxt = np.minimum(seg + 1, len(st.xy) - 1)
        width = st.width[seg] + t * (st.width[nxt] - st.width[seg])
        fa, fb = _footprint(direction, win.res, st.soft)
        alpha = _coverage(dist, width, fa, fb) * (st.alpha[seg] + t * (st.alpha[nxt] - st.alpha[seg]))
        if st.butt:  # the share of the footprint, along the line, before the end
            alpha *= _cdf(-np.maximum(over, -1e6), fa, fb)
        keep = alpha > 1e-4
        if not keep.any():
            continue
        idx, alpha, dist, width, seg, t, nxt = (v[keep] for v in (idx, alpha, dist, width, seg, t,
                                                                     nxt))
        shade = st.shade[seg] + t * (st.shade[nxt] - st.shade[seg])
        with np.errstate(divide="ignore", invalid="ignore"):
            crown = np.clip(1.0 - (2.0 * dist / np.maximum(width, 1e-6)) ** 2, 0.0, 1.0)
        colour = st.edge[:, None] + (st.centre - st.edge)[:, None] * crown[None, :]
        colour = colour * (shade * (1.0 + st.grain * gflat[idx]))[None, :]
        below = flat[:, idx]
        if st.multiply:
            flat[:, idx] = below * (1.0 - alpha + alpha * colour)
        else:
            flat[:, idx] = below + (colour - below) * alpha[None, :]
