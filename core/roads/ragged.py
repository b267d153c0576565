"""Many polylines at once: a ragged array of points with per-line reductions.

The semantic filter measures tens of thousands of segs per tile; looping over
them in Python costs a millisecond each. A :class:`Polylines` holds all of
them as one ``(N, 2)`` array with offsets, and the measurements become a
handful of whole-array NumPy operations: grouped sums, means and medians,
arc-length sampling, splitting at given points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Polylines", "grouped_mean", "grouped_median"]

#: Arc length inserted between consecutive lines on the global arc axis, so
#: one ``np.interp`` samples every line without mixing neighbours.
_GAP = 16.0


@dataclass(frozen=True, eq=False)
class Polylines:
    """Concatenated polylines.

    Attributes
    ----------
    points : (N, 2) ndarray of float
        Every line's points, line after line.
    offsets : (S + 1,) ndarray of int
        Line k is ``points[offsets[k]:offsets[k + 1]]``.
    """

    points: np.ndarray
    offsets: np.ndarray

    @classmethod
    def from_list(cls, lines: Sequence[np.ndarray]) -> Polylines:
        """Pack a list of (n_k, 2) arrays."""
        sizes = np.array([len(a) for a in lines], dtype=np.int64)
        pts = np.concatenate(lines).astype(float) if len(lines) else np.zeros((0, 2))
        return cls(pts, np.r_[0, np.cumsum(sizes)])

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def to_list(self) -> list[np.ndarray]:
        """Unpack into a list of arrays (views)."""
        return [self.points[a:b] for a, b in zip(self.offsets[:-1], self.offsets[1:], strict=True)]

    @property
    def sizes(self) -> np.ndarray:
        """(S,) points per line."""
        return np.diff(self.offsets)

    @property
    def line_of_point(self) -> np.ndarray:
        """(N,) line index of every point."""
        return np.repeat(np.arange(len(self)), self.sizes)

    def steps(self) -> tuple[np.ndarray, np.ndarray]:
        """Steps between consecutive points of the same line: ((M, 2) vectors, (M,) line ids)."""
        d = np.diff(self.points, axis=0)
        lid = self.line_of_point
        same = lid[1:] == lid[:-1]
        return d[same], lid[1:][same]

    def lengths(self) -> np.ndarray:
        """(S,) arc length of every line."""
        d, lid = self.steps()
        return np.bincount(lid, weights=np.hypot(d[:, 0], d[:, 1]), minlength=len(self))

    def global_arc(self) -> tuple[np.ndarray, np.ndarray]:
        """Arc position of every point on one axis (lines separated by gaps), and each line's start."""
        d = np.diff(self.points, axis=0)
        step = np.hypot(d[:, 0], d[:, 1])
        lid = self.line_of_point
        step = np.where(lid[1:] == lid[:-1], step, _GAP)
        s = np.r_[0.0, np.cumsum(step)] if len(self.points) else np.zeros(0)
        starts = s[self.offsets[:-1]] if len(self) else np.zeros(0)
        return s, starts

    def sample(self, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points every `step` along every line, with unit normals and their line ids.

        Returns
        -------
        pts : (M, 2) ndarray
        normals : (M, 2) ndarray
            The tangent turned by 90° (row, col); tangents over ±`step` of arc.
        line : (M,) ndarray of int
        """
        s, starts = self.global_arc()
        lengths = self.lengths()
        counts = (np.floor(lengths / step) + 1).astype(np.int64)
        line = np.repeat(np.arange(len(self)), counts)
        first = np.r_[0, np.cumsum(counts)][:-1]
        k = np.arange(counts.sum()) - np.repeat(first, counts)
        at = starts[line] + step * k
        end = starts[line] + lengths[line]

        def interp(where: np.ndarray) -> np.ndarray:
            return np.column_stack([np.interp(where, s, self.points[:, 0]),
                                    np.interp(where, s, self.points[:, 1])])

        pts = interp(at)
        tangent = interp(np.minimum(at + step, end)) - interp(np.maximum(at - step, starts[line]))
        tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-9)[:, None]
        return pts, np.column_stack([tangent[:, 1], -tangent[:, 0]]), line

    def split(self, cut_points: np.ndarray) -> Polylines:
        """Cut lines at global point indexes (each cut point ends one piece and starts the next)."""
        if not len(cut_points):
            return self
        cuts = np.unique(cut_points)
        # a cut point is duplicated: it closes the piece before and opens the one after
        repeat = np.ones(len(self.points), np.int64)
        repeat[cuts] = 2
        pts = np.repeat(self.points, repeat, axis=0)
        new_index = np.r_[0, np.cumsum(repeat)][:-1]
        starts = new_index[self.offsets[:-1]]
        piece_starts = np.sort(np.r_[starts, new_index[cuts] + 1])
        return Polylines(pts, np.r_[piece_starts, len(pts)])


def grouped_median(values: np.ndarray, groups: np.ndarray, n_groups: int) -> np.ndarray:
    """Median of `values` per group, NaNs left out (NaN for a group with no value)."""
    keep = ~np.isnan(values)
    values, groups = values[keep], groups[keep]
    if not len(values):
        return np.full(n_groups, np.nan)
    # one float sort key (group + value scaled into [0, 1)) is much faster than lexsort
    lo, hi = float(values.min()), float(values.max())
    key = groups + (values - lo) * (0.999 / (hi - lo)) if hi > lo else groups.astype(float)
    order = np.argsort(key, kind="quicksort")
    v, g = values[order], groups[order]
    counts = np.bincount(g, minlength=n_groups)
    start = np.r_[0, np.cumsum(counts)][:-1]
    out = np.full(n_groups, np.nan)
    has = counts > 0
    lo = start[has] + (counts[has] - 1) // 2
    hi = start[has] + counts[has] // 2
    out[has] = 0.5 * (v[lo] + v[hi])
    return out


def grouped_mean(values: np.ndarray, groups: np.ndarray, n_groups: int) -> np.ndarray:
    """Mean of `values` per group (NaN for an empty group)."""
    counts = np.bincount(groups, minlength=n_groups)
    sums = np.bincount(groups, weights=values, minlength=n_groups)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
