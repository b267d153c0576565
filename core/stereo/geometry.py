"""Epipolar geometry of a pair: the rectified (row) case and a given fundamental matrix.

A left point ``x`` has its conjugate on the right epipolar line ``l' = F x``
and a right point ``x'`` on the left line ``l = Fᵀ x'``. Without F the pair
is taken as rectified, as the paper does for its ground-level pairs
("a band of 2·s1 rows", Appendix 3 §4.2): the lines are the image rows,
which is the special fundamental matrix :data:`RECTIFIED_F`.

Bands are addressed in *band coordinates* ``(r, x)``: column x of the image,
and r = 0 … 2·s1 the line offset from the epipolar line rounded to the pixel
grid, so that a band is always a (2·s1 + 1) × W block whatever the slope of
its line. Lines steeper than 45° are refused: rotate such a pair by 90°.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from delineate.core.errors import InvalidInputError

__all__ = ["RECTIFIED_F", "Epipolar", "epipolar_distance"]

#: F of a rectified pair: a left pixel (x, y) has its conjugate on row y.
RECTIFIED_F = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True, eq=False)
class Epipolar:
    """The geometry the matcher searches along.

    Attributes
    ----------
    F : (3, 3) ndarray
        Left points to right lines.
    shape : (int, int)
        ``(H, W)`` of both images.
    rows : bool
        True for the rectified geometry (lines are rows; the fast path).
    """

    F: np.ndarray
    shape: tuple[int, int]
    rows: bool

    @classmethod
    def rectified(cls, shape: tuple[int, int]) -> Epipolar:
        """The row geometry of a rectified pair."""
        return cls(RECTIFIED_F.copy(), shape, True)

    @classmethod
    def from_fundamental(cls, F: np.ndarray, shape: tuple[int, int]) -> Epipolar:
        """A given F; refused when some epipolar line is closer to vertical than horizontal.

        Raises
        ------
        InvalidInputError
            The matrix is degenerate or its lines are steeper than 45°.
        """
        F = np.asarray(F, dtype=float)
        scale = np.abs(F).max()
        if not np.all(np.isfinite(F)) or scale == 0:
            raise InvalidInputError("the fundamental matrix is zero or not finite")
        F = F / scale
        h, w = shape
        corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1], [w / 2, h / 2]], float)
        for mat in (F, F.T):
            lines = np.c_[corners, np.ones(len(corners))] @ mat.T
            if np.any(np.abs(lines[:, 1]) <= np.abs(lines[:, 0])):
                raise InvalidInputError("the epipolar lines of this fundamental matrix are steeper than "
                                        "45°; rotate both images by 90° first")
        return cls(F, shape, False)

    def line_rows(self, x: np.ndarray, y: np.ndarray, *, to_left: bool = False) -> np.ndarray:
        """(n, W) row of the epipolar line of each point at every column of the other image.

        Parameters
        ----------
        x, y : (n,) ndarray
            Points of the left image (or of the right one with `to_left`).
        to_left : bool
            Lines in the left image of right points (``Fᵀ x'``).
        """
        mat = self.F.T if to_left else self.F
        pts = np.c_[np.asarray(x, float), np.asarray(y, float), np.ones(len(np.atleast_1d(x)))]
        a, b, c = (pts @ mat.T).T
        cols = np.arange(self.shape[1], dtype=float)
        return np.asarray(-(a[:, None] * cols[None, :] + c[:, None]) / b[:, None])

    def band_rows(self, x: np.ndarray, y: np.ndarray, s1: int, *, to_left: bool = False) -> np.ndarray:
        """(n, 2·s1 + 1, W) integer image row of each band pixel (may fall outside the image)."""
        if self.rows:
            base = np.broadcast_to(np.asarray(y, np.int64)[:, None], (len(np.atleast_1d(y)), self.shape[1]))
        else:
            base = np.rint(self.line_rows(x, y, to_left=to_left)).astype(np.int64)
        return base[:, None, :] + np.arange(-s1, s1 + 1)[None, :, None]

    def row_at(self, x: np.ndarray, y: np.ndarray, cols: np.ndarray, *, to_left: bool = False) -> np.ndarray:
        """Row of the epipolar line of each point (x, y) at the matching column ``cols``."""
        if self.rows:
            return np.asarray(y, float) + 0.0 * np.asarray(cols, float)
        mat = self.F.T if to_left else self.F
        pts = np.c_[np.asarray(x, float), np.asarray(y, float), np.ones(np.size(x))]
        a, b, c = (pts @ mat.T).T
        return np.asarray(-(a * np.asarray(cols, float) + c) / b)


def epipolar_distance(F: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Larger of the two point-to-line distances of each pair, in pixels.

    Parameters
    ----------
    F : (3, 3) ndarray
    left, right : (n, 2) ndarray
        Conjugate points ``(x, y)``.

    Returns
    -------
    (n,) ndarray
    """
    p = np.c_[left, np.ones(len(left))]
    q = np.c_[right, np.ones(len(right))]
    lr = p @ F.T  # lines in the right image
    ll = q @ F    # lines in the left image
    alg = np.abs((q * lr).sum(1))
    d_r = alg / np.maximum(np.hypot(lr[:, 0], lr[:, 1]), 1e-12)
    d_l = alg / np.maximum(np.hypot(ll[:, 0], ll[:, 1]), 1e-12)
    return np.asarray(np.maximum(d_r, d_l))
