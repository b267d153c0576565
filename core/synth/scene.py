"""Generate a synthetic scene into a folder: orthophoto, DEM, DSM, reference graph, exclusions.

Files (see :data:`SCENE_FILES`): ``image.tif`` (uint8, 1 band or RGB),
``dem.tif`` and ``dsm.tif`` (float32 metres, nodata −9999, pixel size twice
the image's: a different grid on purpose), ``reference.geojson`` (the road
graph), ``dont_evaluate.geojson`` and ``scene.json`` (what was drawn).
Everything is written into a hidden staging folder inside the output folder
through the atomic writers of :mod:`delineate.core.raster`, :mod:`delineate.core.vector` and
:mod:`delineate.core.fileio`, then moved into place with ``scene.json`` last: a folder
holding ``scene.json`` holds a complete scene, and a failure leaves the
previous scene (if any) as it was.

Same arguments, same bytes: every random number comes from the seed.
"""

from __future__ import annotations

import math
import numbers
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from affine import Affine
from pyproj import CRS
from rasterio.windows import Window

from delineate.core import __version__
from delineate.core.errors import InvalidInputError, InvalidParameterError, OutputExistsError
from delineate.core.fileio import atomic_write_json, check_folder
from delineate.core.raster import Grid, RasterWriter
from delineate.core.synth.layout import KINDS, Layout, make_layout
from delineate.core.synth.palette import make_style
from delineate.core.synth.reference import dont_evaluate_features, reference_features, scene_document
from delineate.core.synth.render import Painter
from delineate.core.synth.surface import Surface
from delineate.core.synth.terrain import make_terrain
from delineate.core.vector import write_geojson

__all__ = ["CRS_EPSG", "ORIGIN", "SCENE_FILES", "SceneFiles", "SceneParams", "generate_scene",
           "scene_grids"]

#: The scenes' CRS: WGS 84 / UTM zone 18N.
CRS_EPSG = 32618

#: Upper-left corner of every scene (easting, northing).
ORIGIN = (420000.0, 4510000.0)

#: The files of a scene, in the order they are moved into place (scene.json last).
SCENE_FILES = ("image.tif", "dem.tif", "dsm.tif", "reference.geojson", "dont_evaluate.geojson",
               "scene.json")

#: Pixels per strip are kept near this (rows = pixels / width, 64..1024).
_STRIP_PIXELS = 1 << 22

DEM_NODATA = -9999.0

Progress = Callable[[str, int, int], None]


#: Largest image side in pixels (a 20,000² scene at 1 m is the LD benchmark's big input).
MAX_SIZE = 20000


@dataclass(frozen=True)
class SceneParams:
    """The generator's arguments, validated.

    Attributes
    ----------
    seed : int
        ≥ 0.
    kind : str
        ``"rural"``, ``"grid"`` or ``"mountain"``.
    size : int
        Pixels per side, 128..20000.
    resolution : float
        Metres per pixel, 0.5..8.
    rgb : bool
        Three bands instead of one.
    erase : float
        Grid only: fraction of the grid length erased, 0..0.6.
    """

    seed: int = 0
    kind: str = "rural"
    size: int = 1024
    resolution: float = 2.0
    rgb: bool = False
    erase: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.seed, numbers.Integral) or self.seed < 0:
            raise InvalidParameterError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.kind not in KINDS:
            raise InvalidParameterError(f"unknown scene kind {self.kind!r} "
                                        f"(use one of {', '.join(KINDS)})")
        if not isinstance(self.size, numbers.Integral) or not 128 <= self.size <= MAX_SIZE:
            raise InvalidParameterError(f"size must be an integer in 128..20000, got {self.size!r}")
        if not isinstance(self.resolution, numbers.Real) or not 0.5 <= self.resolution <= 8.0:
            raise InvalidParameterError(f"resolution must be in 0.5..8 m, got {self.resolution!r}")
        if not isinstance(self.erase, numbers.Real) or not 0.0 <= self.erase <= 0.6:
            raise InvalidParameterError(f"erase must be in 0..0.6, got {self.erase!r}")
        if self.erase > 0 and self.kind != "grid":
            raise InvalidParameterError(f"erase applies to the grid kind only, not {self.kind!r}")
        for name, cast in (("seed", int), ("size", int), ("resolution", float), ("erase", float),
                           ("rgb", bool)):
            object.__setattr__(self, name, cast(getattr(self, name)))  # plain JSON types

    @property
    def extent_m(self) -> float:
        """Side of the scene in metres."""
        return self.size * self.resolution


