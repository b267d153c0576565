"""The ribbon fit on drawn roads of known width and position (straight, curved; fine and coarse pixels)."""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import pytest
from affine import Affine
from pyproj import CRS
from shapely import LineString

from delineate.core.graph import RoadGraph
from delineate.core.raster import Grid, write_raster
from delineate.core.roads.refine3d import Refine3DParams, refine_3d
from delineate.core.roads.refine3d.ribbon import deblur_width

UTM = CRS.from_epsg(32618)
X0, Y0 = 420000.0, 4510000.0


def _draw(tmp_path, *, res: float, width_m: float, curve: float = 0.0, light: bool = True, seed: int = 0):
    """A road y(x) = Y0 - 150 + curve·sin(x/60) across a 300 m square; image, flat DEM, true line."""
    n = int(300 / res)
    k = 8
    xs = np.linspace(0, 300, 600)
    ys = 150 + curve * np.sin(xs / 60.0)
    canvas = np.zeros((n * k, n * k), np.uint8)
    pts = np.column_stack([xs / res * k, ys / res * k])
    cv2.polylines(canvas, [np.round(pts * 16).astype(np.int32)], False, 255, max(1, round(width_m / res * k)),
                  cv2.LINE_8, shift=4)
    cover = cv2.resize(canvas.astype(np.float32) / 255, (n, n), interpolation=cv2.INTER_AREA)
    rng = np.random.default_rng(seed)
    img = 100 + (80 if light else -60) * cover
    img = cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6) + rng.normal(0, 4, (n, n))
    grid = Grid(UTM, Affine(res, 0, X0, 0, -res, Y0), n, n)
    image = write_raster(tmp_path / "img.tif", np.clip(img, 0, 255).astype(np.uint8), grid, overwrite=True)
    dgrid = Grid(UTM, Affine(2 * res, 0, X0, 0, -2 * res, Y0), n // 2, n // 2)
    dem = write_raster(tmp_path / "dem.tif", np.full((n // 2, n // 2), 42.0, np.float32), dgrid,
                       overwrite=True)
    truth = LineString(np.column_stack([X0 + xs, Y0 - ys]))
    return image, dem, truth


def _graph(truth: LineString, shift_m: float) -> RoadGraph:
    g = RoadGraph(crs=UTM)
    coords = np.asarray(truth.coords)[5:-5].copy()
    coords[:, 1] += shift_m
    a, b = g.add_vertex(coords[0]), g.add_vertex(coords[-1])
    g.add_edge(a, b, LineString(coords))
    return g


@pytest.mark.parametrize("res, width, curve, light", [(1.0, 7.0, 0.0, True), (1.0, 12.0, 10.0, False),
                                                      (0.5, 4.0, 6.0, True), (2.0, 9.0, 0.0, False)])
def test_width_and_position_of_a_drawn_road(tmp_path, res, width, curve, light):
    image, dem, truth = _draw(tmp_path, res=res, width_m=width, curve=curve, light=light)
    result = refine_3d(_graph(truth, 1.8), [image], dem=dem)
    (_, _, _, d), = result.graph.edges()
    assert d["width_m"] == pytest.approx(width, abs=max(0.6, 0.5 * res))
    line = LineString(np.asarray(d["geometry"].coords)[:, :2])
    dist = [truth.distance(line.interpolate(t, normalized=True)) for t in np.linspace(0.05, 0.95, 40)]
    assert np.sqrt(np.mean(np.square(dist))) < 0.35 * max(1.0, res)
    assert np.allclose(np.asarray(d["geometry"].coords)[:, 2], 42.0)
    assert d["surface_contrast"] * (1 if light else -1) > 0
    assert not d["flags"] and d["visible_fraction"] > 0.95


def test_junction_ends_are_held(tmp_path):
    image, dem, truth = _draw(tmp_path, res=1.0, width_m=8.0)
    g = _graph(truth, 2.0)
    (u, v, _, _), = g.edges()
    for end in (u, v):  # give both ends two more edges: they become junctions
        x, y = g.xy(end)
        for dy in (40.0, -40.0):
            w = g.add_vertex((x, y + dy))
            g.add_edge(end, w, LineString([(x, y), (x, y + dy)]))
    result = refine_3d(g, [image], dem=dem)
    for end in (u, v):
        assert result.graph.xy(end)[:2] == pytest.approx(g.xy(end)[:2])
    free = refine_3d(_graph(truth, 2.0), [image], dem=dem)
    a, b = (n for n in free.graph.graph.nodes)
    assert truth.distance(LineString([free.graph.xy(a)[:2], free.graph.xy(b)[:2]])) < 0.5  # dead ends move
    held = refine_3d(_graph(truth, 2.0), [image], dem=dem, params=Refine3DParams(fix_dead_ends=True))
    assert held.graph.xy(0)[:2] == pytest.approx(_graph(truth, 2.0).xy(0)[:2])


def test_deblur_inverts_the_blur_bias():
    sigma = 2.0
    assert deblur_width(np.array([30.0]), sigma)[0] == pytest.approx(30.0, abs=0.05)  # wide: unchanged
    assert deblur_width(np.array([3.9]), sigma)[0] == 0.0  # below 2σ: not resolvable
    w = np.linspace(3.5, 20, 30)
    x = np.linspace(0, 40, 40001)
    sep = []
    for width in w:  # where the gradient of a blurred bar peaks
        d = np.exp(-0.5 * ((x + width / 2) / sigma) ** 2) - np.exp(-0.5 * ((x - width / 2) / sigma) ** 2)
        sep.append(2 * x[d.argmin()])
    np.testing.assert_allclose(deblur_width(np.array(sep), sigma), w, atol=0.15)
    assert np.all(np.diff(deblur_width(np.linspace(4.1, 40, 100), sigma)) >= 0)


def test_a_road_cut_at_degree_two_vertices_is_fitted_as_one(tmp_path):
    image, dem, truth = _draw(tmp_path, res=1.0, width_m=6.0, curve=8.0)
    whole = _graph(truth, 1.5)
    (_, _, _, d), = whole.edges()
    coords = np.asarray(d["geometry"].coords)
    pieces = RoadGraph(crs=UTM)
    cuts = np.linspace(0, len(coords) - 1, 9).astype(int)  # eight pieces of about 34 m
    ids = {}
    for i in (0, 5, 2, 7, 1, 8, 3, 6, 4):  # vertex ids out of order: some pieces are listed backwards
        ids[i] = pieces.add_vertex(coords[cuts[i]])
    for k, (a, b) in enumerate(itertools.pairwise(cuts)):
        pieces.add_edge(ids[k], ids[k + 1], LineString(coords[a:b + 1]))
    result = refine_3d(pieces, [image], dem=dem)
    widths = [e[3]["width_m"] for e in result.graph.edges()]
    assert max(widths) - min(widths) < 0.6 and np.mean(widths) == pytest.approx(6.0, abs=0.6)
    for *_, e in result.graph.edges():
        line = LineString(np.asarray(e["geometry"].coords)[:, :2])
        assert max(truth.distance(line.interpolate(t, normalized=True)) for t in (0.1, 0.5, 0.9)) < 0.6
