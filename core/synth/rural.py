"""The rural scene: a sparse road network over fields, forests, a river and farms.

The network is what the road linker is designed for (Fischler & Heller,
"Automated Techniques for Road Network Modeling", SRI report, Appendix 2,
§4 "Algorithm Performance": rural roads, relatively uncorrelated, with few
intersections, occupying less than about 1/50 of the image). It is sized to
the extent: main roads every ~2.8 km in two crossing families (X-junctions),
secondary roads that leave them at T-junctions and run to another road or
off the image, dead-end roads to farms, driveways of 300 m and more (the
report's spurs, §6), one frontage road closer than 50 m to a main road (the
ambiguous parallel pair of §6), a track that fades out, and a parking lot;
roads are added until their area reaches :attr:`RuralParams.road_fraction`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.ops
from numpy.random import Generator
from shapely import LineString, Point

from delineate.core.synth.curves import finish, graph_curve, heading_of, hermite, min_radius, offset_along
from delineate.core.synth.curves import tangent_at as _tangent
from delineate.core.synth.landcover import dress
from delineate.core.synth.layout import Layout, ParallelPair, River, Road
from delineate.core.synth.net import Net, Rules
from delineate.core.synth.noise import rng

__all__ = ["RuralParams", "branch", "leave_margin", "rural_layout"]


@dataclass(frozen=True)
class RuralParams:
    """Sizes of the rural layout (metres unless stated).

    Attributes
    ----------
    main_spacing_m : float
        Mean distance between main roads of one family.
    main_width_m, secondary_width_m, driveway_width_m : (float, float)
        Width ranges (main 7–12, secondary 4–7, driveway 3–4.5).
    main_radius_m, secondary_radius_m, driveway_radius_m : float
        Least radius of curvature.
    spur_m : (float, float)
        Driveway lengths; ≥ 300 m, the report's least spur length (§6).
    frontage_offset_m, frontage_length_m : (float, float)
        The parallel pair: separation (< 50 m, §6) and parallel length.
    river_width_m : (float, float)
    road_fraction : float
        Target share of the image covered by roads (< 1/50, §4).
    margin_m : float
        Roads and rivers run this far past the extent.
    """

    main_spacing_m: float = 2800.0
    main_width_m: tuple[float, float] = (7.0, 12.0)
    secondary_width_m: tuple[float, float] = (4.0, 7.0)
    driveway_width_m: tuple[float, float] = (3.0, 4.5)
    main_radius_m: float = 100.0
    secondary_radius_m: float = 50.0
    driveway_radius_m: float = 30.0
    spur_m: tuple[float, float] = (320.0, 600.0)
    frontage_offset_m: tuple[float, float] = (22.0, 38.0)
    frontage_length_m: tuple[float, float] = (310.0, 480.0)
    river_width_m: tuple[float, float] = (20.0, 40.0)
    road_fraction: float = 1.0 / 60.0
    margin_m: float = 150.0


def rural_layout(*, seed: int, extent_m: float, params: RuralParams | None = None) -> Layout:
    """A rural layout in the local frame ``[0, extent_m]²``.

    Parameters
    ----------
    seed : int
    extent_m : float
    params : RuralParams, optional

    Returns
    -------
    Layout
        Below about 800 m of extent not every feature fits; what fits is placed.
    """
    p = params or RuralParams()
    e = float(extent_m)
    for attempt in range(8):  # a small scene may leave no room for the parallel pair: redraw
        theta = float(rng(seed, "rural", "theta", attempt).uniform(0.0, math.pi))
        net = Net((0.0, 0.0, e, e), rules=Rules())
        for river in _rivers(rng(seed, "rural", "river", attempt), e, theta + math.pi / 4, p):
            net.add_river(river)
        _mains(net, rng(seed, "rural", "mains", attempt), e, theta, p)
        ends: list[tuple[Point, float, int]] = []
        pairs = _frontage(net, rng(seed, "rural", "frontage", attempt), p, ends)
        if pairs:
            break
    gen = rng(seed, "rural", "spur")
    for _ in range(60):
        if branch(net, gen, p, "driveway", ends) is not None:
            break
    fade = _fade_track(net, rng(seed, "rural", "fade"), p, ends)
    _fill(net, rng(seed, "rural", "fill"), e, p, ends)
    _ensure_polarity(net)
    return dress(net, seed=seed, kind="rural", dead_ends=ends, pairs=pairs, fade_road=fade,
                 relief_m=min(40.0, 8.0 + 0.01 * e))


def _rivers(gen: Generator, e: float, heading: float, p: RuralParams) -> list[River]:
    n = 1 if e < 20000 else round(e / 20000)
    out = []
    for k in range(n):
        h = heading + float(gen.uniform(-0.1, 0.1))
        off = ((k + 0.5) / n - 0.5) * e * 0.9 + float(gen.uniform(-0.15, 0.15)) * e / n
        width = float(gen.uniform(*p.river_width_m))
        centre = np.array([e / 2, e / 2]) + off * np.array([-math.sin(h), math.cos(h)])
        length = 1.6 * e + 2 * p.margin_m
        start = centre - length / 2 * np.array([math.cos(h), math.sin(h)])
        pts = graph_curve(gen, origin=start, heading=h, length=length,
                          knot_spacing=max(250.0, min(900.0, e / 4)),
                          amplitude=min(0.05 * e, 150.0), min_radius_m=max(150.0, 5 * width))
        out.append(River(_clip_margin(finish(pts), e, p.margin_m), width))
    return out


def _clip_margin(line: LineString, e: float, margin: float) -> LineString:
    """The longest piece of `line` inside the extent grown by `margin`."""
    clipped = line.intersection(shapely.box(-margin, -margin, e + margin, e + margin))
    parts = [g for g in getattr(clipped, "geoms", [clipped]) if g.geom_type == "LineString"]
    return max(parts, key=lambda g: g.length) if parts else line


def _mains(net: Net, gen: Generator, e: float, theta: float, p: RuralParams) -> None:
    m = max(1, round(e / p.main_spacing_m))
    families: list[list[int]] = [[], []]
    for fam in (0, 1):
        base = theta + fam * math.pi / 2
        normal = np.array([-math.sin(base), math.cos(base)])
        for i in range(m):
            for attempt in range(30):
                h = base + float(gen.normal(0.0, 0.06))
                off = ((i + 0.5) / m - 0.5) * e + float(gen.uniform(-0.2, 0.2)) * e / m
                centre = np.array([e / 2, e / 2]) + off * normal
                length = 1.6 * e + 2 * p.margin_m
                start = centre - length / 2 * np.array([math.cos(h), math.sin(h)])
                pts = graph_curve(gen, origin=start, heading=h, length=length,
                                  knot_spacing=float(gen.uniform(350.0, 600.0)),
                                  amplitude=min(0.04 * e, 70.0), min_radius_m=p.main_radius_m)
                line = _clip_margin(finish(pts), e, p.margin_m)
                width = float(gen.uniform(*p.main_width_m))
                relaxed = attempt >= 20
                if _main_ok(net, line, width, families[1 - fam], e, relaxed):
                    surface, material = ("light", "concrete") if gen.random() < 0.2 else (
                        "dark", "asphalt")
                    rid = net.add(line, road_class="main", width_m=width, surface=surface,
                                  material=material)
                    _record_crossings(net, rid, families[1 - fam])
                    families[fam].append(rid)
                    break


def _main_ok(net: Net, line: LineString, width: float, others: list[int], e: float,
             relaxed: bool) -> bool:
    old = net.rules
    net.rules = Rules(separation_m=max(old.separation_m, min(300.0, e / 4)),
                      bridge_angle_deg=25.0 if relaxed else 40.0)
    try:
        ok = net.fits(line, width_m=width, crossings=others,
                      river_crossings=len(net.rivers) + 1)
    finally:
        net.rules = old
    for rid in others:
        hits = line.intersection(net.line(rid))
        if len(shapely.get_coordinates(hits)) > 1 or (not hits.is_empty
                                                       and net.river_gap(hits) < 60.0):
            return False  # one crossing, not on a bridge
    return ok and line.intersects(net.box.buffer(-0.15 * e))


def _record_crossings(net: Net, rid: int, others: list[int]) -> None:
    line = net.line(rid)
    for other in others:
        for x, y in shapely.get_coordinates(line.intersection(net.line(other))):
            pt = Point(x, y)
            net.junctions[rid].append(float(line.project(pt)))
            net.junctions[other].append(float(net.line(other).project(pt)))


def _frontage(net: Net, gen: Generator, p: RuralParams,
              ends: list[tuple[Point, float, int]]) -> list[ParallelPair]:
    mains = [r.road_id for r in net.roads if r.road_class == "main"]
    for _ in range(40 if mains else 0):
        main = int(gen.choice(mains))
        off, length = float(gen.uniform(*p.frontage_offset_m)), float(gen.uniform(*p.frontage_length_m))
        lead = 1.7 * off
        s0 = net.free_stretch(gen, main, lead + length, margin=45.0, inside=25.0)
        if s0 is None:
            continue
        side = 1.0 if gen.random() < 0.5 else -1.0
        line = _frontage_line(net.line(main), s0, lead, length, side * off)
        width = float(gen.uniform(4.0, 6.0))
        if line is None or not net.fits(line, width_m=width, ends=[(main, s0)],
                                        parallel_ok=[main], river_crossings=0):
            continue
        if not net.box.buffer(-25.0).contains(Point(line.coords[-1])):
            continue
        surface, material = ("dark", "asphalt") if gen.random() < 0.5 else ("light", "gravel")
        rid = net.add(line, road_class="frontage", width_m=width, surface=surface,
                      material=material, ends=[(main, s0)])
        ends.append(_end_of(line, rid))
        return [ParallelPair(main, rid, off, length)]
    return []


def _frontage_line(main: LineString, s0: float, lead: float, length: float,
                   off: float) -> LineString | None:
    """Connector leaving `main` at 50° at `s0`, then the offset run of `length`."""
    t0 = _tangent(main, s0)
    ang = heading_of(t0) + math.copysign(math.radians(50.0), off)
    start = np.asarray(main.interpolate(s0).coords[0])
    run = offset_along(main, s0 + lead, s0 + lead + length, off)
    conn = hermite(start, (math.cos(ang), math.sin(ang)), run[0], _tangent(main, s0 + lead),
                   tension=0.9)
    if min_radius(conn) < 12.0:
        return None
    return finish(np.vstack([conn, run[1:]]))


def _end_of(line: LineString, rid: int) -> tuple[Point, float, int]:
    t = _tangent(line, line.length - 1.0)
    return Point(line.coords[-1]), heading_of(t), rid


def branch(net: Net, gen: Generator, p: RuralParams, kind: str,
           ends: list[tuple[Point, float, int]], *, fade: bool = False) -> int | None:
    """Try once to add a road leaving a main or secondary road at a T-junction.

    The road leaves the host road nearest to a random point of the scene,
    towards that point, so that roads fill the scene evenly.

    Parameters
    ----------
    net : Net
    gen : numpy.random.Generator
    p : RuralParams
    kind : {"through", "dead_end", "driveway"}
        ``through`` runs to the first road it meets (a second T) or off the
        image; ``dead_end`` (a secondary road) and ``driveway`` (a spur of
        ≥ 300 m, report §6) end at a building.
    ends : list
        Dead ends are appended here (position, heading, road id).
    fade : bool
        Make the track whose end fades out.

    Returns
    -------
    int or None
        The new road's id, or None when the try broke a placement rule.
    """
    found = _host_towards(net, gen)
    if found is None:
        return None
    host, s, side = found
    if not net.junction_free(host.road_id, s) or not net.box.buffer(-30.0).contains(
            host.geometry.interpolate(s)):
        return None
    t = _tangent(host.geometry, s)
    heading = heading_of(np.array([-t[1], t[0]]) * side) + float(gen.normal(0.0, 0.2))
    start = np.asarray(host.geometry.interpolate(s).coords[0])
    spec = _BRANCH_SPECS[kind]
    length = float(gen.uniform(*spec["length"])) if kind != "driveway" else float(
        gen.uniform(*p.spur_m))
    if fade:
        length = float(gen.uniform(250.0, 420.0))
    reach = length + 80.0 if kind != "through" else min(
        1.6 * (net.bounds[2] - net.bounds[0]) + 400.0, 5000.0)
    pts = graph_curve(gen, origin=start, heading=heading, length=reach,
                      knot_spacing=float(gen.uniform(*spec["knots"])),
                      amplitude=float(gen.uniform(*spec["amplitude"])),
                      min_radius_m=p.driveway_radius_m if kind == "driveway" else p.secondary_radius_m,
                      flat_start=True)
    line = finish(pts)
    return _place_branch(net, gen, p, kind, line, host.road_id, s, length, ends, fade)


_BRANCH_SPECS: dict[str, dict[str, tuple[float, float]]] = {
    "through": {"length": (0.0, 0.0), "knots": (150.0, 300.0), "amplitude": (15.0, 60.0)},
    "dead_end": {"length": (400.0, 1200.0), "knots": (120.0, 250.0), "amplitude": (10.0, 45.0)},
    "driveway": {"length": (0.0, 0.0), "knots": (90.0, 180.0), "amplitude": (5.0, 30.0)},
}


def _host_towards(net: Net, gen: Generator) -> tuple[Road, float, float] | None:
    """A host road near a random point, the arc position facing it and the side it lies on."""
    x0, y0, x1, y1 = net.bounds
    target = Point(gen.uniform(x0, x1), gen.uniform(y0, y1))
    for pad in (300.0, 1200.0, 4000.0):
        near = [(g.distance(target), int(k[1])) for k, g in net.index.near(target, pad)  # type: ignore[index]
                if net.is_host(int(k[1]))]  # type: ignore[index]
        if near:
            break
    else:
        return None
    host = net.roads[min(near)[1]]
    s = float(np.clip(host.geometry.project(target) + gen.normal(0.0, 40.0), 0.0, host.length_m))
    t = _tangent(host.geometry, s)
    rel = np.asarray(target.coords[0]) - np.asarray(host.geometry.interpolate(s).coords[0])
    cross = t[0] * rel[1] - t[1] * rel[0]
    side = (1.0 if gen.random() < 0.5 else -1.0) if abs(cross) < 1e-9 else float(np.sign(cross))
    return host, s, side


def _first_hit(net: Net, line: LineString, host: int) -> tuple[float, int, Point] | None:
    best: tuple[float, int, Point] | None = None
    for key, geom in net.index.near(line, 5.0):
        rid = int(key[1])  # type: ignore[index]
        hits = line.intersection(geom)
        for x, y in shapely.get_coordinates(hits):
            d = float(line.project(Point(x, y)))
            if d < 5.0 and rid == host:
                continue
            if best is None or d < best[0]:
                best = (d, rid, Point(x, y))
    return best


def _place_branch(net: Net, gen: Generator, p: RuralParams, kind: str, line: LineString,
                  host: int, s: float, length: float, ends: list[tuple[Point, float, int]],
                  fade: bool) -> int | None:
    hit = _first_hit(net, line, host)
    joins = [(host, s)]
    if kind == "through":
        if hit is not None:
            d, other, pt = hit
            if other in net.no_attach or d < 150.0:
                return None
            line = _cut_to(line, d, pt)
            joins.append((other, float(net.line(other).project(pt))))
        else:
            exit_line = leave_margin(line, net.bounds[2] - net.bounds[0], p.margin_m)
            if exit_line is None:
                return None
            line = exit_line
    else:
        if hit is not None and hit[0] < length + 70.0:
            return None
        line = _cut_to(line, length, None)
        if not net.box.buffer(-40.0).contains(Point(line.coords[-1])):
            return None
    width = _width(gen, p, kind, fade)
    if not net.fits(line, width_m=width, ends=joins, river_crossings=0 if kind == "driveway" else 1):
        return None
    surface, material = _surface(gen, kind, fade)
    rid = net.add(line, road_class="driveway" if kind == "driveway" else "secondary",
                  width_m=width, surface=surface, material=material, ends=joins,
                  attachable=kind != "driveway" and not fade,
                  fade_m=float(gen.uniform(80.0, 120.0)) if fade else 0.0)
    if kind != "through" and not fade:
        ends.append(_end_of(line, rid))
    return rid


def leave_margin(line: LineString, e: float, margin: float) -> LineString | None:
    """`line` up to where it leaves the extent grown by `margin`; None if it never does."""
    frame = shapely.box(-margin, -margin, e + margin, e + margin).exterior
    hits = line.intersection(frame)
    if hits.is_empty:
        return None
    d = min(float(line.project(Point(x, y))) for x, y in shapely.get_coordinates(hits))
    return _cut_to(line, d, None)


def _cut_to(line: LineString, d: float, pt: Point | None) -> LineString:
    piece = shapely.ops.substring(line, 0.0, d)
    coords = np.asarray(piece.coords)
    if pt is not None:
        coords[-1] = (pt.x, pt.y)
    coords[0] = line.coords[0]
    return LineString(coords)


def _width(gen: Generator, p: RuralParams, kind: str, fade: bool) -> float:
    if fade:
        return float(gen.uniform(4.0, 4.6))
    rng_w = p.driveway_width_m if kind == "driveway" else p.secondary_width_m
    return float(gen.uniform(*rng_w))


def _surface(gen: Generator, kind: str, fade: bool) -> tuple[str, str]:
    u = float(gen.random())
    if fade or kind == "driveway":
        return ("light", "gravel") if u < 0.8 else ("dark", "asphalt")
    if u < 0.55:
        return "dark", "asphalt"
    return ("light", "gravel") if u < 0.8 else ("light", "concrete")


def _fade_track(net: Net, gen: Generator, p: RuralParams,
                ends: list[tuple[Point, float, int]]) -> int | None:
    for _ in range(60):
        rid = branch(net, gen, p, "dead_end", ends, fade=True)
        if rid is not None:
            return rid
    return None


def _fill(net: Net, gen: Generator, e: float, p: RuralParams,
          ends: list[tuple[Point, float, int]]) -> None:
    """Add secondary roads and driveways until the road area reaches the target fraction."""
    target = p.road_fraction * e * e
    area = sum(net.inside[r.road_id] * r.width_m for r in net.roads)
    kinds = ("through", "dead_end", "driveway")
    expected = max(target / (900.0 * 5.0), 3.0)
    attempts, budget = 0, int(40 * expected) + 60
    while area < target and attempts < budget:
        attempts += 1
        kind = kinds[int(gen.choice(3, p=(0.4, 0.2, 0.4)))]
        rid = branch(net, gen, p, kind, ends)
        if rid is not None:
            r = net.roads[rid]
            area += net.inside[rid] * r.width_m


def _ensure_polarity(net: Net) -> None:
    """Both polarities among the visible main and secondary roads (light and dark, §4)."""
    cands = [r for r in net.roads if r.road_class in ("main", "secondary") and r.fade_m == 0]
    surfaces = {r.surface for r in cands}
    if len(cands) < 2 or len(surfaces) == 2:
        return
    r = max(cands[1:], key=lambda x: net.inside[x.road_id])
    light = r.surface == "dark"
    net.roads[r.road_id] = dataclasses.replace(r, surface="light" if light else "dark",
                                               material="concrete" if light else "asphalt")
