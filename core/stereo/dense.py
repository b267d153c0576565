"""Dense modelling: disparity everywhere the scene allows it (Appendix 3 §4.8).

:func:`dense_model` matches every pixel semi-globally (:mod:`delineate.core.stereo.sgm`)
inside the disparity range that the matches of its epipolar band allow,
checks each left disparity against the right image's (left–right
consistency), and marks depth discontinuities and occlusions — the
*unstable* pixels the consensus filter keeps certified matches away from.

:func:`densify` then builds the disparity map:

1. the left–right consistent disparities, with the certified matches
   written in at their pixels;
2. recursive matching between anchors: a pixel still unknown is matched
   again with its search confined between the disparities of the nearest
   known pixels on its left and right along the epipolar line (the ordering
   constraint), accepted at a strict local minimum of the aggregated cost;
   twice, so the new matches narrow their neighbours' intervals;
3. interpolation guided by the scene sketch (§4.8): no depth in sky; a
   least-squares plane over the known disparities of each water region and
   its shore; elsewhere, along the rows inside one semantic region, the
   background (smaller) disparity of the two neighbours for a pixel left of
   a rise in disparity (an occlusion of the left view) and their linear
   interpolation otherwise; then without regard to the regions.

Each pixel's confidence ranks how it was obtained: certified 1, consistent
semi-global 0.5–0.9 (by its uniqueness margin), recursive 0.3,
interpolated 0.1, sky 0.

References
----------
.. [1] SRI report, Appendix 3 §4.8 "Dense-modeling/interpolation", Figures 17–18.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.io import StereoImage
from delineate.core.stereo.sgm import OUT_OF_RANGE, aggregate, census, cost_volume, right_volume, winner

__all__ = ["DenseModel", "dense_model", "densify", "disparity_range"]

SKY, WATER = 1, 2

#: Rows per epipolar band of the disparity-range constraint.
BAND_ROWS = 16

#: Regions of the semi-global map smaller than this are speckles.
SPECKLE_PX = 100


@dataclass(frozen=True, eq=False)
class DenseModel:
    """The semi-global model of a pair.

    Attributes
    ----------
    agg : (H, W, D) ndarray of float32
        Aggregated costs.
    dmin : int
        Disparity of index 0.
    disparity : (H, W) ndarray of float32
        Winner-take-all disparity (every pixel).
    consistent : (H, W) ndarray of bool
        Left–right consistent within 1 px.
    margin : (H, W) ndarray of float32
        Uniqueness margin of the winner.
    unstable : (H, W) ndarray of bool
        Not consistent, or a disparity step of more than 1 px to a 4-neighbour.
    """

    agg: np.ndarray
    dmin: int
    disparity: np.ndarray
    consistent: np.ndarray
    margin: np.ndarray
    unstable: np.ndarray


def disparity_range(left: np.ndarray, right: np.ndarray, shape: tuple[int, int], *,
                    margin: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """The global and per-band disparity ranges the matches allow.

    Parameters
    ----------
    left, right : (n, 2) ndarray
        Matches; disparity is ``x_left − x_right``.
    shape : (int, int)
        ``(H, W)``.
    margin : int
        Added at both ends (and 2× for bands).

    Returns
    -------
    dmin, dmax : int
        Global range (robust: 1st–99th percentile, widened by a tenth of the span).
    lo, hi : (H,) ndarray of float
        Per-row bounds from the matches of the row's band and its two
        neighbours (the global range where they are fewer than 5).
    """
    h, w = shape
    d = left[:, 0] - right[:, 0]
    if len(d) == 0:
        return 0, max(w // 4, 1), np.zeros(h), np.full(h, w // 4)
    q0, q1 = np.percentile(d, [1, 99]) if len(d) >= 20 else (d.min(), d.max())
    pad = margin + 0.1 * (q1 - q0)
    dmin, dmax = int(np.floor(q0 - pad)), int(np.ceil(q1 + pad))
    lo, hi = np.full(h, float(dmin)), np.full(h, float(dmax))
    band = (left[:, 1] // BAND_ROWS).astype(int)
    for b in range((h + BAND_ROWS - 1) // BAND_ROWS):
        sel = np.abs(band - b) <= 1
        if sel.sum() >= 5:
            rows = slice(b * BAND_ROWS, (b + 1) * BAND_ROWS)
            lo[rows] = max(dmin, d[sel].min() - 2 * pad)
            hi[rows] = min(dmax, d[sel].max() + 2 * pad)
    return dmin, dmax, lo, hi


def _confine(vol: np.ndarray, dmin: int, lo: np.ndarray, hi: np.ndarray) -> None:
    """Add the out-of-range cost to disparities outside each row's band range (in place).

    The right view's rows take the bounds of the same left rows: the pair is
    rectified or its epipolar lines are within 45° of the rows.
    """
    ds = dmin + np.arange(vol.shape[2])
    outside = (ds[None, :] < lo[:, None]) | (ds[None, :] > hi[:, None])   # (H, D)
    vol += OUT_OF_RANGE * outside[:, None, :].astype(np.float32)


def dense_model(left: StereoImage, right: StereoImage, geom: Epipolar, dmin: int, dmax: int,
                lo: np.ndarray, hi: np.ndarray, *, radius: int, p1: float, p2: float, ad_weight: float,
                ad_truncation: float) -> DenseModel:
    """Semi-global matching of every pixel with the left–right check.

    Parameters
    ----------
    left, right : StereoImage
        The brightness-matched pair.
    geom : Epipolar
        Rows, or a given F (then the right view is matched on its own).
    dmin, dmax : int
        Disparity range.
    lo, hi : (H,) ndarray
        Per-row bounds (:func:`disparity_range`).
    radius : int
        Census half-window.
    p1, p2 : float
        Smoothness penalties.
    ad_weight, ad_truncation : float
        The absolute-difference term of the costs (:func:`delineate.core.stereo.sgm.cost_volume`).

    Returns
    -------
    DenseModel
    """
    bits = (2 * radius + 1) ** 2 - 1
    cl, cr = census(left.grey, radius), census(right.grey, radius)
    kw: dict[str, Any] = {"bits": bits, "ad_weight": ad_weight, "ad_truncation": ad_truncation}
    vol = cost_volume(cl, cr, geom, dmin, dmax, colour_ref=left.picture, colour_other=right.picture, **kw)
    _confine(vol, dmin, lo, hi)
    agg = aggregate(vol, p1, p2)
    del vol
    disp, margin = winner(agg, dmin)
    if geom.rows:
        right_disp = (right_volume(agg, dmin).argmin(axis=2) + dmin).astype(np.float32)
    else:
        rvol = cost_volume(cr, cl, geom, dmin, dmax, reverse=True, colour_ref=right.picture,
                           colour_other=left.picture, **kw)
        _confine(rvol, dmin, lo, hi)
        right_disp, _ = winner(aggregate(rvol, p1, p2), dmin)
    consistent = _lr_check(disp, right_disp, geom) & ~_speckles(disp)
    step = np.zeros(disp.shape, bool)
    jump_x = np.abs(np.diff(disp, axis=1)) > 1.0
    jump_y = np.abs(np.diff(disp, axis=0)) > 1.0
    step[:, 1:] |= jump_x
    step[:, :-1] |= jump_x
    step[1:] |= jump_y
    step[:-1] |= jump_y
    return DenseModel(agg, dmin, disp, consistent, margin, step | ~consistent)


def _speckles(disp: np.ndarray, *, size: int = SPECKLE_PX, step: float = 1.0) -> np.ndarray:
    """Pixels of the small islands of the map: regions joined by steps ≤ `step` px holding < `size` px.

    Semi-global matching leaves thin streaks where no conjugate exists (the
    left border of a rectified pair, occlusions) that can pass the
    left–right check by chance; SGBM removes them the same way.
    """
    d16 = np.rint(np.clip(disp, -2000, 2000) * 16).astype(np.int16)
    marked = d16.copy()
    cv2.filterSpeckles(marked, -32768, size, int(step * 16))
    return np.asarray((marked == -32768) & (d16 != -32768))


def _lr_check(disp: np.ndarray, right_disp: np.ndarray, geom: Epipolar) -> np.ndarray:
    h, w = disp.shape
    yy, xx = np.mgrid[:h, :w]
    xr = np.rint(xx - disp).astype(np.int64)
    if geom.rows:
        yr = yy
    else:
        yr = np.rint(geom.row_at(xx.ravel(), yy.ravel(), (xx - disp).ravel())).reshape(h, w).astype(np.int64)
    inside = (xr >= 0) & (xr < w) & (yr >= 0) & (yr < h)
    back = right_disp[np.clip(yr, 0, h - 1), np.clip(xr, 0, w - 1)]
    return np.asarray(inside & (np.abs(back - disp) <= 1.0))


def _neighbours(known: np.ndarray, barrier: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Column of the nearest known pixel at or left of, and at or right of, each pixel (−1: none).

    `barrier` (H, W) int: segment ids; a neighbour must lie in the pixel's segment.
    """
    h, w = known.shape
    cols = np.broadcast_to(np.arange(w), (h, w))
    left = np.maximum.accumulate(np.where(known, cols, -1), axis=1)
    rev = np.maximum.accumulate(np.where(known[:, ::-1], cols, -1), axis=1)[:, ::-1]
    right = np.where(rev >= 0, w - 1 - rev, -1)
    if barrier is not None:
        rows = np.arange(h)[:, None]
        left = np.where((left >= 0) & (barrier[rows, np.maximum(left, 0)] == barrier), left, -1)
        right = np.where((right >= 0) & (barrier[rows, np.maximum(right, 0)] == barrier), right, -1)
    return left, right


