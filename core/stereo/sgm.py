"""Dense matching costs and their semi-global aggregation along eight paths.

The dense model of the pair (Appendix 3 §4.8) starts from a cost volume
``C[y, x, k]``: the Hamming distance between the census transforms of the
left pixel and of its candidate conjugate at disparity ``dmin + k`` along
the epipolar line, normalised to 0–1 and averaged over 3 × 3. The wavelet
features serve the certified matches and the census the dense ones: census
costs give fewer bad disparities under the same aggregation.

The volume is aggregated along eight paths with Hirschmüller's recursion
``L(p, d) = C(p, d) + min(L(p−r, d), L(p−r, d±1) + P1, min_k L(p−r, k) + P2) − min_k L(p−r, k)``:
the "recursive matching inside the epipolar bands" of the paper, done by
dynamic programming instead of by recursion on sub-regions. Disparities
outside the range allowed by the certified matches of each band carry an
extra cost, so the search is confined between them.

References
----------
.. [1] SRI report, Appendix 3 §4.8 and Figure 18.
.. [2] H. Hirschmüller, "Stereo processing by semiglobal matching and mutual
       information", IEEE PAMI 30(2), 2008.
.. [3] R. Zabih, J. Woodfill, "Non-parametric local transforms for computing
       visual correspondence", ECCV 1994 (census).
"""

from __future__ import annotations

import cv2
import numpy as np

from delineate.core.stereo.geometry import Epipolar

__all__ = ["aggregate", "census", "cost_volume", "right_volume", "winner"]

#: Cost of a disparity outside the image or outside the allowed range.
OUT_OF_RANGE = 1.0


def census(grey: np.ndarray, radius: int = 3) -> np.ndarray:
    """Census transform: bit k says whether the k-th neighbour in the window is darker.

    Parameters
    ----------
    grey : (H, W) ndarray
    radius : int
        1–3; the window is ``(2r + 1)²`` less its centre (at most 48 bits).

    Returns
    -------
    (H, W) ndarray of uint64
    """
    g = np.asarray(grey, np.float32)
    h, w = g.shape
    pad = np.pad(g, radius, mode="edge")
    out = np.zeros((h, w), np.uint64)
    bit = 0
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dy == 0 and dx == 0:
                continue
            darker = pad[radius + dy:radius + dy + h, radius + dx:radius + dx + w] < g
            out |= darker.astype(np.uint64) << np.uint64(bit)
            bit += 1
    return out


