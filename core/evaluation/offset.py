"""How far matched centrelines sit from the reference: RMS, mean and 95th percentile offset.

The buffer method (:mod:`delineate.core.evaluation.buffer`) says which derived lines
are within the tolerance; this says how well they are placed. The matched
derived pieces are sampled at equal steps of about a metre and each sample's
distance to the nearest reference line is taken; the statistics weight every
sample by the length it stands for, so they are averages over matched length
(Wiedemann et al. 1998 report the RMS of this distance as the geometrical
accuracy of an extraction).

References
----------
.. [1] C. Wiedemann, C. Heipke, H. Mayer, O. Jamet, "Empirical evaluation of
   automatically extracted road axes", 1998, §3 (RMS difference).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.buffer import Coverage
from delineate.core.evaluation.lines import Segments

__all__ = ["OffsetStats", "centerline_offset"]


@dataclass(frozen=True)
class OffsetStats:
    """Distances from matched derived centrelines to the reference, in metres.

    Attributes
    ----------
    rms, mean, p95, max : float or None
        Length-weighted statistics; None when nothing is matched.
    samples : int
        Number of sample points.
    spacing_m : float
        Sampling step actually used (coarser than asked when the matched
        length would need more than ``max_samples`` points).
    matched_length_m : float
        Length sampled.
    """

    rms: float | None
    mean: float | None
    p95: float | None
    max: float | None
    samples: int
    spacing_m: float
    matched_length_m: float

    def to_dict(self) -> dict[str, Any]:
        """The report's ``centerline_offset_m`` block."""
        return {"rms": self.rms, "mean": self.mean, "p95": self.p95, "max": self.max,
                "samples": self.samples, "spacing_m": self.spacing_m,
                "matched_length_m": self.matched_length_m}


def _weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    k = int(np.searchsorted(cum, q * cum[-1], side="left"))
    return float(values[order][min(k, len(values) - 1)])


def _bounded_distances(xy: np.ndarray, reference: np.ndarray, bound: float) -> np.ndarray:
    """Distance from each point to the nearest reference segment, capped at `bound`.

    The segments whose envelopes come within `bound` of a point are found
    with an STRtree box query and measured in closed form, which is several
    times faster than a nearest-neighbour search per point.
    """
    segs = Segments.from_lines(reference)
    dist = np.full(len(xy), bound)
    if not len(segs):
        return dist
    tree = shapely.STRtree(segs.geometries())
    for lo in range(0, len(xy), 100_000):
        p = xy[lo:lo + 100_000]
        i, j = tree.query(shapely.box(p[:, 0] - bound, p[:, 1] - bound,
                                      p[:, 0] + bound, p[:, 1] + bound))
        a, ab = segs.a[j], segs.b[j] - segs.a[j]
        t = np.clip(np.einsum("ij,ij->i", p[i] - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
        d = np.hypot(*(p[i] - a - t[:, None] * ab).T)
        np.minimum.at(dist, i + lo, d)
    return dist


def centerline_offset(matched: Coverage, reference: np.ndarray, *, spacing_m: float = 1.0,
                      max_samples: int = 200_000, max_distance_m: float | None = None,
                      ) -> OffsetStats:
    """Offset statistics of the matched parts of the derived lines.

    Parameters
    ----------
    matched : Coverage
        The derived lines' coverage by the reference (``BufferMatch.derived``).
    reference : (M,) ndarray of shapely.LineString
        The reference lines, in the same CRS.
    spacing_m : float
        Sampling step along the matched pieces (each piece gets
        ``ceil(length / step)`` samples at the centres of equal parts).
    max_samples : int
        Upper bound on the number of samples; the step grows to respect it.
    max_distance_m : float, optional
        A bound on the offsets known beforehand (the buffer tolerance, for
        pieces matched by the buffer method): it limits the nearest-line
        search; samples with no reference line that near get this value.

    Returns
    -------
    OffsetStats

    Raises
    ------
    InvalidParameterError
        `spacing_m` not positive or `max_samples` below 1.
    """
    if not (np.isfinite(spacing_m) and spacing_m > 0) or max_samples < 1:
        raise InvalidParameterError(
            f"spacing_m must be > 0 and max_samples >= 1, got {spacing_m!r}, {max_samples!r}")
    span = matched.end - matched.start
    total = float(span.sum())
    step = max(float(spacing_m), total / max_samples)
    if total <= 0 or not len(reference):
        return OffsetStats(None, None, None, None, 0, step, total)
    count = np.maximum(np.ceil(span / step).astype(int), 1)
    piece = np.repeat(np.arange(len(span)), count)
    rank = np.arange(len(piece)) - np.repeat(np.cumsum(count) - count, count)
    weight = span[piece] / count[piece]
    where = matched.start[piece] + (rank + 0.5) * weight
    points = shapely.line_interpolate_point(matched.lines[matched.line[piece]], where)
    if max_distance_m is None:
        _, dist = shapely.STRtree(reference).query_nearest(points, return_distance=True,
                                                           all_matches=False)
    else:
        dist = _bounded_distances(shapely.get_coordinates(points), reference, float(max_distance_m))
    wsum = float(weight.sum())
    return OffsetStats(
        rms=float(np.sqrt((weight * dist**2).sum() / wsum)),
        mean=float((weight * dist).sum() / wsum),
        p95=_weighted_quantile(dist, weight, 0.95),
        max=float(dist.max()),
        samples=len(points),
        spacing_m=step,
        matched_length_m=total,
    )
