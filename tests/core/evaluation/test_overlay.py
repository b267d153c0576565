from __future__ import annotations

import cv2
import numpy as np
import pytest
import shapely
from affine import Affine
from pyproj import CRS
from shapely import LineString

from delineate.core.errors import OutputExistsError, RasterIOError
from delineate.core.evaluation import evaluate, evaluate_files
from delineate.core.evaluation.overlay import image_grid, render_overlay, write_overlay
from delineate.core.raster import Grid, write_raster
from delineate.core.vector import read_lines, reproject, to_local_metric

UTM11 = CRS.from_epsg(32611)
X0, Y0 = 660_000.0, 4_011_000.0


def _scene():
    """Reference: three roads. Derived: the first found 2 m off, the second missed, one false."""
    ref = [LineString([(X0, Y0), (X0 + 400, Y0)]),
           LineString([(X0, Y0 + 200), (X0 + 400, Y0 + 200)]),
           LineString([(X0 + 200, Y0 - 150), (X0 + 200, Y0 - 60)])]
    der = [shapely.affinity.translate(ref[0], 0, 2.0), shapely.affinity.translate(ref[2], 1.0, 0),
           LineString([(X0 + 50, Y0 + 100), (X0 + 350, Y0 + 100)])]
    return der, ref


def _dominant(pixel: np.ndarray, channel: int) -> bool:
    others = [int(pixel[c]) for c in range(3) if c != channel]
    return int(pixel[channel]) > max(others) + 60


def _check_colours(img: np.ndarray, grid: Grid, geoms, channel: int, box, crs=None) -> None:
    """Most points along the pieces show the class colour (BGR channel)."""
    if crs is not None and grid.crs is not None and crs != grid.crs:
        geoms = reproject(list(geoms), crs, grid.crs)
    hits = total = 0
    for g in geoms:
        for f in np.linspace(0.1, 0.9, 9):
            p = g.interpolate(f, normalized=True)
            row, col = (int(np.floor(v)) for v in grid.rowcol(p.x, p.y))
            if not (0 <= row < img.shape[0] and 0 <= col < img.shape[1]):
                continue
            if box[0] <= col <= box[2] and box[1] <= row <= box[3]:
                continue
            total += 1
            hits += _dominant(img[row, col], channel)
    assert total > 0 and hits >= 0.8 * total, (hits, total)


def test_canvas_without_image_shows_each_class_in_its_colour():
    der, ref = _scene()
    report = evaluate(der, ref, metric_crs=UTM11)
    pieces = report.match.pieces()
    assert len(pieces.tp) and len(pieces.fp) and len(pieces.fn)
    ov = render_overlay(pieces, crs=UTM11, report=report)
    assert max(ov.image.shape[:2]) == 1600 and ov.image.dtype == np.uint8
    _check_colours(ov.image, ov.grid, pieces.tp, 1, ov.legend_box)  # green
    _check_colours(ov.image, ov.grid, pieces.fp, 2, ov.legend_box)  # red
    _check_colours(ov.image, ov.grid, pieces.fn, 0, ov.legend_box)  # blue
    corner = ov.image[-5, -5]
    assert (corner == 255).all()  # white page away from the lines


def test_png_over_a_georeferenced_image_is_downsized_and_written_atomically(tmp_path):
    # a 3000 × 1200 grey image at 0.25 m in UTM covering the scene
    grid = Grid(UTM11, Affine(0.25, 0, X0 - 100, 0, -0.25, Y0 + 250), 3000, 1200)
    rng = np.random.default_rng(0)
    tif = tmp_path / "ortho.tif"
    write_raster(tif, (rng.random(grid.shape) * 120 + 60).astype(np.uint8), grid)
    g = image_grid(tif)
    assert max(g.width, g.height) <= 2048 and g.crs == UTM11
    der, ref = _scene()
    report = evaluate(der, ref, metric_crs=UTM11)
    pieces = report.match.pieces()
    ov = render_overlay(pieces, crs=UTM11, report=report, image=tif)
    out = write_overlay(tmp_path / "overlay.png", ov)
    img = cv2.imread(str(out), cv2.IMREAD_COLOR)
    assert img is not None and img.shape[:2] == (g.height, g.width)
    _check_colours(img, ov.grid, pieces.tp, 1, ov.legend_box)
    _check_colours(img, ov.grid, pieces.fp, 2, ov.legend_box)
    _check_colours(img, ov.grid, pieces.fn, 0, ov.legend_box)
    background = img[-3, 3]
    assert background.min() > 140  # the orthophoto is faint
    with pytest.raises(OutputExistsError):
        write_overlay(out, ov)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_unreadable_image_is_an_error(tmp_path):
    bad = tmp_path / "not.tif"
    bad.write_text("hello")
    der, ref = _scene()
    pieces = evaluate(der, ref).match.pieces()
    with pytest.raises(RasterIOError):
        render_overlay(pieces, crs=UTM11, image=bad)


@pytest.mark.realdata
def test_real_overlay_on_the_spacenet_chip(data_path, tmp_path):
    # SpaceNet 3 Las Vegas chip (EPSG:4326 WorldView-3, CC BY-SA 4.0): two roads removed,
    # the rest shifted 3 m, one moved 30 m away
    path = data_path("roads", "spacenet_vegas0", "reference.geojson")
    image = data_path("roads", "spacenet_vegas0", "image.tif")
    fc = to_local_metric(read_lines(path))
    roads = fc.geometries
    der = [shapely.affinity.translate(g, 3, 0) for g in roads[2:]]
    der.append(shapely.affinity.translate(roads[0], 30, 0))
    report = evaluate(der, roads, metric_crs=fc.crs)
    pieces = report.match.pieces()
    ov = render_overlay(pieces, crs=fc.crs, report=report, image=image)
    out = write_overlay(tmp_path / "o.png", ov)
    img = cv2.imread(str(out))
    g = image_grid(image)
    assert img.shape[:2] == (g.height, g.width) and max(img.shape[:2]) <= 2048
    _check_colours(img, ov.grid, pieces.tp, 1, ov.legend_box, crs=fc.crs)
    _check_colours(img, ov.grid, pieces.fp, 2, ov.legend_box, crs=fc.crs)
    _check_colours(img, ov.grid, pieces.fn, 0, ov.legend_box, crs=fc.crs)
    assert evaluate_files(path, path).completeness == 1.0


def test_a_small_image_is_enlarged_to_a_readable_size(tmp_path):
    from delineate.core.render import READABLE_SIDE

    grid = Grid(UTM11, Affine(2.0, 0, X0 - 100, 0, -2.0, Y0 + 250), 300, 250)  # 300 × 250 at 2 m
    tif = tmp_path / "small.tif"
    write_raster(tif, np.full(grid.shape, 120, np.uint8), grid)
    der, ref = _scene()
    report = evaluate(der, ref, metric_crs=UTM11)
    pieces = report.match.pieces()
    ov = render_overlay(pieces, crs=UTM11, report=report, image=tif)
    assert max(ov.image.shape[:2]) == READABLE_SIDE and ov.grid.resolution[0] == pytest.approx(0.75, rel=0.01)
    _check_colours(ov.image, ov.grid, pieces.tp, 1, ov.legend_box)
    _check_colours(ov.image, ov.grid, pieces.fn, 0, ov.legend_box)
