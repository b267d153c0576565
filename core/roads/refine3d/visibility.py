"""The road-segment visibility table: which images see which stretch of which road, and which to use.

Following the report [1]_, the table is built in passes:

1. *Footprint and data*: for every centre-line sample and every image,
   whether the whole cross-section that the ribbon fit may look at lies on
   valid pixels of the image (inside its footprint, not nodata).
2. *Occlusion by modelled objects*: where a DSM is given, samples whose
   ribbon has DSM − DEM above :attr:`Refine3DParams.occlusion_height_m`
   (tree canopy, buildings — the report's EFSARE vegetation model) are hidden
   in every image. The images are orthophotos, so one vertical line of sight
   serves them all; an oblique image would need its own ray cast (not done).
3. *Filter on local contrast and resolution*: an image passes for an edge
   when it is at most :attr:`Refine3DParams.max_image_resolution_m`, sees at
   least :attr:`Refine3DParams.min_visible_fraction` of the edge, and shows
   edge evidence (see :mod:`delineate.core.roads.refine3d.ribbon`) of at least
   :attr:`Refine3DParams.min_contrast`.
4. *Keep the best few*: the passing images are ranked by evidence ×
   seen fraction × a resolution weight and at most
   :attr:`Refine3DParams.max_images` are kept ("using more than four or five
   images for each road does not provide significant improvement and in some
   cases can degrade performance").

The report also filters on sensor type and acquisition geometry; orthophotos
carry neither, so those filters are not implemented.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from delineate.core.graph import RoadGraph
from delineate.core.roads.refine3d.elevation import ElevationGrid
from delineate.core.roads.refine3d.imagery import ImageLayer
from delineate.core.roads.refine3d.monoplot import Centerlines
from delineate.core.roads.refine3d.params import Refine3DParams

__all__ = ["Selection", "canopy_height", "occlusion", "select_images"]


def canopy_height(cl: Centerlines, dem: ElevationGrid, dsm: ElevationGrid, crs: Any,
                  offsets_m: np.ndarray) -> np.ndarray:
    """DSM − DEM at lateral offsets of every sample.

    Parameters
    ----------
    cl : Centerlines
    dem, dsm : ElevationGrid
    crs : pyproj.CRS
        The graph's CRS.
    offsets_m : (N, K) ndarray of float
        Lateral offsets (metres, along the left normal) per sample.

    Returns
    -------
    (N, K) ndarray of float
        Metres; NaN where either model has a gap.
    """
    x = cl.xy[:, :1] + offsets_m / cl.unit_m * cl.normal[:, :1]
    y = cl.xy[:, 1:] + offsets_m / cl.unit_m * cl.normal[:, 1:]
    top, gap_top = dsm.sample(x.ravel(), y.ravel(), crs)
    ground, gap_ground = dem.sample(x.ravel(), y.ravel(), crs)
    hag = np.where(gap_top | gap_ground, np.nan, top - ground)
    return hag.reshape(x.shape)


def occlusion(cl: Centerlines, dem: ElevationGrid, dsm: ElevationGrid | None, graph: RoadGraph, *,
              width_m: np.ndarray, params: Refine3DParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which samples are hidden under canopy or buildings, which are kept out of the fit, and the heights.

    Parameters
    ----------
    cl : Centerlines
    dem : ElevationGrid
    dsm : ElevationGrid or None
        Without a DSM nothing is occluded.
    graph : RoadGraph
    width_m : (N,) ndarray of float
        The ribbon width assumed at each sample.
    params : Refine3DParams

    Returns
    -------
    hidden : (N,) ndarray of bool
        The road is under cover: the centre or at least half of five points across the ribbon
        above :attr:`Refine3DParams.occlusion_height_m` (the ``occluded_fraction`` attribute).
    excluded : (N,) ndarray of bool
        Kept out of the fit: any point from one metre outside one ribbon edge to one metre
        outside the other is above the threshold (an edge is hidden), grown by
        :attr:`Refine3DParams.occlusion_margin_m` along the road (crown edges, shadows).
    hag : (N,) ndarray of float
        Median DSM − DEM across the ribbon (metres; 0 without a DSM).
    """
    n = len(cl.z)
    if dsm is None or n == 0:
        return np.zeros(n, bool), np.zeros(n, bool), np.zeros(n)
    half = width_m[:, None] / 2
    across = np.concatenate([np.linspace(-0.5, 0.5, 5)[None, :] * width_m[:, None],
                             -(half + 1.0), half + 1.0], axis=1)
    hag = np.nan_to_num(canopy_height(cl, dem, dsm, graph.crs, across), nan=0.0)
    above = hag > params.occlusion_height_m
    hidden = above[:, 2] | (above[:, :5].sum(axis=1) >= 3)
    excluded = _grow(above.any(axis=1), cl, params.occlusion_margin_m)
    return hidden, excluded | hidden, np.median(hag[:, :5], axis=1)


