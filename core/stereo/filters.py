"""The filters a conjugate pair must pass to be certified (Appendix 3 §4.4–4.7).

In order:

1. :func:`semantic_filter` — no match in sky or water (§4.4);
2. :func:`fundamental_filter` — the epipolar "rigidity" condition (§4.5):
   F from :func:`cv2.findFundamentalMat` (LMedS or RANSAC) on the
   surviving pairs when none was given, the given F otherwise;
3. :func:`occlusion_filter` — the chi-square test on the 16 × 16 block of
   intensity differences (§4.6): threshold it to about 50 % ones, count the
   ones in the 4 × 4 sub-blocks, reject when they are not uniform enough.
   Two departures: the differences are divided by
   ``1 + |∇I|/g`` so that a correct match on a strong edge (whose sampling
   differences concentrate on the edge) is not rejected — the paper's
   version rejects most *correct* textured matches — and differences
   below ``floor`` grey levels never count as ones, so a block that matches
   everywhere passes; Pearson's χ² is then compared with its 15-dof bound
   whatever the number of ones;
4. :func:`mahalanobis_filter` — per semantic label, the 7 × 7 covariance of
   the pairs' wavelet-feature differences and a χ²₇ cut at 1 − α (§4.7).
   The covariance is estimated once, the cut applied, and estimated again
   from the survivors (one robust re-weighting: the paper's point that
   wrong pairs must not contaminate the statistics);
5. :func:`consensus_filter` — not in the paper: the dense model (an
   independent, semi-global opinion on census costs) must agree within
   1 px and see no depth discontinuity or occlusion within a few pixels.
   Nearly every gross error the first four filters leave is
   a pixel on an occluding contour whose neighbourhood is homogeneous on the
   background side, where the edge it matches belongs to the foreground.

Each returns a boolean "keep" mask over the pairs it is given.

References
----------
.. [1] SRI report, Appendix 3 §4.4–4.7 and Figure 16.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.stats import chi2

from delineate.core.stereo.geometry import epipolar_distance
from delineate.core.stereo.overlay import UNMATCHABLE

__all__ = ["consensus_filter", "fundamental_filter", "mahalanobis_filter", "occlusion_filter",
           "semantic_filter"]


def semantic_filter(left_labels: np.ndarray, right_labels: np.ndarray, left: np.ndarray,
                    right: np.ndarray) -> np.ndarray:
    """Keep the pairs whose points are neither sky nor water in their image's overlay (§4.4).

    Parameters
    ----------
    left_labels, right_labels : (H, W) ndarray of uint8
        Scene sketches.
    left, right : (n, 2) ndarray
        Points ``(x, y)``.

    Returns
    -------
    (n,) ndarray of bool
    """
    def labels(img: np.ndarray, pts: np.ndarray) -> np.ndarray:
        h, w = img.shape
        x = np.clip(np.rint(pts[:, 0]).astype(int), 0, w - 1)
        y = np.clip(np.rint(pts[:, 1]).astype(int), 0, h - 1)
        return img[y, x]

    bad = np.isin(labels(left_labels, left), UNMATCHABLE) | np.isin(labels(right_labels, right), UNMATCHABLE)
    return np.asarray(~bad)


def fundamental_filter(left: np.ndarray, right: np.ndarray, *, F: np.ndarray | None, method: str,
                       tolerance: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Keep the pairs consistent with the epipolar geometry (§4.5).

    Parameters
    ----------
    left, right : (n, 2) ndarray
        Conjugate points.
    F : (3, 3) ndarray, optional
        A given fundamental matrix; estimated when None.
    method : {"lmeds", "ransac"}
        Robust estimator.
    tolerance : float
        Epipolar distance (px) for RANSAC and for a given F.

    Returns
    -------
    keep : (n,) ndarray of bool
    F : (3, 3) ndarray or None
        The matrix used (None when fewer than 8 pairs remain to estimate it;
        then every pair is kept).
    """
    n = len(left)
    if F is not None:
        return np.asarray(epipolar_distance(F, left, right) <= tolerance), F
    if n < 8:
        return np.ones(n, bool), None
    flag = cv2.FM_LMEDS if method == "lmeds" else cv2.FM_RANSAC
    est, mask = cv2.findFundamentalMat(left.astype(np.float64), right.astype(np.float64), flag,
                                       ransacReprojThreshold=tolerance, confidence=0.999)
    if est is None or mask is None or est.shape != (3, 3):
        return np.ones(n, bool), None
    keep = mask.ravel().astype(bool)
    if method == "lmeds":  # LMedS's own inlier band is loose: hold the pairs to the tolerance as well
        keep &= epipolar_distance(est, left, right) <= max(tolerance, 1.0)
    return keep, est / np.abs(est).max()


