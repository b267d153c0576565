"""Editing tools: trace a road between points, follow a road from a seed.

The SRI system's third component is "a person edits the automatic result
with automated tools" (report Appendix 1 §2–3, §7): at Ft. Benning 280
minutes of manual digitising became under 3 minutes of editing. Two tools
do most of that work:

* :func:`trace` — the least-cost path through two or more clicked points on
  a cost raster made from the image's line response (the dense form of the
  MASK: cheap on a line of the right polarity, dear elsewhere), found with
  F* (Dijkstra, :mod:`delineate.core.roads.costpath`) and then moved onto the
  ridge of the response with sub-pixel precision;
* :func:`follow` — a road follower: from a seed point and direction it
  steps along the road, each step matching the cross profile of the road
  (normalised cross-correlation against a slowly updated template) over a
  fan of directions and lateral shifts, and stops when it loses the road
  (the profile no longer matches for a few steps), leaves the image or
  reaches its length limit.

Both work on a window of the image around the points, at the image's own
resolution unless that window would be larger than ``max_window_px``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from pyproj import CRS
from rasterio.windows import Window
from shapely import LineString

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.raster import Grid, Raster, inspect_raster, read_raster, target_grid, to_panchromatic
from delineate.core.roads.costpath import least_cost_path
from delineate.core.roads.line_mask import LineMaskParams, line_response

__all__ = ["FollowParams", "FollowResult", "TraceParams", "TraceResult", "follow", "trace"]


@dataclass(frozen=True)
class TraceParams:
    """Parameters of :func:`trace`.

    Attributes
    ----------
    margin_m : float
        Context read around the points' bounding box.
    max_window_px : int
        The window is read coarser than the image when it would be larger.
    off_road_cost : float
        Cost of a pixel with no line response, relative to 1 on a clear line.
    sigmas_px : tuple of float
        Scales of the line response (pixels of the window).
    resolution_m : float, optional
        Read the window at this ground resolution (never finer than the
        image's own); default: the image's.
    """

    margin_m: float = 120.0
    max_window_px: int = 1200
    off_road_cost: float = 25.0
    sigmas_px: tuple[float, ...] = (1.0, 1.6, 2.5, 4.0)
    resolution_m: float | None = None

    def __post_init__(self) -> None:
        if self.margin_m < 0 or self.max_window_px < 64 or self.off_road_cost <= 0:
            raise InvalidParameterError("margin_m >= 0, max_window_px >= 64 and off_road_cost > 0 needed")
        if self.resolution_m is not None and not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise InvalidParameterError(f"resolution_m must be a positive number, got {self.resolution_m}")


@dataclass(frozen=True)
class TraceResult:
    """A traced road: its centre line in the image's CRS, and how well the image supports it.

    ``cost`` is the path's accumulated F* cost (1 per pixel of step on a
    clear line, up to ``1 + off_road_cost`` off the road).
    """

    line: LineString
    crs: CRS
    support: float
    resolution_m: float
    cost: float = 0.0


@dataclass(frozen=True)
class _Window:
    grid: Grid
    pan: np.ndarray
    valid: np.ndarray
    resolution_m: float


def _window(image: str, xy: np.ndarray, radius_m: float, max_px: int, min_res_m: float = 0.0) -> _Window:
    """The panchromatic image around the points, on the image's grid (coarser if too large)."""
    info = inspect_raster(image)
    if info.grid.crs is None or info.ground_resolution_m is None:
        raise InvalidInputError(f"{image}: tracing needs an image with a CRS")
    res = max(info.ground_resolution_m, min_res_m)
    unit = info.ground_resolution_m / max(info.grid.resolution)  # metres per CRS unit
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    pad = radius_m / unit
    span_px = max(x1 - x0 + 2 * pad, y1 - y0 + 2 * pad) * unit / res
    if span_px > max_px:
        res *= span_px / max_px
    grid = target_grid(info, res) if res != info.ground_resolution_m else info.grid
    rows, cols = grid.rowcol(np.array([x0 - pad, x1 + pad]), np.array([y1 + pad, y0 - pad]))
    r0, c0 = math.floor(rows.min()), math.floor(cols.min())
    r1, c1 = math.ceil(rows.max()), math.ceil(cols.max())
    win = Window(c0, r0, c1 - c0 + 1, r1 - r0 + 1)
    raster = read_raster(image, grid=grid if grid != info.grid else None, window=win)
    pan = _unit(to_panchromatic(raster))
    return _Window(raster.grid, pan, raster.valid, res)


