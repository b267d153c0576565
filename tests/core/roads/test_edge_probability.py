"""The road probability along edges: the weakest stretch, within a few metres across the line."""

from __future__ import annotations

import numpy as np
import pytest
from affine import Affine
from pyproj import CRS, Transformer

from delineate.core.raster import Grid, write_raster
from delineate.core.roads.edge_probability import probability_percentiles

UTM = CRS.from_epsg(32618)
X0, Y0 = 420000.0, 4510000.0


@pytest.fixture(scope="module")
def raster(tmp_path_factory):
    """200 × 200 px at 1 m, uint8: a road 3 px wide along row 100 of probability 0.9, cut at cols 150–169."""
    prob = np.zeros((200, 200), np.float32)
    prob[99:102, 20:150] = 0.9
    prob[99:102, 170:200] = 0.9
    path = tmp_path_factory.mktemp("prob") / "prob.tif"
    grid = Grid(UTM, Affine(1.0, 0, X0, 0, -1.0, Y0), 200, 200)
    write_raster(path, np.rint(prob * 255).astype(np.uint8)[None], grid)
    return path


def _row_line(row: float, c0: float, c1: float) -> np.ndarray:
    return np.array([[X0 + c0, Y0 - row - 0.5], [X0 + c1, Y0 - row - 0.5]])


def test_the_weakest_stretch_of_an_edge_sets_its_low_probability(raster):
    on_road = _row_line(100, 20.5, 149.5)
    across_the_cut = _row_line(100, 20.5, 199.5)  # 20 of its 180 m see no road
    low = probability_percentiles(raster, [on_road, across_the_cut], UTM, percentile=10)
    assert low[0] == pytest.approx(0.9, abs=0.01)
    assert low[1] == 0.0
    at_20 = probability_percentiles(raster, [across_the_cut], UTM, percentile=20)[0]
    assert at_20 == pytest.approx(0.9, abs=0.01)  # the cut is 11 % of it


def test_a_line_a_metre_or_two_beside_the_ridge_still_sees_it(raster):
    lines = [_row_line(row, 30.5, 140.5) for row in (98, 103, 106)]  # 2, 3 and 6 px off the centre row
    low = probability_percentiles(raster, lines, UTM, lateral_m=2.0)
    assert low[0] == pytest.approx(0.9, abs=0.01) and low[1] == pytest.approx(0.9, abs=0.01)
    assert low[2] == 0.0
    assert probability_percentiles(raster, lines[:1], UTM, lateral_m=0.0)[0] == 0.0


def test_lines_in_another_crs_are_reprojected_and_lines_off_the_raster_see_nothing(raster):
    other = CRS.from_epsg(32617)  # the next UTM zone west
    line = _row_line(100, 30.5, 140.5)
    x, y = Transformer.from_crs(UTM, other, always_xy=True).transform(line[:, 0], line[:, 1])
    low = probability_percentiles(raster, [np.column_stack([x, y])], other, lateral_m=2.0)
    assert low[0] == pytest.approx(0.9, abs=0.01)
    assert probability_percentiles(raster, [line + np.array([1000.0, 0.0])], UTM)[0] == 0.0
    assert len(probability_percentiles(raster, [], UTM)) == 0


def test_a_dead_ends_last_metres_can_be_left_out(raster):
    # a line along the road that runs 15 m past its end at col 150 into the cut
    line = _row_line(100, 60.5, 164.5)
    assert probability_percentiles(raster, [line], UTM)[0] == 0.0
    low = probability_percentiles(raster, [line, line], UTM, tips=[(False, True), (True, False)], tip_m=16.0)
    assert low[0] == pytest.approx(0.9, abs=0.01)  # the tip at the cut end left out
    assert low[1] == 0.0  # the other end is the tip: the cut stays in