def occlusion_filter(grey_left: np.ndarray, grey_right: np.ndarray, left: np.ndarray, right: np.ndarray, *,
                     chi2_bound: float, floor: float, gradient: float) -> np.ndarray:
    """Keep the pairs whose 16 × 16 difference block looks uniformly random (§4.6).

    Parameters
    ----------
    grey_left, grey_right : (H, W) ndarray
        Brightness-matched grey images (grey levels).
    left, right : (n, 2) ndarray
        Conjugate points; the right ones are rounded to the pixel.
    chi2_bound : float
        Reject when Pearson's χ² of the ones over the 16 sub-blocks exceeds
        it (the paper's 0.15 at 50 % ones is 0.15 × 128 = 19.2).
    floor : float
        Differences at or below this never count as ones.
    gradient : float
        Differences are divided by ``1 + |∇I_left| / gradient``.

    Returns
    -------
    (n,) ndarray of bool
        Pairs too close to the border for a block are rejected.
    """
    h, w = grey_left.shape
    gl = grey_left.astype(np.float32)
    gx, gy = cv2.Sobel(gl, cv2.CV_32F, 1, 0), cv2.Sobel(gl, cv2.CV_32F, 0, 1)
    norm = 1.0 + np.sqrt(gx * gx + gy * gy) / (4.0 * gradient)
    p = np.rint(left).astype(int)
    q = np.rint(right).astype(int)
    inside = np.all((p >= 8) & (p < [w - 8, h - 8]) & (q >= 8) & (q < [w - 8, h - 8]), axis=1)
    keep = np.zeros(len(p), bool)
    idx = np.flatnonzero(inside)
    if len(idx) == 0:
        return keep
    off = np.arange(-8, 8)
    ya, xa = p[idx, 1, None, None] + off[None, :, None], p[idx, 0, None, None] + off[None, None, :]
    yb, xb = q[idx, 1, None, None] + off[None, :, None], q[idx, 0, None, None] + off[None, None, :]
    d = np.abs(gl[ya, xa] - grey_right[yb, xb]) / norm[ya, xa]                     # step 2
    level = np.maximum(np.median(d.reshape(len(idx), -1), axis=1), floor)
    ones = d > level[:, None, None]                                                 # about 50 % ones
    n = ones.sum(axis=(1, 2))
    counts = ones.reshape(-1, 4, 4, 4, 4).sum(axis=(2, 4))                         # step 3: 4 × 4 sub-blocks
    expected = np.maximum(n, 1) / 16.0
    stat = ((counts - expected[:, None, None]) ** 2).sum(axis=(1, 2)) / expected
    keep[idx] = (n < 16) | (stat <= chi2_bound)
    return keep


def mahalanobis_filter(delta: np.ndarray, labels: np.ndarray, *, alpha: float,
                       min_pairs: int = 21) -> tuple[np.ndarray, np.ndarray]:
    """Keep the pairs whose feature difference is typical of their semantic label (§4.7).

    Parameters
    ----------
    delta : (n, 7) ndarray
        Wavelet features of the left point minus those of the right point.
    labels : (n,) ndarray of int
        Semantic label of each pair.
    alpha : float
        The χ²₇ tail cut (0.02 in the paper).
    min_pairs : int
        A label with fewer pairs uses the covariance of all pairs.

    Returns
    -------
    keep : (n,) ndarray of bool
    d2 : (n,) ndarray
        Squared Mahalanobis distances (inf where no covariance could be formed).
    """
    n = len(delta)
    d2 = np.full(n, np.inf)
    if n < 8:
        return np.ones(n, bool), d2
    cut = float(chi2.ppf(1.0 - alpha, df=delta.shape[1]))
    pooled = _robust_d2(delta, cut)
    for lab in np.unique(labels):
        sel = labels == lab
        d2[sel] = _robust_d2(delta[sel], cut) if sel.sum() >= min_pairs else pooled[sel]
    return np.asarray(d2 <= cut), d2


def _robust_d2(delta: np.ndarray, cut: float) -> np.ndarray:
    """Squared distances under the second-moment matrix of the differences, re-estimated once."""
    keep = np.ones(len(delta), bool)
    d2 = np.zeros(len(delta))
    for _ in range(2):
        sub = delta[keep] if keep.sum() > delta.shape[1] else delta
        # the pairs' differences have zero mean (§4.7, "identically distributed")
        cov = sub.T @ sub / len(sub)
        cov += np.eye(cov.shape[0]) * (1e-6 * np.trace(cov) / cov.shape[0] + 1e-12)
        d2 = np.einsum("ij,jk,ik->i", delta, np.linalg.inv(cov), delta)
        keep = d2 <= cut
    return d2


def consensus_filter(disparity: np.ndarray, unstable: np.ndarray, left: np.ndarray, right: np.ndarray, *,
                     radius: int, tolerance: float) -> np.ndarray:
    """Keep the pairs the dense model confirms away from its discontinuities.

    Parameters
    ----------
    disparity : (H, W) ndarray
        The dense model's disparity along the epipolar line (x_left − x_right), NaN unknown.
    unstable : (H, W) ndarray of bool
        Depth discontinuities and occlusions of the dense model.
    left, right : (n, 2) ndarray
        Conjugate points.
    radius : int
        No unstable pixel may lie within this Chebyshev distance of the left point.
    tolerance : float
        Largest disagreement with the dense disparity, px.

    Returns
    -------
    (n,) ndarray of bool
    """
    h, w = disparity.shape
    x = np.clip(np.rint(left[:, 0]).astype(int), 0, w - 1)
    y = np.clip(np.rint(left[:, 1]).astype(int), 0, h - 1)
    near = unstable
    if radius > 0:
        near = cv2.dilate(unstable.astype(np.uint8), np.ones((2 * radius + 1, 2 * radius + 1), np.uint8)) > 0
    d = left[:, 0] - right[:, 0]
    dense = disparity[y, x]
    with np.errstate(invalid="ignore"):
        agree = np.abs(dense - d) <= tolerance
    return np.asarray(agree & ~near[y, x])
