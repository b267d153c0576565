"""bench/realdata.py's reference: the centre lines of a rasterised road mask form a road network."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
from affine import Affine
from pyproj import CRS

from delineate.core.evaluation.topology import contract_degree_two
from delineate.core.linework import build_line_graph
from delineate.core.raster import Grid

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import realdata


def test_a_rasterised_crossing_and_t_junction_are_one_connected_network():
    # roads drawn 7 px wide as the Massachusetts labels are: a main road, a road crossing it
    # obliquely and a side road ending on it obliquely (a T); thinned, the crossing is two
    # three-way vertices and the T's arm stops short of the main road
    mask = np.zeros((300, 400), np.uint8)
    cv2.line(mask, (10, 150), (390, 150), 1, 7)  # main road, row 150
    cv2.line(mask, (60, 20), (200, 290), 1, 7)  # crossing it at col ~127
    cv2.line(mask, (300, 150), (360, 290), 1, 7)  # T at col 300, from the south-east
    grid = Grid(CRS.from_epsg(32619), Affine(1.0, 0, 300000.0, 0, -1.0, 4700000.0), 400, 300)
    lines = realdata.mask_centrelines(mask.astype(bool), grid)
    g = contract_degree_two(build_line_graph(lines))
    degrees = sorted(int(d) for d in g.degree)
    assert degrees == [1, 1, 1, 1, 1, 3, 4]  # one crossing, one T, five ends at the image's edge
    junctions = g.nodes[g.degree >= 3]
    cols = sorted(junctions[:, 0] - 300000.0)
    assert abs(cols[0] - 127) <= 4 and abs(cols[1] - 300) <= 4
    assert np.all(np.abs(4700000.0 - junctions[:, 1] - 150) <= 4)
