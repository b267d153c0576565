"""The real road data sets of ../shared/data, made ready for the benchmarks.

* Massachusetts (Mnih 2013; MassGIS imagery, OSM labels): 1500² RGB PNG tiles
  at 1 m with no georeferencing, partly white no-data, and OSM centre lines
  rasterised ~7 px wide. We wrap each tile into a GeoTIFF (EPSG:32619, 1 m,
  an internal mask for the no-data) as a user would, turn the label mask into
  centre lines (scikit-image skeleton → our own MST/RPATHS parser), and give
  the no-data as a don't-evaluate region.
* SpaceNet 3 Las Vegas (CC BY-SA 4.0, imagery Maxar): a 0.3 m pan-sharpened
  chip with 38 labelled centre lines, used as is.

Files are cached under out/bench/realdata/.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import rasterio.features
import shapely
from affine import Affine
from pyproj import CRS
from shapely.geometry import shape
from skimage.morphology import skeletonize

from delineate.core.raster import Grid, write_raster
from delineate.core.roads.mst import MSTParams, spanning_forest
from delineate.core.roads.paths import PathParams, parse_paths

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "data"
CACHE = REPO / "out" / "bench" / "realdata"
MASSACHUSETTS = ("10228660_15", "10528795_15", "10078735_15")
UTM19 = CRS.from_epsg(32619)


@dataclass(frozen=True)
class RealTile:
    """One real image with its reference, ready for the pipeline and the evaluation."""

    name: str
    image: Path
    reference: list[shapely.LineString]
    reference_crs: CRS
    dont_evaluate: list[shapely.Polygon]
    source: str


def available() -> bool:
    """Whether ../shared/data is there."""
    return SHARED.exists()


def mask_centrelines(mask: np.ndarray, grid: Grid) -> list[shapely.LineString]:
    """Centre lines of a rasterised road mask, in the grid's CRS."""
    skel = skeletonize(mask)
    forest = spanning_forest(skel, params=MSTParams(max_gap_px=1.5, direction_weight=0.0))
    paths = parse_paths(forest, params=PathParams(prune_px=8.0, min_length_px=10.0, max_turn_deg=60.0))
    lines = []
    for p in paths:
        x, y = grid.xy(p.rc[:, 0], p.rc[:, 1])
        lines.append(shapely.LineString(np.column_stack([x, y])).simplify(0.5))
    return lines


def nodata_regions(valid: np.ndarray, grid: Grid) -> list[shapely.Polygon]:
    """Polygons of the invalid pixels."""
    shapes = rasterio.features.shapes((~valid).astype(np.uint8), mask=~valid, transform=grid.transform)
    return [shape(geom).buffer(0) for geom, value in shapes if value == 1]


def massachusetts(name: str) -> RealTile:
    """A Massachusetts tile wrapped as a GeoTIFF at 1 m with its centre-line reference."""
    folder = SHARED / "roads" / "massachusetts"
    rgb = cv2.imread(str(folder / f"{name}_image.png"), cv2.IMREAD_COLOR)[:, :, ::-1]
    labels = cv2.imread(str(folder / f"{name}_mask.png"), cv2.IMREAD_GRAYSCALE) > 127
    valid = ~(rgb >= 250).all(axis=2)
    grid = Grid(UTM19, Affine(1.0, 0, 300000.0, 0, -1.0, 4700000.0), rgb.shape[1], rgb.shape[0])
    CACHE.mkdir(parents=True, exist_ok=True)
    tif = CACHE / f"massachusetts_{name}.tif"
    if not tif.exists():
        write_raster(tif, np.moveaxis(rgb, 2, 0), grid, valid=valid, colorinterp=["red", "green", "blue"])
    return RealTile(name=f"massachusetts/{name}", image=tif, reference=mask_centrelines(labels, grid),
                    reference_crs=UTM19, dont_evaluate=nodata_regions(valid, grid),
                    source="Mnih, Massachusetts Roads Dataset (2013); MassGIS imagery, OSM labels")


def spacenet_vegas() -> RealTile:
    """The SpaceNet 3 Las Vegas chip with its 38 centre lines (lon/lat)."""
    from delineate.core.vector import read_lines

    folder = SHARED / "roads" / "spacenet_vegas0"
    ref = read_lines(folder / "reference.geojson")
    return RealTile(name="spacenet_vegas0", image=folder / "image.tif",
                    reference=[f.geometry for f in ref.features], reference_crs=ref.crs,
                    dont_evaluate=[], source="SpaceNet 3 (CC BY-SA 4.0), imagery Maxar, via CosmiQ apls")
