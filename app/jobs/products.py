"""A road job's display products: what the viewer draws, written by the worker beside the outputs.

The outputs of a job (``roads``, ``report``, ``overlay``) are what the
process promises; the products are what a map page needs on top of them, in
a form it can draw without GDAL:

=============  ====================  ===========================================================
name           file                  what
=============  ====================  ===========================================================
image          image.png             the orthophoto warped to EPSG:3857 (RGBA: in colour for an
                                     RGB image), with bbox
panchromatic   panchromatic.png      an RGB image's panchromatic band, what the road job works on
                                     (grey, RGBA, EPSG:3857), with bbox
mask           mask.png              the MASK warped to EPSG:3857 (coloured on transparent)
NAME-world     NAME.pgw              the world file of each picture above (EPSG:3857), for a GIS
mask-raster    mask.tif              the MASK on the LD grid (0/1 GeoTIFF), for GIS
segs           segs.geojson          the road-segs (LD → SF), lon/lat
gpkg           roads.gpkg            the road graph as a GeoPackage (``edges``, ``vertices``)
reference      reference.geojson     the reference lines (with a reference input)
evaluation     evaluation.geojson    the TP/FP/FN pieces, property ``class`` (with a reference)
=============  ====================  ===========================================================

``products/products.json`` lists them: ``{name: {"file", "mediaType",
"title", "bbox"?}}``; ``bbox`` is ``[west, south, east, north]`` in degrees,
the corners an image overlay is stretched between. The API serves them at
``/jobs/{id}/products[/{name}]`` (:mod:`delineate.app.api.products`).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from delineate.core.fileio import atomic_write_bytes, atomic_write_json
from delineate.schemas.processes import GEOJSON, GEOTIFF, PNG

if TYPE_CHECKING:
    from delineate.core.evaluation.report import EvaluationReport
    from delineate.core.graph import RoadGraph
    from delineate.core.roads.job import RoadsResult

PRODUCTS_DIR = "products"
MANIFEST = "products.json"
GPKG = "application/geopackage+sqlite3"
#: An ESRI world file (``.pgw``): six lines of text.
WORLD_FILE = "text/plain"

#: BGR colour of the MASK on the map (as in the LD debug pictures).
MASK_COLOUR = (0, 190, 230)


def products_dir(outdir: str | Path) -> Path:
    """The products folder of a job's output folder."""
    return Path(outdir) / PRODUCTS_DIR


def read_manifest(outdir: str | Path) -> dict[str, Any]:
    """The products of a job (empty when it wrote none)."""
    import json

    path = products_dir(outdir) / MANIFEST
    return json.loads(path.read_text()) if path.exists() else {}


def write_road_products(
    outdir: str | Path,
    image: str | Path,
    result: RoadsResult,
    graph: RoadGraph,
    *,
    reference: str | Path | None = None,
    evaluation: EvaluationReport | None = None,
    max_side: int = 2048,
) -> dict[str, Any]:
    """Write the products of a road job into ``outdir/products`` and its manifest.

    Parameters
    ----------
    outdir : path-like
        The job's output folder.
    image : path-like
        The orthophoto the job read.
    result : RoadsResult
        The job's result (the MASK and road-segs are taken from ``result.ld``).
    graph : RoadGraph
        The final graph (after the 3-D refinement, if any).
    reference : path-like, optional
        The reference lines the job was evaluated against.
    evaluation : EvaluationReport, optional
        That evaluation (its TP/FP/FN pieces become a product).
    max_side : int
        Longest side of the pictures in pixels.

    Returns
    -------
    dict
        The manifest.
    """
    from delineate.core.raster import inspect_raster
    from delineate.core.roads.outputs import seg_features, write_mask
    from delineate.core.vector import read_lines, write_geojson
    from delineate.core.webmap import WebPicture, image_picture, mask_picture, picture_png, world_file

    folder = products_dir(outdir)
    folder.mkdir(parents=True, exist_ok=True)
    ld = result.ld
    assert ld.grid.crs is not None
    manifest: dict[str, Any] = {}

    def add(name: str, file: str, media_type: str, title: str, **extra: Any) -> None:
        manifest[name] = {"file": file, "mediaType": media_type, "title": title, **extra}

    def picture(name: str, pic: WebPicture, title: str) -> None:
        atomic_write_bytes(folder / f"{name}.png", picture_png(pic), overwrite=True)
        add(name, f"{name}.png", PNG, f"{title} in EPSG:3857", bbox=list(pic.bounds_lonlat))
        atomic_write_bytes(folder / f"{name}.pgw", world_file(pic).encode(), overwrite=True)
        add(f"{name}-world", f"{name}.pgw", WORLD_FILE, f"the world file of {name}.png (EPSG:3857)")

    picture("image", image_picture(image, max_side=max_side), "the orthophoto")
    if len(inspect_raster(image).data_bands) in (3, 4):
        picture("panchromatic", image_picture(image, max_side=max_side, colour=False),
                "the panchromatic band the road job works on")
    write_mask(folder / "mask.tif", ld, overwrite=True)
    add("mask-raster", "mask.tif", GEOTIFF, "the MASK on the LD grid (0/1)")
    picture("mask", mask_picture(folder / "mask.tif", colour=MASK_COLOUR, max_side=max_side), "the MASK")
    write_geojson(folder / "segs.geojson", seg_features(ld.segments, ld.params.resolution_m),
                  crs=ld.grid.crs, overwrite=True)
    add("segs", "segs.geojson", GEOJSON, "the road-segs (LD → SF)")
    graph.write_gpkg(folder / "roads.gpkg", overwrite=True)
    add("gpkg", "roads.gpkg", GPKG, "the road graph as a GeoPackage")
    if reference is not None:
        ref = read_lines(reference)
        write_geojson(folder / "reference.geojson", ref.features, crs=ref.crs, overwrite=True)
        add("reference", "reference.geojson", GEOJSON, "the reference lines")
    if evaluation is not None and evaluation.match is not None:
        write_geojson(folder / "evaluation.geojson", evaluation.match.pieces().features(),
                      crs=graph.crs, overwrite=True)
        add("evaluation", "evaluation.geojson", GEOJSON, "the evaluation's TP/FP/FN pieces")
    atomic_write_json(folder / MANIFEST, manifest, overwrite=True)
    return manifest