def _recursive(model: DenseModel, disp: np.ndarray, known: np.ndarray, rounds: int = 2) -> np.ndarray:
    """Re-match unknown pixels between the known ones along each row (§4.8); returns the new ones."""
    added = np.zeros(known.shape, bool)
    nd = model.agg.shape[2]
    rows = np.arange(known.shape[0])[:, None]
    for _ in range(rounds):
        left, right = _neighbours(known)
        todo = ~known & (left >= 0) & (right >= 0)
        if not todo.any():
            break
        dl = disp[rows, np.maximum(left, 0)][todo]
        dr = disp[rows, np.maximum(right, 0)][todo]
        k_lo = np.floor(np.minimum(dl, dr) - 1 - model.dmin).astype(int)
        k_hi = np.ceil(np.maximum(dl, dr) + 1 - model.dmin).astype(int)
        cost = model.agg[todo]                                            # (m, D)
        ks = np.arange(nd)[None, :]
        masked = np.where((ks >= k_lo[:, None]) & (ks <= k_hi[:, None]), cost, np.inf)
        k = masked.argmin(axis=1)
        c = masked[np.arange(len(k)), k]
        below = masked[np.arange(len(k)), np.clip(k - 1, 0, nd - 1)]
        above = masked[np.arange(len(k)), np.clip(k + 1, 0, nd - 1)]
        ok = (k > k_lo) & (k < k_hi) & (c < below) & (c < above) & np.isfinite(c)
        ys, xs = np.nonzero(todo)
        disp[ys[ok], xs[ok]] = k[ok] + model.dmin
        known[ys[ok], xs[ok]] = True
        added[ys[ok], xs[ok]] = True
    return added