def _unit(pan: Raster) -> np.ndarray:
    v = pan.data[0][pan.valid]
    if not v.size:
        raise InvalidInputError("the points lie where the image has no data")
    lo, hi = np.percentile(v, [1, 99])
    return np.clip((pan.data[0] - lo) / max(hi - lo, 1e-9), 0, 1).astype(np.float32)


def _pixel(grid: Grid, xy: np.ndarray) -> np.ndarray:
    rows, cols = grid.rowcol(xy[:, 0], xy[:, 1])
    return np.column_stack([rows - 0.5, cols - 0.5])  # pixel-centre coordinates


def _refine(rc: np.ndarray, snr: np.ndarray) -> np.ndarray:
    """Move path points across the path onto the ridge of the response (parabolic sub-pixel peak)."""
    if len(rc) < 3:
        return rc.astype(float)
    pts = rc.astype(float)
    sm = pts.copy()
    sm[1:-1] = (pts[:-2] + pts[1:-1] + pts[2:]) / 3
    t = np.gradient(sm, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
    n = np.column_stack([t[:, 1], -t[:, 0]])
    offs = np.arange(-2.0, 2.01, 0.5)
    rr = (sm[:, :1] + n[:, :1] * offs).astype(np.float32)
    cc = (sm[:, 1:] + n[:, 1:] * offs).astype(np.float32)
    prof = cv2.remap(snr, cc, rr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    k = np.clip(np.argmax(prof, axis=1), 1, len(offs) - 2)
    a, b, c = (prof[np.arange(len(k)), k + d] for d in (-1, 0, 1))
    denom = a - 2 * b + c
    frac = np.where(np.abs(denom) > 1e-9, 0.5 * (a - c) / np.where(np.abs(denom) > 1e-9, denom, 1), 0)
    shift = offs[k] + 0.5 * np.clip(frac, -1, 1)
    out = sm + n * shift[:, None]
    out[0], out[-1] = pts[0], pts[-1]
    return out


def _polarities(resp: object, ends: np.ndarray) -> tuple[int, int]:
    """Light (+1) or dark (−1) road first: by the line strength of each polarity around the clicks."""
    votes = {1: 0.0, -1: 0.0}
    snr, pol = resp.snr, resp.polarity  # type: ignore[attr-defined]
    for r, c in ends:
        win = (slice(max(r - 3, 0), r + 4), slice(max(c - 3, 0), c + 4))
        for sign in (1, -1):
            votes[sign] += float(np.where(pol[win] == sign, snr[win], 0).max(initial=0.0))
    return (1, -1) if votes[1] >= votes[-1] else (-1, 1)


def trace(image: str, points: Sequence[Sequence[float]], *, crs: CRS | None = None,
          params: TraceParams | None = None) -> TraceResult:
    """The road through two or more points: least-cost path on the image's line response.

    Parameters
    ----------
    image : path-like
        The orthophoto.
    points : sequence of (x, y)
        At least two, in `crs` (default: the image's CRS), in order.
    crs : pyproj.CRS, optional
        CRS of the points.
    params : TraceParams, optional

    Returns
    -------
    TraceResult
        The centre line in the image's CRS, through the points' nearest
        pixels, and `support`: the share of it on a clear line.

    Raises
    ------
    InvalidInputError
        Fewer than two points, points off the image or on no-data, or all on one pixel.
    """
    p = params or TraceParams()
    if len(points) < 2:
        raise InvalidInputError("tracing needs at least two points")
    info_crs = inspect_raster(image).grid.crs
    xy = np.asarray(points, dtype=float)[:, :2]
    if crs is not None and info_crs is not None and CRS.from_user_input(crs) != info_crs:
        from pyproj import Transformer

        x, y = Transformer.from_crs(crs, info_crs, always_xy=True).transform(xy[:, 0], xy[:, 1])
        xy = np.column_stack([x, y])
    w = _window(str(image), xy, p.margin_m, p.max_window_px, p.resolution_m or 0.0)
    resp = line_response(w.pan, w.valid, params=LineMaskParams(sigmas_px=p.sigmas_px))
    rc = _pixel(w.grid, xy)
    h, wd = w.pan.shape
    if np.any(rc < 0) or np.any(rc[:, 0] > h - 1) or np.any(rc[:, 1] > wd - 1):
        raise InvalidInputError("a point lies outside the image")
    ends = np.round(rc).astype(int)
    if not all(w.valid[r, c] for r, c in ends):
        raise InvalidInputError("a point lies where the image has no data")
    keep = np.r_[True, np.any(ends[1:] != ends[:-1], axis=1)]  # a point repeated adds no leg
    ends = ends[keep]
    if len(ends) < 2:
        raise InvalidInputError(
            f"the points fall on one pixel ({w.resolution_m:g} m): give points apart along the road")
    best = None
    # both polarities, the cheaper path wins: the clicks alone can mislead (a click on a junction
    # with a wide light road, beside a narrow dark one); ties go to the polarity at the clicks
    for pol in _polarities(resp, ends):
        snr = np.where(resp.polarity == pol, resp.snr, 0).astype(np.float32)
        ref = max(float(np.percentile(snr[snr > 0], 90)) if (snr > 0).any() else 1.0, 1e-6)
        road = np.clip(snr / ref, 0, 1)
        cost = (1.0 + p.off_road_cost * (1.0 - road) ** 2).astype(np.float64)
        cost[~w.valid] = np.inf
        legs: list[np.ndarray] = []
        total = 0.0
        for a, b in itertools.pairwise(ends):
            path = least_cost_path(cost, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])))
            if path is None:
                break
            legs.append(path.rc if not legs else path.rc[1:])
            total += path.cost
        else:
            if best is None or total < best[0]:
                best = (total, np.vstack(legs), snr, road)
    if best is None:
        raise InvalidInputError("no path between the points through valid pixels")
    cost, path_rc, snr, road = best
    refined = _refine(path_rc, snr)
    support = float(np.mean(road[path_rc[:, 0], path_rc[:, 1]] > 0.3))
    x, y = w.grid.xy(refined[:, 0], refined[:, 1])
    line = LineString(np.column_stack([x, y])).simplify(0.25 * max(w.grid.resolution))
    assert w.grid.crs is not None
    return TraceResult(line=line, crs=w.grid.crs, support=support, resolution_m=w.resolution_m,
                       cost=float(cost))


