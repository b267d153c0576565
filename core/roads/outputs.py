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

from delineate.core import __version__
from delineate.core.graph import RoadGraph
from delineate.core.raster import RasterWriter
from delineate.core.roads.pipeline import LDResult, RoadSeg
from delineate.core.vector import Feature, jsonable, write_geojson

__all__ = [
    "metadata", "roads_picture", "seg_features", "write_debug", "write_mask", "write_roads_overlay",
    "write_segments",
]


def metadata(result: LDResult, *, stage: str, source: str | None = None) -> dict[str, Any]:
    """The ``delineate`` foreign member for a result, in JSON types (an unbounded parameter as None)."""
    crs = result.grid.crs
    return jsonable({
        "version": __version__,
        "stage": stage,
        "source": source,
        "crs": crs.to_string() if crs is not None else None,
        "resolution_m": result.params.resolution_m,
        "parameters": dataclasses.asdict(result.params),
        "counts": result.counts,
        "timings_s": {k: round(v, 4) for k, v in result.timings.items()},
    })


def seg_features(segs: tuple[RoadSeg, ...], resolution_m: float, *, kind: str = "road_seg") -> list[Feature]:
    """One GeoJSON feature per seg, its scores as properties."""
    out = []
    for i, s in enumerate(segs):
        props: dict[str, Any] = {"kind": kind, "seg_id": i, "length_m": round(s.geometry.length, 3)}
        props.update({k: (round(v, 4) if isinstance(v, float) else v)
                      for k, v in dataclasses.asdict(s.scores).items()})
        props["length_px"] = round(s.scores.length_px, 3)
        if not s.accepted:
            props["reasons"] = [str(r) for r in s.reasons]  # the Rejection values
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
    """Write the MASK, RPATHS, road-segs and rejected segs into a folder, and a picture per stage.

    Files: ``mask.tif``, ``rpaths.geojson``, ``road_segs.geojson``,
    ``rejected_segs.geojson``, and (when the image is known) ``mask.png``,
    ``rpaths.png``, ``road_segs.png`` — each stage drawn on the faint image.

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
    written.append(write_mask(folder / "mask.tif", result, overwrite=overwrite))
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
    if result.source is not None:
        written.extend(_stage_pictures(result, folder, overwrite=overwrite))
    return written


def _stage_pictures(result: LDResult, folder: Path, *, overwrite: bool) -> list[Path]:
    """mask.png, rpaths.png, road_segs.png: each LD stage over the faint image."""
    from delineate.core.fileio import atomic_write_bytes
    from delineate.core.render import background, draw_legend, draw_lines, image_grid, line_width, png_bytes

    assert result.source is not None
    grid = image_grid(result.source, max_side=2048, assume_crs=result.source_crs)
    base = background(result.source, grid, assume_crs=result.source_crs)
    width = max(1, line_width(base) - 1)
    c = result.counts
    out = []
    # MASK: points as 1-pixel dots of the LD grid, scaled to the picture
    img = base.copy()
    pts = [_line(np.array([[r, cc], [r, cc + 0.01]]), result) for r, cc in _mask_points(result, 200_000)]
    draw_lines(img, pts, grid, colour=(0, 190, 230), width=width, src_crs=result.grid.crs)
    draw_legend(img, [((0, 190, 230), "MASK point", f"{c.get('mask_points', 0):,}", "dot"),
                      (None, "pixels", f"{c.get('pixels', 0):,}", "")])
    out.append(atomic_write_bytes(folder / "mask.png", png_bytes(img), overwrite=overwrite))
    img = base.copy()
    draw_lines(img, [_line(rc, result) for rc in result.rpaths if len(rc) >= 2], grid,
               colour=(200, 120, 0), width=width, src_crs=result.grid.crs)
    draw_legend(img, [((200, 120, 0), "RPATH", f"{c.get('rpaths', 0):,}", "line"),
                      (None, "points", f"{c.get('rpath_points', 0):,}", "")])
    out.append(atomic_write_bytes(folder / "rpaths.png", png_bytes(img), overwrite=overwrite))
    img = base.copy()
    draw_lines(img, [s.geometry for s in result.rejected], grid, colour=(0, 0, 210), width=width,
               src_crs=result.grid.crs)
    draw_lines(img, [s.geometry for s in result.segments], grid, colour=(0, 170, 0), width=width + 1,
               src_crs=result.grid.crs)
    draw_legend(img, [((0, 170, 0), "road-seg (accepted)", f"{len(result.segments):,}", "line"),
                      ((0, 0, 210), "seg rejected by SF", f"{len(result.rejected):,}", "line")])
    out.append(atomic_write_bytes(folder / "road_segs.png", png_bytes(img), overwrite=overwrite))
    return out


def _mask_points(result: LDResult, limit: int) -> list[tuple[int, int]]:
    """MASK points (row, col), a regular subsample when there are more than `limit`."""
    h, w = result.mask.shape
    rows, cols = [], []
    for r0 in range(0, h, 1024):
        rr, cc = np.nonzero(result.mask.window(r0, min(h, r0 + 1024), 0, w))
        rows.append(rr + r0)
        cols.append(cc)
    r, c = np.concatenate(rows), np.concatenate(cols)
    step = max(1, len(r) // limit)
    return list(zip(r[::step].tolist(), c[::step].tolist(), strict=True))


def write_mask(path: str | os.PathLike[str], result: LDResult, *, overwrite: bool = False) -> Path:
    """The MASK as a uint8 0/1 GeoTIFF on the LD grid, written in strips (bounded memory)."""
    h, w = result.mask.shape
    with RasterWriter(path, result.grid, count=1, dtype="uint8", overwrite=overwrite) as writer:
        for r0 in range(0, h, 1024):
            r1 = min(h, r0 + 1024)
            writer.write(result.mask.window(r0, r1, 0, w).astype(np.uint8), Window(0, r0, w, r1 - r0))
    return Path(path)


def _line(rc: np.ndarray, result: LDResult) -> LineString:
    x, y = result.grid.xy(rc[:, 0], rc[:, 1])
    return LineString(np.column_stack([x, y]))


#: BGR colours of vertices by degree.
VERTEX_COLOURS = {1: (0, 140, 255), 2: (160, 160, 160), 3: (200, 80, 0), 4: (160, 0, 160)}


def roads_picture(image: str | os.PathLike[str], lines: list[LineString], crs: Any, *,
                  graph: RoadGraph | None = None, max_side: int = 2048, assume_crs: Any = None) -> np.ndarray:
    """The roads on their image: edges coloured by confidence, dubious ones dashed, vertices by degree.

    Without a graph (road-segs), the lines are drawn in one colour.
    """
    from shapely import Point

    from delineate.core.render import (
        READABLE_SIDE,
        background,
        confidence_colour,
        draw_legend,
        draw_lines,
        draw_points,
        image_grid,
        line_width,
    )

    grid = image_grid(image, max_side=max_side, min_side=READABLE_SIDE, assume_crs=assume_crs)
    img = background(image, grid, assume_crs=assume_crs)
    width = line_width(img)
    rows: list[Any] = []
    if graph is None:
        draw_lines(img, lines, grid, colour=(0, 170, 0), width=width, src_crs=crs)
        rows = [((0, 170, 0), "road-seg", f"{len(lines)}", "line")]
    else:
        for _, _, _, d in graph.edges():
            draw_lines(img, [d["geometry"]], grid, colour=confidence_colour(d.get("confidence") or 0.0),
                       width=width, src_crs=graph.crs, dashed=bool(d.get("dubious")))
        nodes = sorted(graph.graph.nodes)
        degrees = [graph.graph.degree(n) for n in nodes]
        draw_points(img, [Point(graph.xy(n)[:2]) for n in nodes], grid,
                    colours=[VERTEX_COLOURS.get(min(d, 4), (0, 0, 0)) for d in degrees],
                    radius=max(2, width + 1), src_crs=graph.crs)
        n_dub = sum(1 for *_, d in graph.edges() if d.get("dubious"))
        rows = [(confidence_colour(1.0), "confident edge", "", "line"),
                (confidence_colour(0.3), "weak edge", "", "line"),
                ((120, 120, 120), "dubious (dashed)", f"{n_dub}", "dash"),
                (VERTEX_COLOURS[1], "dead end", f"{degrees.count(1)}", "dot"),
                (VERTEX_COLOURS[3], "T-junction", f"{degrees.count(3)}", "dot"),
                (VERTEX_COLOURS[4], "crossing (4+)", f"{sum(1 for d in degrees if d >= 4)}", "dot"),
                (None, "edges", f"{graph.n_edges}", ""),
                (None, "road length", f"{graph.total_length() / 1000:.2f} km", "")]
    draw_legend(img, rows)
    return img


def write_roads_overlay(path: str | os.PathLike[str], image: str | os.PathLike[str],
                        lines: list[LineString], crs: Any, *, graph: RoadGraph | None = None,
                        overwrite: bool = False, assume_crs: Any = None) -> Path:
    """Write :func:`roads_picture` as PNG, atomically (`assume_crs`: the CRS of an image that has none)."""
    from delineate.core.fileio import atomic_write_bytes
    from delineate.core.render import png_bytes

    picture = roads_picture(image, lines, crs, graph=graph, assume_crs=assume_crs)
    return atomic_write_bytes(path, png_bytes(picture), overwrite=overwrite)
