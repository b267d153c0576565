"""The HRA's report: per-stage counts and timings, width and z statistics, what was used.

References
----------
.. [1] SRI road-network report, Appendix 1 §5.1.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from delineate.core.graph import RoadGraph
from delineate.core.roads.refine3d.elevation import ElevationGrid
from delineate.core.roads.refine3d.imagery import ImageLayer
from delineate.core.roads.refine3d.monoplot import Centerlines
from delineate.core.roads.refine3d.params import Refine3DParams
from delineate.core.roads.refine3d.ribbon import Fit
from delineate.core.roads.refine3d.visibility import Selection

__all__ = ["build_report"]


def _stats(values: Sequence[float | None]) -> dict[str, float | None]:
    arr = np.asarray([v for v in values if v is not None], float)
    if not arr.size:
        return {"mean": None, "median": None, "min": None, "max": None}
    return {"mean": round(float(arr.mean()), 3), "median": round(float(np.median(arr)), 3),
            "min": round(float(arr.min()), 3), "max": round(float(arr.max()), 3)}


def _model(grid: ElevationGrid | None) -> dict[str, Any] | None:
    if grid is None:
        return None
    auth = grid.grid.crs.to_authority() if grid.grid.crs is not None else None
    return {"source": grid.source, "crs": f"{auth[0]}:{auth[1]}" if auth else (
        grid.grid.crs.name if grid.grid.crs is not None else None),
        "resolution_m": round(grid.resolution_m, 4), "unit_m": grid.unit_m,
        "unit_source": grid.unit_source, "gap_fraction": round(float(grid.gap.mean()), 4)}


def build_report(graph: RoadGraph, cl: Centerlines, layers: Sequence[ImageLayer], selection: Selection,
                 fit: Fit, *, dem: ElevationGrid, dsm: ElevationGrid | None, timings: dict[str, float],
                 params: Refine3DParams) -> dict[str, Any]:
    """The report of one :func:`delineate.core.roads.refine3d.refine_3d` run.

    Parameters
    ----------
    graph : RoadGraph
        The refined graph.
    cl : Centerlines
    layers : sequence of ImageLayer
    selection : Selection
    fit : Fit
    dem, dsm : ElevationGrid
    timings : dict
        Seconds per stage.
    params : Refine3DParams

    Returns
    -------
    dict
        ``counts``, ``timings_s``, ``width_m``, ``z_m``, ``dem``, ``dsm``, ``images``, ``ribbon``,
        ``params`` (JSON-ready).
    """
    attrs = [d for *_, d in graph.edges()]
    chosen_counts = [len(c) for c in selection.chosen]
    per_image = np.bincount([i for c in selection.chosen for i in c], minlength=len(layers))
    moved = fit.offset_m[fit.data]
    counts = {
        "edges": graph.n_edges, "vertices": graph.n_vertices, "images": len(layers),
        "samples": len(cl.z), "samples_fitted": int(fit.data.sum()),
        "edges_fitted": int(sum(1 for c in selection.chosen if c)),
        "edges_without_images": int(sum(1 for c in selection.chosen if not c)),
        "images_per_edge_max": max(chosen_counts, default=0),
        "dubious": sum(1 for d in attrs if d.get("dubious")),
        "occluded_edges": sum(1 for d in attrs if "occluded" in d.get("flags", [])),
        "dem_gap_edges": sum(1 for d in attrs if "DEM gap" in d.get("flags", [])),
        "low_contrast_edges": sum(1 for d in attrs if "low contrast" in d.get("flags", [])),
        "unstable_width_edges": sum(1 for d in attrs if "unstable width" in d.get("flags", [])),
        "visibility_rows": len(selection.rows),
    }
    z = np.asarray([c[2] for d in attrs for c in d["geometry"].coords])
    return {
        "counts": counts,
        "timings_s": {k: round(v, 4) for k, v in timings.items()},
        "width_m": _stats([d.get("width_m") for d in attrs]),
        "z_m": {"min": round(float(z.min()), 3), "max": round(float(z.max()), 3),
                "mean": round(float(z.mean()), 3)} if z.size else None,
        "road_length_km": round(cl.s_m[cl.offsets[1:] - 1].sum() / 1000.0, 4) if len(cl.keys) else 0.0,
        "dem": _model(dem), "dsm": _model(dsm),
        "images": [{"index": layer.index, "path": layer.path, "gsd_m": round(layer.gsd_m, 4),
                    "pixel_m": round(layer.pixel_m, 4), "noise": round(layer.noise, 5),
                    "edges_chosen": int(per_image[i])} for i, layer in enumerate(layers)],
        "ribbon": {"iterations_mean": round(float(fit.iterations.mean()), 2) if len(fit.iterations) else 0.0,
                   "iterations_max": int(fit.iterations.max(initial=0)),
                   "mean_abs_offset_m": round(float(np.abs(moved).mean()), 3) if moved.size else 0.0,
                   "max_abs_offset_m": round(float(np.abs(moved).max()), 3) if moved.size else 0.0},
        "params": params.as_dict(),
    }