@dataclass(frozen=True)
class FollowParams:
    """Parameters of :func:`follow` (metres unless ``_px`` or ``_deg``).

    Attributes
    ----------
    step_m : float
        Length of one step.
    half_width_m : float
        Half-length of the cross profile matched at each step.
    max_length_m : float
        Stop after this much road.
    max_turn_deg : float
        Largest change of direction tried per step.
    min_ncc : float
        A step whose best profile correlates less than this is a miss.
    max_misses : int
        Consecutive misses after which the road is lost.
    """

    step_m: float = 4.0
    half_width_m: float = 12.0
    max_length_m: float = 2000.0
    max_turn_deg: float = 12.0
    min_ncc: float = 0.6
    max_misses: int = 3

    def __post_init__(self) -> None:
        if self.step_m <= 0 or self.half_width_m <= 0 or self.max_length_m <= self.step_m:
            raise InvalidParameterError("step_m, half_width_m > 0 and max_length_m > step_m needed")
        if not 0 < self.min_ncc < 1 or self.max_misses < 1:
            raise InvalidParameterError("min_ncc in (0, 1) and max_misses >= 1 needed")


@dataclass(frozen=True)
class FollowResult:
    """The followed road and why the follower stopped."""

    line: LineString
    crs: CRS
    steps: int
    stopped: str
    mean_ncc: float


def _profile(img: np.ndarray, pos: np.ndarray, normal: np.ndarray, offs: np.ndarray) -> np.ndarray:
    rr = (pos[0] + normal[0] * offs).astype(np.float32)[None, :]
    cc = (pos[1] + normal[1] * offs).astype(np.float32)[None, :]
    return cv2.remap(img, cc, rr, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)[0]


