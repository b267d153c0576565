"""Completeness, correctness and quality by the buffer method, with the TP, FP and FN pieces.

The buffer method (Wiedemann et al. 1998; SRI report, Appendix 1 §6.1)
matches two line networks by distance alone: a point of one network is
*matched* when it lies within the tolerance ``r`` of the other network. With
``R`` the reference and ``D`` the derived network:

- ``tp_reference`` — length of ``R`` within ``r`` of ``D`` (the reference
  "found" by the extraction);
- ``tp_derived`` — length of ``D`` within ``r`` of ``R``;
- ``fn = |R| − tp_reference``, ``fp = |D| − tp_derived``;
- completeness ``= tp_reference / |R|``, correctness ``= tp_derived / |D|``,
  quality ``= tp_derived / (|D| + fn)``.

The matched length is computed exactly, not through buffer polygons: the
set of points of a straight segment within ``r`` of another straight segment
is a single interval of the first (the other's buffer, a stadium, is
convex), found in closed form from the line/rectangle and line/disc
intersections. Candidate segment pairs come from an STRtree (``dwithin``),
so the work is proportional to the number of segment pairs that really are
within the tolerance, never to all pairs; the intervals of one line are
merged by a sweep. A matched interval therefore includes the round caps a
buffer of ``r`` has at the ends of the other network's lines.

References
----------
.. [1] C. Wiedemann, C. Heipke, H. Mayer, O. Jamet, "Empirical evaluation of
   automatically extracted road axes", in *Empirical Evaluation Techniques in
   Computer Vision*, IEEE Computer Society Press, 1998, pp. 172–187.
.. [2] SRI International, road-extraction report, Appendix 1 §6–6.1
   ("Evaluation Rationale and Metrics": TP, FP, FN within a tolerance,
   completeness = TP/(TP+FN), correctness = TP/(TP+FP)).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import InvalidParameterError
from delineate.core.evaluation.lines import Segments, as_lines, as_polygons, remove_regions
from delineate.core.vector import Feature

__all__ = [
    "BufferMatch",
    "BufferMetrics",
    "BufferPieces",
    "Coverage",
    "buffer_match",
    "buffer_metrics",
    "check_tolerance",
    "coverage",
    "tp_fp_fn_pieces",
]

#: Segment pairs handled per vectorized batch (bounds memory on big networks).
_CHUNK = 250_000

#: Douglas–Peucker tolerance applied to both networks before matching, in metres
#: (a micrometre): vertices that only resample a straight run, as densified lines
#: have by the thousand, are dropped so that such a line costs what its shape
#: costs; every vertex that shapes the line is kept.
SIMPLIFY_M = 1e-6


def check_tolerance(tolerance_m: float, name: str = "tolerance_m") -> float:
    """`tolerance_m` as a float, after refusing values that are not positive and finite.

    Raises
    ------
    InvalidParameterError
        Zero, negative, NaN, infinite or not a number.
    """
    try:
        value = float(tolerance_m)
    except (TypeError, ValueError) as err:
        raise InvalidParameterError(f"{name} must be a number of metres, got {tolerance_m!r}") from err
    if not (math.isfinite(value) and value > 0):
        raise InvalidParameterError(f"{name} must be a positive number of metres, got {tolerance_m!r}")
    return value


def _linear_interval(alpha: np.ndarray, beta: np.ndarray, low: np.ndarray | float,
                     high: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """The t with ``low <= alpha + beta t <= high`` as ``[lo, hi]`` (empty when lo > hi)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = 1.0 / beta
        t_low = (low - alpha) * inv
        t_high = (high - alpha) * inv
    lo, hi = np.minimum(t_low, t_high), np.maximum(t_low, t_high)
    flat = beta == 0
    if flat.any():  # the condition does not depend on t: all or nothing
        a = alpha[flat]
        inside = (a >= np.broadcast_to(low, alpha.shape)[flat]) & \
                 (a <= np.broadcast_to(high, alpha.shape)[flat])
        lo[flat] = np.where(inside, -np.inf, np.inf)
        hi[flat] = np.where(inside, np.inf, -np.inf)
    return lo, hi


def _disc_interval(fx: np.ndarray, fy: np.ndarray, ux: np.ndarray, uy: np.ndarray,
                   inv_uu: np.ndarray, r2: float) -> tuple[np.ndarray, np.ndarray]:
    """The t with ``|f + t u| <= r``: roots of ``t² + 2 (u·f / u·u) t + (|f|² − r²) / u·u``."""
    b = (ux * fx + uy * fy) * inv_uu
    c = (fx * fx + fy * fy - r2) * inv_uu
    disc = b * b - c
    ok = disc >= 0
    root = np.sqrt(np.where(ok, disc, 0.0))
    return np.where(ok, -b - root, np.inf), np.where(ok, -b + root, -np.inf)


