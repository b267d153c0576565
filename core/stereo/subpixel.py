"""Sub-pixel position of the right point of a match, by Lucas–Kanade on the grey levels.

The paper reports its matches at pixel precision. The uniqueness search
(:mod:`delineate.core.stereo.uniqueness`) finds q* on the pixel grid, and a parabola
through the descriptor distances of its neighbours is a poor interpolant:
the wavelet detail bands change several-fold within one pixel, so the
distance curve is neither a parabola nor a V, and the vertex locks onto
the grid.
We refine instead by Gauss–Newton on the grey-level difference over a
window around the match (Lucas & Kanade's translation model): along the
row for a rectified pair, in both directions for a given F. The step is
bounded to ``max_shift`` from q*, so the refinement can never move a match
by more than a fraction of a pixel, and a window without gradient keeps the
position it was given.

References
----------
.. [1] B. D. Lucas, T. Kanade, "An iterative image registration technique
       with an application to stereo vision", IJCAI 1981.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["refine_right"]


def _sample(img: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Bilinear samples of `img` at float positions (n, m), replicating the border."""
    mx, my = xs.astype(np.float32), ys.astype(np.float32)
    parts = [cv2.remap(img, mx[i:i + 16384], my[i:i + 16384], cv2.INTER_LINEAR,
                       borderMode=cv2.BORDER_REPLICATE).reshape(-1, xs.shape[1])
             for i in range(0, len(xs), 16384)]     # remap's maps are at most 32767 on a side
    return np.asarray(np.concatenate(parts), np.float64)


def refine_right(grey_left: np.ndarray, grey_right: np.ndarray, left: np.ndarray, right: np.ndarray, *,
                 rows: bool, radius: int = 4, iterations: int = 6, max_shift: float = 0.75) -> np.ndarray:
    """The right points of matches refined to sub-pixel.

    Parameters
    ----------
    grey_left, grey_right : (H, W) ndarray
        Brightness-matched grey images.
    left : (n, 2) ndarray
        Left points ``(x, y)``, pixels.
    right : (n, 2) ndarray
        Their conjugates on the pixel grid (the starting point).
    rows : bool
        Rectified pair: refine x only (the conjugate stays on the row).
    radius : int
        Half-size of the window.
    iterations : int
        Gauss–Newton steps.
    max_shift : float
        Largest move from the starting point, px (per coordinate).

    Returns
    -------
    (n, 2) ndarray of float
        The refined points; a point whose window has no gradient is returned as given.
    """
    q0 = np.asarray(right, float).reshape(-1, 2)
    if len(q0) == 0:
        return q0.copy()
    gl = np.asarray(grey_left, np.float32)
    gr = np.asarray(grey_right, np.float32)
    gx = cv2.Sobel(gr, cv2.CV_32F, 1, 0, ksize=3, scale=1 / 8)
    gy = cv2.Sobel(gr, cv2.CV_32F, 0, 1, ksize=3, scale=1 / 8)
    off = np.arange(-radius, radius + 1, dtype=float)
    oy, ox = (a.ravel() for a in np.meshgrid(off, off, indexing="ij"))
    p = np.asarray(left, float).reshape(-1, 2)
    template = _sample(gl, p[:, :1] + ox, p[:, 1:] + oy)               # (n, w²)
    template -= template.mean(axis=1, keepdims=True)
    q = q0.copy()
    for _ in range(iterations):
        xs, ys = q[:, :1] + ox, q[:, 1:] + oy
        img = _sample(gr, xs, ys)
        err = template - (img - img.mean(axis=1, keepdims=True))     # zero-mean: robust to brightness
        ix, iy = _sample(gx, xs, ys), _sample(gy, xs, ys)
        if rows:
            a = (ix * ix).sum(1)
            step = np.c_[np.where(a > 1e-3, (ix * err).sum(1) / np.maximum(a, 1e-3), 0.0), np.zeros(len(q))]
        else:
            step = _solve2(ix, iy, err)
        q = np.clip(q + step, q0 - max_shift, q0 + max_shift)
    return q


def _solve2(ix: np.ndarray, iy: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Per row, the least-squares translation of the 2 × 2 normal equations (0 where singular)."""
    a, b, c = (ix * ix).sum(1), (ix * iy).sum(1), (iy * iy).sum(1)
    u, v = (ix * err).sum(1), (iy * err).sum(1)
    det = a * c - b * b
    ok = det > 1e-6 * np.maximum(a + c, 1e-9) ** 2
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    return np.c_[(c * u - b * v) * inv, (a * v - b * u) * inv]
