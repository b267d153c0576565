"""The mountain scene: a valley with a river and a valley road, switchbacks up the slopes, forest.

This is the contextual setting the linker was built for (Fischler & Heller,
"Automated Techniques for Road Network Modeling", SRI report, Appendix 2,
§4, Figs. 12–20: "a rural mountainous environment"). The valley axis is the
river; the terrain (see :mod:`delineate.core.synth.terrain`) rises from the valley
floor by a few hundred metres. The valley road follows the river on the
floor and crosses it once on a bridge; switchback roads leave it and climb
the slope away from the river in legs joined by hairpin bends of 15–30 m
radius; tracks traverse the slopes; forest covers most of the slopes, with
many crowns over the roads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.random import Generator
from shapely import LineString, Point

from delineate.core.synth.curves import (
    Move,
    finish,
    graph_curve,
    heading_of,
    min_radius,
    offset_along,
    tangent_at,
    turtle,
    unit,
)
from delineate.core.synth.landcover import DressParams, dress
from delineate.core.synth.layout import Layout, River
from delineate.core.synth.net import Net, Rules
from delineate.core.synth.noise import rng
from delineate.core.synth.rural import RuralParams, branch, leave_margin

__all__ = ["MountainParams", "mountain_layout"]


@dataclass(frozen=True)
class MountainParams:
    """Sizes of the mountain layout (metres unless stated).

    Attributes
    ----------
    river_width_m, valley_road_width_m, switchback_width_m : (float, float)
    hairpin_radius_m : (float, float)
        Radius of the hairpin bends (15–30 m).
    leg_length_m : (float, float)
        Straight legs between hairpins.
    leg_climb_deg : (float, float)
        Plan angle between a leg and the contour direction.
    floor_m : (float, float)
        Half-width of the valley floor (meadows, no forest).
    relief_per_m : float
        Relief per metre of extent (capped by `max_relief_m`).
    max_relief_m : float
    switchback_every_m : float
        One switchback road per this much valley.
    margin_m : float
        Roads and the river run this far past the extent.
    """

    river_width_m: tuple[float, float] = (18.0, 28.0)
    valley_road_width_m: tuple[float, float] = (6.0, 8.0)
    switchback_width_m: tuple[float, float] = (4.5, 6.0)
    hairpin_radius_m: tuple[float, float] = (15.0, 30.0)
    leg_length_m: tuple[float, float] = (90.0, 190.0)
    leg_climb_deg: tuple[float, float] = (16.0, 30.0)
    floor_m: tuple[float, float] = (90.0, 150.0)
    relief_per_m: float = 0.35
    max_relief_m: float = 900.0
    switchback_every_m: float = 1000.0
    margin_m: float = 150.0


def mountain_layout(*, seed: int, extent_m: float, params: MountainParams | None = None) -> Layout:
    """A mountain layout in the local frame ``[0, extent_m]²``.

    Parameters
    ----------
    seed : int
    extent_m : float
    params : MountainParams, optional

    Returns
    -------
    Layout
        ``switchbacks`` holds the hairpin centres; below about 800 m of
        extent fewer than three hairpins may fit.
    """
    p = params or MountainParams()
    e = float(extent_m)
    gen = rng(seed, "mountain", "axis")
    heading = float(gen.uniform(0.0, math.pi))
    centre = np.array([e / 2, e / 2]) + gen.uniform(-0.1, 0.1, 2) * e
    length = 1.6 * e + 2 * p.margin_m
    axis = finish(graph_curve(gen, origin=centre - unit(heading) * length / 2, heading=heading,
                              length=length, knot_spacing=max(300.0, e / 3),
                              amplitude=min(0.04 * e, 90.0), min_radius_m=250.0))
    axis = axis.intersection(shapely.box(-p.margin_m, -p.margin_m, e + p.margin_m,
                                         e + p.margin_m))
    if axis.geom_type != "LineString":
        axis = max(axis.geoms, key=lambda g: g.length)
    net = Net((0.0, 0.0, e, e), rules=Rules(separation_m=55.0, junction_gap_m=90.0,
                                             bridge_angle_deg=40.0))
    net.add_river(River(axis, float(gen.uniform(*p.river_width_m))))
    valley = _valley_road(net, rng(seed, "mountain", "valley"), p)
    ends: list[tuple[Point, float, int]] = []
    centres: list[Point] = []
    n_sw = max(2, round(e / p.switchback_every_m))
    for k in range(n_sw):
        _switchback(net, rng(seed, "mountain", "switchback", k), valley, p, ends, centres)
    gen = rng(seed, "mountain", "tracks")
    wanted = max(2, int(e / 700.0))
    for _ in range(10 * wanted):
        if _track(net, gen, valley, ends):
            wanted -= 1
            if wanted == 0:
                break
    rural = RuralParams(secondary_radius_m=40.0)
    for _ in range(30):
        if branch(net, gen, rural, "driveway", ends) is not None:
            break
    floor = float(gen.uniform(*p.floor_m))
    zone = shapely.box(-60.0, -60.0, e + 60.0, e + 60.0).difference(axis.buffer(floor))
    dress_p = DressParams(canopy_every_m=400.0, low_contrast_every_m=2500.0, house_every_m=700.0,
                          parking_lot=False, forest_fraction=0.9, field_spacing_m=(110.0, 200.0),
                          verge_m=2.5, zone_cover="meadow")
    relief = float(np.clip(p.relief_per_m * e, 20.0, p.max_relief_m))
    return dress(net, seed=seed, kind="mountain", dead_ends=ends, pairs=[], fade_road=None,
                 relief_m=relief, params=dress_p, forest_zone=zone, switchbacks=tuple(centres))


def _valley_road(net: Net, gen: Generator, p: MountainParams) -> int:
    """The road along the river on the valley floor, crossing it once on a bridge."""
    river = net.rivers[0]
    axis = river.geometry
    side = 1.0 if gen.random() < 0.5 else -1.0
    width = float(gen.uniform(*p.valley_road_width_m))
    off = river.width_m / 2 + float(gen.uniform(35.0, 60.0))
    n = max(math.ceil(axis.length / 0.5), 1)
    s = np.linspace(0.0, axis.length, n + 1)
    offsets = np.full(n + 1, side * off)
    e = net.bounds[2] - net.bounds[0]
    if e >= 700.0:
        s_x, half = float(gen.uniform(0.35, 0.65)) * axis.length, 100.0
        ramp = np.clip((s - (s_x - half)) / (2 * half), 0.0, 1.0)
        offsets = side * off * np.cos(math.pi * ramp)
    pts = offset_along(axis, 0.0, axis.length, offsets)
    return net.add(finish(pts), road_class="main", width_m=width, surface="dark",
                   material="asphalt")


def _up_slope(net: Net, line: LineString, s: float) -> np.ndarray:
    """Unit normal of `line` at `s` pointing away from the river (up the slope)."""
    t = tangent_at(line, s)
    n = np.array([-t[1], t[0]])
    a = np.asarray(line.interpolate(s).coords[0])
    river = net.rivers[0].geometry
    q = np.asarray(river.interpolate(river.project(Point(a))).coords[0])
    return n if float(np.dot(n, a - q)) >= 0 else -n


def _switchback_moves(gen: Generator, p: MountainParams, hairpins: int, shrink: float,
                      sigma: float) -> list[Move]:
    beta = math.radians(float(gen.uniform(*p.leg_climb_deg)))
    moves: list[Move] = [("S", float(gen.uniform(25.0, 40.0))),
                         ("A", 30.0, sigma * (math.pi / 2 - beta))]
    for k in range(hairpins):
        moves.append(("S", shrink * float(gen.uniform(*p.leg_length_m))))
        turn = -sigma * (-1.0) ** k * (math.pi - 2 * beta)
        moves.append(("A", float(gen.uniform(*p.hairpin_radius_m)), turn))
    moves.append(("S", shrink * float(gen.uniform(*p.leg_length_m))))
    return moves


def _switchback(net: Net, gen: Generator, valley: int, p: MountainParams,
                ends: list[tuple[Point, float, int]], centres: list[Point]) -> None:
    """A road climbing from the valley road in legs joined by hairpins (radius 15–30 m)."""
    line_v = net.line(valley)
    inner = net.box.buffer(-30.0)
    for attempt in range(40):
        hairpins = max(6 - attempt // 6, 2)
        shrink = 0.92 ** (attempt % 6)
        s = float(gen.uniform(0.1, 0.9)) * line_v.length
        start = line_v.interpolate(s)
        if not net.junction_free(valley, s) or not net.box.buffer(-80.0).contains(start):
            continue
        up = _up_slope(net, line_v, s)
        sigma = 1.0 if gen.random() < 0.5 else -1.0
        moves = _switchback_moves(gen, p, hairpins, shrink, sigma)
        pts, arcs = turtle(start.coords[0], heading_of(up) + float(gen.normal(0.0, 0.05)), moves)
        line = finish(pts)
        width = float(gen.uniform(*p.switchback_width_m))
        if not inner.contains(line) or net.river_gap(line) < 35.0:
            continue
        if not net.fits(line, width_m=width, ends=[(valley, s)], river_crossings=0):
            continue
        light = gen.random() < 0.5
        rid = net.add(line, road_class="switchback", width_m=width,
                      surface="light" if light else "dark",
                      material="gravel" if light else "asphalt", ends=[(valley, s)])
        t = tangent_at(line, line.length - 1.0)
        ends.append((Point(line.coords[-1]), heading_of(t), rid))
        centres.extend(Point(c) for c in arcs[1:])
        return


def _track(net: Net, gen: Generator, valley: int, ends: list[tuple[Point, float, int]]) -> bool:
    """A gravel track leaving the valley road and traversing the slope, gently climbing.

    It ends at a hut inside the image or runs off it; returns whether it was placed.
    """
    line_v = net.line(valley)
    s = float(gen.uniform(0.05, 0.95)) * line_v.length
    if not net.junction_free(valley, s) or not net.box.buffer(-40.0).contains(
            line_v.interpolate(s)):
        return False
    up = _up_slope(net, line_v, s)
    climb = math.radians(float(gen.uniform(20.0, 35.0)))
    heading = heading_of(up) + (1.0 if gen.random() < 0.5 else -1.0) * (math.pi / 2 - climb)
    length = float(gen.uniform(400.0, 1000.0))
    pts = graph_curve(gen, origin=line_v.interpolate(s).coords[0], heading=heading, length=length,
                      knot_spacing=150.0, amplitude=20.0, min_radius_m=40.0, flat_start=True)
    if min_radius(pts) < 40.0:
        return False
    line = finish(pts)
    width = float(gen.uniform(3.5, 5.0))
    e = net.bounds[2] - net.bounds[0]
    exits = not net.box.buffer(-40.0).contains(Point(line.coords[-1]))
    if exits:
        line = leave_margin(line, e, 150.0)
        if line is None:
            return False
    if not net.fits(line, width_m=width, ends=[(valley, s)], river_crossings=0):
        return False
    rid = net.add(line, road_class="secondary", width_m=width, surface="light", material="gravel",
                  ends=[(valley, s)])
    if not exits:
        t = tangent_at(line, line.length - 1.0)
        ends.append((Point(line.coords[-1]), heading_of(t), rid))
    return True