def stadium_intervals(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray,
                      r: float) -> tuple[np.ndarray, np.ndarray]:
    """Where segments ``a→b`` come within `r` of segments ``c→d``, as parameters of ``a→b``.

    Parameters
    ----------
    a, b : (P, 2) ndarray of float
        The segments measured (non-degenerate).
    c, d : (P, 2) ndarray of float
        The segments they are compared with (may be degenerate).
    r : float
        Tolerance.

    Returns
    -------
    lo, hi : (P,) ndarray of float
        ``{t in [0, 1] : dist(a + t (b − a), [c, d]) <= r} = [lo, hi]``;
        ``lo > hi`` where the set is empty.

    Notes
    -----
    The buffer of ``[c, d]`` is the union of the rectangle
    ``{0 <= λ <= 1, |h| <= r}`` (λ the position along ``c→d``, h the signed
    distance from it, both linear in t) and the discs of radius `r` at `c`
    and `d`; being convex, its intersection with the line is one interval,
    the hull of the three intersections.
    """
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    cx, cy, dx, dy = c[:, 0], c[:, 1], d[:, 0], d[:, 1]
    ux, uy = bx - ax, by - ay
    inv_uu = 1.0 / (ux * ux + uy * uy)
    fx, fy = ax - cx, ay - cy
    lo_c, hi_c = _disc_interval(fx, fy, ux, uy, inv_uu, r * r)
    lo_d, hi_d = _disc_interval(ax - dx, ay - dy, ux, uy, inv_uu, r * r)
    wx, wy = dx - cx, dy - cy
    ww = wx * wx + wy * wy
    # λ(t) |w|² = f·w + t u·w in [0, |w|²];  h(t) |w| = f×w + t u×w in [−r|w|, r|w|]
    lo_1, hi_1 = _linear_interval(fx * wx + fy * wy, ux * wx + uy * wy, 0.0, ww)
    rw = r * np.sqrt(ww)
    lo_2, hi_2 = _linear_interval(fx * wy - fy * wx, ux * wy - uy * wx, -rw, rw)
    lo_r, hi_r = np.maximum(lo_1, lo_2), np.minimum(hi_1, hi_2)
    no_rect = (lo_r > hi_r) | (ww == 0)
    lo_r[no_rect], hi_r[no_rect] = np.inf, -np.inf
    lo = np.maximum(np.minimum(np.minimum(lo_c, lo_d), lo_r), 0.0)
    hi = np.minimum(np.maximum(np.maximum(hi_c, hi_d), hi_r), 1.0)
    return lo, hi


@dataclass(frozen=True, eq=False)
class Coverage:
    """The parts of each line within the tolerance of another network.

    Attributes
    ----------
    lines : (L,) ndarray of shapely.LineString
        The lines measured.
    line_length : (L,) ndarray of float
        Their lengths.
    line : (K,) ndarray of int
        Owner of each covered interval.
    start, end : (K,) ndarray of float
        Covered intervals, as distances along the owner; disjoint, sorted
        along each line.
    """

    lines: np.ndarray
    line_length: np.ndarray
    line: np.ndarray
    start: np.ndarray
    end: np.ndarray

    @property
    def total_length(self) -> float:
        """Length of all lines."""
        return float(self.line_length.sum())

    @property
    def covered_length(self) -> float:
        """Length within the tolerance."""
        return float((self.end - self.start).sum())

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """The covered and the uncovered pieces as geometry.

        Returns
        -------
        inside, outside : ndarray of shapely.LineString
            A line entirely covered (or not at all) is returned whole.
        """
        n = len(self.lines)
        first = np.searchsorted(self.line, np.arange(n + 1))
        inside: list[Any] = []
        outside: list[Any] = []
        for i in range(n):
            lo, hi = first[i], first[i + 1]
            starts, ends, total = self.start[lo:hi], self.end[lo:hi], self.line_length[i]
            if hi == lo:
                outside.append(self.lines[i])
            elif hi - lo == 1 and starts[0] <= 1e-9 and ends[0] >= total - 1e-9:
                inside.append(self.lines[i])
            else:
                _cut_line(self.lines[i], starts, ends, total, inside, outside)
        return np.asarray(inside, dtype=object), np.asarray(outside, dtype=object)


