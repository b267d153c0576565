"""What LD → SF writes: road-segs as GeoJSON, and the intermediates of ``--debug-dir``.

Road-segs are RFC 7946 LineStrings (lon/lat) with the filter's scores as
properties and a ``delineate`` foreign member that records the version, the
native CRS, the LD resolution, every parameter and the per-stage counts and
timings (report Appendix 1 §4.2: 489,984 pixels → 55,480 MASK points → 340
RPATHS with 21,255 points).

The debug folder holds the MASK as a GeoTIFF on the LD grid, the RPATHS,
the road-segs and the rejected segs (with the filter's reasons) as GeoJSON.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np
from rasterio.windows import Window
from shapely import LineString

from core import __version__
from core.raster import RasterWriter
from core.roads.pipeline import LDResult, RoadSeg
from core.vector import Feature, write_geojson

__all__ = ["metadata", "seg_features", "write_debug", "write_segments"]


def metadata(result: LDResult, *, stage: str, source: str | None = None) -> dict[str, Any]:
    """The ``delineate`` foreign member for a result."""
    crs = result.grid.crs
    return {
        "version": __version__,
        "stage": stage,
        "source": source,
        "crs": crs.to_string() if crs is not None else None,
        "resolution_m": result.params.resolution_m,
        "parameters": dataclasses.asdict(result.params),
        "counts": result.counts,
        "timings_s": {k: round(v, 4) for k, v in result.timings.items()},
    }


def seg_features(segs: tuple[RoadSeg, ...], resolution_m: float, *, kind: str = "road_seg") -> list[Feature]:
    """One GeoJSON feature per seg, its scores as properties."""
    out = []
    for i, s in enumerate(segs):
        props: dict[str, Any] = {"kind": kind, "seg_id": i, "length_m": round(s.geometry.length, 3)}
        props.update({k: (round(v, 4) if isinstance(v, float) else v)
                      for k, v in dataclasses.asdict(s.scores).items()})
        props["length_px"] = round(s.scores.length_px, 3)
        if not s.accepted:
            props["reasons"] = list(s.reasons)
        out.append(Feature(s.geometry, props))
    return out


def write_segments(path: str | os.PathLike[str], result: LDResult, *, overwrite: bool = False,
                   source: str | None = None) -> Path:
    """Write the road-segs as GeoJSON with the ``delineate`` member."""
    assert result.grid.crs is not None
    return write_geojson(path, seg_features(result.segments, result.params.resolution_m),
                         crs=result.grid.crs, members={"delineate": metadata(result, stage="segments",
                                                                             source=source)},
                         overwrite=overwrite)


def write_debug(result: LDResult, debug_dir: str | os.PathLike[str], *, overwrite: bool = True) -> list[Path]:
    """Write the MASK, RPATHS, road-segs and rejected segs into a folder.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    folder = Path(debug_dir)
    folder.mkdir(parents=True, exist_ok=True)
    crs = result.grid.crs
    assert crs is not None
    written = []
    written.append(_write_mask(folder / "mask.tif", result, overwrite=overwrite))
    member = {"delineate": metadata(result, stage="debug")}
    rpath_feats = [Feature(_line(rc, result), {"kind": "rpath", "rpath_id": i, "points": len(rc)})
                   for i, rc in enumerate(result.rpaths) if len(rc) >= 2]
    written.append(write_geojson(folder / "rpaths.geojson", rpath_feats, crs=crs, members=member,
                                 overwrite=overwrite))
    written.append(write_geojson(folder / "road_segs.geojson",
                                 seg_features(result.segments, result.params.resolution_m), crs=crs,
                                 members=member, overwrite=overwrite))
    written.append(write_geojson(folder / "rejected_segs.geojson",
                                 seg_features(result.rejected, result.params.resolution_m,
                                              kind="rejected_seg"),
                                 crs=crs, members=member, overwrite=overwrite))
    return written


def _write_mask(path: Path, result: LDResult, *, overwrite: bool) -> Path:
    """The MASK as a uint8 0/1 GeoTIFF on the LD grid, written in strips (bounded memory)."""
    h, w = result.mask.shape
    with RasterWriter(path, result.grid, count=1, dtype="uint8", overwrite=overwrite) as writer:
        for r0 in range(0, h, 1024):
            r1 = min(h, r0 + 1024)
            writer.write(result.mask.window(r0, r1, 0, w).astype(np.uint8), Window(0, r0, w, r1 - r0))
    return path


def _line(rc: np.ndarray, result: LDResult) -> LineString:
    x, y = result.grid.xy(rc[:, 0], rc[:, 1])
    return LineString(np.column_stack([x, y]))