def _ncc(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    den = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / den) if den > 1e-12 else 0.0


def follow(image: str, seed: Sequence[float], direction: Sequence[float], *, crs: CRS | None = None,
           params: FollowParams | None = None) -> FollowResult:
    """Follow a road from a seed point in a direction until the road is lost.

    Parameters
    ----------
    image : path-like
        The orthophoto.
    seed : (x, y)
        A point on the road, in `crs` (default: the image's).
    direction : (dx, dy)
        Roughly along the road, in the same CRS axes (east, north).
    crs : pyproj.CRS, optional
    params : FollowParams, optional

    Returns
    -------
    FollowResult
        ``stopped`` is ``"lost the road"``, ``"left the image"`` or
        ``"length limit"``.
    """
    p = params or FollowParams()
    info_crs = inspect_raster(image).grid.crs
    pt = np.asarray(seed, float)[:2]
    d = np.asarray(direction, float)[:2]
    if crs is not None and info_crs is not None and CRS.from_user_input(crs) != info_crs:
        from pyproj import Transformer

        tr = Transformer.from_crs(crs, info_crs, always_xy=True)
        a = np.array(tr.transform(*pt))
        b = np.array(tr.transform(*(pt + 1e-4 * d / max(np.hypot(*d), 1e-12))))
        pt, d = a, b - a
    if np.hypot(*d) == 0:
        raise InvalidInputError("the direction must not be zero")
    w = _window(str(image), pt[None, :], p.max_length_m, 2000)
    res = w.resolution_m
    pos = _pixel(w.grid, pt[None, :])[0]
    # (east, north) on a north-up grid is (-north, east) in (row, col)
    heading = np.array([-d[1], d[0]]) / float(np.hypot(*d))
    return _walk(w, pos, heading, p, res)


def _walk(w: _Window, pos: np.ndarray, heading: np.ndarray, p: FollowParams, res: float) -> FollowResult:
    step = p.step_m / res
    offs = np.arange(-p.half_width_m, p.half_width_m + 1e-9, 0.5 * res) / res

    def normal_of(t: np.ndarray) -> np.ndarray:
        return np.array([t[1], -t[0]])

    template = _profile(w.pan, pos, normal_of(heading), offs)
    pts, scores, misses = [pos.copy()], [], 0
    h, wd = w.pan.shape
    turns = np.radians(np.linspace(-p.max_turn_deg, p.max_turn_deg, 7))
    shifts = np.arange(-1.5, 1.51, 0.5)
    stopped = "length limit"
    for _ in range(int(p.max_length_m / p.step_m)):
        best = (-2.0, pos, heading)
        for a in turns:
            ca, sa = math.cos(a), math.sin(a)
            t = np.array([ca * heading[0] - sa * heading[1], sa * heading[0] + ca * heading[1]])
            n = normal_of(t)
            for s in shifts:
                cand = pos + step * t + s * n
                score = _ncc(template, _profile(w.pan, cand, n, offs))
                if score > best[0]:
                    best = (score, cand, t)
        score, cand, t = best
        r, c = round(cand[0]), round(cand[1])
        if not (0 <= r < h and 0 <= c < wd) or not w.valid[r, c]:
            stopped = "left the image"
            break
        misses = misses + 1 if score < p.min_ncc else 0
        if misses >= p.max_misses:
            stopped = "lost the road"
            break
        pos, heading = cand, t / np.hypot(*t)
        pts.append(pos.copy())
        scores.append(score)
        if score >= p.min_ncc:
            template = 0.9 * template + 0.1 * _profile(w.pan, pos, normal_of(heading), offs)
    keep = len(pts) - min(misses, len(pts) - 1)  # steps taken while missing are not road
    arr = np.array(pts[:max(keep, 1)])
    if len(arr) < 2:
        arr = np.vstack([arr, arr + 1e-6])
    x, y = w.grid.xy(arr[:, 0], arr[:, 1])
    assert w.grid.crs is not None
    return FollowResult(line=LineString(np.column_stack([x, y])), crs=w.grid.crs, steps=len(arr) - 1,
                        stopped=stopped, mean_ncc=float(np.mean(scores)) if scores else 0.0)