def _conjugates(geom: Epipolar, d: int, *, reverse: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel of the other image at disparity d for every pixel: (rows, cols, inside).

    Columns beyond the other image are clamped to its edge (as SGBM's border
    replication does): such a pixel has no conjugate, and a replicated cost
    lets the smoothness term carry the surface into the strip instead of
    pushing it to the disparities that stay inside. The left–right check
    rejects those pixels afterwards.
    """
    h, w = geom.shape
    yy, xx = np.mgrid[:h, :w]
    cols = xx + d if reverse else xx - d
    if geom.rows:
        rows = yy
    else:
        rows = np.rint(geom.row_at(xx.ravel(), yy.ravel(), cols.ravel(), to_left=reverse)).reshape(h, w)
        rows = rows.astype(np.int64)
    inside = (rows >= 0) & (rows < h)
    return np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1), inside


def _shifted(a: np.ndarray, d: int) -> np.ndarray:
    """``a[:, clip(x − d)]`` for every column x: the other image of a rectified pair at disparity d."""
    w = a.shape[1]
    d = int(np.clip(d, -(w - 1), w - 1))
    if d == 0:
        return a
    out = np.empty_like(a)
    if d > 0:
        out[:, d:] = a[:, :w - d]
        out[:, :d] = a[:, :1]
    else:
        out[:, :w + d] = a[:, -d:]
        out[:, w + d:] = a[:, -1:]
    return out


def cost_volume(census_ref: np.ndarray, census_other: np.ndarray, geom: Epipolar, dmin: int, dmax: int, *,
                bits: int, reverse: bool = False, box: int = 3, colour_ref: np.ndarray | None = None,
                colour_other: np.ndarray | None = None, ad_weight: float = 0.0,
                ad_truncation: float = 20.0) -> np.ndarray:
    """(H, W, D) matching costs, reference image first: census Hamming (0–1) plus truncated AD.

    Parameters
    ----------
    census_ref, census_other : (H, W) ndarray of uint64
        Census of the reference image and of the other one.
    geom : Epipolar
        Where the conjugates lie.
    dmin, dmax : int
        Disparity range, ``x_left − x_right``.
    bits : int
        Bits per census (to normalise to 0–1).
    reverse : bool
        The right image is the reference (conjugates at x' + d).
    box : int
        Side of the averaging window.
    colour_ref, colour_other : (H, W) or (H, W, C) ndarray, optional
        Images for the absolute-difference term (AD-census, Mei et al. 2011):
        ``ad_weight × min(mean |ΔI| / ad_truncation, 1)`` is added, which
        sharpens the census at depth edges.
    ad_weight, ad_truncation : float
        Weight and truncation (grey levels) of that term.
    """
    h, w = census_ref.shape
    vol = np.empty((h, w, dmax - dmin + 1), np.float32)
    use_ad = ad_weight > 0 and colour_ref is not None and colour_other is not None
    if use_ad:
        ref = np.asarray(colour_ref, np.float32).reshape(h, w, -1)
        other = np.asarray(colour_other, np.float32).reshape(h, w, -1)
    for k, d in enumerate(range(dmin, dmax + 1)):
        if geom.rows:
            inside = None
            cen = _shifted(census_other, -d if reverse else d)
            col = _shifted(other, -d if reverse else d) if use_ad else None
        else:
            rows, cols, inside = _conjugates(geom, d, reverse=reverse)
            cen = census_other[rows, cols]
            col = other[rows, cols] if use_ad else None
        c = np.bitwise_count(census_ref ^ cen).astype(np.float32) / bits
        if col is not None:
            c += ad_weight * np.minimum(np.abs(ref - col).mean(axis=2) / ad_truncation, 1.0)
        if inside is not None:
            c[~inside] = OUT_OF_RANGE * (1.0 + ad_weight)
        vol[:, :, k] = c
    if box > 1:
        for k0 in range(0, vol.shape[2], 512):   # OpenCV filters at most 512 channels at once
            vol[:, :, k0:k0 + 512] = cv2.boxFilter(vol[:, :, k0:k0 + 512], -1, (box, box),
                                                   borderType=cv2.BORDER_REPLICATE).reshape(h, w, -1)
    return vol


def _step(prev: np.ndarray, cur: np.ndarray, p1: float, p2: float) -> np.ndarray:
    """One step of the path recursion for a line of pixels: prev, cur (n, D)."""
    m = prev.min(axis=1, keepdims=True)
    t = np.minimum(prev, m + p2)
    np.minimum(t[:, 1:], prev[:, :-1] + p1, out=t[:, 1:])
    np.minimum(t[:, :-1], prev[:, 1:] + p1, out=t[:, :-1])
    t -= m
    t += cur
    return t


def aggregate(cost: np.ndarray, p1: float, p2: float) -> np.ndarray:
    """Sum of the eight path costs (horizontal, vertical, diagonal, both ways).

    Parameters
    ----------
    cost : (H, W, D) ndarray of float32
    p1, p2 : float
        Penalties for a disparity change of 1 and of more.

    Returns
    -------
    (H, W, D) ndarray of float32
    """
    h, w, _ = cost.shape
    total = np.zeros_like(cost)
    for cols in (range(w), range(w - 1, -1, -1)):                  # along the rows
        prev = None
        for x in cols:
            prev = cost[:, x].copy() if prev is None else _step(prev, cost[:, x], p1, p2)
            total[:, x] += prev
    for shift in (0, 1, -1):                                        # down the columns and diagonals
        for rows in (range(h), range(h - 1, -1, -1)):
            prev = None
            for y in rows:
                if prev is None:
                    prev = cost[y].copy()
                else:
                    pp = prev if shift == 0 else np.roll(prev, shift, axis=0)
                    cur = _step(pp, cost[y], p1, p2)
                    if shift == 1:
                        cur[0] = cost[y, 0]
                    elif shift == -1:
                        cur[-1] = cost[y, -1]
                    prev = cur
                total[y] += prev
    return total


def winner(agg: np.ndarray, dmin: int) -> tuple[np.ndarray, np.ndarray]:
    """Winner-take-all disparity with parabola sub-pixel refinement, and the uniqueness margin.

    Returns
    -------
    disparity : (H, W) ndarray of float32
    margin : (H, W) ndarray of float32
        ``(second − best) / second``, the second best taken more than one
        disparity away from the winner (0: ambiguous, 1: unique).
    """
    nd = agg.shape[2]
    k = agg.argmin(axis=2)
    kc = np.clip(k, 1, max(nd - 2, 1))[..., None]
    c0 = np.take_along_axis(agg, np.clip(kc - 1, 0, nd - 1), 2)[..., 0]
    c1 = np.take_along_axis(agg, kc, 2)[..., 0]
    c2 = np.take_along_axis(agg, np.clip(kc + 1, 0, nd - 1), 2)[..., 0]
    den = c0 - 2 * c1 + c2
    off = np.where(den > 0, 0.5 * (c0 - c2) / np.maximum(den, 1e-9), 0.0)
    disp = np.where((k >= 1) & (k <= nd - 2), kc[..., 0] + np.clip(off, -0.5, 0.5), k) + dmin
    best = np.take_along_axis(agg, k[..., None], 2)[..., 0]
    masked = agg.copy()
    for o in (-1, 0, 1):
        np.put_along_axis(masked, np.clip(k + o, 0, nd - 1)[..., None], np.inf, 2)
    second = masked.min(axis=2) if nd > 3 else best + 1.0
    margin = np.where(np.isfinite(second), (second - best) / np.maximum(second, 1e-6), 1.0)
    return disp.astype(np.float32), np.clip(margin, 0, 1).astype(np.float32)


def right_volume(agg: np.ndarray, dmin: int) -> np.ndarray:
    """The right image's view of a rectified left volume: ``R[y, x', k] = agg[y, x' + d, k]``."""
    w, nd = agg.shape[1:]
    out = np.full_like(agg, np.inf)
    for k in range(nd):
        d = dmin + k
        if d >= 0:
            out[:, :w - d, k] = agg[:, d:, k]
        else:
            out[:, -d:, k] = agg[:, :w + d, k]
    return out
