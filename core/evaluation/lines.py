"""Line sets for the evaluation: clean input, remove don't-evaluate regions, split into segments.

Every metric of :mod:`delineate.core.evaluation` works on plain 2-D LineStrings in one
metric CRS. :func:`as_lines` turns whatever the caller has (LineStrings,
MultiLineStrings, collections, None) into that; :func:`remove_regions` cuts
the don't-evaluate regions out of both sides (SRI report, Appendix 1 §6:
"portions of the scene which are excluded from the evaluation");
:class:`Segments` is the straight-segment view that the buffer method and
the centreline offsets are computed on, vectorized.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from delineate.core.errors import InvalidInputError

__all__ = ["Segments", "as_lines", "as_polygons", "remove_regions", "total_length"]

_LINEAR = ("LineString", "LinearRing")


def _explode(geoms: Iterable[BaseGeometry | None], kinds: tuple[str, ...], what: str) -> np.ndarray:
    arr = np.asarray([g for g in geoms if g is not None], dtype=object)
    if not arr.size:
        return np.empty(0, dtype=object)
    bad = [type(g).__name__ for g in arr if not isinstance(g, BaseGeometry)]
    if bad:
        raise InvalidInputError(f"{what} must be shapely geometries, got {bad[0]}")
    parts = shapely.get_parts(shapely.force_2d(arr))
    while True:  # collections may nest
        nested = shapely.get_type_id(parts) == shapely.GeometryType.GEOMETRYCOLLECTION
        if not nested.any():
            break
        parts = np.concatenate([parts[~nested], shapely.get_parts(parts[nested])])
    types = np.asarray(shapely.get_type_id(parts))
    keep = np.zeros(len(parts), dtype=bool)
    for kind in kinds:
        keep |= types == getattr(shapely.GeometryType, kind.upper())
    parts = parts[keep & ~shapely.is_empty(parts)]
    return parts


def as_lines(geoms: Iterable[BaseGeometry | None] | BaseGeometry) -> np.ndarray:
    """The non-empty 2-D LineStrings of some geometries.

    Parameters
    ----------
    geoms : shapely geometry or iterable of shapely geometry or None
        LineStrings, MultiLineStrings, LinearRings, collections; points and
        polygons are ignored, z is dropped, None is skipped.

    Returns
    -------
    (L,) ndarray of shapely.LineString
        Zero-length lines are left out. The input is not modified.

    Raises
    ------
    InvalidInputError
        An item is not a shapely geometry.
    """
    if isinstance(geoms, BaseGeometry):
        geoms = [geoms]
    parts = _explode(geoms, _LINEAR, "lines")
    if not parts.size:
        return parts
    rings = shapely.get_type_id(parts) == shapely.GeometryType.LINEARRING
    if rings.any():
        parts[rings] = [shapely.LineString(r.coords) for r in parts[rings]]
    return parts[shapely.length(parts) > 0]


def as_polygons(geoms: Iterable[BaseGeometry | None] | BaseGeometry | None) -> np.ndarray:
    """The non-empty 2-D Polygons of some geometries (MultiPolygons split).

    Returns
    -------
    (P,) ndarray of shapely.Polygon
        Invalid polygons are repaired with :func:`shapely.make_valid`.
    """
    if geoms is None:
        return np.empty(0, dtype=object)
    if isinstance(geoms, BaseGeometry):
        geoms = [geoms]
    parts = _explode(geoms, ("Polygon", "MultiPolygon"), "don't-evaluate regions")
    if not parts.size:
        return parts
    invalid = ~shapely.is_valid(parts)
    if invalid.any():
        fixed = shapely.make_valid(parts[invalid])
        parts = np.concatenate([parts[~invalid], _explode(fixed, ("Polygon",), "regions")])
    return parts[shapely.area(parts) > 0]


def remove_regions(lines: np.ndarray, regions: np.ndarray) -> np.ndarray:
    """Cut regions out of lines.

    Parameters
    ----------
    lines : (L,) ndarray of shapely.LineString
    regions : (P,) ndarray of shapely.Polygon
        Don't-evaluate regions, in the lines' CRS.

    Returns
    -------
    (M,) ndarray of shapely.LineString
        The parts of the lines outside every region (boundaries count as
        inside), in input order; lines that touch no region are returned as
        they are.
    """
    if not len(regions) or not len(lines):
        return lines
    tree = shapely.STRtree(regions)
    hit = np.zeros(len(lines), dtype=bool)
    hit[np.unique(tree.query(lines, predicate="intersects")[0])] = True
    if not hit.any():
        return lines
    mask = shapely.union_all(regions)
    cut = shapely.difference(lines[hit], mask)
    out = np.empty(len(lines), dtype=object)
    out[~hit] = lines[~hit]
    out[hit] = cut
    return as_lines(out)


def total_length(lines: np.ndarray) -> float:
    """Sum of planar lengths (CRS units)."""
    return float(shapely.length(lines).sum()) if len(lines) else 0.0


@dataclass(frozen=True, eq=False)
class Segments:
    """The straight segments of a set of lines, as arrays.

    Attributes
    ----------
    a, b : (S, 2) ndarray of float
        Start and end of each segment (zero-length segments are left out).
    line : (S,) ndarray of int
        Index of the line each segment belongs to.
    s0, s1 : (S,) ndarray of float
        Distance along its line of the segment's start and end; ``s1[k] ==
        s0[k + 1]`` exactly for consecutive segments of one line.
    lines : (L,) ndarray of shapely.LineString
        The lines.
    line_length : (L,) ndarray of float
        Length of each line, measured as `s0`, `s1` are.
    """

    a: np.ndarray
    b: np.ndarray
    line: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    lines: np.ndarray
    line_length: np.ndarray

    @classmethod
    def from_lines(cls, lines: np.ndarray) -> Segments:
        """Split lines (as from :func:`as_lines`) into segments."""
        if not len(lines):
            z2, z1 = np.zeros((0, 2)), np.zeros(0)
            return cls(z2, z2, np.zeros(0, dtype=int), z1, z1, lines, np.zeros(len(lines)))
        coords, owner = shapely.get_coordinates(lines, return_index=True)
        same = owner[1:] == owner[:-1]
        step = np.where(same, np.hypot(*np.diff(coords, axis=0).T), 0.0)
        cum = np.concatenate([[0.0], np.cumsum(step)])
        first = np.searchsorted(owner, owner)  # index of each line's first vertex
        along = cum - cum[first]
        seg = np.flatnonzero(same & (step > 0))
        last = np.searchsorted(owner, np.arange(len(lines)), side="right") - 1
        return cls(coords[seg], coords[seg + 1], owner[seg], along[seg], along[seg + 1], lines,
                   along[last])

    def __len__(self) -> int:
        return len(self.line)

    @property
    def length(self) -> np.ndarray:
        """(S,) ndarray of float: segment lengths."""
        return np.hypot(*(self.b - self.a).T)

    def geometries(self) -> np.ndarray:
        """(S,) ndarray of two-point shapely.LineString."""
        return shapely.linestrings(np.stack([self.a, self.b], axis=1))
