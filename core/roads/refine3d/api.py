"""The high-resolution analysis in one call, :func:`refine_3d`.

Stages, as the report orders them [1]_ (timings in ``report["timings_s"]``):

1. ``elevation``: the DEM and the DSM (or both gridded from a LAS/LAZ cloud)
   over the roads, in metres (:mod:`.elevation`, :mod:`.las`);
2. ``monoplot``: resample, snake, z from the DEM (:mod:`.monoplot`);
3. ``images``: every image onto the graph's CRS with its gradients (:mod:`.imagery`);
4. ``visibility``: footprint, data, canopy occlusion, contrast and resolution
   filters, best few images per edge (:mod:`.visibility`);
5. ``width_search`` and ``ribbon_fit``: the two optimisation phases (:mod:`.ribbon`), which
   place the centre line;
6. ``edges``: the width measured from the road surface's edges on the images, and the centre
   moved to their midpoint (:mod:`.edges`);
7. ``attributes``: the 3-D centre lines generalised, attributes, flags,
   confidence and ribbon polygons (:mod:`.attributes`).

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1, "The High-Resolution Analysis Phase".
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
from pyproj import CRS
from scipy.sparse.linalg import spsolve
from shapely import LineString

from delineate.core.errors import InvalidInputError, InvalidParameterError
from delineate.core.graph import RoadGraph
from delineate.core.raster import linear_unit_m
from delineate.core.roads.refine3d.attributes import edge_attributes, ribbon_polygon, surface_stats
from delineate.core.roads.refine3d.edges import Canopy, MeasuredWidths, measure_widths
from delineate.core.roads.refine3d.elevation import ElevationGrid, parse_units, read_elevation
from delineate.core.roads.refine3d.imagery import ImageLayer, load_image
from delineate.core.roads.refine3d.inputs import check_inputs
from delineate.core.roads.refine3d.monoplot import (
    Centerlines,
    generalize,
    heights,
    monoplot,
    stiffness,
)
from delineate.core.roads.refine3d.params import Refine3DParams
from delineate.core.roads.refine3d.report import build_report
from delineate.core.roads.refine3d.ribbon import Fit, best_width, fit_edges, profiles, width_search
from delineate.core.roads.refine3d.visibility import Selection, canopy_height, occlusion, select_images
from delineate.core.vector import Feature, write_geojson

__all__ = ["Refine3DResult", "check_inputs", "refine_3d", "write_ribbons"]


@dataclass(frozen=True, eq=False)
class Refine3DResult:
    """What :func:`refine_3d` returns.

    Attributes
    ----------
    graph : RoadGraph
        A new graph: 3-D LineStrings (x, y in the input's CRS, z in metres), the HRA attributes on
        every edge, vertices with z, metadata extended with ``hra``.
    ribbons : list of core.vector.Feature
        One ribbon polygon per edge (``edge_id``, ``from``, ``to``, ``width_m``), graph CRS.
    visibility : list of dict
        The visibility table, one row per (edge, image) (see
        :class:`delineate.core.roads.refine3d.visibility.Selection`).
    report : dict
        Per-stage counts and timings, width and z statistics, the DEM, DSM and images used.
    """

    graph: RoadGraph
    ribbons: list[Feature]
    visibility: list[dict[str, Any]]
    report: dict[str, Any] = field(default_factory=dict)


def _bounds(graph: RoadGraph) -> tuple[float, float, float, float]:
    xy = np.vstack([np.asarray(g.coords)[:, :2] for g in graph.lines()]
                   + [np.asarray([graph.xy(v)[:2] for v in graph.graph.nodes])])
    return (float(xy[:, 0].min()), float(xy[:, 1].min()), float(xy[:, 0].max()), float(xy[:, 1].max()))


def _padded(bounds: tuple[float, float, float, float], pad: float) -> tuple[float, float, float, float]:
    return (bounds[0] - pad, bounds[1] - pad, bounds[2] + pad, bounds[3] + pad)


def _elevation(graph: RoadGraph, bounds: tuple[float, float, float, float], *, dem: Any, dsm: Any,
               las: Any, units: str | None, p: Refine3DParams,
               assume_crs: Any) -> tuple[ElevationGrid, ElevationGrid | None]:
    """The DEM and DSM over `bounds` (a LAS cloud fills whichever is not given as a raster)."""
    margin = p.width_max_m + p.max_offset_m + 20.0
    dem_grid = read_elevation(dem, bounds=bounds, bounds_crs=graph.crs, units=units, margin_m=margin) \
        if dem is not None else None
    dsm_grid = read_elevation(dsm, bounds=bounds, bounds_crs=graph.crs, units=units, margin_m=margin) \
        if dsm is not None else None
    if las is not None and (dem_grid is None or dsm_grid is None):
        import rasterio.warp

        from delineate.core.roads.refine3d.las import grid_point_cloud, read_las

        cloud = read_las(las, assume_crs=assume_crs, units=units)
        box = bounds if cloud.crs == graph.crs else tuple(rasterio.warp.transform_bounds(
            graph.crs.to_wkt(), cloud.crs.to_wkt(), *bounds, densify_pts=21))
        las_dem, las_dsm = grid_point_cloud(cloud, cell_m=p.las_cell_m, bounds=box, margin_m=margin)
        dem_grid, dsm_grid = dem_grid or las_dem, dsm_grid or las_dsm
    assert dem_grid is not None
    return dem_grid, dsm_grid


def _chains(cl: Centerlines) -> list[list[tuple[int, bool]]]:
    """Edges joined through vertices of degree 2 (one road cut into pieces), each with its direction."""
    ends: dict[int, list[tuple[int, int]]] = {}
    for e, (u, v, _) in enumerate(cl.keys):
        ends.setdefault(u, []).append((e, 0))
        ends.setdefault(v, []).append((e, 1))
    used: set[int] = set()
    chains = []
    for first in range(len(cl.keys)):
        if first in used:
            continue
        used.add(first)
        chain = [(first, False)]
        for forward in (True, False):
            e, rev = first, False
            while True:
                u, v, _ = cl.keys[e]
                at = (u if rev else v) if forward else (v if rev else u)
                nxt = [(f, end) for f, end in ends[at] if f != e] if len(ends[at]) == 2 else []
                if not nxt or nxt[0][0] in used:
                    break
                e, end = nxt[0]
                rev = (end == 1) if forward else (end == 0)
                used.add(e)
                if forward:
                    chain.append((e, rev))
                else:
                    chain.insert(0, (e, rev))
        chains.append(chain)
    return chains


def _fixed_ends(graph: RoadGraph, cl: Centerlines, p: Refine3DParams) -> np.ndarray:
    """(E, 2) bool: which edge ends are held (junctions, loops; dead ends too when asked)."""
    out = np.ones((len(cl.keys), 2), bool)
    if not p.fix_dead_ends:
        for e, (u, v, _) in enumerate(cl.keys):
            out[e] = (graph.graph.degree(u) != 1, graph.graph.degree(v) != 1)
    return out


def _initial_width(graph: RoadGraph, cl: Centerlines, p: Refine3DParams) -> np.ndarray:
    """(E,) the incoming widths (LD's), clipped to the search range; 6 m when unknown."""
    out = []
    for u, v, k in cl.keys:
        w = graph.graph.edges[u, v, k].get("width_m")
        out.append(float(np.clip(w, p.width_min_m, p.width_max_m)) if isinstance(w, int | float) else 6.0)
    return np.asarray(out)


def _blur(layers: Sequence[ImageLayer], chosen: Sequence[Sequence[int]], contrast: np.ndarray,
          weights: np.ndarray) -> np.ndarray:
    """(E,) blur σ of each edge's images, weighted as their evidence is summed."""
    out = np.full(len(chosen), min(layer.blur_m for layer in layers))
    for e, imgs in enumerate(chosen):
        if imgs:
            w = np.array([weights[i] * contrast[e, i] for i in imgs]) + 1e-9
            out[e] = float(np.average([layers[i].blur_m for i in imgs], weights=w))
    return out


@dataclass(frozen=True, eq=False)
class _Stages:
    """Intermediate products passed from the fit to the output stage."""

    cl: Centerlines
    layers: list[ImageLayer]
    selection: Selection
    fit: Fit
    occluded: np.ndarray
    contrast: np.ndarray
    width0: np.ndarray
    visible: np.ndarray
    fixed: np.ndarray
    widths: MeasuredWidths


#: Least number of measured samples for an edge's width to be the measured one.
MIN_MEASURED = 3

#: An edge whose centre the first measurement moves by more than this (metres) is measured again.
RECENTRE_M = 0.5


def _recentred(cl: Centerlines, offset_m: np.ndarray, mw: MeasuredWidths, fixed: np.ndarray,
               p: Refine3DParams) -> np.ndarray:
    """Offsets moved onto the measured edges' midpoints, smoothly, junction ends held.

    Per edge ``Σ w (s − c)² + λ Σ |Δ²s|²`` over the shifts ``s`` (one sparse solve for all edges),
    with ``w`` 1 where the centre ``c`` was measured and 0.05 (towards no shift, so no trend is
    extrapolated past the measurements) elsewhere; edges with fewer than `MIN_MEASURED` measured
    samples are not moved.
    """
    n = len(offset_m)
    count = np.bincount(cl.edge, weights=mw.measured, minlength=len(cl.keys))
    moving = (count >= MIN_MEASURED)[cl.edge]
    if not moving.any():
        return offset_m.copy()
    lam = stiffness(p.position_smoothing_m, p.spacing_m, 2)
    held = np.zeros(n, bool)
    starts, stops = cl.offsets[:-1], cl.offsets[1:] - 1
    nonempty = cl.offsets[1:] > cl.offsets[:-1]
    held[starts[nonempty]] = fixed[nonempty, 0]
    held[stops[nonempty]] |= fixed[nonempty, 1]
    held |= ~moving
    i = np.arange(n - 2)
    inner = (cl.edge[i] == cl.edge[i + 2]) if n > 2 else np.zeros(0, bool)  # second differences within edges
    rows = i[inner]
    d2 = sp.csr_matrix((np.tile([1.0, -2.0, 1.0], len(rows)),
                        (np.repeat(np.arange(len(rows)), 3), (rows[:, None] + np.arange(3)).ravel())),
                       shape=(len(rows), n))
    w = np.where(mw.measured, 1.0, 0.05)
    free = (~held).astype(float)
    a = sp.diags(held.astype(float)) + sp.diags(free) @ (sp.diags(w) + lam * (d2.T @ d2))  # held rows: s = 0
    rhs = np.where(mw.measured, mw.centre_m, 0.0) * w * free
    shift = spsolve(a.tocsc(), rhs)
    return np.clip(offset_m + shift, -p.max_offset_m, p.max_offset_m)


def _measured(cl: Centerlines, layers: Sequence[ImageLayer], fit: Fit, usable: np.ndarray,
              chosen: Sequence[Sequence[int]], weights: np.ndarray, fixed: np.ndarray,
              p: Refine3DParams, canopy: Canopy | None) -> tuple[Fit, MeasuredWidths]:
    """The fit with the widths measured on the images and its centre on the measured edges' midpoint.

    The edges whose centre the first pass moved by more than `RECENTRE_M` are measured again with
    the profiles centred there (a ribbon that paired a centre line's paint with one edge sits on
    one lane). Edges with fewer than `MIN_MEASURED` measured samples keep the ribbon's width and
    position.
    """
    mw = measure_widths(cl, layers, offset_m=fit.offset_m, guide_m=fit.width_m, usable=usable & fit.data,
                        chosen=chosen, weights=weights, params=p, canopy=canopy)
    offset = _recentred(cl, fit.offset_m, mw, fixed, p)
    moved = np.zeros(len(cl.keys), bool)
    np.logical_or.at(moved, cl.edge, np.abs(offset - fit.offset_m) > RECENTRE_M)
    again = moved[cl.edge]
    if again.any():  # the second pass, where the first moved the centre
        mw2 = measure_widths(cl, layers, offset_m=offset, guide_m=mw.width_m,
                             usable=usable & fit.data & again[None, :], chosen=chosen, weights=weights,
                             params=p, canopy=canopy, blur_m=mw.blur_m)
        offset = np.where(again, _recentred(cl, offset, mw2, fixed, p), offset)
        mw = MeasuredWidths(np.where(again, mw2.width_m, mw.width_m), np.where(again, mw2.raw_m, mw.raw_m),
                            np.where(again, mw2.centre_m, mw.centre_m),
                            np.where(again, mw2.measured, mw.measured), mw.blur_m)
    count = np.bincount(cl.edge, weights=mw.measured, minlength=len(cl.keys))
    enough = np.repeat(count >= MIN_MEASURED, np.diff(cl.offsets))
    measured = mw.measured & enough
    mw = MeasuredWidths(np.where(enough, mw.width_m, fit.width_m), np.where(enough, mw.raw_m, np.nan),
                        np.where(measured, mw.centre_m, np.nan), measured, mw.blur_m)
    return replace(fit, width_m=mw.width_m, offset_m=np.where(enough, offset, fit.offset_m)), mw


def _fit(graph: RoadGraph, images: Sequence[Any], dem: ElevationGrid, dsm: ElevationGrid | None,
         bounds: tuple[float, float, float, float], p: Refine3DParams, assume_crs: Any,
         timings: dict[str, float]) -> _Stages:
    """Stages 2–5: monoplot, images, visibility, width search, per-point fit."""
    t = time.perf_counter()
    cl = monoplot(graph, dem, spacing_m=p.spacing_m, smoothing_m=p.smoothing_m)
    if cl.gap.all():
        raise InvalidInputError(f"{dem.source} does not cover the roads (only nodata under them)")
    timings["monoplot"], t = time.perf_counter() - t, time.perf_counter()
    pad = (p.width_max_m / 2 + p.max_offset_m + 10.0) / cl.unit_m
    layers = [load_image(path, index=i, bounds=_padded(bounds, pad), crs=graph.crs,
                         min_pixel_m=p.min_pixel_m, assume_crs=assume_crs) for i, path in enumerate(images)]
    timings["images"], t = time.perf_counter() - t, time.perf_counter()
    width_in = _initial_width(graph, cl, p)
    occluded, excluded, _ = occlusion(cl, dem, dsm, graph, width_m=np.repeat(width_in, np.diff(cl.offsets)),
                                      params=p)
    reach = np.repeat(width_in / 2 + 3.0, np.diff(cl.offsets))
    prof = profiles(cl, layers, p, reach_m=reach)
    visible = prof.section & ~excluded[None, :]
    usable = visible & ~_near_junctions(graph, cl, p.junction_clear_m)[None, :]
    evidence, contrast, polarity = width_search(prof, cl, usable, p)
    some = np.bincount(cl.edge, weights=usable.any(axis=0), minlength=len(cl.keys)) > 0
    if not some.all():  # edges that lie all within junctions: judge the images on all they see
        ev_all, contrast_all, polarity_all = width_search(prof, cl, visible, p)
        evidence = np.where(some[:, None, None], evidence, ev_all)
        contrast = np.where(some[:, None], contrast, contrast_all)
        polarity = np.where(some[:, None], polarity, polarity_all)
    ids = [graph.graph.edges[key].get("edge_id", e) for e, key in enumerate(cl.keys)]
    selection = select_images(cl, layers, in_footprint=prof.centre, visible=visible, occluded=occluded,
                              contrast=contrast, polarity=polarity, params=p, edge_ids=ids)
    timings["visibility"], t = time.perf_counter() - t, time.perf_counter()
    finest = min(layer.gsd_m for layer in layers)
    weights = np.array([np.sqrt(finest / layer.gsd_m) for layer in layers])
    width0 = best_width(evidence, weights, selection.chosen, p, width_in)
    timings["width_search"], t = time.perf_counter() - t, time.perf_counter()
    fixed = _fixed_ends(graph, cl, p)
    blur = _blur(layers, selection.chosen, contrast, weights)
    fit = fit_edges(prof, cl, visible=usable, polarity=polarity, weights=weights, chosen=selection.chosen,
                    width0=width0, fixed_ends=fixed, blur_m=blur, params=p, chains=_chains(cl))
    timings["ribbon_fit"], t = time.perf_counter() - t, time.perf_counter()
    canopy = None if dsm is None else partial(canopy_height, cl, dem, dsm, graph.crs)
    fit, widths = _measured(cl, layers, fit, usable, selection.chosen, weights, fixed, p, canopy)
    timings["edges"] = time.perf_counter() - t
    had_images = np.array([bool(c) for c in selection.chosen])
    width0 = np.where(had_images, _neighbour_widths(graph, cl, fit, width0), np.nan)
    return _Stages(cl, layers, selection, fit, occluded, contrast, width0, visible, fixed, widths)


def _near_junctions(graph: RoadGraph, cl: Centerlines, clear_m: float) -> np.ndarray:
    """(N,) samples within `clear_m` of a junction (degree ≥ 3): the crossing road hides the edges there."""
    out = np.zeros(len(cl.z), bool)
    for e, (u, v, _) in enumerate(cl.keys):
        sl = cl.part(e)
        s = cl.s_m[sl]
        if graph.graph.degree(u) >= 3:
            out[sl] |= s < clear_m
        if graph.graph.degree(v) >= 3:
            out[sl] |= s > s[-1] - clear_m
    return out


def _neighbour_widths(graph: RoadGraph, cl: Centerlines, fit: Fit, width0: np.ndarray) -> np.ndarray:
    """Phase 1's widths, with edges the fit did not see (short junction links) given their neighbours'."""
    fitted = {}
    for e, key in enumerate(cl.keys):
        sl = cl.part(e)
        if fit.data[sl].any():
            fitted[key] = float(np.median(fit.width_m[sl][fit.data[sl]]))
    out = np.asarray(width0, float).copy()
    for e, (u, v, k) in enumerate(cl.keys):
        if (u, v, k) in fitted:
            continue
        near = [w for (a, b, c), w in fitted.items() if {a, b} & {u, v}]
        if near:
            out[e] = float(np.median(near))
    return out


def _vertices(graph: RoadGraph, out: RoadGraph, cl: Centerlines, xy: np.ndarray, z: np.ndarray,
              dem: ElevationGrid) -> None:
    """Every vertex of `graph` into `out` with z (dead ends where their edge's fit moved them)."""
    ends: dict[int, tuple[np.ndarray, float]] = {}
    for e, (u, v, _) in enumerate(cl.keys):
        sl = cl.part(e)
        ends.setdefault(u, (xy[sl.start], float(z[sl.start])))
        ends.setdefault(v, (xy[sl.stop - 1], float(z[sl.stop - 1])))
    for vid in sorted(graph.graph.nodes):
        if vid in ends:
            (x, y), zz = ends[vid]
        else:  # an isolated vertex
            x, y = graph.xy(vid)[:2]
            zz = float(dem.sample(np.array([x]), np.array([y]), graph.crs)[0][0])
        out.graph.add_node(vid, xy=(float(x), float(y), round(zz, 3)))


def _cross_slope(xy: np.ndarray, cl: Centerlines, width_m: np.ndarray, dem: ElevationGrid,
                 crs: CRS) -> np.ndarray:
    """(N,) across-road slope of the DEM between the ribbon edges, per cent (left minus right)."""
    half = (width_m / 2 / cl.unit_m)[:, None] * cl.normal
    zl, _ = dem.sample((xy + half)[:, 0], (xy + half)[:, 1], crs)
    zr, _ = dem.sample((xy - half)[:, 0], (xy - half)[:, 1], crs)
    return np.asarray((zl - zr) / np.maximum(width_m, 1e-6) * 100.0)


def _edge(graph: RoadGraph, st: _Stages, e: int, xy: np.ndarray, z: np.ndarray, gap: np.ndarray,
          cross: np.ndarray, p: Refine3DParams) -> tuple[LineString, dict[str, Any]]:
    """The final line and the attributes of edge `e`."""
    cl, fit = st.cl, st.fit
    sl = cl.part(e)
    u, v, k = cl.keys[e]
    line = generalize(xy[sl], z[sl], unit_m=cl.unit_m, tolerance_m=p.generalize_tolerance_m)
    old = dict(graph.graph.edges[u, v, k])
    chosen = st.selection.chosen[e]
    surface: tuple[float | None, float | None, float | None] = (None, None, None)
    if chosen:
        surface = surface_stats(st.layers[chosen[0]], xy[sl], cl.normal[sl], fit.width_m[sl],
                                st.visible[chosen[0], sl], cl.unit_m)
    attrs = edge_attributes(old, line, unit_m=cl.unit_m, s_m=cl.s_m[sl], z=z[sl], width_m=fit.width_m[sl],
                            data=fit.data[sl], measured_m=st.widths.raw_m[sl], cross_pct=cross[sl],
                            occluded=st.occluded[sl], gap=gap[sl],
                            contrast=float(st.contrast[e, chosen[0]]) if chosen else 0.0,
                            width0=None if np.isnan(st.width0[e]) else float(st.width0[e]),
                            surface=surface, images=[st.layers[i].index for i in chosen], p=p)
    extra = {key: val for key, val in old.items() if key != "geometry" and key not in attrs}
    return line, {**extra, **attrs}


def _output(graph: RoadGraph, st: _Stages, dem: ElevationGrid,
            p: Refine3DParams) -> tuple[RoadGraph, list[Feature]]:
    """Stage 6: the new graph with 3-D edges and attributes, and the ribbon polygons."""
    cl, fit = st.cl, st.fit
    xy = cl.xy + (fit.offset_m / cl.unit_m)[:, None] * cl.normal
    z, gap = heights(xy, cl.offsets, dem, graph, cl.s_m)
    cross = _cross_slope(xy, cl, fit.width_m, dem, graph.crs)
    out = RoadGraph(crs=graph.crs, metadata=graph.copy().metadata)
    _vertices(graph, out, cl, xy, z, dem)
    ribbons = []
    for e, (u, v, k) in enumerate(cl.keys):
        line, attrs = _edge(graph, st, e, xy, z, gap, cross, p)
        out.add_edge(u, v, line, **attrs)
        sl = cl.part(e)
        props = {"kind": "ribbon", "edge_id": attrs.get("edge_id", e), "from": u, "to": v, "key": k,
                 "width_m": attrs["width_m"]}
        polygon = ribbon_polygon(xy[sl], cl.normal[sl], fit.width_m[sl], cl.unit_m, z[sl])
        ribbons.append(Feature(polygon, props))
    return out, ribbons


def _check_args(images: Sequence[Any], dem: Any, las: Any, dem_units: str | None,
                params: Refine3DParams | None) -> Refine3DParams:
    if isinstance(images, str | os.PathLike) or not len(images):
        raise InvalidParameterError("give a sequence of one or more images (images[0]: the orthophoto)")
    if dem is None and las is None:
        raise InvalidParameterError("the high-resolution analysis needs a DEM or a LAS point cloud")
    if dem_units is not None:
        parse_units(dem_units)
    if params is not None and not isinstance(params, Refine3DParams):
        raise InvalidParameterError(f"params must be a Refine3DParams, got {type(params).__name__}")
    return params or Refine3DParams()


def refine_3d(graph: RoadGraph, images: Sequence[str | Path], *, dem: str | Path | None = None,
              dsm: str | Path | None = None, las: str | Path | None = None, dem_units: str | None = None,
              params: Refine3DParams | None = None, assume_crs: Any = None) -> Refine3DResult:
    """The high-resolution analysis: 3-D road ribbons with widths and attributes (see the module text).

    Parameters
    ----------
    graph : RoadGraph
        The road graph (LD/SNL's, or any) in a projected CRS; not modified.
    images : sequence of path-like
        Orthophotos of the area, any CRS and resolution; ``images[0]`` is the one the graph came from.
    dem : path-like, optional
        Bare-earth elevation model (any CRS, resolution, metres or feet).
    dsm : path-like, optional
        Surface model (tree tops, roofs) for the occlusion test.
    las : path-like, optional
        LAS/LAZ point cloud, gridded to the DEM (ground class) and/or the DSM (all points) that
        `dem` / `dsm` do not give. At least one of `dem` and `las` is needed.
    dem_units : {"m", "ft", "us-ft"}, optional
        Vertical unit of the DEM, DSM and cloud (default: from their CRS, see
        :func:`delineate.core.roads.refine3d.elevation.vertical_unit`).
    params : Refine3DParams, optional
    assume_crs : CRS-like, optional
        CRS for images and point clouds that declare none (DEMs and DSMs must declare theirs).

    Returns
    -------
    Refine3DResult

    Raises
    ------
    InvalidParameterError
        No image, neither DEM nor LAS, an unknown unit.
    CRSError
        The graph's CRS is not projected; a DEM, image or cloud without CRS.
    InvalidInputError
        The DEM (or cloud) does not cover the roads.
    RasterIOError
        Missing or unreadable files.

    References
    ----------
    .. [1] SRI road-network report, Appendix 1 §5.1.
    """
    p = _check_args(images, dem, las, dem_units, params)
    linear_unit_m(graph.crs)  # a projected CRS, or CRSError
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    if graph.n_edges == 0:
        empty = RoadGraph(crs=graph.crs, metadata=graph.copy().metadata)
        none = {"mean": None, "median": None, "min": None, "max": None}
        return Refine3DResult(empty, [], [], {"counts": {"edges": 0}, "timings_s": {"total": 0.0},
                                              "width_m": none, "z_m": dict(none)})
    bounds = _bounds(graph)
    dem_grid, dsm_grid = _elevation(graph, bounds, dem=dem, dsm=dsm, las=las, units=dem_units, p=p,
                                    assume_crs=assume_crs)
    timings["elevation"] = time.perf_counter() - t0
    stages = _fit(graph, list(images), dem_grid, dsm_grid, bounds, p, assume_crs, timings)
    t = time.perf_counter()
    out, ribbons = _output(graph, stages, dem_grid, p)
    timings["attributes"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0
    report = build_report(out, stages.cl, stages.layers, stages.selection, stages.fit, dem=dem_grid,
                          dsm=dsm_grid, timings=timings, params=p)
    report["counts"]["samples_width_measured"] = int(stages.widths.measured.sum())
    report["counts"]["edges_width_not_measured"] = sum(
        "width not measured" in (d.get("flags") or []) for *_, d in out.edges())
    out.metadata["hra"] = {k: report[k] for k in ("counts", "width_m", "z_m", "dem", "dsm", "images")}
    out.metadata["hra"]["params"] = p.as_dict()
    out.metadata["z_units"] = "m"
    out.metadata.setdefault("timings_s", {}).update({f"hra_{k}": round(v, 4) for k, v in timings.items()})
    return Refine3DResult(out, ribbons, stages.selection.rows, report)


def write_ribbons(path: str | os.PathLike[str], result: Refine3DResult, *, overwrite: bool = False) -> Path:
    """Write the ribbon polygons of a result as RFC 7946 GeoJSON (lon/lat, z in metres), atomically.

    Parameters
    ----------
    path : path-like
    result : Refine3DResult
    overwrite : bool
        Replace an existing file (otherwise :class:`delineate.core.errors.OutputExistsError`).

    Returns
    -------
    pathlib.Path
    """
    crs: CRS = result.graph.crs
    return write_geojson(path, result.ribbons, crs=crs, members={"delineate": {
        "kind": "ribbons", "crs": result.graph.member()["crs"], "z_units": "m"}}, overwrite=overwrite)