@dataclass(frozen=True)
class SceneFiles:
    """The files of a generated scene.

    Attributes
    ----------
    outdir, image, dem, dsm, reference, dont_evaluate, scene : pathlib.Path
    summary : dict
        What the CLI prints: paths, road length, counts.
    """

    outdir: Path
    image: Path
    dem: Path
    dsm: Path
    reference: Path
    dont_evaluate: Path
    scene: Path
    summary: dict[str, Any] = field(default_factory=dict)


def scene_grids(size: int, resolution: float) -> tuple[Grid, Grid]:
    """The image grid and the elevation grid (pixels twice as large) of a scene.

    Parameters
    ----------
    size : int
    resolution : float

    Returns
    -------
    image_grid, elevation_grid : Grid
        North-up, upper-left corner at :data:`ORIGIN`. The elevation grid has
        ``ceil(size / 2)`` pixels per side (it covers the image).
    """
    crs = CRS.from_epsg(CRS_EPSG)
    x0, y0 = ORIGIN
    image = Grid(crs, Affine(resolution, 0.0, x0, 0.0, -resolution, y0), size, size)
    n = math.ceil(size / 2)
    dem = Grid(crs, Affine(2 * resolution, 0.0, x0, 0.0, -2 * resolution, y0), n, n)
    return image, dem


