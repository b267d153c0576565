"""Smooth plane curves for the synthetic layouts: splines, connectors, arcs and offsets.

A curve is first sampled finely (every :data:`STEP` metres, where the chord
departs from the curve by far less than a millimetre), its curvature is
checked on that sampling, and it becomes a LineString by Douglas–Peucker
simplification with :data:`TOLERANCE`: the LineString follows the smooth
curve within 0.05 m and is the centreline that is drawn and written to the
reference, vertex for vertex.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import shapely
from numpy.random import Generator
from scipy.interpolate import CubicSpline
from shapely import LineString

__all__ = [
    "STEP",
    "TOLERANCE",
    "Move",
    "Vec",
    "finish",
    "graph_curve",
    "heading_of",
    "hermite",
    "menger_radii",
    "min_radius",
    "offset_along",
    "tangent_at",
    "turtle",
    "unit",
]

#: Spacing of the fine sampling of analytic curves, metres.
STEP = 0.5

#: Douglas–Peucker tolerance from the fine sampling to the written LineString,
#: metres; with the sampling's own sagitta (< 3 mm for radii ≥ 10 m) the
#: written line stays within 0.05 m of the smooth curve.
TOLERANCE = 0.045

#: A point or a direction: a pair of floats or a (2,) array.
Vec = Sequence[float] | np.ndarray

#: One move of :func:`turtle`: ``("S", length)`` or ``("A", radius, turn_rad)``
#: (a circular arc, turning left for positive `turn_rad`).
Move = tuple[str, float] | tuple[str, float, float]


def unit(angle: float) -> np.ndarray:
    """The unit vector at `angle` radians from the x axis (east), counter-clockwise."""
    return np.array([math.cos(angle), math.sin(angle)])


def heading_of(vec: np.ndarray) -> float:
    """Angle of a vector from the x axis, radians."""
    return math.atan2(float(vec[1]), float(vec[0]))


def finish(points: np.ndarray) -> LineString:
    """The written LineString of a finely sampled curve.

    Parameters
    ----------
    points : (N, 2) ndarray of float
        Samples of the smooth curve, at most :data:`STEP` apart.

    Returns
    -------
    shapely.LineString
        Simplified within :data:`TOLERANCE`; end points kept exactly.
    """
    pts = np.asarray(points, dtype=float)
    keep = np.ones(len(pts), bool)
    keep[1:] = np.any(np.diff(pts, axis=0) != 0.0, axis=1)
    line = LineString(pts[keep])
    return shapely.simplify(line, TOLERANCE, preserve_topology=False)


def menger_radii(points: np.ndarray) -> np.ndarray:
    """Radius of the circle through each vertex and its two neighbours.

    Parameters
    ----------
    points : (N, 2) ndarray of float

    Returns
    -------
    (N - 2,) ndarray of float
        ``inf`` where three points are collinear.
    """
    p = np.asarray(points, dtype=float)
    if len(p) < 3:
        return np.full(0, np.inf)
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = b - a, c - b, a - c
    cross = np.abs(ab[:, 0] * bc[:, 1] - ab[:, 1] * bc[:, 0])
    lengths = np.hypot(*ab.T) * np.hypot(*bc.T) * np.hypot(*ca.T)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = lengths / (2.0 * cross)
    return np.where(cross > 1e-12, r, np.inf)


def min_radius(points: np.ndarray) -> float:
    """Smallest Menger radius of a sampled curve (``inf`` for a straight one)."""
    r = menger_radii(points)
    return float(r.min()) if r.size else math.inf


def _graph_sample(spline: CubicSpline, length: float, step: float) -> tuple[np.ndarray, float]:
    probe = np.linspace(0.0, length, max(int(length / 5.0), 8))
    slope = float(np.max(np.abs(spline(probe, 1))))
    n = max(math.ceil(length * math.sqrt(1.0 + slope * slope) / step), 2)
    u = np.linspace(0.0, length, n + 1)
    v, d1, d2 = spline(u), spline(u, 1), spline(u, 2)
    with np.errstate(divide="ignore"):
        radius = (1.0 + d1 * d1) ** 1.5 / np.abs(d2)
    return np.column_stack([u, v]), float(np.min(radius))


def graph_curve(gen: Generator, *, origin: Vec, heading: float, length: float,
                knot_spacing: float, amplitude: float, min_radius_m: float,
                flat_start: bool = False, step: float = STEP) -> np.ndarray:
    """A gently winding curve: a cubic spline ``v(u)`` through jittered knots, in a rotated frame.

    The lateral amplitude is reduced (×0.7 per try) until the smallest radius
    of curvature is at least `min_radius_m`; a straight line is the last resort.

    Parameters
    ----------
    gen : numpy.random.Generator
    origin : (float, float)
        Start point (world metres).
    heading : float
        Direction of the frame's u axis, radians.
    length : float
        Extent along u, metres.
    knot_spacing : float
        Mean u spacing of the spline knots.
    amplitude : float
        Standard deviation of the knots' lateral offsets v.
    min_radius_m : float
        Smallest radius of curvature allowed.
    flat_start : bool
        Start at v = 0 heading exactly along u (a road leaving another one).
    step : float
        Sampling step, metres.

    Returns
    -------
    (N, 2) ndarray of float
        Fine samples in world coordinates, starting exactly at `origin`.
    """
    n_knots = max(round(length / knot_spacing), 1) + 1
    u = np.linspace(0.0, length, n_knots)
    u[1:-1] += gen.uniform(-0.2, 0.2, n_knots - 2) * (length / (n_knots - 1))
    v_raw = gen.standard_normal(n_knots)
    if flat_start:
        v_raw[0] = 0.0
    bc: object = ((1, 0.0), (2, 0.0)) if flat_start else "natural"
    pts = np.column_stack([np.linspace(0.0, length, 3), np.zeros(3)])
    for attempt in range(12):
        scale = amplitude * 0.7 ** attempt
        spline = CubicSpline(u, v_raw * scale, bc_type=bc)
        pts, radius = _graph_sample(spline, length, step)
        if radius >= min_radius_m:
            break
    else:
        n = max(math.ceil(length / step), 2)
        pts = np.column_stack([np.linspace(0.0, length, n + 1), np.zeros(n + 1)])
    return _to_world(pts, origin, heading)


def _to_world(local: np.ndarray, origin: Vec, heading: float) -> np.ndarray:
    c, s = math.cos(heading), math.sin(heading)
    x = origin[0] + c * local[:, 0] - s * local[:, 1]
    y = origin[1] + s * local[:, 0] + c * local[:, 1]
    out = np.column_stack([x, y])
    out[0] = origin  # exactly
    return out


def hermite(p0: Vec, d0: Vec, p1: Vec, d1: Vec,
            *, tension: float = 1.0, step: float = STEP) -> np.ndarray:
    """A cubic Hermite connector from `p0` (heading `d0`) to `p1` (heading `d1`).

    Parameters
    ----------
    p0, p1 : (float, float)
        End points; the samples start and end on them exactly.
    d0, d1 : (float, float)
        End directions (normalised here).
    tension : float
        Tangent length as a multiple of the chord.
    step : float
        Approximate sampling step, metres.

    Returns
    -------
    (N, 2) ndarray of float
    """
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    chord = float(np.hypot(*(b - a)))
    u0, u1 = np.asarray(d0, float), np.asarray(d1, float)
    t0 = u0 / np.hypot(*u0) * chord * tension
    t1 = u1 / np.hypot(*u1) * chord * tension
    n = max(math.ceil(2.0 * chord * max(tension, 1.0) / step), 8)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
    h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
    pts = h00 * a + h10 * t0 + h01 * b + h11 * t1
    pts[0], pts[-1] = a, b
    return _resample(pts, step)


def _resample(pts: np.ndarray, step: float) -> np.ndarray:
    """Resample a dense polyline at (nearly) equal arc-length steps, keeping its ends."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(math.ceil(cum[-1] / step), 1)
    s = np.linspace(0.0, cum[-1], n + 1)
    out = np.column_stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])])
    out[0], out[-1] = pts[0], pts[-1]
    return out


