"""Strokes of a layout's lines: rivers with their banks, road shoulders, bridge decks, roads.

Each road is one stroke on its own centreline (densified, never moved), with
its drawn width; along it the tone drifts by a few per cent, low-contrast
stretches lose most of their opacity (the road's brightness comes within a
few DN of the background), a fading end narrows and vanishes, and erased
grid pieces are simply not drawn (square ends). Shoulders are drawn for all
roads before any road surface so that one road's verge never paints over
another road at a junction.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
import shapely.ops
from shapely import LineString

from delineate.core.synth.layout import Layout, Road
from delineate.core.synth.noise import rng
from delineate.core.synth.palette import RenderStyle, colour
from delineate.core.synth.strokes import Stroke

__all__ = ["road_strokes", "water_strokes"]

#: Densification of the drawn polylines (adds vertices on the segments only).
_DENSIFY_M = 4.0

#: Opacity left on a low-contrast stretch, and the length of its ramps.
_LOW_ALPHA = 0.12
_LOW_RAMP_M = 25.0

_MATERIAL = {
    "asphalt": ("asphalt", "asphalt_centre", 0.03, "shoulder_dark"),
    "gravel": ("gravel", "gravel_centre", 0.05, "shoulder_light"),
    "concrete": ("concrete", "concrete_centre", 0.025, "shoulder_light"),
}


def _vertices(line: LineString) -> tuple[np.ndarray, np.ndarray]:
    xy = shapely.get_coordinates(shapely.segmentize(line, _DENSIFY_M))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    return xy, s


def _drift(seed: int, key: int, s: np.ndarray, length: float, amp: float,
           knot_m: float = 30.0) -> np.ndarray:
    n = math.ceil(length / knot_m) + 2
    knots = rng(seed, "drift", key).normal(0.0, 1.0, n)
    return 1.0 + amp * np.interp(s, np.arange(n) * knot_m, knots)


def _visible_pieces(road: Road) -> list[tuple[LineString, float]]:
    """The drawn pieces of a road and the arc position where each starts."""
    if not road.hidden:
        return [(road.geometry, 0.0)]
    cuts = [0.0] + [v for gap in road.hidden for v in gap] + [road.length_m]
    return [(shapely.ops.substring(road.geometry, cuts[k], cuts[k + 1]), cuts[k])
            for k in range(0, len(cuts), 2) if cuts[k + 1] - cuts[k] > 0.01]


def _opacity(road: Road, layout: Layout, s: np.ndarray) -> np.ndarray:
    alpha = np.ones_like(s)
    for st in layout.low_contrast:
        if st.road_id != road.road_id:
            continue
        inside = np.clip(np.minimum(s - (st.start_m - _LOW_RAMP_M),
                                    (st.end_m + _LOW_RAMP_M) - s) / _LOW_RAMP_M, 0.0, 1.0)
        ramp = 0.5 - 0.5 * np.cos(math.pi * inside)
        alpha *= 1.0 - (1.0 - _LOW_ALPHA) * ramp
    if road.fade_m > 0:
        alpha *= np.clip((road.length_m - s) / road.fade_m, 0.0, 1.0)
    return alpha


def _width(road: Road, s: np.ndarray) -> np.ndarray:
    w = np.full_like(s, road.width_m)
    if road.fade_m > 0:
        w *= 0.3 + 0.7 * np.clip((road.length_m - s) / road.fade_m, 0.0, 1.0)
    return w


def road_strokes(layout: Layout, channels: int, style: RenderStyle) -> list[Stroke]:
    """Shoulders, bridge decks and road surfaces, in drawing order.

    Parameters
    ----------
    layout : Layout
    channels : {1, 3}
    style : RenderStyle
        For the bridges' shadows.

    Returns
    -------
    list of Stroke
    """
    shoulders, surfaces = [], []
    for road in layout.roads:
        edge_name, centre_name, grain, shoulder_name = _MATERIAL[road.material]
        gen = rng(layout.seed, "shoulder", road.road_id)
        shoulder_m = float(gen.uniform(0.6, 1.6))
        for piece, s0 in _visible_pieces(road):
            xy, s = _vertices(piece)
            s = s + s0
            alpha, width = _opacity(road, layout, s), _width(road, s)
            shade = _drift(layout.seed, road.road_id, s, road.length_m, 0.04)
            butt = bool(road.hidden)
            shoulders.append(Stroke(xy, width + 2 * shoulder_m, 0.55 * alpha, np.ones_like(s),
                                    colour(shoulder_name, channels), colour(shoulder_name, channels),
                                    soft=shoulder_m, grain=0.06, butt=butt))
            surfaces.append(Stroke(xy, width, alpha, shade, colour(edge_name, channels),
                                   colour(centre_name, channels), grain=grain, butt=butt))
    return shoulders + _bridges(layout, channels, style) + surfaces


def _bridges(layout: Layout, channels: int, style: RenderStyle) -> list[Stroke]:
    out = []
    shadow = style.shadow_per_m * 3.0
    for road in layout.roads:
        for river in layout.rivers:
            hits = road.geometry.intersection(river.geometry)
            for x, y in shapely.get_coordinates(hits):
                s = road.geometry.project(shapely.Point(x, y))
                half = river.width_m / 2 + 10.0
                deck = shapely.ops.substring(road.geometry, max(s - 2.2 * half, 0.0),
                                             min(s + 2.2 * half, road.length_m))
                xy, sd = _vertices(deck)
                ones = np.ones_like(sd)
                width = ones * (road.width_m + 3.0)
                dark = np.full(channels, 0.55, np.float32)
                out.append(Stroke(xy + shadow, width, 0.8 * ones, ones, dark, dark, multiply=True))
                out.append(Stroke(xy, width, ones, ones, colour("deck", channels),
                                  colour("deck", channels), grain=0.03, butt=True))
    return out


def water_strokes(layout: Layout, channels: int) -> list[Stroke]:
    """River banks (riparian strip) and water, in drawing order.

    Parameters
    ----------
    layout : Layout
    channels : {1, 3}

    Returns
    -------
    list of Stroke
    """
    out = []
    for k, river in enumerate(layout.rivers):
        xy, s = _vertices(river.geometry)
        ones = np.ones_like(s)
        width = river.width_m * _drift(layout.seed, 10_000 + k, s, float(s[-1]), 0.06, 120.0)
        bank = float(rng(layout.seed, "bank", k).uniform(3.0, 7.0))
        out.append(Stroke(xy, width + 2 * bank, ones, ones, colour("bank", channels),
                          colour("bank", channels), soft=2.0, grain=0.18))
        out.append(Stroke(xy, width, ones, _drift(layout.seed, 20_000 + k, s, float(s[-1]), 0.05),
                          colour("water", channels), colour("water_deep", channels), soft=1.0,
                          grain=0.08))
    return out
