"""What a scene's files say about it: the reference road graph, the don't-evaluate regions, scene.json.

The reference is built from the drawn centrelines clipped to the image
extent with :func:`delineate.core.linework.build_line_graph`, which puts vertices at
every crossing (X-junctions), at every T where a road starts on another one,
and at the dead ends; each edge carries the attributes of the road it is a
piece of (width as drawn, surface, class) and how much of it is hidden under
canopy or drawn with low contrast. The format is the project's road-graph
GeoJSON (docs/architecture.md, the road graph GeoJSON).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely import Point
from shapely.geometry.base import BaseGeometry

from delineate.core.linework import LineGraph, build_line_graph
from delineate.core.synth.layout import CanopyPatch, Layout, Road
from delineate.core.synth.net import chop
from delineate.core.synth.palette import RenderStyle
from delineate.core.vector import Feature

__all__ = ["BORDER_M", "Reference", "dont_evaluate_features", "graph_summary",
           "reference_features", "scene_document"]

#: Width of the border strip excluded from evaluation: two pixels at the
#: coarsest LD resolution (2 × 8 m).
BORDER_M = 16.0

_SNAP_M = 0.5


def _edge_road(graph: LineGraph, layout: Layout) -> list[Road]:
    """The road each edge of the graph is a piece of (found at the edge's midpoint)."""
    lines = layout.reference_lines()
    tree = shapely.STRtree([g for _, g in lines])
    roads = {r.road_id: r for r in layout.roads}
    mids = [e.geometry.interpolate(0.5, normalized=True) for e in graph.edges]
    idx = tree.nearest(mids) if mids else np.zeros(0, int)
    return [roads[lines[int(i)][0]] for i in idx]


def _overlap(edges: np.ndarray, areas: list[BaseGeometry]) -> np.ndarray:
    """Length of each edge inside the areas (which do not overlap one another)."""
    out = np.zeros(len(edges))
    if not len(edges) or not areas:
        return out
    geoms = np.asarray(areas, dtype=object)
    e_idx, a_idx = shapely.STRtree(geoms).query(edges, predicate="intersects")
    np.add.at(out, e_idx, shapely.length(shapely.intersection(edges[e_idx], geoms[a_idx])))
    return out


def _flags(edge: BaseGeometry, road: Road, occluded: float, low: bool, bridge: bool) -> list[str]:
    flags = []
    if occluded > 0:
        flags.append("occluded")
    if low:
        flags.append("low_contrast")
    if road.fade_m > 0 and edge.distance(Point(road.geometry.coords[-1])) < 1.0:
        flags.append("fades_out")
    if bridge:
        flags.append("bridge")
    if road.hidden:
        flags.append("partly_erased")
    return flags


@dataclass(frozen=True, eq=False)
class Reference:
    """The reference road graph of a layout.

    Attributes
    ----------
    features : list of core.vector.Feature
        One LineString per edge (``kind="road"``, ``edge_id``, ``from``,
        ``to``, ``length_m``, ``width_m``, ``surface``, ``road_class``,
        ``occluded_fraction``, ``low_contrast``, ``confidence``, ``dubious``,
        ``flags``, ``road_id``), then one Point per vertex (``kind="vertex"``,
        ``vertex_id``, ``degree``); layout CRS coordinates.
    graph : core.linework.LineGraph
    edge_roads : list of Road
        The road each edge is a piece of.
    """

    features: list[Feature]
    graph: LineGraph
    edge_roads: list[Road]


def reference_features(layout: Layout) -> Reference:
    """The reference road graph of a layout (vertices at the true intersections).

    Parameters
    ----------
    layout : Layout

    Returns
    -------
    Reference
    """
    graph = build_line_graph([g for _, g in layout.reference_lines()], snap_tolerance=_SNAP_M)
    edges = np.asarray([e.geometry for e in graph.edges], dtype=object)
    occluded = _overlap(edges, [p.geometry for p in layout.canopy])
    low = _overlap(edges, [s.geometry.buffer(0.05) for s in layout.low_contrast])
    water = np.asarray([g for r in layout.rivers for g in chop(r.geometry)], dtype=object)
    bridged = set(shapely.STRtree(water).query(edges, predicate="intersects")[0].tolist()) \
        if len(water) and len(edges) else set()
    feats = []
    roads = _edge_road(graph, layout)
    for i, (edge, road) in enumerate(zip(graph.edges, roads, strict=True)):
        length = edge.length
        frac = float(occluded[i] / length) if length else 0.0
        is_low = bool(low[i] >= 5.0)
        feats.append(Feature(edge.geometry, {
            "kind": "road", "edge_id": i, "from": edge.u, "to": edge.v,
            "length_m": round(length, 3), "width_m": round(road.width_m, 3),
            "surface": road.surface, "road_class": road.road_class,
            "occluded_fraction": round(min(frac, 1.0), 4), "low_contrast": is_low,
            "confidence": 1.0, "dubious": False, "road_id": road.road_id,
            "flags": _flags(edge.geometry, road, frac, is_low, i in bridged)}))
    for v, ((x, y), deg) in enumerate(zip(graph.nodes, graph.degree, strict=True)):
        feats.append(Feature(Point(x, y), {"kind": "vertex", "vertex_id": v, "degree": int(deg)}))
    return Reference(feats, graph, roads)


def dont_evaluate_features(layout: Layout) -> list[Feature]:
    """Regions excluded from evaluation: the image border strip and the ambiguous places.

    Parameters
    ----------
    layout : Layout

    Returns
    -------
    list of core.vector.Feature
        Polygons with a ``reason`` property.
    """
    box = layout.extent
    border = box.difference(box.buffer(-BORDER_M, join_style="mitre"))
    feats = [Feature(border, {"reason": "image border"})]
    for amb in layout.ambiguities:
        clipped = amb.geometry.intersection(box)
        if not clipped.is_empty:
            feats.append(Feature(clipped, {"reason": amb.reason}))
    return feats


def graph_summary(ref: Reference, layout: Layout) -> dict[str, Any]:
    """Total length, junction counts by degree, dead ends (away from the border), road area.

    Parameters
    ----------
    ref : Reference
    layout : Layout

    Returns
    -------
    dict
    """
    graph = ref.graph
    deg = graph.degree
    inner = layout.extent.buffer(-1.0)
    ends = [i for i, d in enumerate(deg) if d == 1]
    dead = sum(1 for i in ends if inner.contains(Point(graph.nodes[i])))
    counts = Counter(int(d) for d in deg if d >= 3)
    area = sum(e.length * r.width_m for e, r in zip(graph.edges, ref.edge_roads, strict=True))
    return {"road_length_m": round(graph.total_length, 2), "edges": len(graph.edges),
            "vertices": len(graph.nodes), "junctions_by_degree": {str(k): counts[k]
                                                                 for k in sorted(counts)},
            "dead_ends": dead, "border_ends": len(ends) - dead,
            "road_area_fraction": round(area / layout.extent.area, 5)}


def _covered(layout: Layout, patch: CanopyPatch) -> list[dict[str, float]]:
    """The stretch of each covered road between the first and the last point under the crowns."""
    out = []
    for rid in patch.road_ids:
        line = layout.road(rid).geometry
        pts = shapely.get_coordinates(line.intersection(patch.geometry))
        if len(pts):
            s = shapely.line_locate_point(line, shapely.points(pts))
            out.append({"road_id": rid, "start_m": round(float(s.min()), 2),
                        "end_m": round(float(s.max()), 2)})
    return out


def _bounds(g: BaseGeometry) -> list[float]:
    return [round(float(v), 3) for v in g.bounds]


def _occlusions(layout: Layout) -> dict[str, Any]:
    return {
        "canopy": {"patches": [{"bounds": _bounds(p.geometry), "crowns": len(p.crowns),
                                "road_ids": list(p.road_ids), "stretches": _covered(layout, p),
                                "occluded_m": round(p.occluded_m, 2),
                                "height_m": [round(float(p.crowns[:, 3].min()), 2),
                                             round(float(p.crowns[:, 3].max()), 2)]}
                               for p in layout.canopy],
                   "occluded_road_m": round(sum(p.occluded_m for p in layout.canopy), 2)},
        "low_contrast": [{"road_id": s.road_id, "start_m": round(s.start_m, 2),
                          "end_m": round(s.end_m, 2), "length_m": round(s.end_m - s.start_m, 2)}
                         for s in layout.low_contrast],
        "erased": {"pieces": [shapely.to_wkt(g, rounding_precision=3) for g in layout.erased],
                   "length_m": round(sum(g.length for g in layout.erased), 2)},
        "ambiguities": [{"reason": a.reason, "bounds": _bounds(a.geometry)}
                        for a in layout.ambiguities],
    }


def _scenery(layout: Layout) -> dict[str, Any]:
    box = layout.extent
    furrowed = [f.furrow_period_m for f in layout.fields if f.furrow_period_m > 0]
    return {
        "rivers": [{"centerline_wkt": shapely.to_wkt(r.geometry, rounding_precision=2),
                    "width_m": round(r.width_m, 2)} for r in layout.rivers],
        "buildings": len(layout.buildings),
        "lots": [{"bounds": _bounds(lt.geometry), "material": lt.material} for lt in layout.lots],
        "fields": {"count": len(layout.fields), "furrowed": len(furrowed),
                   "furrow_period_m": [round(min(furrowed, default=0.0), 2),
                                       round(max(furrowed, default=0.0), 2)]},
        "forests": {"count": len(layout.forests),
                    "area_fraction": round(sum(f.geometry.intersection(box).area
                                               for f in layout.forests) / box.area, 4)},
        "trees": len(layout.trees),
        "parallel_pairs": [{"road_a": p.road_a, "road_b": p.road_b,
                            "separation_m": round(p.separation_m, 2),
                            "length_m": round(p.length_m, 2)} for p in layout.parallel_pairs],
        "switchbacks": {"count": len(layout.switchbacks),
                        "centres": [[round(p.x, 2), round(p.y, 2)] for p in layout.switchbacks]},
    }


def scene_document(layout: Layout, style: RenderStyle, ref: Reference,
                   header: dict[str, Any]) -> dict[str, Any]:
    """The content of scene.json: what was drawn, and the summary.

    Parameters
    ----------
    layout : Layout
    style : RenderStyle
    ref : Reference
        The reference graph.
    header : dict
        Generator arguments, CRS, extent and file names (put first).

    Returns
    -------
    dict
        JSON-ready.
    """
    doc = dict(header)
    doc["roads"] = [{"id": r.road_id, "class": r.road_class, "width_m": round(r.width_m, 3),
                     "surface": r.surface, "material": r.material,
                     "length_m": round(r.geometry.intersection(layout.extent).length, 2),
                     "fade_m": round(r.fade_m, 2)} for r in layout.roads]
    doc.update(_occlusions(layout))
    doc.update(_scenery(layout))
    doc["imaging"] = {"noise_sigma_dn": round(style.noise_sigma, 3),
                      "blur_sigma_px": round(style.blur_sigma, 3),
                      "sun_azimuth_deg": round(style.sun_azimuth, 2),
                      "sun_elevation_deg": round(style.sun_elevation, 2),
                      "hillshade_strength": style.shade_strength}
    doc["relief_m"] = round(layout.relief_m, 1)
    doc["summary"] = graph_summary(ref, layout)
    return doc