def _occlusions(disp: np.ndarray, known: np.ndarray, skip: np.ndarray) -> np.ndarray:
    """Fill the pixels hidden from the right view with the background disparity; returns them.

    An unknown run of a row whose known neighbour on the right has the larger
    disparity lies left of a foreground edge: the right camera cannot see
    it, so no matching can find it, and the surface behind (the left
    neighbour's disparity) continues under the foreground.
    """
    h = disp.shape[0]
    rows = np.arange(h)[:, None]
    left, right = _neighbours(known)
    dl = np.where(left >= 0, disp[rows, np.maximum(left, 0)], np.nan)
    dr = np.where(right >= 0, disp[rows, np.maximum(right, 0)], np.nan)
    with np.errstate(invalid="ignore"):
        hidden = ~known & ~skip & (dr > dl + 1.0)
    disp[hidden] = dl[hidden]
    known |= hidden
    return hidden


def _segments(labels: np.ndarray) -> np.ndarray:
    """(H, W) id of the run of equal labels each pixel belongs to, unique over the image."""
    change = np.ones(labels.shape, bool)
    change[:, 1:] = labels[:, 1:] != labels[:, :-1]
    return np.cumsum(change.ravel()).reshape(labels.shape)


def _fill_rows(disp: np.ndarray, known: np.ndarray, barrier: np.ndarray | None,
               skip: np.ndarray) -> np.ndarray:
    """Fill unknown pixels (not `skip`) along the rows from their known neighbours; returns them."""
    h, w = disp.shape
    rows = np.arange(h)[:, None]
    left, right = _neighbours(known, barrier)
    dl = np.where(left >= 0, disp[rows, np.maximum(left, 0)], np.nan)
    dr = np.where(right >= 0, disp[rows, np.maximum(right, 0)], np.nan)
    cols = np.arange(w)[None, :]
    t = np.where((left >= 0) & (right > left), (cols - left) / np.maximum(right - left, 1), 0.5)
    occluded = dr > dl + 1.0                          # left of a rise: hidden from the right view
    both = np.where(occluded | (np.abs(dr - dl) > 2.0), np.fmin(dl, dr), dl + t * (dr - dl))
    value = np.where(np.isnan(dl), dr, np.where(np.isnan(dr), dl, both))
    fill = ~known & ~skip & np.isfinite(value)
    disp[fill] = value[fill]
    known |= fill
    return fill