def _cut_line(line: shapely.LineString, starts: np.ndarray, ends: np.ndarray, total: float,
              inside: list[Any], outside: list[Any]) -> None:
    coords = shapely.get_coordinates(line)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(coords, axis=0).T))])
    along *= total / along[-1]  # the same scale as the intervals
    bounds = np.concatenate([[0.0], np.column_stack([starts, ends]).ravel(), [total]])
    for k in range(len(bounds) - 1):
        s, e = bounds[k], bounds[k + 1]
        if e - s > 1e-9:
            (inside if k % 2 else outside).append(_substring(coords, along, s, e))


def _substring(coords: np.ndarray, along: np.ndarray, s: float, e: float) -> shapely.LineString:
    def point(x: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(along, x, side="right") - 1, 0, len(along) - 2))
        span = along[k + 1] - along[k]
        t = (x - along[k]) / span if span > 0 else 1.0
        return (1.0 - t) * coords[k] + t * coords[k + 1]  # exact at t = 0 and t = 1

    inner = coords[np.searchsorted(along, s, side="right"):np.searchsorted(along, e, side="left")]
    return shapely.LineString(np.vstack([point(s), inner, point(e)]))


def _segment_pairs(mine: Segments, other: Segments, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Indexes (i in mine, j in other) of segment pairs whose envelopes come within `r`.

    An STRtree of the other segments is queried with each segment's envelope
    grown by `r`: a superset of the pairs within `r`, found much faster than
    with a distance predicate; the exact test is :func:`stadium_intervals`.
    """
    tree = shapely.STRtree(other.geometries())
    lo_xy, hi_xy = np.minimum(mine.a, mine.b) - r, np.maximum(mine.a, mine.b) + r
    found_i, found_j = [], []
    for lo in range(0, len(mine), _CHUNK):
        sl = slice(lo, lo + _CHUNK)
        boxes = shapely.box(lo_xy[sl, 0], lo_xy[sl, 1], hi_xy[sl, 0], hi_xy[sl, 1])
        i, j = tree.query(boxes)
        found_i.append(i + lo)
        found_j.append(j)
    return np.concatenate(found_i), np.concatenate(found_j)


def _union(owner: np.ndarray, start: np.ndarray, end: np.ndarray,
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge intervals per owner by a sweep (touching intervals merge)."""
    n = len(owner)
    pos = np.concatenate([start, end])
    who = np.concatenate([owner, owner])
    kind = np.concatenate([np.zeros(n, dtype=np.int8), np.ones(n, dtype=np.int8)])
    order = np.lexsort((kind, pos, who))  # by owner, position, starts before ends
    delta = np.where(kind[order] == 0, 1, -1)
    depth = np.cumsum(delta)  # every owner's events sum to zero: the sweep resets itself
    opens = order[(delta == 1) & (depth == 1)]
    closes = order[(delta == -1) & (depth == 0)]
    return who[opens], pos[opens], pos[closes]


def _simplified(lines: np.ndarray) -> np.ndarray:
    """`lines` without the vertices within :data:`SIMPLIFY_M` of a straight run.

    Douglas–Peucker also drops the turning point of a line that doubles back
    on itself along a straight run (0 → 1 → 0 → 1 would become 0 → 1, a third
    of its length); a line whose length the simplification changes by more
    than :data:`SIMPLIFY_M` is kept as it was.
    """
    if not len(lines):
        return lines
    with np.errstate(all="ignore"):  # GEOS reports degenerate segments as numpy warnings
        simple = shapely.simplify(lines, SIMPLIFY_M, preserve_topology=False)
    shortened = np.abs(shapely.length(simple) - shapely.length(lines)) > SIMPLIFY_M
    return np.where(shortened, lines, simple)


def coverage(lines: np.ndarray, other: np.ndarray, *, tolerance_m: float) -> Coverage:
    """The parts of `lines` within `tolerance_m` of `other`, exactly.

    Parameters
    ----------
    lines, other : (L,) and (M,) ndarray of shapely.LineString
        In one metric CRS (as from :func:`delineate.core.evaluation.lines.as_lines`).
    tolerance_m : float
        Distance within which a point of `lines` counts as matched.

    Returns
    -------
    Coverage
        Of `lines` after a 1 µm Douglas–Peucker simplification
        (:data:`SIMPLIFY_M`), which only drops vertices on straight runs.

    Raises
    ------
    InvalidParameterError
        `tolerance_m` not positive and finite.
    """
    r = check_tolerance(tolerance_m)
    # drop vertices within 1 µm of a straight run: densely sampled lines cost only their shape
    lines, other = _simplified(lines), _simplified(other)
    mine, theirs = Segments.from_lines(lines), Segments.from_lines(other)
    empty = np.zeros(0)
    if not len(mine) or not len(theirs):
        return Coverage(lines, mine.line_length, np.zeros(0, dtype=int), empty, empty)
    pi, pj = _segment_pairs(mine, theirs, r)
    owners, starts, ends = [], [], []
    for lo in range(0, len(pi), _CHUNK):
        i, j = pi[lo:lo + _CHUNK], pj[lo:lo + _CHUNK]
        t0, t1 = stadium_intervals(mine.a[i], mine.b[i], theirs.a[j], theirs.b[j], r)
        keep = t1 > t0
        i, t0, t1 = i[keep], t0[keep], t1[keep]
        # (1 − t) s0 + t s1 is exact at t = 0 and t = 1: intervals meet exactly at vertices
        starts.append((1.0 - t0) * mine.s0[i] + t0 * mine.s1[i])
        ends.append((1.0 - t1) * mine.s0[i] + t1 * mine.s1[i])
        owners.append(mine.line[i])
    if not owners:
        return Coverage(lines, mine.line_length, np.zeros(0, dtype=int), empty, empty)
    who, start, end = _union(np.concatenate(owners), np.concatenate(starts), np.concatenate(ends))
    return Coverage(lines, mine.line_length, who, start, end)


@dataclass(frozen=True)
class BufferMetrics:
    """Lengths and ratios of the buffer method (all lengths in metres).

    Attributes
    ----------
    tolerance_m : float
    reference_m, derived_m : float
        Total lengths ``|R|`` and ``|D|``.
    tp_reference_m : float
        Length of the reference within the tolerance of the derived lines.
    tp_derived_m : float
        Length of the derived lines within the tolerance of the reference.
    """

    tolerance_m: float
    reference_m: float
    derived_m: float
    tp_reference_m: float
    tp_derived_m: float

    @property
    def fn_m(self) -> float:
        """Reference length not found: ``|R| − tp_reference``."""
        return max(self.reference_m - self.tp_reference_m, 0.0)

    @property
    def fp_m(self) -> float:
        """Derived length not in the reference: ``|D| − tp_derived``."""
        return max(self.derived_m - self.tp_derived_m, 0.0)

    @property
    def completeness(self) -> float | None:
        """``tp_reference / |R|``; None without reference length."""
        return self.tp_reference_m / self.reference_m if self.reference_m > 0 else None

    @property
    def correctness(self) -> float | None:
        """``tp_derived / |D|``; None without derived length."""
        return self.tp_derived_m / self.derived_m if self.derived_m > 0 else None

    @property
    def quality(self) -> float | None:
        """``tp_derived / (|D| + fn)``; None when both sides are empty."""
        denom = self.derived_m + self.fn_m
        return self.tp_derived_m / denom if denom > 0 else None

    def notes(self) -> list[str]:
        """Why a ratio is undefined, if one is."""
        out = []
        if self.reference_m <= 0:
            out.append("completeness is undefined: the reference has no length to evaluate")
        if self.derived_m <= 0:
            out.append("correctness is undefined: the derived network has no length to evaluate")
        if self.derived_m + self.fn_m <= 0:
            out.append("quality is undefined: both networks are empty")
        return out

    def lengths_dict(self) -> dict[str, float]:
        """The lengths block of the report."""
        return {"reference": self.reference_m, "derived": self.derived_m,
                "tp_reference": self.tp_reference_m, "tp_derived": self.tp_derived_m,
                "fp": self.fp_m, "fn": self.fn_m}


@dataclass(frozen=True)
class BufferPieces:
    """The networks cut into matched and unmatched pieces.

    Attributes
    ----------
    tp : ndarray of shapely.LineString
        Derived pieces within the tolerance of the reference.
    fp : ndarray of shapely.LineString
        Derived pieces farther than the tolerance from it.
    fn : ndarray of shapely.LineString
        Reference pieces farther than the tolerance from the derived lines.
    tp_reference : ndarray of shapely.LineString
        Reference pieces within the tolerance of the derived lines.
    """

    tp: np.ndarray
    fp: np.ndarray
    fn: np.ndarray
    tp_reference: np.ndarray

    def features(self, *, include_reference_tp: bool = False) -> list[Feature]:
        """One Feature per piece: properties ``class`` (tp, fp, fn), ``side``, ``length_m``.

        Parameters
        ----------
        include_reference_tp : bool
            Also return the matched reference pieces (class ``tp``, side
            ``reference``); by default the tp pieces are the derived ones,
            so that tp + fp lengths add up to the derived length.
        """
        groups = [("tp", "derived", self.tp), ("fp", "derived", self.fp),
                  ("fn", "reference", self.fn)]
        if include_reference_tp:
            groups.append(("tp", "reference", self.tp_reference))
        return [Feature(g, {"class": cls, "side": side, "length_m": round(float(g.length), 3)})
                for cls, side, geoms in groups for g in geoms]


@dataclass(frozen=True, eq=False)
class BufferMatch:
    """Both directions of the buffer method.

    Attributes
    ----------
    reference : Coverage
        The reference within the tolerance of the derived lines.
    derived : Coverage
        The derived lines within the tolerance of the reference.
    tolerance_m : float
    """

    reference: Coverage
    derived: Coverage
    tolerance_m: float

    @property
    def metrics(self) -> BufferMetrics:
        """The lengths and ratios."""
        return BufferMetrics(self.tolerance_m, self.reference.total_length, self.derived.total_length,
                             self.reference.covered_length, self.derived.covered_length)

    def pieces(self) -> BufferPieces:
        """Cut both networks into TP, FP and FN pieces (geometry; built on request)."""
        tp, fp = self.derived.pieces()
        tp_ref, fn = self.reference.pieces()
        return BufferPieces(tp=tp, fp=fp, fn=fn, tp_reference=tp_ref)


def buffer_match(derived: Iterable[BaseGeometry], reference: Iterable[BaseGeometry], *,
                 tolerance_m: float = 8.0) -> BufferMatch:
    """Match two line networks by the buffer method.

    Parameters
    ----------
    derived, reference : iterable of shapely geometry
        Lines (LineString, MultiLineString) in one metric CRS; z is ignored.
    tolerance_m : float
        Buffer half-width ``r`` in metres (default 8 m: two pixels at the 4 m
        LD resolution).

    Returns
    -------
    BufferMatch
        ``.metrics`` for the numbers, ``.pieces()`` for the geometry.

    Raises
    ------
    InvalidParameterError
        `tolerance_m` not positive and finite.

    References
    ----------
    .. [1] Wiedemann et al. 1998 (see the module text); SRI report,
       Appendix 1 §6.1.
    """
    r = check_tolerance(tolerance_m)
    d, ref = as_lines(derived), as_lines(reference)
    return BufferMatch(reference=coverage(ref, d, tolerance_m=r),
                       derived=coverage(d, ref, tolerance_m=r), tolerance_m=r)


def buffer_metrics(derived: Iterable[BaseGeometry], reference: Iterable[BaseGeometry], *,
                   tolerance_m: float = 8.0) -> BufferMetrics:
    """Completeness, correctness and quality of `derived` against `reference`.

    See :func:`buffer_match` for the parameters; this returns its ``.metrics``.
    """
    return buffer_match(derived, reference, tolerance_m=tolerance_m).metrics


def tp_fp_fn_pieces(derived: Iterable[BaseGeometry], reference: Iterable[BaseGeometry], *,
                    tolerance_m: float = 8.0, dont_evaluate: Any = None,
                    include_reference_tp: bool = False) -> list[Feature]:
    """The TP, FP and FN pieces of two networks as Features.

    Parameters
    ----------
    derived, reference : iterable of shapely geometry
        Lines in one metric CRS.
    tolerance_m : float
        Buffer half-width in metres.
    dont_evaluate : shapely geometry or iterable of them, optional
        Polygons cut out of both networks first.
    include_reference_tp : bool
        Add the matched reference pieces (see :meth:`BufferPieces.features`).

    Returns
    -------
    list of Feature
        Properties ``class`` (``"tp"``, ``"fp"``, ``"fn"``), ``side``
        (``"derived"``, ``"reference"``) and ``length_m``.

    Raises
    ------
    InvalidParameterError
        `tolerance_m` not positive and finite.
    """
    regions = as_polygons(dont_evaluate)
    d = remove_regions(as_lines(derived), regions)
    ref = remove_regions(as_lines(reference), regions)
    match = buffer_match(d, ref, tolerance_m=tolerance_m)
    return match.pieces().features(include_reference_tp=include_reference_tp)
