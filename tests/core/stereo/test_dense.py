from __future__ import annotations

import numpy as np

from delineate.core.stereo.dense import _neighbours, dense_model, densify, disparity_range
from delineate.core.stereo.geometry import Epipolar
from delineate.core.stereo.io import load_pair
from delineate.core.stereo.sgm import aggregate, census

from .pairs import layered_pair


def test_census_bits_say_which_neighbours_are_darker():
    g = np.array([[5, 5, 5], [1, 4, 9], [5, 5, 5]], np.float32)
    c = census(g, radius=1)
    # window order: (-1,-1) (-1,0) (-1,1) (0,-1) (0,1) (1,-1) (1,0) (1,1); only (0,-1) is darker than 4
    assert int(c[1, 1]) == 0b0001000


def test_aggregation_prefers_the_smooth_solution():
    cost = np.ones((9, 9, 3), np.float32)
    cost[:, :, 1] = 0.5
    cost[4, 4] = [0.45, 0.5, 1.0]       # one noisy pixel prefers disparity 0
    assert (aggregate(cost, 0.1, 1.0).argmin(axis=2) == 1).all()
    assert aggregate(cost, 0.0, 0.0).argmin(axis=2)[4, 4] == 0    # without penalties it would not


def test_neighbours_along_rows_respect_barriers():
    known = np.array([[True, False, False, True, False]])
    left, right = _neighbours(known)
    assert left.tolist() == [[0, 0, 0, 3, 3]] and right.tolist() == [[0, 3, 3, 3, -1]]
    seg = np.array([[1, 1, 2, 2, 2]])
    left, right = _neighbours(known, seg)
    assert left.tolist() == [[0, 0, -1, 3, 3]] and right.tolist() == [[0, -1, 3, 3, -1]]


def test_a_layered_scene_gets_its_disparities_and_its_occlusion_filled_behind(tmp_path):
    lp, rp, truth = layered_pair(tmp_path)          # square at 9 px over a background at 3 px
    a, b = load_pair(lp, rp)
    geom = Epipolar.rectified(a.shape)
    pts = np.array([[20.0, 20.0], [60.0, 60.0], [120.0, 100.0]])
    dmin, dmax, lo, hi = disparity_range(pts, pts - [[3, 0], [9, 0], [3, 0]], a.shape, margin=4)
    assert dmin <= 3 and dmax >= 9
    model = dense_model(a, b, geom, dmin, dmax, lo, hi, radius=3, p1=0.15, p2=1.0, ad_weight=1.0,
                        ad_truncation=20.0)
    ok = model.consistent
    assert ok.mean() > 0.85
    assert (np.abs(model.disparity - truth) <= 1)[ok].mean() > 0.98
    # the strip left of the square (x 31..39) is hidden from the right view: not consistent
    assert ok[35:85, 33:38].mean() < 0.3
    assert model.unstable[35:85, 34:41].any(axis=1).all()          # every row sees the depth edge
    disp, conf, counts = densify(model, np.zeros(a.shape, np.uint8), pts, pts - [[3, 0], [9, 0], [3, 0]],
                                 semantic=False)
    assert np.isfinite(disp).all() and counts["interpolated"] > 0
    assert (np.abs(disp - truth) <= 1).mean() > 0.97
    assert np.all(np.abs(disp[35:85, 33:38] - 3) <= 1)           # filled with the background
    assert conf[20, 20] == 1.0 and 0 < conf[35, 35] < 0.5


def test_sky_gets_no_depth(tmp_path):
    lp, rp, _ = layered_pair(tmp_path)
    a, b = load_pair(lp, rp)
    h = a.shape[0]
    model = dense_model(a, b, Epipolar.rectified(a.shape), 0, 14, np.zeros(h), np.full(h, 14.0),
                        radius=3, p1=0.15, p2=1.0, ad_weight=1.0, ad_truncation=20.0)
    labels = np.full(a.shape, 3, np.uint8)
    labels[:10] = 1
    disp, conf, _ = densify(model, labels, np.zeros((0, 2)), np.zeros((0, 2)), semantic=True)
    assert np.isnan(disp[:10]).all() and (conf[:10] == 0).all()
    assert np.isfinite(disp[10:]).all()
