"""Uniqueness: the ambiguity matrix A and the computed thresholds t1, t2 (Appendix 3 §4.2).

For a candidate pixel p of the left image (not homogeneous, on the candidate
lattice):

* steps 4–6: its descriptor is compared with every pixel of the band of
  ``2·s1 + 1`` epipolar lines in the right image (rows without F); the
  closest is its conjugate q* at distance d*;
* step 7: the threshold t2 — how dissimilar the conjugate's own
  neighbourhood is. The paper takes the maximum distance over the
  s2-neighbourhood of q*; with wavelet detail bands the distance grows
  several-fold within one pixel, so that maximum is larger than the
  distance to *some* far pixel for nearly every candidate (nothing
  passes). We take t2 = d* + λ·(g − d*) with g the median distance of the
  8 neighbours of q*: what the true conjugate may cost when it lies λ px
  off the pixel grid (λ = ``subpixel_tolerance``);
* step 8: any band pixel outside the s2-neighbourhood of q* closer than t2
  discards p; otherwise A(p) accumulates 1/d over those pixels;
* steps 9–10: the same in the first image — the descriptor of q* against
  the band of its epipolar line in the left image, around p, with t1 from
  p's neighbours — so ambiguity hidden by occlusion in one image is still
  seen in the other. This pass also gives the best left match of q*, which
  §4.3 step 6 (mutual consistency) needs.

Distances use the query's adaptive support weights (see
:mod:`delineate.core.stereo.features`). The rectified case computes each row's band
with two matrix products; a given F gathers each candidate's band.
``q_sub`` is a first sub-pixel estimate of the conjugate, the vertex of a
parabola through the squared distances of its horizontal (and vertical)
neighbours; :func:`delineate.core.stereo.run_stereo` reports the grey-level
refinement of :mod:`delineate.core.stereo.subpixel` instead, which is several times
more accurate.

References
----------
.. [1] SRI report, Appendix 3 §4.2 "Uniqueness evaluation", steps 1–10 and Figure 7.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from delineate.core.stereo.features import FeatureImage, descriptor_at, descriptor_rows, query_weights
from delineate.core.stereo.geometry import Epipolar

__all__ = ["BANDS", "Ambiguity", "ambiguity", "grouped_squares", "weighted_sq_distances"]

#: Channels per lattice sample of a descriptor, over which the support weight is constant.
BANDS = 7

#: The 8-neighbourhood, as (dr, dx).
_N8 = np.array([(dr, dx) for dr in (-1, 0, 1) for dx in (-1, 0, 1) if dr or dx])


@dataclass(frozen=True, eq=False)
class Ambiguity:
    """Result of the uniqueness evaluation, one entry per candidate.

    Attributes
    ----------
    xs, ys : (n,) ndarray of int
        Candidate pixels of the left image.
    qx, qy : (n,) ndarray of int
        Best match q* in the right band.
    q_sub : (n, 2) ndarray of float
        q* refined to sub-pixel ``(x, y)``.
    dstar : (n,) ndarray
        d(p, q*) with p's support weights.
    dstar_back : (n,) ndarray
        d(q*, p) with q*'s support weights.
    t1, t2 : (n,) ndarray
        Computed thresholds of steps 7 and 9.
    score : (n,) ndarray
        A(p); inf for a discarded (ambiguous) candidate.
    back_x, back_y : (n,) ndarray of int
        Best match of q* in the left band (for §4.3 step 6).
    """

    xs: np.ndarray
    ys: np.ndarray
    qx: np.ndarray
    qy: np.ndarray
    q_sub: np.ndarray
    dstar: np.ndarray
    dstar_back: np.ndarray
    t1: np.ndarray
    t2: np.ndarray
    score: np.ndarray
    back_x: np.ndarray
    back_y: np.ndarray

    @property
    def unambiguous(self) -> np.ndarray:
        """(n,) bool: candidates that passed steps 8 and 10."""
        return np.asarray(np.isfinite(self.score))


def weighted_sq_distances(P: np.ndarray, Wq: np.ndarray, Tt: np.ndarray, T2t: np.ndarray | None = None, *,
                          group: int = 1) -> np.ndarray:
    """(k, n) squared distances Σ_c w_c (p_c − t_c)² of k weighted queries to n targets.

    Parameters
    ----------
    P, Wq : (k, C) ndarray
        Query descriptors and their weights.
    Tt : (C, n) ndarray
        Targets, transposed (C-contiguous: BLAS is several times faster so).
    T2t : (C // group, n) ndarray, optional
        ``Tt * Tt`` summed over each group of channels, when the caller has it
        (:func:`grouped_squares`).
    group : int
        The weights are the same over each run of this many channels (the 7
        bands of one lattice sample of a descriptor): the Σ w t² term then
        takes C / group columns of the product instead of C.
    """
    T2t = grouped_squares(Tt, group) if T2t is None else T2t
    wp = Wq * P
    D = np.concatenate([Wq[:, ::group], -2.0 * wp], axis=1) @ np.concatenate([T2t, Tt], axis=0)
    D += (wp * P).sum(1)[:, None]
    np.maximum(D, 0.0, out=D)
    return np.asarray(D)


def grouped_squares(Tt: np.ndarray, group: int) -> np.ndarray:
    """(C // group, n) sums of ``Tt * Tt`` over each run of `group` channels of (C, n) `Tt`."""
    sq = Tt * Tt
    if group == 1:
        return sq
    return np.ascontiguousarray(sq.reshape(sq.shape[0] // group, group, -1).sum(axis=1))


def _inside(shape: tuple[int, int], border: int) -> np.ndarray:
    h, w = shape
    m = np.zeros(shape, bool)
    m[border:h - border, border:w - border] = True
    return m


def _band_volume(query: FeatureImage, target: FeatureImage, xs: np.ndarray, ys: np.ndarray,
                 rows: np.ndarray | int, inside: np.ndarray, s1: int) -> np.ndarray:
    """(k, 2·s1 + 1, W) distances from the queries to their band pixels (inf outside `inside`).

    `rows` is the first image row of a straight band shared by all queries
    (the rectified case), or the (k, R, W) rows of each query's band (a
    given F): the queries, neighbours on one image row, then share the union
    of their bands, which for a distant epipole is hardly taller than one
    band. Either way the distances are one matrix product.
    """
    h, w = target.shape
    nr = 2 * s1 + 1
    P = descriptor_at(query, ys, xs)
    Wq = query_weights(query, ys, xs)
    k = len(P)
    if isinstance(rows, int):
        lo, hi = max(rows, 0), min(rows + nr, h)
        Tt = np.ascontiguousarray(descriptor_rows(target, lo, hi).reshape(-1, P.shape[1]).T)
        D = np.full((k, nr, w), np.inf, np.float32)
        if hi > lo:
            sub = np.sqrt(weighted_sq_distances(P, Wq, Tt, group=BANDS).reshape(k, hi - lo, w))
            D[:, lo - rows:hi - rows] = np.where(inside[lo:hi][None], sub, np.inf)
        return D
    # Curved bands (a given F): compare with the union of the group's bands once, then pick each band.
    top, bottom = rows[:, 0, :].min(axis=0), rows[:, -1, :].max(axis=0)      # (W,)
    heights = bottom - top + 1
    start = np.r_[0, np.cumsum(heights)[:-1]]
    cols_u = np.repeat(np.arange(w), heights)
    rows_u = np.repeat(top - start, heights) + np.arange(int(heights.sum()))
    ok_u = (rows_u >= 0) & (rows_u < h)
    rows_c = np.clip(rows_u, 0, h - 1)
    ok_u &= inside[rows_c, cols_u]
    Tt = np.ascontiguousarray(descriptor_at(target, rows_c, cols_u).T)
    Du = np.sqrt(weighted_sq_distances(P, Wq, Tt, group=BANDS))
    Du[:, ~ok_u] = np.inf
    idx = start[None, None, :] + rows - top[None, None, :]
    return np.asarray(Du[np.arange(k)[:, None, None], idx], np.float32)


def _gather(D: np.ndarray, r: np.ndarray, x: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, ...]:
    """Row/col index arrays of `offsets` around (r, x) per query, clipped to the band."""
    k, nr, w = D.shape
    rr = np.clip(r[:, None] + offsets[None, :, 0], 0, nr - 1)
    xx = np.clip(x[:, None] + offsets[None, :, 1], 0, w - 1)
    return np.arange(k)[:, None], rr, xx


#: Offsets within the s2-neighbourhood, by s2.
_WINDOWS: dict[int, np.ndarray] = {}


def _window(s2: int) -> np.ndarray:
    if s2 not in _WINDOWS:
        _WINDOWS[s2] = np.array([(a, b) for a in range(-s2, s2 + 1) for b in range(-s2, s2 + 1)
                                 if a * a + b * b < s2 * s2])
    return _WINDOWS[s2]


def _around(D: np.ndarray, r: np.ndarray, x: np.ndarray, dref: np.ndarray, *, s2: int,
            lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Threshold t, far minimum and Σ 1/d over the band outside the s2-neighbourhood of (r, x).

    `D` is overwritten (the neighbourhood set to inf).
    """
    kk, rr, xx = _gather(D, r, x, _N8)
    nb = D[kk, rr, xx]
    g = np.median(np.where(np.isfinite(nb), nb, dref[:, None]), axis=1)
    t = dref + lam * np.maximum(g - dref, 0.0)
    kk, rr, xx = _gather(D, r, x, _window(s2))
    D[kk, rr, xx] = np.inf
    flat = D.reshape(len(D), -1)
    inv = np.reciprocal(np.maximum(flat, 1e-6)).sum(1)
    return t, flat.min(1), inv


def _subpixel(D: np.ndarray, r: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parabola vertex offsets (±0.5 px) of the distance around (r, x), along x and r."""
    k = np.arange(len(r))
    nr, w = D.shape[1:]

    def vertex(m: np.ndarray, c: np.ndarray, p: np.ndarray) -> np.ndarray:
        den = m - 2 * c + p
        with np.errstate(invalid="ignore", divide="ignore"):
            off = np.where(np.isfinite(den) & (den > 0), 0.5 * (m - p) / den, 0.0)
        return np.clip(np.nan_to_num(off), -0.5, 0.5)

    S = D.astype(np.float64) ** 2          # squared distances are parabolic about the minimum
    c = S[k, r, x]
    ox = vertex(S[k, r, np.clip(x - 1, 0, w - 1)], c, S[k, r, np.clip(x + 1, 0, w - 1)])
    oy = vertex(S[k, np.clip(r - 1, 0, nr - 1), x], c, S[k, np.clip(r + 1, 0, nr - 1), x])
    return ox, oy


def _groups(keys: np.ndarray, size: int) -> Iterator[np.ndarray]:
    """Indexes grouped by key (a row), in chunks of at most `size`."""
    order = np.argsort(keys, kind="stable")
    splits = np.flatnonzero(np.diff(keys[order])) + 1
    for grp in np.split(order, splits):
        for i in range(0, len(grp), size):
            yield grp[i:i + size]


def ambiguity(left: FeatureImage, right: FeatureImage, xs: np.ndarray, ys: np.ndarray, geom: Epipolar, *,
              s1: int, s2: int, lam: float, border: int) -> Ambiguity:
    """The ambiguity score A of each candidate, with its conjugate and thresholds (§4.2).

    Parameters
    ----------
    left, right : FeatureImage
        The pair's features.
    xs, ys : (n,) ndarray of int
        Candidate pixels of the left image.
    geom : Epipolar
        Where the bands lie.
    s1, s2 : int
        Band half-width and neighbourhood radius (step 3).
    lam : float
        Sub-pixel tolerance of the thresholds t1, t2.
    border : int
        Band pixels this close to the edge are not compared.

    Returns
    -------
    Ambiguity

    References
    ----------
    Appendix 3 §4.2 steps 1–10.
    """
    n = len(xs)
    inside = _inside(right.shape, border)
    qx, qy = np.zeros(n, np.int64), np.zeros(n, np.int64)
    q_sub, dstar = np.zeros((n, 2)), np.full(n, np.inf, np.float32)
    t2, m2, score = np.zeros(n, np.float32), np.zeros(n, np.float32), np.zeros(n)
    chunk = 256 if geom.rows else 32
    for idx in _groups(ys, chunk):                                   # steps 4–8
        rows = int(ys[idx[0]]) - s1 if geom.rows else geom.band_rows(xs[idx], ys[idx], s1)
        D = _band_volume(left, right, xs[idx], ys[idx], rows, inside, s1)
        k = np.arange(len(idx))
        r, x = np.divmod(D.reshape(len(idx), -1).argmin(1), D.shape[2])
        d0 = D[k, r, x]
        ox, oy = _subpixel(D, r, x)
        qx[idx], qy[idx] = x, (rows + r if isinstance(rows, int) else rows[k, r, x])
        q_sub[idx] = np.c_[x + ox, qy[idx] + oy]
        dstar[idx] = d0
        t2[idx], m2[idx], score[idx] = _around(D, r, x, d0, s2=s2, lam=lam)
    alive = np.flatnonzero(np.isfinite(dstar) & (m2 >= t2))              # step 8
    t1, m1, inv1, dback = (np.zeros(n, np.float32), np.zeros(n, np.float32), np.zeros(n),
                           np.full(n, np.inf, np.float32))
    bx, by = np.full(n, -10, np.int64), np.full(n, -10, np.int64)
    back = _left_pass(left, right, xs[alive], ys[alive], qx[alive], qy[alive], geom, s1=s1, s2=s2, lam=lam,
                      border=border)
    t1[alive], m1[alive], inv1[alive], dback[alive], bx[alive], by[alive] = back
    ambiguous = np.ones(n, bool)
    ambiguous[alive] = (m1[alive] < t1[alive]) | ~np.isfinite(dback[alive])   # step 10
    a = np.where(ambiguous, np.inf, score + inv1)
    return Ambiguity(xs, ys, qx, qy, q_sub, dstar, dback, t1, t2, a, bx, by)


def _left_pass(left: FeatureImage, right: FeatureImage, xs: np.ndarray, ys: np.ndarray, qx: np.ndarray,
               qy: np.ndarray, geom: Epipolar, *, s1: int, s2: int, lam: float,
               border: int) -> tuple[np.ndarray, ...]:
    """Steps 9–10 (and §4.3 step 6): q* against the band of its epipolar line in the left image."""
    n = len(xs)
    inside = _inside(left.shape, border)
    t1, m1, inv = np.zeros(n, np.float32), np.zeros(n, np.float32), np.zeros(n)
    dback = np.full(n, np.inf, np.float32)
    bx, by = np.zeros(n, np.int64), np.zeros(n, np.int64)
    chunk = 256 if geom.rows else 32
    for idx in _groups(qy, chunk):
        rows = int(qy[idx[0]]) - s1 if geom.rows else geom.band_rows(qx[idx], qy[idx], s1, to_left=True)
        D = _band_volume(right, left, qx[idx], qy[idx], rows, inside, s1)
        k = np.arange(len(idx))
        j = D.reshape(len(idx), -1).argmin(1)
        r, x = np.divmod(j, D.shape[2])
        top = rows if isinstance(rows, int) else rows[k, 0, xs[idx]]
        bx[idx], by[idx] = x, (rows + r if isinstance(rows, int) else rows[k, r, x])
        pr = ys[idx] - top                             # p in band coordinates
        inband = (pr >= 0) & (pr <= 2 * s1)
        pr = np.clip(pr, 0, 2 * s1)
        d0 = np.where(inband, D[k, pr, xs[idx]], np.inf)
        t1[idx], m1[idx], inv[idx] = _around(D, pr, xs[idx], d0, s2=s2, lam=lam)
        dback[idx] = d0
    return t1, m1, inv, dback, bx, by