def _strips(grid: Grid, bands: int) -> list[tuple[int, int]]:
    rows = max(64, min(1024, _STRIP_PIXELS // (grid.width * bands)))
    rows = max(64, rows // 64 * 64)
    return [(r, min(r + rows, grid.height)) for r in range(0, grid.height, rows)]


def _write_image(path: Path, painter: Painter, grid: Grid, rgb: bool,
                 progress: Progress | None) -> None:
    bands = 3 if rgb else 1
    interp = ("red", "green", "blue") if rgb else ("gray",)
    strips = _strips(grid, bands)
    with RasterWriter(path, grid, count=bands, dtype="uint8", colorinterp=interp,
                      overviews=True) as writer:
        for k, (r0, r1) in enumerate(strips):
            writer.write(painter.render(r0, r1), Window(0, r0, grid.width, r1 - r0))
            if progress:
                progress("image.tif", k + 1, len(strips))


def _write_elevation(dem_path: Path, dsm_path: Path, surface: Surface, grid: Grid,
                     progress: Progress | None) -> None:
    strips = _strips(grid, 2)
    kw: dict[str, Any] = {"count": 1, "dtype": "float32", "nodata": DEM_NODATA, "overviews": True}
    with RasterWriter(dem_path, grid, **kw) as dem_w, RasterWriter(dsm_path, grid, **kw) as dsm_w:
        for k, (r0, r1) in enumerate(strips):
            dem, dsm = surface.strip(r0, r1)
            win = Window(0, r0, grid.width, r1 - r0)
            dem_w.write(dem, win)
            dsm_w.write(dsm, win)
            if progress:
                progress("dem.tif, dsm.tif", k + 1, len(strips))


def _check_outdir(out: Path, overwrite: bool) -> None:
    if out.exists() and not out.is_dir():
        raise InvalidInputError(f"{out} exists and is not a directory")
    if out.is_dir() and not overwrite:
        present = [n for n in SCENE_FILES if (out / n).exists()]
        if present:
            raise OutputExistsError(f"{out} already holds a scene ({', '.join(present)}); "
                                    "use --overwrite to replace it")
    check_folder(out)


def _header(p: SceneParams, layout: Layout, image: Grid, dem: Grid) -> dict[str, Any]:
    return {
        "delineate_version": __version__,
        "kind": p.kind, "seed": p.seed, "size": p.size, "resolution_m": p.resolution,
        "rgb": p.rgb, "erase": p.erase, "crs": f"EPSG:{CRS_EPSG}",
        "extent": [round(v, 3) for v in layout.bounds],
        "image_grid": {"width": image.width, "height": image.height,
                       "transform": list(image.transform)[:6]},
        "elevation_grid": {"width": dem.width, "height": dem.height,
                           "transform": list(dem.transform)[:6]},
        "files": list(SCENE_FILES),
    }


def _write_all(stage: Path, p: SceneParams, progress: Progress | None) -> dict[str, Any]:
    image, dem = scene_grids(p.size, p.resolution)
    x0, y0 = ORIGIN
    layout = make_layout(p.kind, seed=p.seed, extent_m=p.extent_m,
                         origin=(x0, y0 - p.extent_m), erase=p.erase)
    if progress:
        progress("layout", 1, 1)
    style = make_style(p.kind, p.seed)
    terrain = make_terrain(layout, sun_azimuth=style.sun_azimuth,
                           sun_elevation=style.sun_elevation, shade_strength=style.shade_strength)
    _write_image(stage / "image.tif", Painter(layout, terrain, style, image,
                                              channels=3 if p.rgb else 1), image, p.rgb, progress)
    _write_elevation(stage / "dem.tif", stage / "dsm.tif", Surface(layout, terrain, dem), dem,
                     progress)
    ref = reference_features(layout)
    crs = CRS.from_epsg(CRS_EPSG)
    generator = {"seed": p.seed, "kind": p.kind, "size": p.size, "resolution": p.resolution,
                 "rgb": p.rgb, "erase": p.erase}
    write_geojson(stage / "reference.geojson", ref.features, crs=crs, members={"delineate": {
        "version": __version__, "kind": "reference", "crs": f"EPSG:{CRS_EPSG}",
        "resolution_m": p.resolution, "generator": generator}})
    write_geojson(stage / "dont_evaluate.geojson", dont_evaluate_features(layout), crs=crs,
                  members={"delineate": {"version": __version__, "kind": "dont_evaluate",
                                         "crs": f"EPSG:{CRS_EPSG}", "generator": generator}})
    doc = scene_document(layout, style, ref, _header(p, layout, image, dem))
    atomic_write_json(stage / "scene.json", doc)
    return doc


def generate_scene(outdir: str | os.PathLike[str], *, seed: int = 0, kind: str = "rural",
                   size: int = 1024, resolution: float = 2.0, rgb: bool = False,
                   erase: float = 0.0, overwrite: bool = False,
                   progress: Progress | None = None) -> SceneFiles:
    """Generate a synthetic scene into `outdir`.

    Parameters
    ----------
    outdir : path-like
        Created when missing.
    seed : int
        Same seed and arguments, byte-identical files.
    kind : {"rural", "grid", "mountain"}
    size : int
        Pixels per side of the image, 128..20000.
    resolution : float
        Metres per image pixel, 0.5..8 (the DEM and DSM have twice that).
    rgb : bool
        RGB image instead of panchromatic.
    erase : float
        Grid only: fraction of the grid length left out of the image, 0..0.6.
    overwrite : bool
        Replace a scene already in `outdir`.
    progress : callable, optional
        Called as ``progress(stage, done, total)``.

    Returns
    -------
    SceneFiles

    Raises
    ------
    InvalidParameterError
        An argument out of range.
    InvalidInputError
        `outdir` exists and is not a directory.
    OutputExistsError
        `outdir` holds scene files and `overwrite` is False.
    """
    p = SceneParams(seed=seed, kind=kind, size=size, resolution=resolution, rgb=rgb, erase=erase)
    out = Path(outdir)
    _check_outdir(out, overwrite)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".synth-", suffix=".part", dir=out))
    try:
        doc = _write_all(stage, p, progress)
        (out / "scene.json").unlink(missing_ok=True)
        for name in SCENE_FILES:
            os.replace(stage / name, out / name)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created and not any(out.iterdir()):
            out.rmdir()
        raise
    shutil.rmtree(stage, ignore_errors=True)
    files = {n: out / n for n in SCENE_FILES}
    return SceneFiles(out, files["image.tif"], files["dem.tif"], files["dsm.tif"],
                      files["reference.geojson"], files["dont_evaluate.geojson"],
                      files["scene.json"], _summary(out, p, doc))


def _summary(out: Path, p: SceneParams, doc: dict[str, Any]) -> dict[str, Any]:
    """What the CLI prints: the paths, the road length and the counts."""
    s = doc["summary"]
    return {"outdir": str(out), "files": {n: str(out / n) for n in SCENE_FILES},
            "kind": p.kind, "seed": p.seed, "size": p.size, "resolution_m": p.resolution,
            **s, "road_length_km": round(s["road_length_m"] / 1000, 3),
            "roads": len(doc["roads"]), "canopy_patches": len(doc["canopy"]["patches"]),
            "low_contrast_stretches": len(doc["low_contrast"]), "buildings": doc["buildings"],
            "switchbacks": doc["switchbacks"]["count"],
            "erased_pieces": len(doc["erased"]["pieces"])}