def _grow(mask: np.ndarray, cl: Centerlines, margin_m: float) -> np.ndarray:
    """`mask` grown by `margin_m` along each edge (crown edges and their shadows), never across edges."""
    out = mask.copy()
    same = cl.edge[:-1] == cl.edge[1:]
    prev, nxt = mask.copy(), mask.copy()
    for _ in range(max(1, round(margin_m / max(float(np.median(np.diff(cl.s_m)[same])) if same.any()
                                                  else 1.0, 1e-6)))):
        prev = np.r_[False, prev[:-1] & same]
        nxt = np.r_[nxt[1:] & same, False]
        out |= prev | nxt
    return out


@dataclass(frozen=True, eq=False)
class Selection:
    """The visibility table and the images chosen per edge.

    Attributes
    ----------
    rows : list of dict
        One per (edge, image): ``edge_id``, ``u``, ``v``, ``key``, ``image``, ``path``,
        ``in_footprint``, ``visible_fraction``, ``occluded_fraction``, ``gsd_m``, ``contrast``,
        ``polarity``, ``passed``, ``reason``, ``chosen``, ``rank``.
    chosen : list of list of int
        Per edge, the image indexes kept, best first.
    """

    rows: list[dict[str, Any]]
    chosen: list[list[int]]


def _reason(gsd: float, seen: float, contrast: float, p: Refine3DParams) -> str | None:
    if seen <= 0.0:
        return "not visible"
    if gsd > p.max_image_resolution_m:
        return "resolution"
    if seen < p.min_visible_fraction:
        return "little visible"
    if not contrast >= p.min_contrast:
        return "low contrast"
    return None


def select_images(cl: Centerlines, layers: Sequence[ImageLayer], *, in_footprint: np.ndarray,
                  visible: np.ndarray, occluded: np.ndarray, contrast: np.ndarray, polarity: np.ndarray,
                  params: Refine3DParams, edge_ids: Sequence[int] | None = None) -> Selection:
    """Filter and rank the images of every edge (steps 3 and 4 of the module text).

    Parameters
    ----------
    cl : Centerlines
    layers : sequence of ImageLayer
    in_footprint, visible : (I, N) ndarray of bool
        Per image and sample: centre on the image; whole cross-section seen and not occluded.
    occluded : (N,) ndarray of bool
    contrast, polarity : (E, I) ndarray of float
        Edge evidence of each image for each edge and its sign (+1 light road, −1 dark road).
    params : Refine3DParams
    edge_ids : sequence of int, optional
        The edges' stable ids (``edge_id`` attributes); default their positions.

    Returns
    -------
    Selection
    """
    edge, n_edges = cl.edge, len(cl.keys)
    count = np.maximum(np.bincount(edge, minlength=n_edges), 1)
    seen = np.stack([np.bincount(edge, weights=v, minlength=n_edges) for v in visible]) / count
    inside = np.stack([np.bincount(edge, weights=v, minlength=n_edges) for v in in_footprint]) / count
    occ = np.bincount(edge, weights=occluded, minlength=n_edges) / count
    finest = min((layer.gsd_m for layer in layers), default=1.0)
    rows: list[dict[str, Any]] = []
    chosen: list[list[int]] = []
    for e, (u, v, k) in enumerate(cl.keys):
        scores = []
        for i, layer in enumerate(layers):
            reason = _reason(layer.gsd_m, float(seen[i, e]), float(contrast[e, i]), params)
            weight = float(np.sqrt(finest / layer.gsd_m))
            if reason is None:
                scores.append((contrast[e, i] * seen[i, e] * weight, i))
            rows.append({"edge_id": e if edge_ids is None else edge_ids[e], "u": u, "v": v, "key": k,
                         "image": layer.index, "path": layer.path,
                         "in_footprint": round(float(inside[i, e]), 4),
                         "visible_fraction": round(float(seen[i, e]), 4),
                         "occluded_fraction": round(float(occ[e]), 4), "gsd_m": round(layer.gsd_m, 4),
                         "contrast": round(float(contrast[e, i]), 3), "polarity": int(polarity[e, i]),
                         "passed": reason is None, "reason": reason, "chosen": False, "rank": None})
        best = [i for _, i in sorted(scores, key=lambda s: (-s[0], s[1]))][:params.max_images]
        base = len(rows) - len(layers)
        for rank, i in enumerate(best):
            rows[base + i].update(chosen=True, rank=rank)
        chosen.append(best)
    return Selection(rows, chosen)