def _water_planes(disp: np.ndarray, known: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Least-squares planes over water regions and their shores; returns the filled mask."""
    filled = np.zeros(known.shape, bool)
    water = (labels == WATER).astype(np.uint8)
    n, comp = cv2.connectedComponents(water, connectivity=4)
    for c in range(1, n):
        region = comp == c
        shore = cv2.dilate(region.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        ys, xs = np.nonzero(shore & known)
        if len(ys) < 10:
            continue
        A = np.c_[xs, ys, np.ones(len(xs))]
        coef, *_ = np.linalg.lstsq(A, disp[ys, xs], rcond=None)
        res = np.abs(A @ coef - disp[ys, xs])
        good = res <= max(1.0, float(np.median(res)) * 2)
        coef, *_ = np.linalg.lstsq(A[good], disp[ys, xs][good], rcond=None)
        ry, rx = np.nonzero(region & ~known)
        disp[ry, rx] = np.c_[rx, ry, np.ones(len(rx))] @ coef
        filled[ry, rx] = True
    known |= filled
    return filled


def densify(model: DenseModel, labels: np.ndarray, left: np.ndarray, right: np.ndarray,
            *, semantic: bool) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """The disparity map and its per-pixel confidence (§4.8).

    Parameters
    ----------
    model : DenseModel
    labels : (H, W) ndarray of uint8
        Scene sketch of the left image.
    left, right : (n, 2) ndarray
        Certified matches.
    semantic : bool
        Use the scene sketch (sky: no depth; water: planes; regions bound the interpolation).

    Returns
    -------
    disparity : (H, W) ndarray of float32
        NaN where unknown (sky).
    confidence : (H, W) ndarray of float32
    counts : dict
        Pixels by origin: ``semi_global``, ``certified``, ``recursive``, ``water``, ``interpolated``.
    """
    h, w = labels.shape
    disp = np.where(model.consistent, model.disparity, np.nan).astype(np.float32)
    known = model.consistent.copy()
    conf = np.where(known, 0.5 + 0.4 * np.clip(model.margin / 0.5, 0, 1), 0.0).astype(np.float32)
    x = np.clip(np.rint(left[:, 0]).astype(int), 0, w - 1)
    y = np.clip(np.rint(left[:, 1]).astype(int), 0, h - 1)
    disp[y, x] = left[:, 0] - right[:, 0]
    known[y, x] = True
    conf[y, x] = 1.0
    sky = (labels == SKY) if semantic else np.zeros((h, w), bool)
    known &= ~sky
    counts = {"semi_global": int(model.consistent.sum()), "certified": len(left)}
    occluded = _occlusions(disp, known, sky)
    conf[occluded] = 0.1
    added = _recursive(model, disp, known)
    conf[added] = 0.3
    counts["recursive"] = int(added.sum())
    water = _water_planes(disp, known, labels) if semantic else np.zeros((h, w), bool)
    conf[water] = 0.1
    counts["water"] = int(water.sum())
    filled = _fill_rows(disp, known, _segments(labels) if semantic else None, sky)
    filled |= _fill_rows(disp, known, None, sky)
    conf[filled] = 0.1
    counts["interpolated"] = int(filled.sum() + occluded.sum())
    disp[sky] = np.nan
    conf[sky] = 0.0
    return disp, conf, counts
