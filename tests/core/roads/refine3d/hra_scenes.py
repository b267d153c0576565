"""Synthetic scenes and derived inputs for the HRA tests: image copies, DEMs in feet or another CRS, holes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from affine import Affine
from pyproj import CRS

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, read_raster, write_raster


def resampled_copy(src: Path, dst: Path, *, resolution_m: float | None = None, shift_px: float = 0.0,
                   crs: str | None = None, keep: str | None = None, noise_dn: float = 4.0,
                   seed: int = 0) -> Path:
    """A copy of an image: at another resolution, on a shifted lattice, in another CRS, or half of it.

    keep: "west" or "east" keeps only that half (the rest is nodata 0). Fresh sensor noise of
    `noise_dn` is added, as another acquisition would have its own.
    """
    r = read_raster(src)
    g = r.grid
    if crs is not None:
        from delineate.core.raster import target_grid

        grid = target_grid(g, resolution_m or r.grid.resolution[0], crs=crs)
    else:
        res = resolution_m or g.resolution[0]
        t = g.transform
        w = round(g.width * g.resolution[0] / res)
        h = round(g.height * g.resolution[1] / res)
        grid = Grid(g.crs, Affine(res, 0, t.c + shift_px * res, 0, -res, t.f - shift_px * res), w, h)
    out = read_raster(src, grid=grid)
    data = np.nan_to_num(out.data, nan=0.0) + np.random.default_rng(seed).normal(0, noise_dn, out.data.shape)
    valid = out.valid.copy()
    if keep is not None:
        half = grid.width // 2
        if keep == "west":
            valid[:, half:] = False
        else:
            valid[:, :half] = False
    data = np.clip(np.round(data), 1, 255).astype(np.uint8)
    data[:, ~valid] = 0
    return write_raster(dst, data, grid, nodata=0, overwrite=True)


def dem_copy(src: Path, dst: Path, *, scale: float = 1.0, crs: str | None = None,
             resolution_m: float | None = None, hole: tuple[float, float, float] | None = None,
             units_tag: str | None = None) -> Path:
    """A DEM copy: values × scale (feet), reprojected, with a nodata disc (x, y, radius) punched in."""
    r = read_raster(src)
    grid = r.grid
    if crs is not None or resolution_m is not None:
        from delineate.core.raster import target_grid

        grid = target_grid(r.grid, resolution_m or r.grid.resolution[0], crs=crs)
        r = read_raster(src, grid=grid)
    data = np.where(r.valid, r.data[0].astype(np.float64) * scale, -9999.0)
    if hole is not None:
        rows, cols = np.mgrid[0:grid.height, 0:grid.width]
        x, y = grid.xy(rows, cols)
        if crs is not None:
            from pyproj import Transformer

            hx, hy = Transformer.from_crs(CRS.from_epsg(32618), grid.crs, always_xy=True).transform(*hole[:2])
        else:
            hx, hy = hole[:2]
        data[np.hypot(x - hx, y - hy) < hole[2]] = -9999.0
    path = write_raster(dst, data.astype(np.float32), grid, nodata=-9999.0, overwrite=True)
    if units_tag is not None:
        import rasterio

        with rasterio.open(path, "r+") as ds:
            ds.units = (units_tag,)
    return path


def perturbed(graph: RoadGraph, *, amplitude_m: float = 2.0, wavelength_m: float = 80.0) -> RoadGraph:
    """The graph with every edge moved sideways by a wave that vanishes at its ends (vertices stay)."""
    out = graph.copy()
    for u, _v, _k, d in list(out.edges()):
        line = shapely.LineString(np.asarray(d["geometry"].coords)[:, :2])
        n = max(4, int(line.length / 2))
        s = np.linspace(0, line.length, n)
        pts = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
        t = np.gradient(pts, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1), 1e-9)[:, None]
        off = amplitude_m * np.sin(np.pi * s / line.length) * np.sin(2 * np.pi * s / wavelength_m + u)
        d["geometry"] = shapely.LineString(pts + off[:, None] * np.column_stack([-t[:, 1], t[:, 0]]))
        d["width_m"] = None
    return out


def offsets(graph: RoadGraph, truth: RoadGraph, *, step_m: float = 2.0) -> np.ndarray:
    """Distances from points every `step_m` along each edge to the same edge of `truth`."""
    ref = {(u, v, k): d["geometry"] for u, v, k, d in truth.edges()}
    out = []
    for u, v, k, d in graph.edges():
        line = shapely.LineString(np.asarray(d["geometry"].coords)[:, :2])
        s = np.linspace(0, line.length, max(3, int(line.length / step_m)))[1:-1]
        target = ref.get((u, v, k)) or ref[(v, u, k)]
        out.append(shapely.distance(shapely.line_interpolate_point(line, s), target))
    return np.concatenate(out)


def reference(scene: Path) -> RoadGraph:
    """The scene's reference road graph."""
    return RoadGraph.read_geojson(scene / "reference.geojson")


def visible_edges(graph: RoadGraph, truth: RoadGraph, scene: Path) -> list[tuple[dict, dict]]:
    """(result, reference) attributes of the edges the reference calls visible: not under canopy, not
    low-contrast, not fading out, and with both road edges well inside the image (not along the border)."""
    from delineate.core.raster import inspect_raster

    left, bottom, right, top = inspect_raster(scene / "image.tif").grid.bounds
    inner = shapely.box(left, bottom, right, top)
    ref = {(u, v, k): d for u, v, k, d in truth.edges()}
    out = []
    for u, v, k, d in graph.edges():
        r = ref.get((u, v, k)) or ref[(v, u, k)]
        ribbon = r["geometry"].buffer(r["width_m"] / 2 + 4.0, cap_style="flat")
        on_image = ribbon.intersection(inner).area / ribbon.area > 0.98
        plain = r["occluded_fraction"] == 0 and not r["low_contrast"] and "fades_out" not in r["flags"]
        if on_image and plain:
            out.append((d, r))
    return out