def turtle(start: Vec, heading: float, moves: Sequence[Move], *,
           step: float = STEP) -> tuple[np.ndarray, list[np.ndarray]]:
    """A path of straight runs and circular arcs with a continuous tangent.

    Parameters
    ----------
    start : (float, float)
    heading : float
        Initial direction, radians.
    moves : sequence of Move
        ``("S", length)`` or ``("A", radius, turn)``; positive turns are left.
    step : float
        Sampling step, metres.

    Returns
    -------
    points : (N, 2) ndarray of float
        Fine samples, starting exactly at `start`.
    centres : list of (2,) ndarray
        Centre of each arc, in order.
    """
    pos = np.asarray(start, dtype=float)
    head = float(heading)
    chunks = [pos[None, :]]
    centres: list[np.ndarray] = []
    for move in moves:
        if move[0] == "S":
            length = float(move[1])
            n = max(math.ceil(length / step), 1)
            s = np.linspace(0.0, length, n + 1)[1:, None]
            chunks.append(pos + s * unit(head))
            pos = pos + length * unit(head)
        else:
            radius, turn = float(move[1]), float(move[2])  # type: ignore[misc]
            side = 1.0 if turn > 0 else -1.0
            centre = pos + radius * unit(head + side * math.pi / 2)
            n = max(math.ceil(abs(turn) * radius / step), 2)
            ang = head - side * math.pi / 2 + np.linspace(0.0, turn, n + 1)[1:]
            chunks.append(centre + radius * np.column_stack([np.cos(ang), np.sin(ang)]))
            centres.append(centre)
            head += turn
            pos = chunks[-1][-1].copy()
    return np.vstack(chunks), centres


def tangent_at(line: LineString, s: float, h: float = 0.5) -> np.ndarray:
    """Unit tangent of a line at arc length `s` (central difference over ±`h`)."""
    a = np.asarray(line.interpolate(max(s - h, 0.0)).coords[0])
    b = np.asarray(line.interpolate(min(s + h, line.length)).coords[0])
    d = b - a
    return d / np.hypot(*d)


def offset_along(line: LineString, s0: float, s1: float, offsets: np.ndarray | float, *,
                 step: float = STEP) -> np.ndarray:
    """Fine samples of a curve at a (varying) perpendicular offset from `line`.

    Parameters
    ----------
    line : shapely.LineString
    s0, s1 : float
        Arc-length range on `line`.
    offsets : float or callable-free ndarray
        Left offset in metres (negative: right), one value or one per sample
        (``ceil((s1 - s0) / step) + 1`` samples).
    step : float

    Returns
    -------
    (N, 2) ndarray of float
    """
    n = max(math.ceil(abs(s1 - s0) / step), 1)
    s = np.linspace(s0, s1, n + 1)
    pts = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
    ahead = shapely.get_coordinates(shapely.line_interpolate_point(line, np.minimum(s + 0.5,
                                                                                    line.length)))
    behind = shapely.get_coordinates(shapely.line_interpolate_point(line, np.maximum(s - 0.5, 0.0)))
    tang = ahead - behind
    tang /= np.hypot(*tang.T)[:, None]
    normal = np.column_stack([-tang[:, 1], tang[:, 0]])
    off = np.broadcast_to(np.asarray(offsets, dtype=float), s.shape)
    return pts + off[:, None] * normal
